#!/usr/bin/env bash
# compare_lammps.sh -- one-thread cost of pdfatigue's explicit step against LAMMPS peri/lps.
#
# What it measures: point-steps per second (points x steps / wall) and ns per point-step of
#   (a) `pdfatigue bench input/pure_shear_notched.toml` (bond-associated correspondence model:
#       per-bond F, P and force; the timed loop is the explicit step, setup excluded), and
#   (b) LAMMPS `pair_style peri/lps` (state-based linear peridynamic solid, fix nve; timing from
#       LAMMPS's "Loop time of ..." line, setup excluded),
#   on the SAME grid: nx x (ny + 6) points with spacing dx = 1/3 mm, one layer of a simple-cubic
#   lattice for LAMMPS, horizon 3.015 dx (<= 28 bonds per point, identical bond count on both
#   sides). OMP_NUM_THREADS=1 and one MPI rank (plain `lmp`, no mpirun), both under nice -n 19.
#   The LAMMPS sheet gets a small velocity ramp (vx 0 -> 0.01 m/s across the sheet) so every bond
#   is stretched a little and does work; s00 = 10, alpha = 0: nothing breaks (checked: max damage
#   is printed after the timed run). The two models do different work per bond (pdfatigue solves
#   a bond-associated deformation gradient per bond, LPS only a dilatation per point), so the
#   ratio is the price of the model + implementation, not of the implementation alone.
#
# Grids: for each target point count (default 4500 and 72000) ny is chosen with nx = 5 ny so that
#   nx (ny + 6) is closest to the target (4500 -> 135 x 27 = 4455 points, 72000 -> 585 x 117 =
#   71955 points); geometry.length = nx dx, height = ny dx, notch_length = 0.4 length, so dx stays
#   1/3 mm as in the paper.
#
# Full size (defaults, 300 steps, both sizes, 3 repeats): about 3-4 minutes on one core (72k
#   points: ~20-30 s per run of each code; setup adds a few seconds).
#
# Options (env vars):
#   PDFATIGUE=build/pdfatigue     binary, relative to the repo root (built with `make build` if missing)
#   LMP=lmp                       LAMMPS binary (default: first of lmp lmp_serial lammps lmp_mpi on
#                                 PATH; if none, `apt-get install -y lammps` is tried, Debian's
#                                 package installs /usr/bin/lmp)
#   COMPARE_STEPS=300             timed steps for both codes
#   COMPARE_REPEATS=3             runs of each code, alternating; the table keeps each one's fastest
#   COMPARE_POINTS="4500 72000"   target point counts (total, grips included)
#   COMPARE_GRIDS="135x27 ..."    explicit nx x ny grids instead of COMPARE_POINTS
#   COMPARE_OUT=perf/results      where compare_lammps.csv / .md and the run folders go
#
# Output: a Markdown table on stdout, perf/results/compare_lammps.csv and compare_lammps.md,
#   and the raw runs in perf/results/compare_lammps/<grid>/{bench.json,in.sheet,log.lammps}.
set -euo pipefail
. "$(dirname "$0")/lib.sh"

STEPS=${COMPARE_STEPS:-300}
REPEATS=${COMPARE_REPEATS:-3}
POINTS=${COMPARE_POINTS:-"4500 72000"}
OUTROOT=${COMPARE_OUT:-perf/results}
RUNS=$OUTROOT/compare_lammps
DX=3.3333333333333335e-4   # 1/3 mm

perf_build

if [ -z "${LMP:-}" ]; then
  for c in lmp lmp_serial lammps lmp_mpi; do
    if command -v $c >/dev/null 2>&1; then LMP=$(command -v $c); break; fi
  done
fi
if [ -z "${LMP:-}" ]; then
  echo "no LAMMPS binary on PATH: installing Debian package 'lammps' (provides /usr/bin/lmp)" >&2
  perf_apt lammps
  LMP=/usr/bin/lmp
fi
[ -x "$LMP" ] || { echo "error: LAMMPS binary '$LMP' not executable (set LMP=...)" >&2; exit 2; }

# grids "nx x ny"
if [ -n "${COMPARE_GRIDS:-}" ]; then
  GRIDS=$COMPARE_GRIDS
else
  GRIDS=""
  for p in $POINTS; do
    GRIDS="$GRIDS $(awk -v p="$p" 'BEGIN{best=-1; for (ny = 2; ny < 2000; ny++) {
        d = 5*ny*(ny+6) - p; if (d < 0) d = -d; if (best < 0 || d < best) {best = d; b = ny}}
        printf "%dx%d", 5*b, b}')"
  done
