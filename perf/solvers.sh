#!/bin/bash
# solvers.sh -- the quasi-static solvers against each other on the paper's notched sheet.
#
# What it measures: `pdfatigue run input/fatigue_paper.toml` (150 x 30, lambda_bulk 1.55) to a
# short crack extension (default 1 mm, ~26 re-solves after breaking) with each solver.method
# at each solver.tolerance, plus one reference run (newton at a tight tolerance). Per run: the
# first solve's iterations and wall time, the fatigue part's iterations and wall time, N at the
# end and its error against the reference, and the wall time of damped_explicit (same
# tolerance, same fictitious density) over that of the run, for the fatigue part ("x vs
# damped_explicit") and for the whole run, first solve included ("whole run").
#
# A method may carry a fictitious density: damped_explicit@1 is damped_explicit with
# solver.density_safety = 1 (the classic dynamic-relaxation bound; the default is 0.5).
#
# chord keeps its factorisation between the re-solves, so its first solve carries the first
# factorisation (and one more at the first re-solve, as the first solve takes > 8 iterations).
#
# Usage: perf/solvers.sh        (from a fresh clone; builds if needed; ~5 min on 2 cores with
#                                the default tolerances, ~20 min with 1e-4 1e-5 1e-6)
#   SOLVERS_METHODS="adr damped_explicit damped_explicit@1 newton chord"
#   SOLVERS_TOLS="1e-4 1e-6"
#   SOLVERS_REF_METHOD=newton    the reference run: this method ...
#   SOLVERS_REF_TOL=1e-9         ... at this tolerance (for long runs: chord at 1e-7)
#   SOLVERS_DA=0.001             fatigue.target_crack_extension [m]
#   OMP_NUM_THREADS=$(nproc)
#   SOLVERS_OUT=perf/results     writes solvers.csv and solvers.md there (runs under OUT/solvers/)
#   PDFATIGUE=build/pdfatigue
set -euo pipefail
. "$(dirname "$0")/lib.sh"
METHODS=${SOLVERS_METHODS:-"adr damped_explicit damped_explicit@1 newton chord"}
TOLS=${SOLVERS_TOLS:-"1e-4 1e-6"}
REF_TOL=${SOLVERS_REF_TOL:-1e-9}
REF_METHOD=${SOLVERS_REF_METHOD:-newton}
export SOLVERS_REF_METHOD=$REF_METHOD SOLVERS_REF_TOL=$REF_TOL
DA=${SOLVERS_DA:-0.001}
OUT=${SOLVERS_OUT:-perf/results}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-$(nproc)}
perf_build
perf_load_check
RUNS=$OUT/solvers
mkdir -p "$RUNS"
fit=$(awk -v a="$DA" 'BEGIN{ printf "%g", a / 2 }')

run() {  # run LABEL METHOD DENSITY TOL
  local d=$RUNS/$1
  local dens=()
  [ -n "$3" ] && dens=(--set solver.density_safety="$3")
  echo "[$1] solver.method=$2 ${3:+density_safety=$3 }tolerance=$4 ..." >&2
  rm -rf "$d"
  $NICE "$PDFATIGUE" run input/fatigue_paper.toml --out "$d" --quiet --set output.vtu=false \
    --set solver.method="$2" "${dens[@]}" --set solver.tolerance="$4" \
    --set fatigue.target_crack_extension="$DA" --set fatigue.fit_from="$fit" > "$d.stdout" 2> "$d.stderr" \
    || echo "  exit $? (see $d.stderr)" >&2
}

run reference "$REF_METHOD" "" "$REF_TOL"
labels=()
for tol in $TOLS; do
  for spec in $METHODS; do
    method=${spec%@*}
    dens=""
    [ "$spec" != "$method" ] && dens=${spec#*@}
    label="${spec/@/_rho}_tol$tol"
    run "$label" "$method" "$dens" "$tol"
    labels+=("$label:$spec:$tol")
  done
done

/usr/bin/python3 - "$RUNS" "$OUT" "$OMP_NUM_THREADS" "${labels[@]}" <<'EOF'
import csv, json, math, os, sys
runs, out, threads, items = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]

def load(label):
    d = os.path.join(runs, label)
    try:
        res = json.load(open(os.path.join(d, "summary.json")))["results"]
        rows = list(csv.DictReader(open(os.path.join(d, "crack_growth.csv"))))
    except (OSError, ValueError, KeyError):
        return None
    first_wall = float(rows[0]["wall_s"])
    return {"first_it": int(rows[0]["solver_iterations"]), "first_s": first_wall,
            "fat_it": sum(int(r["solver_iterations"]) for r in rows[1:]),
            "fat_s": float(rows[-1]["wall_s"]) - first_wall, "steps": len(rows) - 1,
            "N": float(res["final_cycles"]), "da": float(res["final_crack_extension_mm"])}

ref = load("reference")
table = []
for it in items:
    label, spec, tol = it.split(":")
    r = load(label)
    table.append((spec, tol, r))
base = {tol: r for spec, tol, r in table if spec == "damped_explicit"}
header = ["solver", "tolerance", "first_solve_iterations", "first_solve_s", "fatigue_iterations",
          "fatigue_s", "steps", "N_end", "err_N_vs_reference_pct", "fatigue_speedup_vs_damped_explicit",
          "whole_run_speedup_vs_damped_explicit"]
lines = []
for spec, tol, r in table:
    if r is None:
        lines.append([spec, tol] + [""] * 8 + ["failed"])
        continue
    err = 100.0 * (r["N"] / ref["N"] - 1.0) if ref else float("nan")
    b = base.get(tol)
    sp = b["fat_s"] / r["fat_s"] if b and r["fat_s"] > 0 else float("nan")
    whole = (b["first_s"] + b["fat_s"]) / (r["first_s"] + r["fat_s"]) if b else float("nan")
    lines.append([spec, tol, r["first_it"], f'{r["first_s"]:.2f}', r["fat_it"], f'{r["fat_s"]:.2f}',
                  r["steps"], f'{r["N"]:.2f}', f"{err:+.3f}", f"{sp:.2f}", f"{whole:.2f}"])
with open(os.path.join(out, "solvers.csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(header)
    w.writerows(lines)
md = []
if ref:
    md.append(f"Reference: {os.environ['SOLVERS_REF_METHOD']} at tolerance {os.environ['SOLVERS_REF_TOL']}: N = "
              f"{ref['N']:.2f} at da = {ref['da']:.3f} mm after {ref['steps']} steps ({ref['fat_it']} iterations, "
              f"{ref['fat_s']:.1f} s). {threads} thread(s).\n")
md.append("| solver | tolerance | first solve: it., s | fatigue: it., s | steps | N at the end | error vs reference | x vs damped_explicit | whole run |")
md.append("|---|---|---|---|---|---|---|---|---|")
for l in lines:
    if l[-1] == "failed":
        md.append(f"| {l[0]} | {l[1]} | failed | | | | | | |")
        continue
    md.append(f"| {l[0]} | {l[1]} | {l[2]}, {l[3]} | {l[4]}, {l[5]} | {l[6]} | {l[7]} | {l[8]} % | {l[9]}x | {l[10]}x |")
open(os.path.join(out, "solvers.md"), "w").write("\n".join(md) + "\n")
print("\n".join(md))
EOF
