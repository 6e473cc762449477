#!/usr/bin/env bash
# scaling.sh -- OpenMP strong scaling and memory of pdfatigue's explicit step.
#
# What it measures: `pdfatigue bench input/pure_shear_notched.toml` on 150 x 30 (5,400 points
#   with the grips) and 600 x 120 (75,600 points) with OMP_NUM_THREADS = 1, 2, 4, 8, 16 (only the
#   counts <= `nproc`), each under `/usr/bin/time -v`: point-steps/s, speedup and parallel
#   efficiency against 1 thread of the same grid, peak resident memory (whole process, setup
#   included) and bytes per bond = peak RSS / bonds.
#   Optionally (SCALING_FATIGUE=1) one fatigue run on 600 x 120:
#   `pdfatigue run input/fatigue_paper.toml --set geometry.nx=600 --set geometry.ny=120
#    --set output.vtu=false --set fatigue.target_crack_extension=$SCALING_DA` under /usr/bin/time -v:
#   wall time, peak memory, steps, cycles and solver iterations.
#
# Full size: the bench part takes about 1-2 minutes on this 2-core machine (200 steps; the 600 x 120
#   runs dominate, ~20 s at 1 thread). The fatigue run is long: many minutes even for
#   SCALING_DA=0.002 (2 mm of growth at 4x the paper's resolution), which is why it is opt-in.
#
# Options (env vars):
#   PDFATIGUE=build/pdfatigue          binary, relative to the repo root (built if missing)
#   SCALING_GRIDS="150x30 600x120"     nx x ny grids (length/height stay 5; nx = 5 ny)
#   SCALING_THREADS="1 2 4 8 16"       thread counts; those above `nproc` are skipped
#   SCALING_STEPS=200                  timed steps per bench
#   SCALING_REPEAT=3                   the thread counts are run in turn this many times and each
#                                      one's fastest run is kept (this VM's second core comes and
#                                      goes: single runs of 600 x 120 gave 1.52x to 1.95x)
#   SCALING_FATIGUE=0                  1: also the 600 x 120 fatigue run
#   SCALING_DA=0.002                   its fatigue.target_crack_extension (m); at or below 2 mm
#                                      fatigue.fit_from is set to half of it (else exit 2)
#   SCALING_FATIGUE_THREADS=$(nproc)   its OMP_NUM_THREADS
#   SCALING_FATIGUE_GRID=600x120       its grid
#   SCALING_OUT=perf/results           where scaling.csv / scaling.md (and scaling_fatigue.csv)
#                                      and the run folders (scaling/<grid>_t<threads>/) go
set -euo pipefail
. "$(dirname "$0")/lib.sh"

GRIDS=${SCALING_GRIDS:-"150x30 600x120"}
THREADS=${SCALING_THREADS:-"1 2 4 8 16"}
STEPS=${SCALING_STEPS:-200}
REPEAT=${SCALING_REPEAT:-3}
OUTROOT=${SCALING_OUT:-perf/results}
RUNS=$OUTROOT/scaling
NPROC=$(nproc)

perf_build
[ -x /usr/bin/time ] || perf_apt time

json() {  # $1 = file, $2 = python expression on d
  $PY -c "import json,sys; d=json.load(open(sys.argv[1])); print($2)" "$1"
}
rss_kb() { sed -n 's/^[[:space:]]*Maximum resident set size (kbytes): *//p' "$1"; }
elapsed_s() {  # "Elapsed (wall clock) time (h:mm:ss or m:ss): 1:02.33" -> seconds
  sed -n 's/^[[:space:]]*Elapsed (wall clock) time[^:]*: *//p' "$1" \
    | awk -F: '{s = 0; for (i = 1; i <= NF; i++) s = s * 60 + $i; print s}'
}

mkdir -p "$RUNS"
csv=$OUTROOT/scaling.csv
md=$OUTROOT/scaling.md
echo "grid,threads,points,bonds,steps,wall_s,point_steps_per_s,ns_per_bond_step,speedup,efficiency,peak_rss_mb,bytes_per_bond" > "$csv"
{
  echo "| grid | threads | points | bonds | point-steps/s | ns/bond-step | speedup | efficiency | peak RSS (MB) | bytes/bond |"
  echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
} > "$md"

