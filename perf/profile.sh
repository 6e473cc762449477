#!/usr/bin/env bash
# profile.sh -- where the time goes in the paper's fatigue case.
#
# What it measures: the paper's fatigue job, shortened,
#     pdfatigue run input/fatigue_paper.toml --set fatigue.target_crack_extension=$PROFILE_DA
#                                            --set output.vtu=false
#   1. `perf stat` (software counters; the hardware ones -- cycles, instructions, branches,
#      cache misses -- where the machine has them: on this VM they are "<not supported>");
#   2. `perf record -g` (event `cycles` where it exists, else the software `cpu-clock` timer) and
#      the top $PROFILE_TOP functions by self time from `perf report --no-children --stdio`;
#   3. only if `perf record` fails (no perf, no permission, no samples) or PROFILE_MODE=callgrind
#      or both: `valgrind --tool=callgrind` on a much smaller case (60 x 12 points, 20 x 4 mm
#      sheet, 0.5 mm of growth) and the top functions from `callgrind_annotate` (exclusive Ir).
#   One OpenMP thread by default, so the profile shows the kernel and not barrier waiting.
#
# Full size (PROFILE_DA=0.003): the run is made twice (stat, then record), about 1-2 minutes in
#   all on this machine; the callgrind fallback adds ~10-30 s (the small case is ~50x slower
#   under valgrind).
#
# Options (env vars):
#   PDFATIGUE=build/pdfatigue   binary, relative to the repo root (built if missing)
#   PROFILE_DA=0.003            fatigue.target_crack_extension (m) of the profiled run
#   PROFILE_THREADS=1           OMP_NUM_THREADS of the profiled runs
#   PROFILE_TOP=15              how many functions to list
#   PROFILE_MODE=auto           auto: perf stat + perf record, callgrind only if record fails;
#                               perf: no callgrind; callgrind: only callgrind; both: all three
#   PROFILE_FREQ=999            perf record sampling frequency (Hz)
#   PROFILE_CALLGRAPH=fp        perf record --call-graph mode (fp = what -g does; dwarf for
#                               binaries without frame pointers: much bigger perf.data)
#   PROFILE_EXTRA=""            extra arguments for the perf run (e.g. "--set geometry.nx=60 ...")
#   PROFILE_CG_ARGS=...         the callgrind case's overrides (default: the 60 x 12 case above)
#   PROFILE_OUT=perf/results    where profile.md, profile_top.csv and profile/*.txt go
#   PROFILE_WORK=out/profile    perf.data, callgrind.out and the run folders (big; out/ is ignored)
#
# Output: Markdown on stdout and in perf/results/profile.md; perf/results/profile_top.csv
#   (tool,rank,self_pct,dso,symbol); the full reports in perf/results/profile/.
set -euo pipefail
. "$(dirname "$0")/lib.sh"

DA=${PROFILE_DA:-0.003}
THR=${PROFILE_THREADS:-1}
TOP=${PROFILE_TOP:-15}
MODE=${PROFILE_MODE:-auto}
FREQ=${PROFILE_FREQ:-999}
CALLGRAPH=${PROFILE_CALLGRAPH:-fp}
EXTRA=${PROFILE_EXTRA:-}
CG_ARGS=${PROFILE_CG_ARGS:-"--set geometry.nx=60 --set geometry.ny=12 --set geometry.length=0.02 --set geometry.height=0.004 --set geometry.notch_length=0.008 --set fatigue.target_crack_extension=0.0005"}
OUTROOT=${PROFILE_OUT:-perf/results}
REP=$OUTROOT/profile
WORK=${PROFILE_WORK:-out/profile}
SCENE=input/fatigue_paper.toml

case $MODE in auto|perf|callgrind|both) ;; *) echo "error: PROFILE_MODE=$MODE (auto|perf|callgrind|both)" >&2; exit 2 ;; esac
perf_build

apt_install() { perf_apt "$1"; }  # $1 = package

