#!/bin/sh
# Numerical stress test on the paper's sheet (150 x 30, 20 mm notch): for each case, one
# equilibrium solve and a short fatigue run (STRESS_DA, default 2 mm), each either converging or
# stopping with a message naming the limit it hit (exit 3) - never NaN output.
# Cases: lambda_bulk 1.0-3.0; K/mu 10, 50, 1e3, 1e4; horizon_factor 2.015-4.015; a time step
# at and beyond the stability limit (density_safety 1, 0.5, 0.2).
# Full size: about 10-20 minutes on 2 cores. Env: PDFATIGUE (binary), STRESS_DA (m),
# STRESS_FATIGUE=0 to skip the fatigue runs. Writes perf/results/stress.md.
set -u
. "$(dirname "$0")/lib.sh"
exe=$PDFATIGUE
perf_build
perf_load_check
da=${STRESS_DA:-0.002}
fat=${STRESS_FATIGUE:-1}
out=perf/results/stress
mkdir -p "$out"
md=perf/results/stress.md
printf '| case | equilibrium | iterations | fatigue to %s mm | N at end | restarts | message |\n|---|---|---|---|---|---|---|\n' \
  "$(awk "BEGIN{print $da * 1000}")" > "$md"
field() { /usr/bin/python3 -c "import json,sys; r=json.load(open(sys.argv[1]))['results']; print(r.get(sys.argv[2], '-'))" "$1" "$2" 2>/dev/null || echo -; }
run_case() {
  label=$1; shift
  $NICE "$exe" run input/pure_shear_notched.toml --out "$out/$label/eq" --quiet "$@" 2>"$out/$label.eq.err"
  rc=$?
  eq=$([ $rc -eq 0 ] && echo converged || echo "exit $rc")
  it=$([ $rc -eq 0 ] && field "$out/$label/eq/summary.json" iterations || echo -)
  msg=$(tail -c 160 "$out/$label.eq.err" | tr '\n|' '  ')
  fres=-; fn=-; frs=-
  if [ "$fat" = 1 ]; then
    $NICE "$exe" run input/fatigue_paper.toml --out "$out/$label/fat" --quiet --set output.vtu=false \
      --set fatigue.target_crack_extension="$da" --set fatigue.fit_from=0 "$@" 2>"$out/$label.fat.err"
    frc=$?
    if [ $frc -eq 0 ]; then
      fres=$(field "$out/$label/fat/summary.json" stop_reason)
      fn=$(field "$out/$label/fat/summary.json" final_cycles | cut -c1-8)
      frs=$(field "$out/$label/fat/summary.json" solver_restarts)
    else
      fres="exit $frc"; msg="$msg $(tail -c 160 "$out/$label.fat.err" | tr '\n|' '  ')"
    fi
  fi
  printf '| %s | %s | %s | %s | %s | %s | %s |\n' "$label" "$eq" "$it" "$fres" "$fn" "$frs" "$msg" | tee -a "$md"
}
mu=3060
for l in 1.0 1.3 1.65 2.0 2.5 3.0; do run_case "lambda_$l" --set loading.lambda_bulk=$l; done
for k in 10 50 1000 10000; do run_case "K_over_mu_$k" --set material.bulk_modulus=$((k * mu)); done
for h in 2.015 2.515 3.015 3.515 4.015; do run_case "horizon_$h" --set peridynamics.horizon_factor=$h; done
for s in 1 0.5 0.2; do run_case "density_safety_$s" --set solver.density_safety=$s; done
echo "table: $md"