echo "pdfatigue: $PDFATIGUE    nproc: $NPROC    steps: $STEPS" >&2
perf_load_check
for g in $GRIDS; do
  nx=${g%x*}; ny=${g#*x}
  declare -A best=()
  for ((rep = 1; rep <= REPEAT; rep++)); do
    for t in $THREADS; do
      if [ "$t" -gt "$NPROC" ]; then
        [ "$rep" -gt 1 ] || echo "[$g] skipping $t threads (nproc = $NPROC)" >&2
        continue
      fi
      d=$RUNS/${g}_t${t}_r$rep
      mkdir -p "$d"
      echo "[$g] $t thread(s), $STEPS steps, run $rep of $REPEAT ..." >&2
      OMP_NUM_THREADS=$t nice -n 19 /usr/bin/time -v -o "$d/time.txt" \
        "$PDFATIGUE" bench input/pure_shear_notched.toml --steps "$STEPS" --out "$d" --quiet \
        --set output.vtu=false --set geometry.nx="$nx" --set geometry.ny="$ny" 2> "$d/stderr.txt" \
        || { echo "error: bench failed on $g, $t threads:" >&2; cat "$d/stderr.txt" >&2; exit 3; }
      b=$d/bench.json
      read -r pts bonds steps wall rate nsb thr <<<"$(json "$b" '" ".join(str(d["results"][k]) for k in
        ("points","bonds","steps","wall_s","point_steps_per_s","ns_per_bond_step","threads"))')"
      [ "$thr" = "$t" ] || echo "warning: asked for $t threads, bench.json says $thr" >&2
      rss=$(rss_kb "$d/time.txt")
      old=${best[$t]:-}
      if [ -z "$old" ] || awk -v a="$rate" -v b="${old%% *}" 'BEGIN{exit !(a > b)}'; then
        best[$t]="$rate $pts $bonds $steps $wall $nsb $rss"
      fi
    done
  done
  base=""
  for t in $THREADS; do
    [ -n "${best[$t]:-}" ] || continue
    read -r rate pts bonds steps wall nsb rss <<<"${best[$t]}"
    [ -n "$base" ] || base=$rate
    awk -v OFS=, -v csv="$csv" -v md="$md" -v g="$g" -v t="$t" -v pts="$pts" -v bonds="$bonds" \
        -v steps="$steps" -v wall="$wall" -v rate="$rate" -v nsb="$nsb" -v base="$base" -v rss="$rss" 'BEGIN{
      sp = rate / base; eff = sp / t; mb = rss / 1024; bpb = rss * 1024 / bonds
      print g, t, pts, bonds, steps, wall, rate, nsb, sp, eff, mb, bpb >> csv
      printf "| %s | %d | %d | %d | %.4g | %.1f | %.2f | %.0f %% | %.1f | %.0f |\n",
             g, t, pts, bonds, rate, nsb, sp, 100 * eff, mb, bpb >> md
    }'
  done
  unset best
done
echo "Each thread count's fastest of $REPEAT runs in turn ($STEPS steps each)." >> "$md"
echo
cat "$md"
echo
echo "wrote $csv and $md (raw runs in $RUNS/)"

if [ "${SCALING_FATIGUE:-0}" = 1 ]; then
  da=${SCALING_DA:-0.002}
  ft=${SCALING_FATIGUE_THREADS:-$NPROC}
  fg=${SCALING_FATIGUE_GRID:-600x120}
  fnx=${fg%x*}; fny=${fg#*x}
  d=$RUNS/fatigue_${fg}_t$ft
  mkdir -p "$d"
  echo >&2
  echo "[fatigue $fg] $ft thread(s), target_crack_extension = $da m (this takes a while) ..." >&2
  # fatigue.fit_from (0.002 m in the scene) must be below the target, or the run is refused
  ff=$(awk -v a="$da" 'BEGIN{ if (a <= 0.002) printf "--set fatigue.fit_from=%g", a / 2 }')
  rc=0
  # shellcheck disable=SC2086
  OMP_NUM_THREADS=$ft nice -n 19 /usr/bin/time -v -o "$d/time.txt" \
    "$PDFATIGUE" run input/fatigue_paper.toml --out "$d" --quiet --set output.vtu=false \
    --set geometry.nx="$fnx" --set geometry.ny="$fny" --set fatigue.target_crack_extension="$da" $ff \
    > "$d/stdout.txt" 2> "$d/stderr.txt" || rc=$?
  fcsv=$OUTROOT/scaling_fatigue.csv
  echo "grid,threads,target_da_m,exit_code,wall_s,elapsed_s,peak_rss_mb,steps,final_cycles,solver_iterations_total" > "$fcsv"
  rss=$(rss_kb "$d/time.txt"); el=$(elapsed_s "$d/time.txt")
  if [ -f "$d/summary.json" ]; then
    read -r wall steps cyc its <<<"$(json "$d/summary.json" '" ".join(str(d["results"].get(k)) for k in
      ("wall_s","steps","final_cycles","solver_iterations_total"))')"
  else
    wall=""; steps=""; cyc=""; its=""
  fi
  echo "$fg,$ft,$da,$rc,$wall,$el,$(awk -v r="$rss" 'BEGIN{printf "%.1f", r/1024}'),$steps,$cyc,$its" >> "$fcsv"
  echo
  echo "| fatigue run | threads | da target (m) | exit | wall s (summary) | elapsed s (time -v) | peak RSS (MB) | steps | cycles | solver iterations |"
  echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
  tail -1 "$fcsv" | awk -F, 'function f(x, p) { return x == "" || x == "None" ? "-" : sprintf(p, x) }
    {printf "| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |\n", $1, $2, $3, $4, f($5, "%.1f"),
            f($6, "%.1f"), $7, $8, f($9, "%.0f"), $10}'
  echo
  echo "wrote $fcsv (run in $d/)"
  [ "$rc" = 0 ] || { echo "warning: the fatigue run exited $rc; see $d/stderr.txt" >&2; tail -5 "$d/stderr.txt" >&2; }
fi
