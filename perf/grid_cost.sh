#!/bin/sh
# Cost against grid: the paper's fatigue scene (input/fatigue_paper.toml, its A, B, eps_inf)
# at each grid of GRIDS to da = TARGET, once with the default solver (auto) and once with adr,
# one after the other, 2 threads, no VTU; per run the wall time, the first solve, the time per
# fatigue step, the solver iterations per re-solve, the factorisations, the peak memory
# (/usr/bin/time), what auto chose and its modelled costs (summary.json), and the fitted
# exponent of the time per step in the number of points (log-log least squares over the grids).
#   GRIDS="75x15 150x30 300x60 600x120" TARGET=0.001 METHODS="auto adr" RESULT=grid_cost perf/grid_cost.sh
# Writes out/RESULT/<grid>_<method>/ and perf/results/RESULT.{md,csv}. The two runs of the 600 x 120
# targets of docs/scaling.md:
#   GRIDS=600x120 TARGET=0.002 RESULT=scale_600x120_2mm perf/grid_cost.sh     (default and adr side by side)
#   GRIDS=600x120 TARGET=0.015 METHODS=auto RESULT=scale_600x120_15mm perf/grid_cost.sh
set -eu
. "$(dirname "$0")/lib.sh"
perf_build
perf_load_check
grids=${GRIDS:-"75x15 150x30 300x60 600x120"}
target=${TARGET:-0.001}
methods=${METHODS:-"auto adr"}
result=${RESULT:-grid_cost}
out=out/$result
mkdir -p $out
for g in $grids; do
  nx=${g%x*}; ny=${g#*x}
  for meth in $methods; do
    d=$out/${g}_$meth
    echo "running $g $meth ..." >&2
    OMP_NUM_THREADS=2 $NICE /usr/bin/time -f "%e %M" -o "$d.time" "$PDFATIGUE" run input/fatigue_paper.toml --out "$d" \
      --quiet --set geometry.nx="$nx" --set geometry.ny="$ny" --set solver.method="$meth" --set output.vtu=false \
      --set fatigue.target_crack_extension="$target" --set fatigue.fit_from=0 2> "$d.err" ||
      echo "  $g $meth failed: $(cut -c1-300 "$d.err")" >&2
  done
done
$PY - "$out" "$PERF_COMMIT" "$grids" "$methods" "$target" > "$PERF_RESULTS/$result.md" 3> "$PERF_RESULTS/$result.csv" <<'PY'
import csv, json, math, os, sys
out, commit, grids, methods, target = sys.argv[1], sys.argv[2], sys.argv[3].split(), sys.argv[4].split(), float(sys.argv[5])
w = csv.writer(os.fdopen(3, "w"))
cols = ["grid", "method", "resolved", "points", "steps", "wall_s", "first_solve_s", "s_per_step", "iterations_per_resolve",
        "factorizations", "peak_MB", "model_chord_s", "model_adr_s", "stop"]
w.writerow(cols)
print(f"Cost against grid (perf/grid_cost.sh at {commit}, RESULT={os.path.basename(out)}; input/fatigue_paper.toml to da = {1e3 * target:g} mm, "
      "2 threads, no VTU)\n")
print("| grid | method | points | steps | wall [s] | first solve [s] | s / step | iterations / re-solve | "
      "factorisations | peak [MB] | auto's model: chord / adr [s a re-solve] |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
per_step = {m: [] for m in methods}
for g in grids:
    for m in methods:
        d = os.path.join(out, f"{g}_{m}")
        try:
            r = json.load(open(os.path.join(d, "summary.json")))["results"]
            rec = list(csv.DictReader(open(os.path.join(d, "crack_growth.csv"))))
            el, peak = open(d + ".time").read().split()
        except (OSError, KeyError, ValueError):
            print(f"| {g} | {m} | failed: see {d}.err |")
            continue
        steps = r["steps"]
        first = float(rec[0]["wall_s"])
        sps = (r["wall_s"] - first) / steps if steps else float("nan")
        ipr = (r["solver_iterations_total"] - r["initial_solver_iterations"]) / steps if steps else float("nan")
        ac = r.get("auto_cost", {})
        row = [g, m, r["solver_method"], r["points"], steps, round(r["wall_s"], 1), round(first, 2), round(sps, 4),
               round(ipr, 2), r.get("factorizations_total", ""), round(int(peak) / 1024), ac.get("chord_s", ""),
               ac.get("adr_s", ""), r["stop_reason"]]
        w.writerow(row)
        if r["points"] and sps > 0:
            per_step[m].append((r["points"], sps))
        model = f"{ac['chord_s']:.3g} / {ac['adr_s']:.3g} ({ac['choice']})" if ac else ""
        print(f"| {g} | {m} ({r['solver_method']}) | {r['points']} | {steps} | {r['wall_s']:.1f} | {first:.2f} | "
              f"{sps:.3f} | {ipr:.2f} | {r.get('factorizations_total', '')} | {int(peak) / 1024:.0f} | {model} |")
print()
for m, pts in per_step.items():
    if len(pts) >= 2:
        xs = [math.log(p) for p, _ in pts]; ys = [math.log(t) for _, t in pts]
        mx = sum(xs) / len(xs); my = sum(ys) / len(ys)
        k = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)
        print(f"- {m}: time per fatigue step grows as points^{k:.2f} over {len(pts)} grids")
PY
cat "$PERF_RESULTS/$result.md"
