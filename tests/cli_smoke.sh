#!/bin/sh
# Command-line behaviour: help, version, a small run, and bad input leaving no output behind.
set -u
exe=$1; src=$2
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
"$exe" --help >/dev/null || fail "--help"
"$exe" --version | grep -q "pdfatigue" || fail "--version"
small="--set geometry.nx=60 --set geometry.ny=12 --set geometry.length=0.02 --set geometry.height=0.004 --set geometry.notch_length=0.008"
"$exe" run "$src/input/pure_shear_notched.toml" --out "$tmp/ok" $small --quiet || fail "small run"
[ -s "$tmp/ok/summary.json" ] && [ -s "$tmp/ok/sheet_0000.vtu" ] || fail "run output"
"$exe" run "$src/input/pure_shear_notched.toml" --out "$tmp/bad" --set solver.tolerance=-1 2>"$tmp/err"
[ $? -eq 2 ] || fail "bad value exit code"
grep -q "solver.tolerance" "$tmp/err" || fail "bad value message"
[ ! -e "$tmp/bad" ] || fail "output left behind on bad input"
"$exe" run "$tmp/missing.toml" --out "$tmp/bad2" 2>"$tmp/err"
[ $? -eq 2 ] || fail "missing file exit code"
grep -q "missing.toml" "$tmp/err" || fail "missing file message"
[ ! -e "$tmp/bad2" ] || fail "output left behind on missing scene"
echo "cli smoke: ok"
