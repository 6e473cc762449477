#!/bin/sh
# The fatigue-law fit (`pdfatigue calibrate-fatigue`) on the paper's grid: the default fit
# (1.55 and 1.65, 1.60 predicted), leave-one-out (fit on each pair, predict the third), all three
# loads (least squares), the rate window (calibration.fit_extension 6 mm against 4 and 10 mm)
# and the same fit on one thread (A and B must be the same bits). Prints a Markdown table and
# writes perf/results/fatigue_fit.{csv,md}; the runs are kept in out/fatigue_fit/<variant>.
#   SCENE=input/fatigue_paper.toml perf/fatigue_fit.sh [variant ...]   (default: all below)
# About 50 s per variant on 2 cores (the one-thread variant about 90 s).
set -eu
. "$(dirname "$0")/lib.sh"
exe=$PDFATIGUE
perf_build
perf_load_check
scene=${SCENE:-input/fatigue_paper.toml}
out=out/fatigue_fit
res=perf/results
mkdir -p $out $res
py=$PY
variants=${*:-"default loo_1.65 loo_1.55 all3 window4 window10 threads1"}
args_of() {
  case $1 in
    default|threads1) echo "" ;;
    loo_1.65) echo "--set calibration.fit_loads=[1.55,1.60]" ;;
    loo_1.55) echo "--set calibration.fit_loads=[1.60,1.65]" ;;
    all3) echo "--set calibration.fit_loads=[1.55,1.60,1.65]" ;;
    window4) echo "--set calibration.fit_extension=0.004" ;;
    window10) echo "--set calibration.fit_extension=0.010" ;;
    *) echo "unknown variant $1" >&2; exit 2 ;;
  esac
}
commit=$PERF_COMMIT
csv=$res/fatigue_fit.csv
md=$res/fatigue_fit.md
echo "variant,fit_loads,A,B,A_per_kJ_per_m3,window_mm,evaluations,fatigue_runs,wall_s,load,role,dadN_experiment,dadN_simulated,error" > $csv
{
  echo "Produced by \`perf/fatigue_fit.sh\` at commit $commit ($(nproc) cores; scene $scene)."
  echo
  echo "| variant | fit loads | B | A per (kJ/m^3)^B | window mm | evaluations | wall s | 1.55 | 1.60 | 1.65 |"
  echo "|---|---|---|---|---|---|---|---|---|---|"
} > $md
for v in $variants; do
  d=$out/$v
  threads=${OMP_NUM_THREADS:-$(nproc)}
  [ "$v" = threads1 ] && threads=1
  # shellcheck disable=SC2046
  if ! OMP_NUM_THREADS=$threads $NICE "$exe" calibrate-fatigue "$scene" --out "$d" --quiet $(args_of $v) 2> "$d.err"; then
    echo "| $v | failed: $(head -c 160 "$d.err" | tr '\n|' '  ') |||||||||" >> $md
    continue
  fi
  $py - "$d/fatigue_fit.json" "$v" >> $csv <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
fl = ";".join(f"{l['lambda_bulk']:g}" for l in j["loads"] if l["role"] == "fit")
for l in j["loads"]:
    print(f"{sys.argv[2]},{fl},{j['A']:.10g},{j['B']:.10g},{j['A_per_kJ_per_m3']:.6g},"
          f"{j['rate_window_mm'][0]:g}-{j['rate_window_mm'][1]:g},{j['evaluations']},{j['fatigue_runs']},"
          f"{j['wall_s']:.1f},{l['lambda_bulk']:g},{l['role']},{l['dadN_experiment']:.6g},"
          f"{l['dadN_simulated']:.6g},{l['error']:.5f}")
PY
  $py - "$d/fatigue_fit.json" "$v" >> $md <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
cell = {f"{l['lambda_bulk']:.2f}": ("" if l["role"] == "fit" else "**") + f"{100 * l['error']:+.2f} %"
        + ("" if l["role"] == "fit" else " (pred.)**") for l in j["loads"]}
fl = ", ".join(f"{l['lambda_bulk']:g}" for l in j["loads"] if l["role"] == "fit")
w = j["rate_window_mm"]
print(f"| {sys.argv[2]} | {fl} | {j['B']:.4f} | {j['A_per_kJ_per_m3']:.4g} | {w[0]:g}-{w[1]:g} | "
      f"{j['evaluations']} | {j['wall_s']:.0f} | {cell.get('1.55', '')} | {cell.get('1.60', '')} | {cell.get('1.65', '')} |")
PY
done
{
  echo
  echo "Cells: the model's da/dN against the experiment's (Eq. 4 corrected) at each load; bold: predicted (not fitted)."
} >> $md
cat $md