fi

mkdir -p "$RUNS"
export OMP_NUM_THREADS=1

# LAMMPS input: one layer of an sc lattice, nx x nyt sites (nyt = ny + 6 grip rows).
write_lammps_input() {  # $1 = file
  cat > "$1" <<'EOF'
# pdfatigue perf/compare_lammps.sh: one-layer simple-cubic sheet, peri/lps, fix nve.
# variables from the command line: nx, nyt (rows, grips included), dx (m), steps
units           si
dimension       3
boundary        s s f
atom_style      peri
atom_modify     map array
variable        delta equal 3.015*${dx}
lattice         sc ${dx}
# the box is 8 lattice units thick in z (binning needs box >= cutoff), the atoms one layer at z = 0
region          box   block -0.5 $(v_nx-0.5) -0.5 $(v_nyt-0.5) -4.0 4.0 units lattice
region          sheet block -0.5 $(v_nx-0.5) -0.5 $(v_nyt-0.5) -0.5 0.5 units lattice
create_box      1 box
create_atoms    1 region sheet
# K (Pa), G (Pa), horizon (m), s00, alpha: the paper's hydrogel moduli, s00 large (no breakage)
pair_style      peri/lps
pair_coeff      * * 153000.0 3060.0 ${delta} 10.0 0.0
set             group all density 1000.0
set             group all volume $(v_dx*v_dx*v_dx)
neighbor        $(0.5*v_dx) bin
compute         dmg all damage/atom
compute         dmax all reduce max c_dmg
fix             F1 all nve
timestep        1.0e-6
thermo_style    custom step atoms ke
thermo          ${steps}
# warm-up: the first setup runs the pair before fix PERI_NEIGH has built the bond families, which
# leaves s0 unset (0 in this LAMMPS) and would break every stretched bond on step 1; a `run 0`
# first builds the families, the second setup then sets s0 = s00.
run             0 post no
velocity        all ramp vx 0.0 0.01 x 0.0 $(v_nx*v_dx) sum no units box
run             ${steps}
thermo_style    custom step atoms c_dmax ke
run             0 post no
EOF
}

json() {  # $1 = file, $2 = python expression on d
  $PY -c "import json,sys; d=json.load(open(sys.argv[1])); print($2)" "$1"
}

csv=$OUTROOT/compare_lammps.csv
md=$OUTROOT/compare_lammps.md
echo "code,grid,points,bonds,bonds_per_point,threads,steps,wall_s,point_steps_per_s,ns_per_point_step,ns_per_bond_step,ratio_pdfatigue_over_lammps" > "$csv"
{
  echo "| grid | code | points | bonds/point | steps | timed s | point-steps/s | ns/point-step | ns/bond-step | pdfatigue/LAMMPS (point-steps/s) |"
  echo "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"
} > "$md"

