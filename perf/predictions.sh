#!/bin/sh
# What the fitted fatigue law (input/fatigue_fitted.toml) and the paper's recipe
# (input/fatigue_paper.toml: B from the static Table 1 fit, A by Eq. 15 at 1.65) predict at loads
# they were not fitted at, against the experiment (Eq. 4 corrected), and that both arrest below
# the threshold (1.395). Each run is the scene as it is (to da = 15 mm, da/dN fitted over
# da >= 2 mm) at one load, no VTU; two runs side by side on one thread each. Prints a Markdown
# table and writes perf/results/predictions.{csv,md} (viz/figures --predictions reads the CSV).
#   LOADS="1.35 1.39 1.45 1.50 1.55 1.60 1.65 1.70 1.80" perf/predictions.sh
set -eu
. "$(dirname "$0")/lib.sh"
exe=$PDFATIGUE
perf_build
perf_load_check
loads=${LOADS:-"1.35 1.39 1.45 1.50 1.55 1.60 1.65 1.70 1.80"}
scenes="fatigue_fitted fatigue_paper"
out=out/predictions
res=perf/results
mkdir -p $out $res
py=$PY
commit=$PERF_COMMIT
jobs=""
for s in $scenes; do for l in $loads; do jobs="$jobs $s@$l"; done; done
run_one() {  # run_one scene@load
  s=${1%@*}; l=${1#*@}
  OMP_NUM_THREADS=1 $NICE "$exe" run "input/$s.toml" --out "$out/${s}_$l" --quiet \
    --set loading.lambda_bulk="$l" --set output.vtu=false 2> "$out/${s}_$l.err" || true
}
set -- $jobs
while [ $# -gt 0 ]; do
  run_one "$1" & shift
  if [ $# -gt 0 ]; then run_one "$1" & shift; fi
  wait
done
$py - "$out" "$commit" "$loads" > $res/predictions.md 3> $res/predictions.csv <<'PY'
import json, os, sys
out, commit, loads = sys.argv[1], sys.argv[2], sys.argv[3].split()
csv = os.fdopen(3, "w")
csv.write("scene,lambda_bulk,G_J_per_m2,dadN_experiment,dadN_model,error,stop_reason,final_cycles,wall_s\n")
rows = {}
for s in ("fatigue_fitted", "fatigue_paper"):
    for l in loads:
        f = f"{out}/{s}_{l}/summary.json"
        if not os.path.exists(f):
            err = open(f"{out}/{s}_{l}.err").read().strip().replace("\n", " ")[:120]
            rows[s, l] = None, err
            csv.write(f"{s},{l},,,,,failed: {err.replace(',', ';')},,\n")
            continue
        j = json.load(open(f))
        r, sc = j["results"], j["scene"]
        lam = float(l)
        G = sc["geometry"]["height"] * 0.5 * sc["material"]["shear_modulus"] * (lam * lam + lam ** -2 - 2)
        exp, mod = r["dadN_experiment_mm_per_cycle"], r["dadN_mm_per_cycle"]
        if r["stop_reason"] == "arrested":
            mod = 0.0
        e = (mod / exp - 1) if (mod is not None and exp > 0) else None
        rows[s, l] = (G, exp, mod, e, r["stop_reason"], r["final_cycles"], r["wall_s"]), None
        csv.write(f"{s},{l},{G:.5g},{exp:.6g},{'' if mod is None else f'{mod:.6g}'},"
                  f"{'' if e is None else f'{e:.5f}'},{r['stop_reason']},{r['final_cycles']:.6g},{r['wall_s']:.2f}\n")
def cell(v):
    if v[0] is None:
        return f"failed: {v[1]}"
    G, exp, mod, e, stop, n, w = v[0]
    if stop == "arrested":
        return f"arrested (N = {n:.0f})"
    return f"{mod:.4e} ({100 * e:+.1f} %)" if e is not None else f"{mod}"
print(f"Produced by `perf/predictions.sh` at commit {commit}: each scene as it is at each load (da/dN "
      "over 2 <= da <= 15 mm).\n")
print("| lambda_bulk | G J/m^2 | experiment (Eq. 4) mm/cycle | fitted law (fatigue_fitted.toml) | paper's recipe (fatigue_paper.toml) |")
print("|---|---|---|---|---|")
for l in loads:
    a, b = rows["fatigue_fitted", l], rows["fatigue_paper", l]
    ref = a[0] or b[0]
    G, exp = (ref[0], ref[1]) if ref else (float("nan"), float("nan"))
    print(f"| {l} | {G:.2f} | {exp:.4e} | {cell(a)} | {cell(b)} |")
print("\nThe fitted law was fitted at 1.55 and 1.65; the paper's recipe at 1.65 only (A) and on "
      "the static crack-tip study (B). Experiment 0: below the threshold G = 7.03 J/m^2.")
PY
cat $res/predictions.md
