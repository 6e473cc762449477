#!/bin/sh
# The force kernel against this machine's memory bandwidth (docs/performance.md, "Roofline").
# Builds perf/bandwidth.cpp (g++ -O3 -march=native, in build-roofline/), measures the read
# bandwidth on 1 and 2 threads, and times `pdfatigue bench` on the 72 k-point sheet of
# perf/compare_lammps.sh (585 x 117, 1/3 mm spacing) on 1 and 2 threads, best of
# ROOFLINE_REPEAT (default 3) alternating runs; with ROOFLINE_OTHER=BINARY that binary is timed
# in the same alternation (e.g. a build of another commit). The bandwidth bound is the bytes a
# bond-step streams over the read bandwidth. Those bytes, from the layout (src/model/kernel.cpp,
# include/pdfatigue/model/model.hpp): pass 1 reads nbr 4, g 16, active 1, baf_pattern 4,
# K^-1 24, a 16, z 8 and writes z 8 and t 16 (97 B); pass 2 reads t 16, rev 4, nbr 4 and the
# reverse bond's t 16 (40 B; mostly from cache, counted in full): 137 B.
# About 3 minutes. Writes perf/results/roofline.md.
set -eu
. "$(dirname "$0")/lib.sh"
perf_build
mkdir -p build-roofline
g++ -O3 -march=native -ffast-math -fopenmp perf/bandwidth.cpp -o build-roofline/bandwidth
perf_load_check
bytes=137
rep=${ROOFLINE_REPEAT:-3}
grid="--set geometry.nx=585 --set geometry.ny=117 --set geometry.length=0.195 --set geometry.height=0.039 --set geometry.notch_length=0.078"
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
bw1=$(OMP_NUM_THREADS=1 build-roofline/bandwidth | sed 's/.*read \([0-9.]*\) GB.*/\1/')
bw2=$(OMP_NUM_THREADS=2 build-roofline/bandwidth | sed 's/.*read \([0-9.]*\) GB.*/\1/')
bins="$PDFATIGUE"
[ -n "${ROOFLINE_OTHER:-}" ] && bins="$bins $ROOFLINE_OTHER"
best() { sort -g | head -1; }
for b in $bins; do : > "$tmp/$(echo "$b" | tr / _).1"; : > "$tmp/$(echo "$b" | tr / _).2"; done
k=0
while [ $k -lt "$rep" ]; do
  for t in 1 2; do
    for b in $bins; do
      # shellcheck disable=SC2086
      OMP_NUM_THREADS=$t $NICE "$b" bench input/pure_shear_notched.toml --steps 200 --quiet --out "$tmp/o" $grid
      $PY -c "import json,sys; print(json.load(open(sys.argv[1]))['results']['ns_per_bond_step'])" "$tmp/o/bench.json" \
        >> "$tmp/$(echo "$b" | tr / _).$t"
    done
  done
  k=$((k + 1))
done
out=$PERF_RESULTS/roofline.md
{
  echo "# The force kernel against the memory bandwidth (perf/roofline.sh at $PERF_COMMIT)"
  echo
  echo "Read bandwidth (perf/bandwidth.cpp, best of 5 over 1 GiB): $bw1 GB/s on 1 thread, $bw2 GB/s on 2."
  echo "Bytes a bond-step streams: $bytes. Kernel: \`bench\` at 71,955 points, 200 steps, best of $rep."
  echo
  echo "| binary | threads | ns / bond-step | bandwidth bound ns | measured / bound |"
  echo "|---|---|---|---|---|"
  for b in $bins; do
    for t in 1 2; do
      ns=$(best < "$tmp/$(echo "$b" | tr / _).$t")
      bw=$bw1; [ $t = 2 ] && bw=$bw2
      awk -v b="$b" -v t=$t -v ns="$ns" -v by=$bytes -v bw="$bw" \
        'BEGIN{bound=by/bw; printf "| %s | %d | %.1f | %.1f | %.1f |\n", b, t, ns, bound, ns/bound}'
    done
  done
} > "$out"
cat "$out"
