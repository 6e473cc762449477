#!/usr/bin/env bash
# run_time_vs_error.sh -- the "fast and accurate" study: run time against error of the fatigue run.
#
# What it measures: `pdfatigue run input/fatigue_paper.toml --set output.vtu=false
#   --set fatigue.target_crack_extension=$RTE_DA` swept one parameter at a time from the default
#   (solver.tolerance 1e-4, fatigue.bonds_per_step 2, 150 x 30, solver.method auto, which is
#   chord on all three grids):
#     tolerance   solver.tolerance       1e-3 3e-4 1e-4 3e-5 1e-5
#     bps         fatigue.bonds_per_step 1 2 3 5
#     resolution  geometry.nx x ny       75x15 150x30 300x60
#     solver      solver.method          adr damped_explicit (chord is the default here)
#   Each run records its wall time (results.wall_s), N at da = 10 mm (results.cycles_at_da_mm["10"])
#   and the mean stretch of the bonds broken (results.mean_stretch_of_broken_bonds, the fatigue
#   run's proxy for lambda_tip; pdfatigue averages the per-step mean stretch over the steps with
#   da >= fatigue.fit_from = 2 mm, so it is empty for a run that stops before 2 mm; for
#   RTE_DA <= 2 mm this script sets fit_from = RTE_DA / 2, or pdfatigue refuses the run).
#   Errors are signed, in percent:
#     tolerance, bps and solver rows: against the reference = the tightest tolerance (1e-5) with
#       everything else at the default;
#     resolution rows: against the finest grid (300 x 60).
#   The reference rows have error 0. A run that never reaches da = 10 mm (e.g. the crack arrests,
#   stop_reason "arrested") has an empty N10 and err_N10_pct; its mean stretch error is still given.
#   The default run is shared by the four sweeps (one run, folder rte/default/, four rows).
#
# Output: perf/results/run_time_vs_error.csv with exactly the columns
#     label,parameter,value,wall_s,err_N10_pct,err_lambda_tip_pct,N10,mean_stretch
#   (read by `viz/figures --perf` for the Pareto plot), and a Markdown table sorted by wall_s on
#   stdout and in perf/results/run_time_vs_error.md, with a column marking the Pareto-optimal rows
#   (no other row both faster and smaller |err_N10_pct|). The runs are kept in
#   perf/results/rte/<run>/ (summary.json, crack_growth.csv, cmd.txt, exit_code, stderr.txt) and
#   re-used when their cmd.txt matches the command (so an interrupted sweep resumes; a run that
#   failed is not retried either), unless RTE_FORCE=1. Rebuilt the binary? Use RTE_FORCE=1.
#
# Full size: about 5 min on a 2-core machine with OMP_NUM_THREADS=2 (one sweep): the default 150 x 30 run to 10 mm takes ~10 s; 300 x 60 (4x the points, 2x the
#   steps; ~140 s) and damped_explicit (~25x chord's iterations; ~65 s) dominate.
#   RTE_DRY=1 prints the commands without running anything.
#
# Options (env vars):
#   PDFATIGUE=build/pdfatigue      binary, relative to the repo root (built if missing)
#   RTE_DA=0.010                   fatigue.target_crack_extension (m); must exceed the N key below
#   RTE_ONLY=tolerance,bps,resolution,solver   sweeps to run (aliases: tol, bonds_per_step,
#                                  res, method); the reference run is always made
#   RTE_TOLS="1e-3 3e-4 1e-4 3e-5 1e-5"   RTE_BPS="1 2 3 5"   RTE_RES="75x15 150x30 300x60"
#   RTE_METHODS="adr damped_explicit"  the sweep values (tightest tolerance and last grid
#                                  of RTE_RES are the references)
#   RTE_TOL=1e-4 RTE_BPS0=2 RTE_GRID=150x30 RTE_METHOD=auto   the default point
#   RTE_EXTRA=""                   extra arguments appended to every run (test hook, e.g.
#                                  "--set geometry.length=0.02 ..."; beware it overrides the sweeps)
#   RTE_NKEY=10                    which results.cycles_at_da_mm key is "N10" (5, 10 or 15; for
#                                  quick tests with a small RTE_DA; the CSV column keeps its name)
#   RTE_THREADS=$(nproc)           OMP_NUM_THREADS of every run
#   RTE_FORCE=0                    1: re-run even when a matching summary.json exists
#   RTE_DRY=0                      1: only print the commands
#   RTE_OUT=perf/results           where run_time_vs_error.csv/.md and rte/ go
set -euo pipefail
. "$(dirname "$0")/lib.sh"

