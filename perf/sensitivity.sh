#!/bin/sh
# Sensitivity of the crack-tip stretch lambda_tip (Table 1) to the choices the paper leaves
# open, at lambda_bulk 1.55 and 1.65. Each variant is one `pdfatigue calibrate` run with the
# two loads side by side; prints a Markdown table and writes out/sensitivity/table.csv.
#   ADVANCE=0.005 perf/sensitivity.sh [variant ...]      (default: all variants below)
set -eu
. "$(dirname "$0")/lib.sh"
exe=$PDFATIGUE
perf_build
perf_load_check
adv=${ADVANCE:-0.005}
out=out/sensitivity
mkdir -p $out
variants=${*:-"baseline res75 res300 k10 k200 constant gaussian n1 n3 tol1e-5 frac0 frac0.3 frac0.7"}
args_of() {
  case $1 in
    baseline) echo "" ;;
    res75) echo "--set geometry.nx=75 --set geometry.ny=15" ;;
    res300) echo "--set geometry.nx=300 --set geometry.ny=60" ;;
    k10) echo "--set material.bulk_modulus=30600" ;;
    k200) echo "--set material.bulk_modulus=612000" ;;
    constant) echo "--set peridynamics.weight=constant" ;;
    gaussian) echo "--set peridynamics.weight=gaussian" ;;
    n1) echo "--set calibration.bonds_per_iteration=1" ;;
    n3) echo "--set calibration.bonds_per_iteration=3" ;;
    tol1e-5) echo "--set solver.tolerance=1e-5" ;;
    frac0) echo "--set peridynamics.min_family_fraction=0" ;;
    frac0.3) echo "--set peridynamics.min_family_fraction=0.3" ;;
    frac0.7) echo "--set peridynamics.min_family_fraction=0.7" ;;
    *) echo "unknown variant $1" >&2; exit 2 ;;
  esac
}
echo "variant,lambda_tip_1.55,spread_1.55,lambda_tip_1.65,spread_1.65,wall_s,status" > $out/table.csv
printf '| variant | lambda_tip 1.55 (paper 3.42) | lambda_tip 1.65 (paper 3.88) | wall s |\n|---|---|---|---|\n'
for v in $variants; do
  d=$out/$v
  t0=$(date +%s.%N)
  if $NICE "$exe" calibrate input/paper_calibration.toml --out $d --quiet \
      --set calibration.threshold_load=1.55 --set calibration.loads=[1.65] \
      --set calibration.target_advance=$adv $(args_of $v) 2>$d.err; then
    t1=$(date +%s.%N)
    row=$(awk -F, 'NR==2{a=$2; sa=$7} NR==3{b=$2; sb=$7} END{printf "%.3f,%.3f,%.3f,%.3f", a, sa, b, sb}' $d/table1.csv)
    wall=$(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.1f", b - a}')
    echo "$v,$row,$wall,ok" >> $out/table.csv
    echo "$row" | awk -F, -v v=$v -v w=$wall '{printf "| %s | %s +- %s | %s +- %s | %.0f |\n", v, $1, $2, $3, $4, w}'
  else
    echo "$v,,,,,,failed: $(head -c 200 $d.err | tr ',\n' ';;')" >> $out/table.csv
    echo "| $v | failed: $(head -c 120 $d.err | tr '\n' ' ') | | |"
  fi
done