# fatigue.fit_from (0.002 m in the scene) must be below the target extension, or the run is
# refused (exit 2); for short runs put it at half the target (it only changes the da/dN fit).
fit_from_for() {  # $1 = target da (m)
  awk -v a="$1" 'BEGIN{ if (a <= 0.002) printf "--set fatigue.fit_from=%g", a / 2 }'
}
# the target extension named last in a list of arguments (for fit_from_for)
da_in() { echo "$*" | tr ' ' '\n' | sed -n 's/^fatigue\.target_crack_extension=//p' | tail -1; }

mkdir -p "$REP" "$WORK"
md=$OUTROOT/profile.md
csv=$OUTROOT/profile_top.csv
echo "tool,rank,self_pct,dso,symbol" > "$csv"
: > "$md"
say() { echo "$*" >> "$md"; }
short() { awk -v n=140 '{ if (length($0) > n) print substr($0, 1, n - 3) "..."; else print }'; }

perf_args="--set output.vtu=false --set fatigue.target_crack_extension=$DA"
ff=$(fit_from_for "$(da_in $perf_args $EXTRA)")
perf_args="$perf_args $ff $EXTRA"
record_ok=0

if [ "$MODE" != callgrind ]; then
  command -v perf >/dev/null 2>&1 || apt_install linux-perf
  if ! command -v perf >/dev/null 2>&1; then
    echo "warning: no perf; falling back to callgrind" >&2
  else
    # ---- perf stat
    echo "[perf stat] $SCENE $perf_args (OMP_NUM_THREADS=$THR) ..." >&2
    rc=0
    # shellcheck disable=SC2086
    OMP_NUM_THREADS=$THR nice -n 19 perf stat -o "$REP/perf_stat.txt" \
      -e task-clock,context-switches,cpu-migrations,page-faults,cycles,instructions,branches,branch-misses,cache-references,cache-misses \
      -- "$PDFATIGUE" run $SCENE --out "$WORK/stat_run" --quiet $perf_args 2> "$WORK/stat_run.err" || rc=$?
    if [ "$rc" != 0 ]; then
      echo "error: the profiled run exited $rc:" >&2; cat "$WORK/stat_run.err" >&2; exit "$rc"
    fi
    hw=1
    grep -q '<not supported>.*cycles' "$REP/perf_stat.txt" && hw=0
    say "## perf stat: \`pdfatigue run $SCENE $perf_args\`, OMP_NUM_THREADS=$THR"
    say ""
    say '```'
    grep -v '^#' "$REP/perf_stat.txt" | sed '/^[[:space:]]*$/d' >> "$md"
    say '```'
    [ $hw = 1 ] || say "Hardware counters are not available on this machine (\`<not supported>\`): only the software counters count; perf record samples the \`cpu-clock\` timer."
    say ""

    # ---- perf record -g
    ev=cycles; [ $hw = 1 ] || ev=cpu-clock
    echo "[perf record -g, event $ev, $FREQ Hz] same run ..." >&2
    rc=0
    # shellcheck disable=SC2086
    OMP_NUM_THREADS=$THR nice -n 19 perf record -e $ev -F "$FREQ" --call-graph "$CALLGRAPH" \
      -o "$WORK/perf.data" -- "$PDFATIGUE" run $SCENE --out "$WORK/record_run" --quiet $perf_args \
      > "$WORK/record.log" 2>&1 || rc=$?
    if [ "$rc" = 0 ] && [ -s "$WORK/perf.data" ]; then
      perf report -i "$WORK/perf.data" --no-children --stdio -g none --sort dso,symbol \
        > "$REP/perf_report_flat.txt" 2> /dev/null || rc=$?
      perf report -i "$WORK/perf.data" --no-children --stdio --sort symbol --percent-limit 2 \
        > "$REP/perf_report_callgraph.txt" 2> /dev/null || true
    fi
    # flat lines: "  66.67%  pdfatigue  [.] pdf::compute_forces   -   -"
    grep -E '^ +[0-9.]+%' "$REP/perf_report_flat.txt" 2>/dev/null | head -n "$TOP" \
      | sed -E 's/[[:space:]]+-[[:space:]]+-[[:space:]]*$//; s/[[:space:]]+$//' > "$WORK/top.txt" || true
    if [ "$rc" = 0 ] && [ -s "$WORK/top.txt" ]; then
      record_ok=1
      samples=$(sed -n 's/^# Samples: *\([0-9KM.]*\).*/\1/p' "$REP/perf_report_flat.txt" | head -1)
      wall=$(/usr/bin/python3 -c "import json; print('%.1f' % json.load(open('$WORK/record_run/summary.json'))['results']['wall_s'])" 2>/dev/null || echo "?")
      say "## perf record -g ($ev, $FREQ Hz, $samples samples; run wall ${wall} s): top $TOP by self time"
      say ""
      say "| # | self % | object | function |"
      say "|---:|---:|---|---|"
      n=0
      while read -r pct dso _kind sym; do
        n=$((n + 1))
        sym=$(echo "$sym" | short)
        say "| $n | ${pct%\%} | $dso | \`$sym\` |"
        printf 'perf,%d,%s,%s,"%s"\n' "$n" "${pct%\%}" "$dso" "$(echo "$sym" | sed 's/"/""/g')" >> "$csv"
      done < "$WORK/top.txt"
      say ""
      say "Full reports: \`$REP/perf_report_flat.txt\`, \`$REP/perf_report_callgraph.txt\` (call graph, entries >= 2 %)."
      say ""
    else
      echo "warning: perf record failed (exit $rc); see $WORK/record.log; falling back to callgrind" >&2
      tail -5 "$WORK/record.log" >&2 || true
    fi
  fi