DA=${RTE_DA:-0.010}
ONLY=${RTE_ONLY:-tolerance,bps,resolution,solver}
TOLS=${RTE_TOLS:-"1e-3 3e-4 1e-4 3e-5 1e-5"}
BPSS=${RTE_BPS:-"1 2 3 5"}
RESS=${RTE_RES:-"75x15 150x30 300x60"}
METHODS=${RTE_METHODS:-"adr damped_explicit"}
TOL0=${RTE_TOL:-1e-4}
BPS0=${RTE_BPS0:-2}
GRID0=${RTE_GRID:-150x30}
METHOD0=${RTE_METHOD:-auto}
EXTRA=${RTE_EXTRA:-}
NKEY=${RTE_NKEY:-10}
THR=${RTE_THREADS:-$(nproc)}
FORCE=${RTE_FORCE:-0}
DRY=${RTE_DRY:-0}
OUTROOT=${RTE_OUT:-perf/results}
RUNS=$OUTROOT/rte
SCENE=input/fatigue_paper.toml

[ "$DRY" = 1 ] || perf_build
case $NKEY in 5|10|15) ;; *) echo "error: RTE_NKEY=$NKEY (5, 10 or 15)" >&2; exit 2 ;; esac
[ "$NKEY" = 10 ] || echo "note: RTE_NKEY=$NKEY: the N10 / err_N10_pct columns hold N at da = $NKEY mm" >&2

want() {  # is sweep $1 selected?
  local s
  for s in $(echo "$ONLY" | tr ',' ' '); do
    case $s in
      tol|tolerance) [ "$1" = tolerance ] && return 0 ;;
      bps|bonds_per_step) [ "$1" = bps ] && return 0 ;;
      res|resolution) [ "$1" = resolution ] && return 0 ;;
      solver|method) [ "$1" = solver ] && return 0 ;;
      *) echo "error: RTE_ONLY: unknown sweep '$s' (tolerance, bps, resolution, solver)" >&2; exit 2 ;;
    esac
  done
  return 1
}
want x || true  # validates RTE_ONLY

# the tightest tolerance and the finest grid (the last of RTE_RES)
TOLREF=$(echo "$TOLS" | tr ' ' '\n' | sed '/^$/d' | sort -g | head -1)
GRIDREF=$(echo "$RESS" | tr ' ' '\n' | sed '/^$/d' | tail -1)

# fatigue.fit_from (0.002 m in the scene) must be below the target, or the run is refused (exit 2)
FITFROM=$(awk -v a="$DA" 'BEGIN{ if (a <= 0.002) printf "--set fatigue.fit_from=%g", a / 2 }')

# one run = a point (tol bps grid method); its folder: "default" at the default point, else the
# label of the first row that needs it
run_name() {  # tol bps grid method label
  if [ "$1" = "$TOL0" ] && [ "$2" = "$BPS0" ] && [ "$3" = "$GRID0" ] && [ "$4" = "$METHOD0" ]; then
    echo default
  else
    echo "$5"
  fi
}
run_args() {  # tol bps grid method
  echo "--set solver.tolerance=$1 --set fatigue.bonds_per_step=$2 --set geometry.nx=${3%x*} --set geometry.ny=${3#*x} --set solver.method=$4"
}

