#!/bin/sh
# Whole lives on the paper's sheet (150 x 30, 20 mm notch), run until the sheet fails
# (fatigue.stop = separation): the life curve lambda_bulk 1.0-3.0 by 0.25 with a fracture energy
# (LIFE_GAMMA, default 71 J/m^2; its eps_c measured once and passed on), the high loads again
# without one, holes above, below and on the crack line, and every scene in input/ with a
# fatigue law. Per run: stop reason, cycles to failure, steps, bond pairs by cause, wall, the
# worst step's wall against the median step's, the hard steps' share of the run.
# About 30-60 minutes on 2 cores. Env: PDFATIGUE, LIFE_GAMMA, LIFE_QUICK=1 (the life curve only),
# LIFE_LOADS (the life curve's loads, default "1.0 1.25 ... 3.0"; rows are appended to life.md
# when LIFE_APPEND=1, so a sweep can be run in parts),
# LIFE_TIMEOUT (s per run, default 900; a run stopped by it reads "exit 124").
# Writes perf/results/life.md and perf/results/life_curve.csv.
set -u
. "$(dirname "$0")/lib.sh"
exe=$PDFATIGUE
perf_build
perf_load_check
gamma=${LIFE_GAMMA:-71}
out=$PERF_RESULTS/life
mkdir -p "$out"
md=$PERF_RESULTS/life.md
curve=$PERF_RESULTS/life_curve.csv
# One run's line: reads DIR/summary.json and DIR/crack_growth.csv.
row() {
  $PY - "$@" <<'PY'
import csv, json, statistics, sys
label, d, rc = sys.argv[1], sys.argv[2], sys.argv[3]
try:
    r = json.load(open(d + "/summary.json"))["results"]
except Exception:
    print(f"| {label} | exit {rc} | - | - | - | - | - | - |"); sys.exit()
rows = list(csv.DictReader(open(d + "/crack_growth.csv")))
w = [float(x["wall_s"]) for x in rows]
dt = [b - a for a, b in zip(w, w[1:])] or [0.0]
med = statistics.median(dt)
worst = max(dt)
hard = sum(t for t in dt if t > 10 * med) if med > 0 else 0.0
total = r.get("fatigue_wall_s_all_parts") or r["wall_s"]
c = r["bond_pairs_broken_by_cause"]
n = r.get("cycles_to_failure")
print(f"| {label} | {r['stop_reason']} (exit {rc}) | {'-' if n is None else f'{n:.1f}'} | {r['steps']} | "
      f"{c['fatigue']} / {c['fast_fracture']} / {c['torn']} / {c['fragment']} | {total:.1f} | "
      f"{worst:.2f} / {med:.3f} ({worst / med if med > 0 else 0:.0f}x) | {100 * hard / total if total > 0 else 0:.0f} % |")
PY
}
hdr='| run | stop (exit) | cycles to failure | steps | pairs fatigue / fast / torn / fragment | wall s | worst / median step s | steps > 10x median |
|---|---|---|---|---|---|---|---|'
run() {
  label=$1; shift
  $NICE timeout "${LIFE_TIMEOUT:-900}" "$exe" run "$@" --out "$out/$label" --quiet --set output.vtu=false --set fatigue.stop='"separation"' \
    2>"$out/$label.err"
  rc=$?
  row "$label" "$out/$label" "$rc" >> "$md"
  tail -1 "$md" >&2
}
[ "${LIFE_APPEND:-0}" = 1 ] && [ -f "$md" ] || {
  echo "# Whole lives (perf/life.sh at $PERF_COMMIT)"
  echo
  echo "Paper's sheet, fatigue.stop = separation, VTU off, OMP_NUM_THREADS=${OMP_NUM_THREADS:-all}; fracture energy $gamma J/m^2 where named."
  echo
  echo "$hdr"
} > "$md"
# eps_c of the fracture energy, once.
$NICE "$exe" ramp input/fatigue_paper.toml --out "$out/ramp" --quiet --from 1.5 --step 0.005 \
  --set material.fracture_energy="$gamma" --set output.vtu=false 2>"$out/ramp.err"
epsc=$($PY -c "import json,sys; print(json.load(open(sys.argv[1]))['results']['eps_c'])" "$out/ramp/summary.json")
lrun=$($PY -c "import json,sys; print(json.load(open(sys.argv[1]))['results']['lambda_run'])" "$out/ramp/summary.json")
echo "fracture energy $gamma J/m^2: eps_c = $epsc J/m^3; the ramp ran away at lambda_bulk $lrun" >&2
for lam in ${LIFE_LOADS:-1.0 1.25 1.5 1.75 2.0 2.25 2.5 2.75 3.0}; do
  run "lambda_$lam" input/fatigue_paper.toml --set loading.lambda_bulk=$lam --set material.fracture_energy="$gamma" \
    --set fatigue.eps_c="$epsc"
done
$PY - "$out" "$curve" <<'PY'
import json, sys
out, curve = sys.argv[1], sys.argv[2]
with open(curve, "w") as f:
    f.write("lambda_bulk,G_rivlin_thomas_J_per_m2,stop_reason,cycles_to_failure,final_cycles\n")
    import os
    runs = [d[len("lambda_"):] for d in os.listdir(out) if d.startswith("lambda_") and os.path.isdir(f"{out}/{d}")]
    for lam in sorted((l for l in runs if l.replace(".", "").isdigit()), key=float):
        try:
            r = json.load(open(f"{out}/lambda_{lam}/summary.json"))["results"]
        except Exception:
            continue
        l = float(lam)
        G = 0.5 * 3060 * (l * l + 1 / l / l - 2) * 0.010
        n = r.get("cycles_to_failure")
        f.write(f"{lam},{G:.4f},{r['stop_reason']},{'' if n is None else n},{r['final_cycles']}\n")
PY
[ "${LIFE_QUICK:-0}" = 1 ] && exit 0
for lam in 2.5 2.75 3.0; do
  run "lambda_${lam}_no_gamma" input/fatigue_paper.toml --set loading.lambda_bulk=$lam
done
# Holes of radius 1 mm, 8 mm ahead of the notch tip, centred 0.5-3 mm off the crack line
# (above: +, below: -) and on it.
for off in 0 0.5 -0.5 1.5 -1.5 3 -3; do
  y=$(awk "BEGIN{printf \"%.5f\", 0.005 + $off / 1000}")
  run "hole_${off}mm" input/fatigue_fitted.toml --set "geometry.hole=[{center=[0.028,$y],radius=0.001}]"
done
for s in input/*.toml; do
  grep -q '^enabled *= *true' "$s" || continue
  run "scene_$(basename "$s" .toml)" "$s"
done
echo "Wrote $md and $curve" >&2
