#!/bin/sh
# Which factorisation for chord at large grids: perf/factorisations.cpp on the tangent of the
# paper's scene at its first equilibrium, per grid of GRIDS, with the methods of METHODS (band:
# this code's band LU; umfpack: UMFPACK with METIS; umfpack-amd; mumps: MUMPS single precision
# with METIS; ilu: BiCGSTAB with Eigen's ILUT). Installs the Debian packages the benchmark needs
# (the solver itself uses none), builds it in build-factorisations/, 2 threads.
#   GRIDS="150x30 600x120 1200x240" METHODS=band,umfpack,mumps perf/factorisations.sh
# Writes perf/results/factorisations.md (one table per grid). A method whose own memory estimate
# exceeds BUDGET_MB (default 3/4 of physical memory) is listed and skipped.
set -eu
. "$(dirname "$0")/lib.sh"
perf_apt cmake g++ libeigen3-dev libvtk9-dev libfmt-dev libtomlplusplus-dev nlohmann-json3-dev libcli11-dev \
  libnanoflann-dev doctest-dev libsuitesparse-dev libmetis-dev libmumps-seq-dev libopenblas-openmp-dev
cmake -S . -B build-factorisations -DCMAKE_BUILD_TYPE=Release -DPDF_PERF_FACTORISATIONS=ON > /dev/null
cmake --build build-factorisations --target pdf_factorisations -j2 > /dev/null
perf_load_check
grids=${GRIDS:-"150x30 600x120"}
methods=${METHODS:-band,umfpack,mumps,ilu}
budget=""
[ -n "${BUDGET_MB:-}" ] && budget="--budget-mb $BUDGET_MB"
res=$PERF_RESULTS/${RESULT:-factorisations}.md
{
  echo "# chord's linear solve by factorisation (perf/factorisations.sh at $PERF_COMMIT, OMP_NUM_THREADS=2)"
  echo
  echo "A chord iteration is one force evaluation and one solve; every exact factorisation gives"
  echo "chord the same iterations, so that column is what a re-solve costs per iteration."
} > "$res"
for g in $grids; do
  nx=${g%x*}; ny=${g#*x}
  echo "running $g ..." >&2
  { echo; echo "## $g"; echo; } >> "$res"
  # shellcheck disable=SC2086
  OMP_NUM_THREADS=2 $NICE /usr/bin/time -f "wall time of the run (building the model and the first solve included): %e s" \
    build-factorisations/pdf_factorisations input/fatigue_paper.toml --set geometry.nx="$nx" \
    --set geometry.ny="$ny" --methods "$methods" $budget >> "$res" 2>> "$res.err" || echo "  $g failed: see $res.err" >&2
  tail -n 1 "$res.err" >> "$res"
done
rm -f "$res.err"
cat "$res"