ROWS=$(mktemp); RUNLIST=$(mktemp)
trap 'rm -f "$ROWS" "$RUNLIST"' EXIT
# rows: label \t parameter \t value \t run \t reference run ; runs: run \t args
add() {  # label parameter value tol bps grid method refrun
  local r; r=$(run_name "$4" "$5" "$6" "$7" "$1")
  printf '%s\t%s\t%s\t%s\t%s\n' "$1" "$2" "$3" "$r" "$8" >> "$ROWS"
  grep -q "^$r	" "$RUNLIST" 2>/dev/null || printf '%s\t%s\n' "$r" "$(run_args "$4" "$5" "$6" "$7")" >> "$RUNLIST"
}
REF=$(run_name "$TOLREF" "$BPS0" "$GRID0" "$METHOD0" "tol$TOLREF")
RESREF=$(run_name "$TOL0" "$BPS0" "$GRIDREF" "$METHOD0" "res$GRIDREF")
if want tolerance; then
  for t in $TOLS; do add "tol$t" tolerance "$t" "$t" "$BPS0" "$GRID0" "$METHOD0" "$REF"; done
else  # the reference row is always there
  add "tol$TOLREF" tolerance "$TOLREF" "$TOLREF" "$BPS0" "$GRID0" "$METHOD0" "$REF"
fi
if want bps; then
  for b in $BPSS; do add "bps$b" bps "$b" "$TOL0" "$b" "$GRID0" "$METHOD0" "$REF"; done
fi
if want resolution; then
  for g in $RESS; do add "res$g" resolution "$g" "$TOL0" "$BPS0" "$g" "$METHOD0" "$RESREF"; done
fi
if want solver; then
  for m in $METHODS; do add "$m" solver "$m" "$TOL0" "$BPS0" "$GRID0" "$m" "$REF"; done
fi

nruns=$(wc -l < "$RUNLIST")
msg="run_time_vs_error: $nruns runs, RTE_DA=$DA m, OMP_NUM_THREADS=$THR, reference $REF (tolerance $TOLREF)"
want resolution && msg="$msg, resolution reference $RESREF ($GRIDREF)"
echo "$msg" >&2
perf_load_check
mkdir -p "$RUNS"
i=0
while IFS="$(printf '\t')" read -r name args; do
  i=$((i + 1))
  d=$RUNS/$name
  # shellcheck disable=SC2206
  cmd="OMP_NUM_THREADS=$THR nice -n 19 $PDFATIGUE run $SCENE --out $d --quiet --set output.vtu=false --set fatigue.target_crack_extension=$DA $FITFROM $args $EXTRA"
  cmd=$(echo "$cmd" | tr -s ' ' | sed 's/ $//')
  if [ "$FORCE" != 1 ] && [ -f "$d/cmd.txt" ] && [ "$(cat "$d/cmd.txt")" = "$cmd" ] \
     && { [ -f "$d/summary.json" ] || { [ -f "$d/exit_code" ] && [ "$(cat "$d/exit_code")" != 0 ]; }; }; then
    echo "[$i/$nruns] $name: re-using $d (exit $(cat "$d/exit_code" 2>/dev/null || echo '?'))" >&2
    continue
  fi
  if [ "$DRY" = 1 ]; then
    echo "$cmd"
    continue
  fi
  [ -f "$d/cmd.txt" ] && [ "$(cat "$d/cmd.txt")" != "$cmd" ] && echo "[$i/$nruns] $name: command changed, re-running" >&2
  rm -rf "$d"; mkdir -p "$d"
  echo "$cmd" > "$d/cmd.txt"
  echo "[$i/$nruns] $name: $args $EXTRA ..." >&2
  t0=$(date +%s)
  rc=0
  # shellcheck disable=SC2086
  OMP_NUM_THREADS=$THR nice -n 19 "$PDFATIGUE" run $SCENE --out "$d" --quiet --set output.vtu=false \
    --set fatigue.target_crack_extension="$DA" $FITFROM $args $EXTRA > "$d/stdout.txt" 2> "$d/stderr.txt" || rc=$?
  echo "$rc" > "$d/exit_code"
  echo "[$i/$nruns] $name: exit $rc after $(( $(date +%s) - t0 )) s" >&2
  if [ "$rc" = 2 ]; then
    echo "error: pdfatigue refused the input:" >&2; cat "$d/stderr.txt" >&2; exit 2
  fi
  [ "$rc" = 0 ] || { echo "warning: $name failed (exit $rc):" >&2; tail -3 "$d/stderr.txt" >&2; }
done < "$RUNLIST"
[ "$DRY" = 1 ] && exit 0

