#!/bin/sh
# calibrate-all with its defaults on grids of aspect 5:1 from 100 x 20 to 300 x 60 (odd and even
# ny): per grid eps_inf, B +- its spread, the held-out 1.60's error +- its spread, the rate
# roughness at the fit loads, the evaluations and the wall time. Success (issue: calibration on
# any grid) is the fit finishing, the held-out 1.60 within 5 % and B's spread within 15 %.
#   GRIDS="100x20 105x21 125x25 150x30 175x35 200x40 250x50 300x60" perf/calibration_grids.sh
# Writes perf/results/calibration_grids.{csv,md}; the runs stay in out/calibration_grids/<grid>.
# Wall time on 2 cores: 1-2 minutes a grid up to 150 x 30, several at 200 x 40, tens at 300 x 60.
set -eu
. "$(dirname "$0")/lib.sh"
exe=$PDFATIGUE
perf_build
perf_load_check
grids=${GRIDS:-"100x20 105x21 125x25 150x30 175x35 200x40 250x50 300x60"}
scene=${SCENE:-input/fatigue_paper.toml}
out=out/calibration_grids
res=$PERF_RESULTS
mkdir -p $out
for g in $grids; do
  nx=${g%x*}; ny=${g#*x}
  rm -rf "$out/$g"
  start=$(date +%s.%N)
  rc=0
  $NICE "$exe" calibrate-all "$scene" --out "$out/$g" --quiet --set geometry.nx="$nx" --set geometry.ny="$ny" \
    2> "$out/$g.err" || rc=$?
  end=$(date +%s.%N)
  echo "$g $rc $(awk -v a="$start" -v b="$end" 'BEGIN{print b - a}')" >> "$out/walls.txt.$$"
done
$PY - "$out" "$PERF_COMMIT" "$grids" "$out/walls.txt.$$" > "$res/calibration_grids.md" 3> "$res/calibration_grids.csv" <<'PY'
import json, math, os, sys
out, commit, grids, walls = sys.argv[1], sys.argv[2], sys.argv[3].split(), sys.argv[4]
wall = {}
for line in open(walls):
    g, rc, w = line.split()
    wall[g] = (int(rc), float(w))
csv = os.fdopen(3, "w")
csv.write("grid,exit,eps_inf,B,B_spread,A,A_spread_log,error_1.60,spread_1.60,roughness_1.55,roughness_1.65,evaluations,averaged,wall_s\n")
print(f"Produced by `perf/calibration_grids.sh` at commit {commit}: `calibrate-all input/fatigue_paper.toml` with its "
      "defaults (fit at 1.55 and 1.65, 1.60 predicted) per grid, 2 cores. Spreads: one standard deviation from the "
      "simulated rate's roughness (its spread over notch shifts of 0, 1/3, 2/3 dx, one run's). Averaged: the fit "
      "used each B's mean log rate over the three shifts (B's spread from one run above calibration.max_B_spread).\n")
print("| grid | exit | eps_inf J/m^3 | B | B spread | error at 1.60 | roughness 1.55 / 1.65 | evaluations | averaged | wall s |")
print("|---|---|---|---|---|---|---|---|---|---|")
for g in grids:
    rc, w = wall.get(g, (-1, float("nan")))
    f = os.path.join(out, g, "fatigue_fit.json")
    if rc != 0 or not os.path.exists(f):
        err = open(os.path.join(out, g + ".err")).read().strip().splitlines()
        msg = err[-1][:160] if err else ""
        print(f"| {g} | {rc} | | | | | | | | {w:.0f} |  {msg}")
        csv.write(f"{g},{rc},,,,,,,,,,,,{w:.1f}\n")
        continue
    j = json.load(open(f))
    p = [l for l in j["loads"] if l["role"] == "predicted"]
    e = p[0]["error"] if p else float("nan")
    sp = math.expm1(p[0]["dadN_simulated_spread"]) if p else float("nan")
    r = j["rate_roughness"]
    avg = j.get("rates_averaged_over_shifts", 1)
    print(f"| {g} | 0 | {j['eps_inf']:.0f} | {j['B']:.4f} | {j['B_spread']:.4f} ({100*j['B_spread']/j['B']:.1f} %) | "
          f"{100*e:+.2f} % +- {100*sp:.2f} % | {100*r[0]:.2f} / {100*r[1]:.2f} % | {j['evaluations']} | "
          f"{'3 shifts' if avg > 1 else 'no'} | {w:.0f} |")
    csv.write(f"{g},0,{j['eps_inf']:.6g},{j['B']:.6g},{j['B_spread']:.6g},{j['A']:.6g},{j['A_spread']:.6g},{e:.6g},{sp:.6g},"
              f"{r[0]:.6g},{r[1]:.6g},{j['evaluations']},{avg},{w:.1f}\n")
PY
rm -f "$out/walls.txt.$$"
cat "$res/calibration_grids.md"
