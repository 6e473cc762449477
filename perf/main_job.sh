#!/bin/sh
# The main job (input/fatigue_paper.toml, the paper's fatigue case) timed as whole processes
# (/usr/bin/time: output finished after the summary's wall_s still counts), side by side with
# another build in one alternation: 2 threads with a VTU every step, 2 threads without VTU, and
# 1 thread pinned to one core (taskset -c 0) with VTU. Each binary's best of MAIN_JOB_REPEAT
# (default 3) per case; the ratios other / this build, and 1 thread / 2 threads of each. Checks
# that both builds' crack_growth.csv agree in every column but wall_s (prints "same" or the
# first differing line), and prints each build's N(5 / 10 / 15 mm).
#
#   MAIN_JOB_OTHER=BINARY   the build to compare with (e.g. one of commit 3f1922f:
#                           `git worktree add /tmp/base 3f1922f && cmake -S /tmp/base -B /tmp/base/b
#                           -DCMAKE_BUILD_TYPE=Release && cmake --build /tmp/base/b --target pdfatigue`);
#                           without it only this build is timed
#   MAIN_JOB_REPEAT=3       alternating rounds
#
# About 2 minutes a round with another build. Writes $PERF_RESULTS/main_job.md.
set -eu
. "$(dirname "$0")/lib.sh"
perf_build
perf_load_check
rep=${MAIN_JOB_REPEAT:-3}
other=${MAIN_JOB_OTHER:-}
[ -z "$other" ] || [ -x "$other" ] || { echo "error: MAIN_JOB_OTHER=$other is not an executable" >&2; exit 2; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
bins="this"
[ -n "$other" ] && bins="this other"
path_of() { if [ "$1" = this ]; then echo "$PDFATIGUE"; else echo "$other"; fi; }
cases="vtu2 novtu2 vtu1"
run_case() {  # build case -> seconds on stdout
  exe=$(path_of "$1")
  rm -rf "$tmp/o_$1"
  case $2 in
    vtu2) OMP_NUM_THREADS=2 /usr/bin/time -f %e -o "$tmp/t" $NICE "$exe" run input/fatigue_paper.toml --out "$tmp/o_$1" --quiet ;;
    novtu2) OMP_NUM_THREADS=2 /usr/bin/time -f %e -o "$tmp/t" $NICE "$exe" run input/fatigue_paper.toml --out "$tmp/o_$1" --quiet --set output.vtu=false ;;
    vtu1) OMP_NUM_THREADS=1 /usr/bin/time -f %e -o "$tmp/t" $NICE taskset -c 0 "$exe" run input/fatigue_paper.toml --out "$tmp/o_$1" --quiet ;;
  esac >/dev/null
  tail -1 "$tmp/t"
}
k=0
while [ "$k" -lt "$rep" ]; do
  for c in $cases; do
    for b in $bins; do
      run_case "$b" "$c" >> "$tmp/$b.$c"
      cp "$tmp/o_$b/crack_growth.csv" "$tmp/$b.csv"
      cp "$tmp/o_$b/summary.json" "$tmp/$b.json"
    done
  done
  k=$((k + 1))
done
best() { sort -g "$1" | head -1; }
out="$PERF_RESULTS/main_job.md"
{
  echo "# The main job side by side (perf/main_job.sh at $PERF_COMMIT)"
  echo
  echo "Best of $rep alternating rounds, whole process (/usr/bin/time), seconds; other: ${other:-none}."
  echo
  echo "| build | 2 threads, VTU | 2 threads, no VTU | 1 thread, VTU | 1 / 2 threads (VTU) | N 5 / 10 / 15 mm |"
  echo "|---|---|---|---|---|---|"
  for b in $bins; do
    v2=$(best "$tmp/$b.vtu2"); n2=$(best "$tmp/$b.novtu2"); v1=$(best "$tmp/$b.vtu1")
    N=$($PY -c "import json,sys; c=json.load(open(sys.argv[1]))['results']['cycles_at_da_mm']; print(' / '.join('%.1f' % c[k] for k in ('5','10','15')))" "$tmp/$b.json")
    echo "| $b | $v2 | $n2 | $v1 | $(awk -v a="$v1" -v b="$v2" 'BEGIN{printf "%.2fx", a/b}') | $N |"
  done
  if [ -n "$other" ]; then
    echo
    for c in $cases; do
      echo "- $c: other / this = $(awk -v a="$(best "$tmp/other.$c")" -v b="$(best "$tmp/this.$c")" 'BEGIN{printf "%.2fx", a/b}')"
    done
    # The columns both builds write, less wall_s.
    $PY - "$tmp/this.csv" "$tmp/other.csv" <<'PYEOF'
import csv, sys
a, b = (list(csv.DictReader(open(f))) for f in sys.argv[1:3])
cols = [c for c in a[0] if c in b[0] and c != "wall_s"]
diff = [(k, c) for k in range(max(len(a), len(b))) for c in cols
        if k >= len(a) or k >= len(b) or a[k][c] != b[k][c]]
print(f"- crack_growth.csv, the {len(cols)} columns both write but wall_s: " +
      ("same" if not diff else f"differs from row {diff[0][0]} ({diff[0][1]}), {len(diff)} values"))
PYEOF
  fi
} > "$out"
cat "$out"