$PY - "$ROWS" "$RUNS" "$OUTROOT" "$NKEY" "$DA" "$THR" <<'EOF'
import csv, json, math, os, sys

rows_file, runs, outroot, nkey, da, thr = sys.argv[1:7]

def load(run):
    p = os.path.join(runs, run, "summary.json")
    try:
        with open(p) as f:
            r = json.load(f)["results"]
    except (OSError, ValueError, KeyError):
        r = {}
    try:
        rc = open(os.path.join(runs, run, "exit_code")).read().strip()
    except OSError:
        rc = "?"
    num = lambda x: float(x) if isinstance(x, (int, float)) and math.isfinite(x) else None
    return {"wall": num(r.get("wall_s")),
            "N": num((r.get("cycles_at_da_mm") or {}).get(nkey)),
            "ms": num(r.get("mean_stretch_of_broken_bonds")),
            "stop": r.get("stop_reason") or ("exit " + rc if rc != "0" else "?"),
            "da": num(r.get("final_crack_extension_mm")),
            "steps": r.get("steps"), "its": r.get("solver_iterations_total"), "rc": rc}

def err(x, ref):
    if x is None or ref is None or ref == 0:
        return None
    return 100.0 * (x - ref) / ref

rows = []
for line in open(rows_file):
    label, param, value, run, refrun = line.rstrip("\n").split("\t")
    m, ref = load(run), load(refrun)
    rows.append(dict(label=label, parameter=param, value=value, run=run, refrun=refrun,
                     eN=err(m["N"], ref["N"]), eL=err(m["ms"], ref["ms"]), **m))

fmt = lambda x, f: "" if x is None else format(x, f)
csv_path = os.path.join(outroot, "run_time_vs_error.csv")
with open(csv_path, "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["label", "parameter", "value", "wall_s", "err_N10_pct", "err_lambda_tip_pct",
                "N10", "mean_stretch"])
    for r in rows:
        w.writerow([r["label"], r["parameter"], r["value"], fmt(r["wall"], ".3f"),
                    fmt(r["eN"], ".4f"), fmt(r["eL"], ".4f"), fmt(r["N"], ".2f"), fmt(r["ms"], ".6f")])

# Pareto: not dominated by a row at least as fast and at least as accurate, better in one
ok = [r for r in rows if r["wall"] is not None and r["eN"] is not None]
for r in rows:
    if r not in ok:
        r["pareto"] = "n/a"
        continue
    a = abs(r["eN"])
    dom = any(o is not r and o["wall"] <= r["wall"] and abs(o["eN"]) <= a
              and (o["wall"] < r["wall"] or abs(o["eN"]) < a) for o in ok)
    r["pareto"] = "" if dom else "yes"

rows.sort(key=lambda r: (r["wall"] is None, r["wall"] or 0.0))
nk = "N%s" % nkey
out = ["| label | parameter | value | wall s | %s | err %s %% | mean stretch | err lambda_tip %% | "
       "steps | solver its | stop (da mm) | run (vs) | Pareto |" % (nk, nk),
       "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---|---|---|"]
for r in rows:
    out.append("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s (%s) | %s (vs %s) | %s |" % (
        r["label"], r["parameter"], r["value"], fmt(r["wall"], ".1f"), fmt(r["N"], ".0f"),
        fmt(r["eN"], "+.2f"), fmt(r["ms"], ".4f"), fmt(r["eL"], "+.2f"), r["steps"] or "",
        r["its"] or "", r["stop"], fmt(r["da"], ".2f") or "-", r["run"], r["refrun"], r["pareto"]))
head = ("run time against error: `pdfatigue run input/fatigue_paper.toml` to da = %s m, "
        "OMP_NUM_THREADS=%s; errors signed, %% of the reference run (tolerance/bps/solver rows: "
        "the tightest tolerance; resolution rows: the finest grid). Pareto: no other row both "
        "faster and with smaller |err %s|." % (da, thr, nk))
md = head + "\n\n" + "\n".join(out) + "\n"
with open(os.path.join(outroot, "run_time_vs_error.md"), "w") as f:
    f.write(md)
print(md)
print("wrote %s and %s" % (csv_path, os.path.join(outroot, "run_time_vs_error.md")))
EOF
