#!/bin/sh
# The layers of src/ and include/pdfatigue/, lowest first: a file may include its own layer and
# the layers below it, never one above (docs/developing.md, "Layers").
#   model   config, grid, families, bond state, material, kernel
#   solve   quasi-static solvers, tangent, band LU, solver state
#   io      VTU/PVD, summary.json, checkpoint files
#   fatigue the fatigue loop, the crack-tip study, the fatigue-law fit
#   cli     the commands and main
set -u
src=${1:-$(dirname "$0")/..}
cd "$src" || exit 1
rank() {
  case $1 in model) echo 0 ;; solve) echo 1 ;; io) echo 2 ;; fatigue) echo 3 ;; cli) echo 4 ;; *) echo -1 ;; esac
}
bad=0
files=$(find src include/pdfatigue -name '*.cpp' -o -name '*.hpp')
[ "$(echo "$files" | wc -w)" -ge 40 ] || { echo "layers: found only $(echo "$files" | wc -w) source files under $src"; exit 1; }
for f in $files; do
  case $f in src/*) layer=$(echo "$f" | cut -d/ -f2) ;; *) layer=$(echo "$f" | cut -d/ -f3) ;; esac
  r=$(rank "$layer")
  if [ "$r" -lt 0 ]; then
    case $f in include/pdfatigue/version.hpp.in) continue ;; esac
    echo "layers: $f is in no layer (src/<layer>/ or include/pdfatigue/<layer>/)"; bad=1; continue
  fi
  for inc in $(sed -n 's/^#include "\([^"]*\)".*/\1/p' "$f"); do
    case $inc in
      pdfatigue/version.hpp) continue ;;
      pdfatigue/*/*) l=$(echo "$inc" | cut -d/ -f2) ;;
      */*) l=$(echo "$inc" | cut -d/ -f1) ;;
      *) echo "layers: $f includes \"$inc\", which names no layer"; bad=1; continue ;;
    esac
    ri=$(rank "$l")
    if [ "$ri" -lt 0 ] || [ "$ri" -gt "$r" ]; then
      echo "layers: $f ($layer) includes $inc ($l), a layer above it"; bad=1
    fi
  done
done
exit $bad
