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
printf '# a scene cut off after its first comment\n' > "$tmp/empty.toml"
printf '[geometry]\n[loading]\n' > "$tmp/sections.toml"
for f in empty sections; do
  "$exe" run "$tmp/$f.toml" --out "$tmp/bad3" 2>"$tmp/err"
  [ $? -eq 2 ] && grep -q "$f.toml: the scene sets no key" "$tmp/err" && [ ! -e "$tmp/bad3" ] || fail "scene that sets no key ($f)"
done
"$exe" run "$src/input/pure_shear_notched.toml" --out /proc/pdfatigue-cannot-write $small 2>"$tmp/err"
[ $? -eq 2 ] && grep -q "cannot be created or written" "$tmp/err" || fail "unwritable output directory"
# The fatigue scene on a small sheet: crack_growth.csv, a VTU per step, a .pvd timed in cycles,
# and calibrate-A writing its calibrated_A.toml (the rate itself: tests/test_fatigue.cpp).
fsmall="$small --set fatigue.target_crack_extension=0.001 --set fatigue.fit_from=0.0002 --set loading.lambda_bulk=1.8"
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/fat" $fsmall --quiet || fail "small fatigue run"
[ -s "$tmp/fat/crack_growth.csv" ] && [ -s "$tmp/fat/damage.pvd" ] && [ -s "$tmp/fat/damage_00001.vtu" ] || fail "fatigue output"
steps=$(($(wc -l < "$tmp/fat/crack_growth.csv") - 1))
vtus=$(ls "$tmp/fat"/damage_*.vtu | wc -l)
[ "$steps" -eq "$vtus" ] || fail "a VTU per fatigue step ($steps steps, $vtus VTUs)"
grep -q 'timestep="0"' "$tmp/fat/damage.pvd" || fail "pvd starts at N = 0"
grep -q '"cycles_at_da_mm"' "$tmp/fat/summary.json" || fail "fatigue summary"
"$exe" calibrate-A "$src/input/fatigue_paper.toml" --out "$tmp/cala" $fsmall --quiet || fail "calibrate-A"
grep -q "^A = " "$tmp/cala/calibrated_A.toml" || fail "calibrated_A.toml"
# Resume: a run killed (SIGKILL) after step 7, with checkpoints every 3 steps, resumed, ends
# with exactly the uninterrupted run's crack_growth.csv (wall-time column aside).
fres="$fsmall --set output.checkpoint_every=3 --set output.vtu=true"
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/full" $fres --quiet || fail "uninterrupted run"
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/res" $fres --quiet --test-kill-at-step 7 2>/dev/null
[ $? -ne 0 ] || fail "--test-kill-at-step did not kill the run"
[ "$(($(wc -l < "$tmp/res/crack_growth.csv") - 1))" -eq 8 ] || fail "killed run should have recorded steps 0-7"
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/res" $fres --quiet --resume || fail "resume"
cut -d, -f1-9,11- "$tmp/full/crack_growth.csv" > "$tmp/a.csv"; cut -d, -f1-9,11- "$tmp/res/crack_growth.csv" > "$tmp/b.csv"
cmp -s "$tmp/a.csv" "$tmp/b.csv" || fail "resumed run differs from the uninterrupted one"
[ "$(grep -c '<DataSet' "$tmp/res/damage.pvd")" -eq "$(grep -c '<DataSet' "$tmp/full/damage.pvd")" ] || fail "resumed .pvd"
last=$(ls "$tmp/full"/damage_*.vtu | tail -1); last=${last##*/}
for f in damage_00007.vtu "$last"; do  # step 7 was redone after the resume (checkpoint at 6)
  cmp -s "$tmp/full/$f" "$tmp/res/$f" || fail "VTU $f of a redone step differs"
done
# Ctrl-C (SIGINT after step 5): exit 130, the step finished and checkpointed, crack_path.csv as
# far as crack_growth.csv, stop_reason "interrupted"; the resumed run repeats the full one.
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/int" $fres --quiet --test-interrupt-at-step 5 2>"$tmp/err"
[ $? -eq 130 ] && grep -q "resume" "$tmp/err" || fail "SIGINT: exit 130 with a resume hint"
grep -q '"stop_reason": "interrupted"' "$tmp/int/summary.json" || fail "SIGINT: stop_reason interrupted"
[ "$(tail -1 "$tmp/int/crack_growth.csv" | cut -d, -f1)" = 5 ] && [ "$(tail -1 "$tmp/int/crack_path.csv" | cut -d, -f1)" = 5 ] \
  || fail "SIGINT: the records end at step 5 in both CSVs"
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/int" $fres --quiet --resume || fail "resume after SIGINT"
cut -d, -f1-9,11- "$tmp/int/crack_growth.csv" > "$tmp/b.csv"
cmp -s "$tmp/a.csv" "$tmp/b.csv" || fail "run resumed after SIGINT differs from the uninterrupted one"
# fatigue.max_steps is a run limit: exit 0, stop_reason max_steps. Command-line errors: exit 2.
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/ms" $fres --quiet --set fatigue.max_steps=3 || fail "max_steps exit"
grep -q '"stop_reason": "max_steps"' "$tmp/ms/summary.json" || fail "max_steps stop reason"
# Its final checkpoint lets the run go on: resumed with max_steps 6, steps 0-6 of the full run.
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/ms" $fres --quiet --set fatigue.max_steps=6 --resume || fail "resume past max_steps"
head -8 "$tmp/full/crack_growth.csv" | cut -d, -f1-9,11- > "$tmp/a7.csv"; cut -d, -f1-9,11- "$tmp/ms/crack_growth.csv" > "$tmp/b7.csv"
cmp -s "$tmp/a7.csv" "$tmp/b7.csv" || fail "a max_steps run resumed differs from the full run's first steps"
"$exe" bench "$src/input/fatigue_paper.toml" --steps 0 2>/dev/null; [ $? -eq 2 ] || fail "bad option value: exit 2"
"$exe" run 2>/dev/null; [ $? -eq 2 ] || fail "missing scene: exit 2"
"$exe" run "$src/input/fatigue_paper.toml" --no-such-flag 2>/dev/null; [ $? -eq 2 ] || fail "unknown flag: exit 2"
# Scenes that would compute nothing are refused before any output: a horizon too small for a
# shape tensor (no bond carries force) and a notch along the top grip face (the sheet cut free).
"$exe" run "$src/input/pure_shear_notched.toml" --out "$tmp/nil" $small --set peridynamics.horizon_factor=1.2 2>"$tmp/err"
[ $? -eq 2 ] && grep -q "no bond carries force" "$tmp/err" && [ ! -e "$tmp/nil" ] || fail "a sheet with no active bond"
"$exe" run "$src/input/pure_shear_notched.toml" --out "$tmp/nil" $small --set 'geometry.notch=[{start=[0.0,0.004],end=[0.02,0.004]}]' 2>"$tmp/err"
[ $? -eq 2 ] && grep -q "joins the bottom grip to the top" "$tmp/err" && [ ! -e "$tmp/nil" ] || fail "a notch along the grip face"
# A second run into a folder another run is writing is refused (exit 2, naming the lock).
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/lock" --quiet --set output.vtu=false &
first=$!
i=0; while [ ! -s "$tmp/lock/crack_growth.csv" ] && [ $i -lt 300 ]; do sleep 0.1; i=$((i + 1)); done
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/lock" --quiet 2>"$tmp/err"
rc=$?
kill -TERM $first; wait $first
[ $rc -eq 2 ] && grep -q "being written by another pdfatigue run" "$tmp/err" || fail "second run into a busy folder"
# The same with chord named (auto chose it above) and no VTU: the checkpoint carries what chord's
# factor was computed from, the resumed run rebuilds it and repeats the uninterrupted run exactly.
fch="$fres --set solver.method=chord --set output.vtu=false"
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/cfull" $fch --quiet || fail "uninterrupted chord run"
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/cres" $fch --quiet --test-kill-at-step 7 2>/dev/null
[ $? -ne 0 ] || fail "--test-kill-at-step did not kill the chord run"
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/cres" $fch --quiet --resume || fail "chord resume"
cut -d, -f1-9,11- "$tmp/cfull/crack_growth.csv" > "$tmp/a.csv"; cut -d, -f1-9,11- "$tmp/cres/crack_growth.csv" > "$tmp/b.csv"
cmp -s "$tmp/a.csv" "$tmp/b.csv" || fail "resumed chord run differs from the uninterrupted one"
# A checkpoint whose chord Anderson history (the last value before the solver section's
# checksum; at step 3 the factor of step 1 has had two solves) is overwritten with a NaN, and one
# with a single flipped bit in the run section, are refused (exit 2), and nothing is resumed.
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/cbad" $fch --quiet --test-kill-at-step 4 2>/dev/null
cp "$tmp/cbad/checkpoint.bin" "$tmp/good.bin"
size=$(wc -c < "$tmp/cbad/checkpoint.bin")
printf '\000\000\000\000\000\000\370\177' | dd of="$tmp/cbad/checkpoint.bin" bs=1 seek=$((size - 16)) conv=notrunc 2>/dev/null
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/cbad" $fch --quiet --resume 2>"$tmp/err"
[ $? -eq 2 ] && grep -q 'section "solver" does not match its checksum' "$tmp/err" || fail "checkpoint with a NaN chord history accepted"
cp "$tmp/good.bin" "$tmp/cbad/checkpoint.bin"
byte=$(od -An -tu1 -j $((size / 2)) -N1 "$tmp/cbad/checkpoint.bin" | tr -d ' ')
if [ "$byte" = 1 ]; then printf '\002'; else printf '\001'; fi | dd of="$tmp/cbad/checkpoint.bin" bs=1 seek=$((size / 2)) conv=notrunc 2>/dev/null
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/cbad" $fch --quiet --resume 2>"$tmp/err"
[ $? -eq 2 ] && grep -q "does not match its checksum" "$tmp/err" || fail "checkpoint with a changed byte accepted"
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/none" $fres --quiet --resume 2>"$tmp/err"
[ $? -eq 2 ] && grep -q "checkpoint" "$tmp/err" && [ ! -e "$tmp/none" ] || fail "resume without a checkpoint"
# A resume with a changed scene key is refused, naming the key and both values.
cp "$tmp/good.bin" "$tmp/cbad/checkpoint.bin"
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/cbad" $fch --quiet --resume --set solver.tolerance=1e-5 2>"$tmp/err"
[ $? -eq 2 ] && grep -q "solver.tolerance = 0.0001 there, 1e-05 here" "$tmp/err" || fail "resume with a changed key: $(cat "$tmp/err")"
# Block loading resumes at its place in the history: blocks of 100 cycles at 1.8 and 1.7, killed
# after step 7 (checkpoints every 3 steps; the first block ends within them), resumed: the same
# crack_growth.csv and crack_path.csv as the uninterrupted run.
fbl="$fsmall --set output.checkpoint_every=3 --set output.vtu=false --set loading.blocks=[[1.8,100],[1.7,100]] --set loading.repeat=3"
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/bfull" $fbl --quiet || fail "block run"
grep -q ',1.7,' "$tmp/bfull/crack_growth.csv" || fail "block run never reached its second block"
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/bres" $fbl --quiet --test-kill-at-step 7 2>/dev/null
[ $? -ne 0 ] || fail "--test-kill-at-step did not kill the block run"
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/bres" $fbl --quiet --resume || fail "block resume"
cut -d, -f1-9,11- "$tmp/bfull/crack_growth.csv" > "$tmp/a.csv"; cut -d, -f1-9,11- "$tmp/bres/crack_growth.csv" > "$tmp/b.csv"
cmp -s "$tmp/a.csv" "$tmp/b.csv" && cmp -s "$tmp/bfull/crack_path.csv" "$tmp/bres/crack_path.csv" || fail "resumed block run differs"
# Bad geometry: exit 2, the key named, nothing written.
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/badg" --set 'geometry.hole=[{center=[0.03,0.009],radius=0.002}]' 2>"$tmp/err"
[ $? -eq 2 ] && grep -q "geometry.hole\[1\]" "$tmp/err" && [ ! -e "$tmp/badg" ] || fail "hole into the grip accepted"
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/badg" --set 'geometry.notch=[{start=[0.01,0.005],end=[0.01,0.005]}]' 2>"$tmp/err"
[ $? -eq 2 ] && grep -q "geometry.notch\[1\]" "$tmp/err" && [ ! -e "$tmp/badg" ] || fail "zero-length notch accepted"
# The calibrations run constant loads: a block scene is refused, naming the key.
"$exe" calibrate-A "$src/input/blocks_high_low.toml" --out "$tmp/calb" 2>"$tmp/err"
[ $? -eq 2 ] && grep -q "loading.blocks" "$tmp/err" && [ ! -e "$tmp/calb" ] || fail "calibrate-A of a block scene accepted"
# A new run into the folder of an earlier, longer one (steps 0-2 here) leaves none of its files behind (a user's
# own file stays), so the folder never mixes two runs.
echo mine > "$tmp/full/notes.txt"
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/full" $fres --quiet --set fatigue.max_steps=2 || fail "rerun into a used folder"
[ "$(ls "$tmp/full"/damage_*.vtu | wc -l)" -eq 3 ] && [ "$(($(wc -l < "$tmp/full/crack_growth.csv") - 1))" -eq 3 ] \
  && [ -s "$tmp/full/notes.txt" ] || fail "a rerun left the earlier run's files (or removed a user's)"
# So do a calibration's per-load folders that a kill left with a temp file in them; a folder of the
# same pattern holding a user's file stays.
mkdir -p "$tmp/full/lambda_1.5500" "$tmp/full/threshold" "$tmp/full/lambda_mine"
: > "$tmp/full/lambda_1.5500/crack_growth.csv"; : > "$tmp/full/lambda_1.5500/.crack_growth.csv.4242.tmp"
: > "$tmp/full/threshold/.tip_stretch.csv.4242.tmp"; echo mine > "$tmp/full/lambda_mine/notes.txt"
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/full" $fres --quiet --set fatigue.max_steps=2 || fail "rerun after a killed calibration"
[ ! -e "$tmp/full/lambda_1.5500" ] && [ ! -e "$tmp/full/threshold" ] && [ -s "$tmp/full/lambda_mine/notes.txt" ] \
  || fail "a killed calibration's folders (with its temp files) left behind, or a user's removed"
# A per-load folder holding a symlink (a user's) stays; a scene that is one of the folder's outputs
# (calibrate-fatigue's calibrated.toml, run with the same --out) is refused, exit 2, nothing removed.
mkdir -p "$tmp/full/threshold" && ln -s "$tmp/full/lambda_mine/notes.txt" "$tmp/full/threshold/summary.json"
cp "$src/input/fatigue_paper.toml" "$tmp/full/calibrated.toml"
"$exe" run "$tmp/full/calibrated.toml" --out "$tmp/full" $fres --quiet 2>"$tmp/err"
[ $? -eq 2 ] && grep -q "calibrated.toml: the scene is one of the outputs" "$tmp/err" && [ -s "$tmp/full/calibrated.toml" ] \
  && [ -s "$tmp/full/crack_growth.csv" ] || fail "a run into the folder its scene is an output of"
"$exe" run "$src/input/fatigue_paper.toml" --out "$tmp/full" $fres --quiet --set fatigue.max_steps=2 || fail "rerun with a symlink"
[ -L "$tmp/full/threshold/summary.json" ] && [ ! -e "$tmp/full/calibrated.toml" ] || fail "a folder with a user's symlink removed"
echo "cli smoke: ok"
