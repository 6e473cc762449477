#!/bin/sh
# Grid refinement of the predictive calibration: `pdfatigue calibrate-all` (eps_inf from the
# crack-tip study at the threshold load, then A and B fitted at 1.55 and 1.65, 1.60 predicted)
# at each grid, then the calibrated scene run as it is at 1.65 to da = 15 mm. The horizon is
# 3.015 dx, so it shrinks with the grid. Prints a Markdown table and writes
# perf/results/refinement.{csv,md}; the runs stay in out/refinement/<grid>.
#   GRIDS="75x15 150x30 300x60" perf/refinement.sh
# calibration.fit_tolerance is the default (0.5 %) except at 300 x 60, where the simulated rate
# ratio jumps by a few per cent as B moves (perf/results/refinement.md): there 1.5 %
# (TOL_300x60 overrides it).
# Wall time on 2 cores: seconds at 75 x 15, about 2 minutes at 150 x 30, tens of minutes at 300 x 60.
# FIXED_HORIZON_MM=1.005 keeps the horizon instead (the paper's delta; horizon_factor = delta / dx
# per grid, e.g. 4.02 at 200 x 40 and 5.025 at 250 x 50): the refinement that asks whether the
# fatigue constants belong to the gel. Its runs go to out/refinement_fixed/<grid> and its tables
# to perf/results/refinement_fixed.{csv,md}. RESULT=NAME writes perf/results/NAME.{csv,md} instead
# (a grid added to a table measured before, at its own commit).
set -eu
. "$(dirname "$0")/lib.sh"
exe=$PDFATIGUE
perf_build
perf_load_check
grids=${GRIDS:-"75x15 150x30 300x60"}
scene=${SCENE:-input/fatigue_paper.toml}
out=out/refinement
name=refinement
[ -n "${FIXED_HORIZON_MM:-}" ] && out=out/refinement_fixed && name=refinement_fixed
name=${RESULT:-$name}
res=perf/results
mkdir -p $out $res
py=$PY
commit=$PERF_COMMIT
for g in $grids; do
  nx=${g%x*}; ny=${g#*x}
  d=$out/$g
  tol=0.005
  [ "$g" = 300x60 ] && tol=${TOL_300x60:-0.015}
  hf=3.015
  [ -n "${FIXED_HORIZON_MM:-}" ] && hf=$(awk "BEGIN{printf \"%.6g\", ${FIXED_HORIZON_MM} * $nx / 50}")
  # The crack-tip study's iteration cap (calibration.max_iterations, 600) grows with the bonds a
  # tip advance breaks, as (delta/dx)^2: at 250 x 50 with the paper's delta (5.025) 600 iterations
  # took the tip 2.83 of its 5 mm.
  its=$(awk "BEGIN{printf \"%d\", 600 * ($hf / 3.015)^2 + 0.5}")
  if $NICE "$exe" calibrate-all "$scene" --out "$d/cal" --quiet --set geometry.nx="$nx" --set geometry.ny="$ny" \
      --set peridynamics.horizon_factor="$hf" --set calibration.fit_tolerance="$tol" \
      --set calibration.max_iterations="$its" 2> "$d.err"; then
    $NICE "$exe" run "$d/cal/calibrated.toml" --out "$d/run" --quiet --set output.vtu=false 2>> "$d.err" || true
  fi
done
$py - "$out" "$commit" "$grids" > $res/$name.md 3> $res/$name.csv <<'PY'
import json, os, sys
out, commit, grids = sys.argv[1], sys.argv[2], sys.argv[3].split()
csv = os.fdopen(3, "w")
csv.write("grid,dx_mm,horizon_mm,fit_tolerance,eps_inf,A,A_per_kJ_per_m3,B,dadN_1.60_experiment,dadN_1.60_predicted,error_1.60,"
          "N_5mm,N_10mm,N_15mm,dadN_1.65_run,calibrate_all_wall_s,run_wall_s\n")
print(f"Produced by `perf/refinement.sh` at commit {commit}: `calibrate-all` at each grid (fit at 1.55 and 1.65), "
      "then its calibrated.toml run at 1.65 to 15 mm.\n")
print("| grid | dx mm | delta mm | fit tolerance | eps_inf kJ/m^3 | B | A per (kJ/m^3)^B | da/dN 1.60 predicted (error) | N 5 / 10 / 15 mm "
      "(paper 2564 / 5211 / 7782) | calibrate-all s | run s |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for g in grids:
    f = f"{out}/{g}/cal/fatigue_fit.json"
    if not os.path.exists(f):
        err = open(f"{out}/{g}.err").read().strip().replace("\n", " ")[:160]
        print(f"| {g} | failed: {err} |||||||||")
        continue
    j = json.load(open(f))
    p = [l for l in j["loads"] if l["role"] == "predicted"]
    p = p[0] if p else None
    rs = f"{out}/{g}/run/summary.json"
    r = json.load(open(rs))["results"] if os.path.exists(rs) else None
    n = [r["cycles_at_da_mm"][k] if r else None for k in ("5", "10", "15")]
    fmt = lambda v: "-" if v is None else f"{v:.0f}"
    gr = j["grid"]
    tol = j["scene"]["calibration"]["fit_tolerance"]
    csv.write(f"{g},{1e3 * gr['dx_m']:.5g},{1e3 * gr['horizon_m']:.5g},{tol:g},{j['eps_inf']:.6g},{j['A']:.6g},"
              f"{j['A_per_kJ_per_m3']:.6g},{j['B']:.6g},{p['dadN_experiment'] if p else ''},"
              f"{p['dadN_simulated'] if p else ''},{p['error'] if p else ''},"
              + ",".join("" if v is None else f"{v:.6g}" for v in n)
              + f",{r['dadN_mm_per_cycle'] if r else ''},{j['wall_s']:.1f},{r['wall_s'] if r else ''}\n")
    pred = f"{p['dadN_simulated']:.4e} ({100 * p['error']:+.2f} %)" if p else "-"
    print(f"| {g} | {1e3 * gr['dx_m']:.4g} | {1e3 * gr['horizon_m']:.4g} | {100 * tol:g} % | {j['eps_inf'] / 1e3:.3f} | {j['B']:.4f} | "
          f"{j['A_per_kJ_per_m3']:.4g} | {pred} | {' / '.join(fmt(v) for v in n)} | {j['wall_s']:.0f} | "
          f"{'-' if not r else round(r['wall_s'])} |")
PY
cat $res/$name.md
