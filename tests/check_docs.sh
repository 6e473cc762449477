#!/bin/sh
# The docs name what exists: every backticked file path and code identifier in README.md,
# docs/*.md, input/README.md and perf/README.md is in the repository.
#   - a path (has a "/" or ends in .cpp .hpp .sh .py .toml .md) exists: from the repository's root,
#     or under src/ or include/pdfatigue/ for a path given within a layer (fatigue/crack_paths.hpp),
#     or anywhere in the tree for a bare file name. Skipped: placeholders (<scene>, NAME, DIR/, PID,
#     X/, RESULT, *, {a,b}), absolute paths, out/ and build folders, files that runs write, and
#     under perf/results/ files that a perf script names (it writes them when it runs);
#   - an identifier (letters, digits, _ and ::, with "_" or "::" in it, maybe with "()"), and the
#     last part of a dotted key (fatigue.eps_c), occurs in the sources, tests, scripts or inputs.
#   tests/check_docs.sh SOURCE_DIR
set -u
root=$1
cd "$root" || exit 2
docs="README.md docs/*.md input/README.md perf/README.md"
written="summary.json crack_growth.csv crack_path.csv checkpoint.bin damage.pvd sheet.pvd ramp.csv ramp_end.vtu bench.json
table1.csv calibration.toml calibrated.toml calibrated_A.toml fatigue_fit.json fit_history.csv tip_stretch.csv"
code="src include tests perf viz input CMakeLists.txt Makefile .ci"
# Names of other software the docs compare with (LAMMPS's pair style, MPI's collectives).
external="peri/lps MPI_Allgather MPI_Allreduce"
tmp_bad=$(mktemp); trap 'rm -f "$tmp_bad"' EXIT
# shellcheck disable=SC2086
for doc in $docs; do
  grep -o '`[^` ]*`' "$doc" | tr -d '`' | sort -u | while IFS= read -r t; do
    case "$t" in
      *'<'*|*'>'*|*'*'*|*'{'*|*'$'*|*NAME*|*RESULT*|*DIR/*|*PID*|*X/*|/*|out/*|out|build*|*..*|-*|*=*|*'('*[!\)]*) continue ;;
    esac
    t=${t%,}; t=${t%.}
    for e in $external; do [ "$t" = "$e" ] && continue 2; done
    case "$t" in
      */*|*.cpp|*.hpp|*.sh|*.py|*.toml|*.md)
        for w in $written; do [ "$t" = "$w" ] && continue 2; done
        p=${t%/}
        if [ -e "$p" ] || [ -e "src/$p" ] || [ -e "include/pdfatigue/$p" ]; then continue; fi
        # perf/results/ also holds what a perf script writes when it runs: the script names it.
        case "$p" in perf/results/*) grep -qF -- "${p##*/}" perf/*.sh && continue ;; esac
        case "$p" in */*) ;; *) [ -n "$(find . -path ./build -prune -o -name "$p" -print | head -1)" ] && continue ;; esac
        echo "$doc: \`$t\` names no file of the repository"
        echo x >> "$tmp_bad"
        ;;
      *)
        id=${t%()}
        echo "$id" | grep -Eq '^[A-Za-z_][A-Za-z0-9_]*((::|\.)[A-Za-z_][A-Za-z0-9_]*)*$' || continue
        case "$id" in *_*|*::*) ;; *) continue ;; esac
        last=${id##*::}; last=${last##*.}
        # shellcheck disable=SC2086
        grep -rqF -- "$last" $code 2>/dev/null && continue
        echo "$doc: \`$t\` occurs nowhere in the code"
        echo x >> "$tmp_bad"
        ;;
    esac
  done
done
n=$(wc -l < "$tmp_bad")
[ "$n" -eq 0 ] || { echo "FAIL: $n backticked names in the docs that the repository does not have"; exit 1; }
echo "docs: ok"