fi

if [ "$MODE" = callgrind ] || [ "$MODE" = both ] || { [ "$MODE" = auto ] && [ $record_ok = 0 ]; }; then
  command -v valgrind >/dev/null 2>&1 || apt_install valgrind
  cg_args="--set output.vtu=false $CG_ARGS"
  cg_args="$cg_args $(fit_from_for "$(da_in $cg_args)")"
  echo "[callgrind] $SCENE $cg_args (OMP_NUM_THREADS=$THR) ..." >&2
  rm -f "$WORK/callgrind.out"
  rc=0
  # shellcheck disable=SC2086
  OMP_NUM_THREADS=$THR nice -n 19 valgrind --tool=callgrind --callgrind-out-file="$WORK/callgrind.out" \
    "$PDFATIGUE" run $SCENE --out "$WORK/callgrind_run" --quiet $cg_args > "$WORK/callgrind.log" 2>&1 || rc=$?
  [ "$rc" = 0 ] || { echo "error: callgrind run exited $rc; see $WORK/callgrind.log" >&2; tail -5 "$WORK/callgrind.log" >&2; exit 3; }
  callgrind_annotate --inclusive=no "$WORK/callgrind.out" > "$REP/callgrind_annotate.txt" 2> /dev/null
  total=$(sed -n 's/^ *\([0-9,]*\) (100.0%) *PROGRAM TOTALS.*/\1/p' "$REP/callgrind_annotate.txt" | head -1)
  say "## callgrind (exclusive instructions, Ir = $total): \`pdfatigue run $SCENE $cg_args\`"
  say ""
  say "| # | self % | Ir | function | object |"
  say "|---:|---:|---:|---|---|"
  # lines: "2,556,919,280 (85.72%)  ???:pdf::compute_forces(...) [clone ._omp_fn.0] [/path/obj]"
  grep -E '^ *[0-9,]+ \( *[0-9.]+%\) ' "$REP/callgrind_annotate.txt" | grep -v 'PROGRAM TOTALS' | head -n "$TOP" \
  | sed -E 's/^ *([0-9,]+) \( *([0-9.]+)%\) +(.*) \[([^]]*)\]$/\1\t\2\t\3\t\4/' \
  | { n=0; while IFS="$(printf '\t')" read -r ir pct fn obj; do
        n=$((n + 1)); fn=${fn#\?\?\?:}; fn=$(echo "$fn" | short)
        say "| $n | $pct | $ir | \`$fn\` | $(basename "$obj") |"
        printf 'callgrind,%d,%s,%s,"%s"\n' "$n" "$pct" "$(basename "$obj")" "$(echo "$fn" | sed 's/"/""/g')" >> "$csv"
      done; }
  say ""
  say "Full report: \`$REP/callgrind_annotate.txt\` (data: \`$WORK/callgrind.out\`, open with kcachegrind)."
fi

cat "$md"
echo
echo "wrote $md and $csv (reports in $REP/, raw data in $WORK/)"