echo "pdfatigue: $PDFATIGUE    LAMMPS: $LMP ($("$LMP" -h 2>/dev/null | sed -n 's/^Large-scale[^-]*- //p' | head -1))    steps: $STEPS    OMP_NUM_THREADS=1" >&2
perf_load_check
for g in $GRIDS; do
  nx=${g%x*}; ny=${g#*x}; nyt=$((ny + 6))
  d=$RUNS/$g
  mkdir -p "$d"
  geo=$(awk -v nx="$nx" -v ny="$ny" -v dx="$DX" 'BEGIN{printf "--set geometry.nx=%d --set geometry.ny=%d --set geometry.length=%.17g --set geometry.height=%.17g --set geometry.notch_length=%.17g", nx, ny, nx*dx, ny*dx, 0.4*nx*dx}')
  # Alternate the two codes COMPARE_REPEATS times and keep each one's fastest run: on a shared
  # machine the minimum is the least disturbed estimate of what the code costs.
  write_lammps_input "$d/in.sheet"
  p_wall=""; l_loop=""
  for rep in $(seq "$REPEATS"); do
    echo "[$g] run $rep/$REPEATS: pdfatigue bench ($((nx * nyt)) points, $STEPS steps) ..." >&2
    # shellcheck disable=SC2086
    nice -n 19 "$PDFATIGUE" bench input/pure_shear_notched.toml --steps "$STEPS" --out "$d/rep$rep" --quiet \
      --set output.vtu=false $geo 2> "$d/pdfatigue.err" \
      || { echo "error: pdfatigue bench failed on $g (exit $?):" >&2; cat "$d/pdfatigue.err" >&2; exit 3; }
    w=$(json "$d/rep$rep/bench.json" 'd["results"]["wall_s"]')
    if [ -z "$p_wall" ] || awk -v a="$w" -v b="$p_wall" 'BEGIN{exit !(a < b)}'; then
      p_wall=$w; cp "$d/rep$rep/bench.json" "$d/bench.json"
    fi
    echo "[$g] run $rep/$REPEATS: LAMMPS peri/lps ($((nx * nyt)) atoms, $STEPS steps) ..." >&2
    ( cd "$d" && nice -n 19 "$LMP" -in in.sheet -log "log.lammps.$rep" -screen none \
        -var nx "$nx" -var nyt "$nyt" -var dx "$DX" -var steps "$STEPS" ) \
      || { echo "error: LAMMPS failed on $g; see $d/log.lammps.$rep" >&2; tail -5 "$d/log.lammps.$rep" >&2; exit 3; }
    # the timed run is the second "Loop time" (the first and third are the 0-step runs)
    w=$(grep '^Loop time of' "$d/log.lammps.$rep" | sed -n 2p | awk '{print $4}')
    if [ -z "$l_loop" ] || awk -v a="$w" -v b="$l_loop" 'BEGIN{exit !(a < b)}'; then
      l_loop=$w; cp "$d/log.lammps.$rep" "$d/log.lammps"
    fi
    rm -rf "$d/rep$rep" "$d/log.lammps.$rep"
  done
  b=$d/bench.json
  p_pts=$(json "$b" 'd["results"]["points"]')
  p_bonds=$(json "$b" 'd["results"]["bonds"]')
  p_bpp=$(json "$b" 'd["results"]["bonds_per_point"]')
  p_steps=$(json "$b" 'd["results"]["steps"]')
  p_thr=$(json "$b" 'd["results"]["threads"]')
  log=$d/log.lammps
  l_line=$(grep '^Loop time of' "$log" | sed -n 2p)
  l_steps=$(echo "$l_line" | awk '{print $9}')
  l_atoms=$(echo "$l_line" | awk '{print $12}')
  l_bonds=$(sed -n 's/^ *total # of bonds = *//p' "$log" | head -1)
  l_bpp=$(sed -n 's/^ *bonds\/atom = *//p' "$log" | head -1)
  l_dmax=$(awk '/c_dmax/{getline; print $3}' "$log" | tail -1)
  if awk -v x="$l_dmax" 'BEGIN{exit !(x > 0)}'; then
    echo "warning: LAMMPS max damage $l_dmax > 0 on $g: bonds broke during the timed run" >&2
  fi
  [ "$l_atoms" = "$p_pts" ] || echo "warning: point counts differ on $g: pdfatigue $p_pts, LAMMPS $l_atoms" >&2

  awk -F'\t' -v OFS=, -v g="$g" -v csv="$csv" -v md="$md" \
      -v pp="$p_pts" -v pb="$p_bonds" -v pbpp="$p_bpp" -v pw="$p_wall" -v ps="$p_steps" -v pt="$p_thr" \
      -v la="$l_atoms" -v lb="$l_bonds" -v lbpp="$l_bpp" -v lw="$l_loop" -v ls="$l_steps" 'BEGIN{
    prate = pp * ps / pw; lrate = la * ls / lw; r = prate / lrate
    print "pdfatigue", g, pp, pb, pbpp, pt, ps, pw, prate, 1e9/prate, 1e9*pw/(pb*ps), r >> csv
    print "lammps_peri_lps", g, la, lb, lbpp, 1, ls, lw, lrate, 1e9/lrate, 1e9*lw/(lb*ls), "" >> csv
    printf "| %s | pdfatigue | %d | %.2f | %d | %.3f | %.4g | %.0f | %.1f | %.3f |\n", g, pp, pbpp, ps, pw, prate, 1e9/prate, 1e9*pw/(pb*ps), r >> md
    printf "| %s | LAMMPS peri/lps | %d | %.2f | %d | %.3f | %.4g | %.0f | %.1f | |\n", g, la, lbpp, ls, lw, lrate, 1e9/lrate, 1e9*lw/(lb*ls) >> md
  }'
done
echo
cat "$md"
echo
echo "wrote $csv and $md (raw runs in $RUNS/)"
