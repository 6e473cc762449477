#!/bin/sh
# The single edge notch of input/tall_edge_notch.toml against the Lake-Lindley integral
# N = int da / (da/dN)(G = 2 k W a), in two parts that test different things:
#   1. fatigue alone (no fracture energy): the model's pure-shear rates (the paper's sheet at
#      lambda_bulk 1.5-2.5, to 12 mm) as the law da/dN(G), integrated from the notch to LL_TO mm
#      (default 7: a/W = 0.35, where the sheet's G is still 2 k W a within a few %), against the
#      tall sheet run to the same length;
#   2. with the fracture energy: the critical length where G = Gamma against where the tall
#      sheet's crack runs away, and the cycles to failure against the integral to a_c.
# The sheet's own G per step (a secant over 4 delta of growth) is compared with the mean of
# 2 k W a over the same interval. About 5 minutes on 2 cores.
# Writes perf/results/lake_lindley/ (the runs) and perf/results/lake_lindley.md.
set -u
. "$(dirname "$0")/lib.sh"
exe=$PDFATIGUE
perf_build
perf_load_check
out=$PERF_RESULTS/lake_lindley
mkdir -p "$out"
for lam in 1.5 1.75 2.0 2.25 2.5; do
  $NICE "$exe" run input/fatigue_paper.toml --out "$out/pure_shear_$lam" --quiet --set output.vtu=false \
    --set loading.lambda_bulk=$lam --set fatigue.target_crack_extension=0.012 2>"$out/pure_shear_$lam.err" ||
    echo "pure shear $lam: exit $? ($out/pure_shear_$lam.err)" >&2
done
# A control: a pure-shear sheet twice as high (20 mm, 300 x 60, same dx) at the G of lambda 2.0
# on the 10 mm sheet (H W = 34.4 J/m^2): whether the rate depends on G alone.
$NICE "$exe" run input/fatigue_paper.toml --out "$out/control_H20" --quiet --set output.vtu=false \
  --set geometry.height=0.020 --set geometry.length=0.100 --set geometry.notch_length=0.040 \
  --set geometry.nx=300 --set geometry.ny=60 --set loading.lambda_bulk=1.6623 \
  --set fatigue.target_crack_extension=0.012 2>"$out/control_H20.err" || echo "control: exit $?" >&2
$NICE "$exe" run input/tall_edge_notch.toml --out "$out/tall_no_gamma" --quiet --set output.vtu=false \
  --set material.fracture_energy=0 --set fatigue.stop='"target"' \
  --set fatigue.target_crack_extension="$(awk "BEGIN{print (${LL_TO:-7} - 3) / 1000 + 0.0005}")" \
  2>"$out/tall_no_gamma.err" || echo "tall sheet without fracture energy: exit $?" >&2
$NICE "$exe" run input/tall_edge_notch.toml --out "$out/tall" --quiet --set output.vtu=false 2>"$out/tall.err" ||
  echo "tall sheet: exit $?" >&2
{
  echo "# Single edge notch against Lake-Lindley (perf/lake_lindley.sh at $PERF_COMMIT)"
  echo
  $PY perf/lake_lindley.py "$out" "${LL_TO:-7}"
} > "$PERF_RESULTS/lake_lindley.md"
cat "$PERF_RESULTS/lake_lindley.md"
