#!/bin/sh
# calibrate-fatigue / calibrate-all from the command line: bad calibration input is refused with
# exit 2, the key named and nothing written; calibrate-all on a coarse grid gives the same A and
# B on 1 and 2 threads, and the calibrated.toml it writes runs as it is and grows the crack at
# the fitted rate (it repeats the fit's final run at its load).
set -u
exe=$1; src=$2
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
scene="$src/input/fatigue_paper.toml"
refused() {  # refused KEY ARGS...: exit 2, KEY in the message, no output directory
  key=$1; shift
  "$exe" calibrate-fatigue "$scene" --out "$tmp/bad" --quiet "$@" 2>"$tmp/err"
  [ $? -eq 2 ] || fail "calibrate-fatigue $*: exit code (stderr: $(cat "$tmp/err"))"
  grep -q "$key" "$tmp/err" || fail "calibrate-fatigue $*: message does not name $key: $(cat "$tmp/err")"
  [ "$(wc -l < "$tmp/err")" -eq 1 ] || fail "calibrate-fatigue $*: more than one line on stderr"
  [ ! -e "$tmp/bad" ] || fail "calibrate-fatigue $*: output left behind"
}
refused calibration.fit_loads --set "calibration.fit_loads=[1.65]"
refused calibration.fit_loads --set "calibration.fit_loads=[1.55,1.70]"
refused calibration.loads --set "calibration.loads=[1.30,1.55,1.65]"
refused calibration.experiment --set "calibration.experiment=[[1.55,-1e-3],[1.65,2e-3]]"
refused calibration.experiment --set "calibration.experiment=[[1.30,1e-4],[1.55,1e-3],[1.65,2e-3]]"
refused calibration.experiment --set "calibration.experiment=[[1.55,2e-3],[1.65,1e-3]]"  # rates falling with the load
refused calibration.fit_eps_inf --set calibration.fit_eps_inf=true  # three unknowns from two loads
refused calibration.fit_eps_inf --set calibration.fit_eps_inf=true --set "calibration.fit_loads=[1.55,1.6,1.65]" \
  --set fatigue.eps_inf=0
"$exe" calibrate-all "$src/input/missing.toml" --out "$tmp/bad" 2>"$tmp/err"
[ $? -eq 2 ] && grep -q "missing.toml" "$tmp/err" && [ ! -e "$tmp/bad" ] || fail "calibrate-all of a missing scene"

# Below about 100 x 20 the horizon is more than 16 % of the height: refused, naming geometry.ny.
refused geometry.ny --set geometry.nx=60 --set geometry.ny=12
coarse="--set geometry.nx=100 --set geometry.ny=20"
OMP_NUM_THREADS=1 "$exe" calibrate-all "$scene" --out "$tmp/c1" $coarse --quiet || fail "calibrate-all, 1 thread"
OMP_NUM_THREADS=2 "$exe" calibrate-all "$scene" --out "$tmp/c2" $coarse --quiet || fail "calibrate-all, 2 threads"
for f in fatigue_fit.json calibrated.toml fit_history.csv lambda_1.6000/crack_growth.csv threshold/tip_stretch.csv; do
  [ -s "$tmp/c2/$f" ] || fail "calibrate-all wrote no $f"
done
for k in '"A"' '"B"' '"eps_inf"'; do
  a=$(grep "^  $k:" "$tmp/c1/fatigue_fit.json"); b=$(grep "^  $k:" "$tmp/c2/fatigue_fit.json")
  [ -n "$a" ] && [ "$a" = "$b" ] || fail "$k differs between 1 and 2 threads: '$a' against '$b'"
done
grep -q '"role": "predicted"' "$tmp/c2/fatigue_fit.json" || fail "no predicted load in fatigue_fit.json"
# calibrated.toml is a complete fatigue scene: run it as it is (to 6 mm, the fit's window).
"$exe" run "$tmp/c2/calibrated.toml" --out "$tmp/run" --quiet --set fatigue.target_crack_extension=0.006 \
  --set output.vtu=false || fail "run of calibrated.toml"
# The fit's final run at 1.65 and this one are the same run (same scene, load and window).
cut -d, -f1-9,11 "$tmp/c2/lambda_1.6500/crack_growth.csv" > "$tmp/a.csv"
cut -d, -f1-9,11 "$tmp/run/crack_growth.csv" > "$tmp/b.csv"
cmp -s "$tmp/a.csv" "$tmp/b.csv" || fail "calibrated.toml does not repeat the fit's run at 1.65"
# It carries the law's spread, which a life then reports (the paper's sheet at 2.0 to separation).
grep -q '^rate_spread = \[\[' "$tmp/c2/calibrated.toml" || fail "calibrated.toml has no fatigue.rate_spread"
"$exe" run "$tmp/c2/calibrated.toml" --out "$tmp/life" --set loading.lambda_bulk=2.0 --set fatigue.stop='"separation"' \
  --set output.vtu=false > "$tmp/life.txt" || fail "run of calibrated.toml to separation"
grep -q 'cycles to failure [0-9.]* +- [0-9.]* (the law' "$tmp/life.txt" || fail "no spread of the life: $(head -1 "$tmp/life.txt")"
grep -q '"cycles_to_failure_spread": [0-9]' "$tmp/life/summary.json" || fail "no cycles_to_failure_spread in summary.json"
exit 0
