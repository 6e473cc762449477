#!/bin/sh
# Fault injection: the attacks of a hostile but realistic user, each checked against the
# exit-code contract (README: 0 done, 2 bad input or usage, 3 no equilibrium, 4 the machine
# failed, 130/143 interrupted), the message (one line, "error: ..." naming the file or key), and
# the output folder: it holds either the previous complete run, untouched, or the new one, never
# a mix and never a temp file. Cases: bad scenes and command lines into a folder holding a
# finished run, a damaged checkpoint, a resume with nothing left to do, disk full on a small
# tmpfs with VTU on and off (skipped with a message where mounting is not allowed), an
# address-space limit, concurrent runs, SIGKILL at random times (so also during checkpoint
# writes), SIGINT and SIGTERM, file and folder names that are not UTF-8.
#   tests/faults.sh BUILD/pdfatigue SOURCE_DIR
set -u
exe=$1; src=$2
tmp=$(mktemp -d)
mnt=""
cleanup() { [ -z "$mnt" ] || umount "$mnt" 2>/dev/null; rm -rf "$tmp"; }
trap cleanup EXIT
fail() { echo "FAIL: $*"; exit 1; }
scene="$src/input/fatigue_paper.toml"
small="--set geometry.nx=60 --set geometry.ny=12 --set geometry.length=0.02 --set geometry.height=0.004 --set geometry.notch_length=0.008"
fsmall="$small --set fatigue.target_crack_extension=0.001 --set fatigue.fit_from=0.0002 --set loading.lambda_bulk=1.8"

# The files of a folder with their checksums (the lock file aside: it outlives every run).
listing() { (cd "$1" && find . -type f ! -name .pdfatigue.lock | LC_ALL=C sort | xargs -r md5sum); }
no_temps() { [ -z "$(find "$1" -name '*.tmp')" ] || fail "$2: temp files left in $1: $(find "$1" -name '*.tmp')"; }
# csv_of DIR: crack_growth.csv without its wall-time column (the only column that may differ).
csv_of() { cut -d, -f1-9,11- "$1/crack_growth.csv"; }
# refused RC PATTERN CMD...: exit RC, stderr one line starting "error: " and matching PATTERN.
refused() {
  rc=$1; pat=$2; shift 2
  "$@" 2>"$tmp/err" >/dev/null
  got=$?
  [ "$got" -eq "$rc" ] || fail "$*: exit $got, expected $rc ($(head -c 300 "$tmp/err"))"
  [ "$(wc -l < "$tmp/err")" -eq 1 ] || fail "$*: not one line on stderr: $(head -c 600 "$tmp/err")"
  head -1 "$tmp/err" | grep -q '^error: ' || fail "$*: message does not start with 'error: ': $(cat "$tmp/err")"
  grep -q -- "$pat" "$tmp/err" || fail "$*: message lacks '$pat': $(cat "$tmp/err")"
  tr -d '\n' < "$tmp/err" | LC_ALL=C grep -q '[[:cntrl:]]' && fail "$*: control bytes in the message"
  return 0
}

# --- a finished run, and bad input aimed at its folder --------------------------------------
prev="$tmp/prev"
"$exe" run "$scene" --out "$prev" $fsmall --set output.checkpoint_every=3 --quiet || fail "the reference run"
listing "$prev" > "$tmp/prev.list"
unchanged() { listing "$prev" | cmp -s - "$tmp/prev.list" || fail "$1: the finished run's folder changed"; no_temps "$prev" "$1"; }
bad_scene() {  # bad_scene PATTERN OVERRIDES...: refused with exit 2 into the used folder and into a new one
  pat=$1; shift
  refused 2 "$pat" "$exe" run "$scene" --out "$prev" $fsmall "$@"
  unchanged "run $*"
  refused 2 "$pat" "$exe" run "$scene" --out "$tmp/new" $fsmall "$@"
  [ ! -e "$tmp/new" ] || fail "run $*: created its output folder"
}
for h in 1.01 1.2 1.41 2.0; do bad_scene peridynamics.horizon_factor --set peridynamics.horizon_factor=$h; done
for r in 0.8 0.99 1; do bad_scene peridynamics.min_shape_rcond --set peridynamics.min_shape_rcond=$r; done
bad_scene geometry.length --set geometry.length=5e-80
bad_scene geometry.nx --set geometry.nx=0
bad_scene "joins the bottom grip" --set 'geometry.notch=[{start=[0.0,0.004],end=[0.02,0.004]}]'   # along the top grip face
bad_scene "joins the bottom grip" --set 'geometry.notch=[{start=[0.0,0.0],end=[0.02,0.0]}]'       # along the bottom one
bad_scene "joins the bottom grip" --set 'geometry.notch=[{start=[0.0,0.0021],end=[0.02,0.0021]}]' # across the whole sheet
bad_scene loading.blocks --set 'loading.blocks=[[1.8,nan],[1.7,100]]'
bad_scene loading.lambda_bulk --set loading.lambda_bulk=0.5
bad_scene fatigue.target_crack_extension --set fatigue.target_crack_extension=0.05
bad_scene solver.tolerance --set solver.tolerance=-1
bad_scene "no.such_key" --set no.such_key=1
printf '[geometry]\nnx = [\n' > "$tmp/broken.toml"
printf '[geometry]\nlength = "long"\n' > "$tmp/typed.toml"
: > "$tmp/empty.toml"
for f in broken typed empty; do
  refused 2 "$f.toml" "$exe" run "$tmp/$f.toml" --out "$prev"
  unchanged "scene $f.toml"
done
refused 2 "is a directory" "$exe" run "$src/input" --out "$prev"
refused 2 "missing.toml" "$exe" run "$tmp/missing.toml" --out "$prev"
unchanged "directory or missing file as the scene"
refused 2 "" "$exe" bench "$scene" --steps 0
refused 2 "" "$exe" run "$scene" --no-such-flag
refused 2 "" "$exe" run "$scene" --set a b
refused 2 "" "$exe" run
refused 2 "cannot be created or written" "$exe" run "$scene" --out /proc/pdfatigue-cannot-write $fsmall
refused 2 calibration.experiment "$exe" calibrate-fatigue "$scene" --out "$prev" \
  --set 'calibration.experiment=[[1.55,2e-3],[1.65,1e-3]]'
unchanged "calibrate-fatigue with falling rates"
for c in calibrate calibrate-A calibrate-fatigue calibrate-all bench; do
  refused 2 peridynamics.min_shape_rcond "$exe" $c "$scene" --out "$prev" --set peridynamics.min_shape_rcond=0.8
  unchanged "$c of a scene whose bonds carry a third too little"
done
"$exe" run --set output.vtu=false $fsmall --set fatigue.max_steps=2 --out "$tmp/setfirst" --quiet "$scene" \
  || fail "--set before the scene"

# A resume with nothing left to do (its target, max_steps or max_cycles already passed): exit 2,
# the finished run untouched.
refused 2 "nothing resumed" "$exe" run "$scene" --out "$prev" $fsmall --set output.checkpoint_every=3 \
  --set fatigue.target_crack_extension=0.0005 --resume
refused 2 "fatigue.max_steps" "$exe" run "$scene" --out "$prev" $fsmall --set output.checkpoint_every=3 \
  --set fatigue.target_crack_extension=0.005 --set fatigue.max_steps=4 --resume
unchanged "resume with nothing left to do"

# A checkpoint with a changed header byte, and one cut short: exit 2, one printable line.
cp -r "$prev" "$tmp/ck"
printf 'X' | dd of="$tmp/ck/checkpoint.bin" bs=1 seek=2 conv=notrunc 2>/dev/null
refused 2 checkpoint "$exe" run "$scene" --out "$tmp/ck" $fsmall --set output.checkpoint_every=3 --set fatigue.target_crack_extension=0.002 --resume
cp "$prev/checkpoint.bin" "$tmp/ck/checkpoint.bin"
truncate -s 1000 "$tmp/ck/checkpoint.bin"
refused 2 checkpoint "$exe" run "$scene" --out "$tmp/ck" $fsmall --set output.checkpoint_every=3 --set fatigue.target_crack_extension=0.002 --resume

# --- the machine: an address-space limit, disk full ------------------------------------------
(ulimit -v 400000 && refused 4 "ulimit -v" "$exe" run "$scene" --out "$tmp/oom" --set geometry.nx=600 --set geometry.ny=120 \
  --set solver.method='"adr"' --set output.vtu=false) || exit 1
[ ! -e "$tmp/oom" ] || fail "ulimit -v: output folder created"

mkdir "$tmp/mnt"
if mount -t tmpfs -o size=1200k tmpfs "$tmp/mnt" 2>/dev/null; then
  mnt="$tmp/mnt"
  # The uninterrupted runs to compare with, VTU on and off.
  "$exe" run "$scene" --out "$tmp/full_vtu" $fsmall --set fatigue.target_crack_extension=0.003 --set output.checkpoint_every=3 --quiet || fail "full run (VTU)"
  "$exe" run "$scene" --out "$tmp/full_novtu" $fsmall --set fatigue.target_crack_extension=0.003 \
    --set output.vtu=false --set output.checkpoint_every=5 --quiet || fail "full run (no VTU)"
  for v in vtu novtu; do
    if [ $v = vtu ]; then opts="--set output.vtu=true --set output.checkpoint_every=3"; else opts="--set output.vtu=false --set output.checkpoint_every=5"; fi
    mount -o remount,size=1200k "$mnt" || fail "remount"
    refused 4 "No space left on device" "$exe" run "$scene" --out "$mnt/$v" $fsmall --set fatigue.target_crack_extension=0.003 $opts --quiet
    no_temps "$mnt/$v" "disk full ($v)"
    [ -s "$mnt/$v/checkpoint.bin" ] || fail "disk full ($v): no complete checkpoint kept"
    # With room again the run resumes from its last checkpoint and ends as the uninterrupted one.
    mount -o remount,size=64m "$mnt" || fail "remount"
    "$exe" run "$scene" --out "$mnt/$v" $fsmall --set fatigue.target_crack_extension=0.003 $opts --quiet --resume \
      || fail "disk full ($v): resume with room again"
    csv_of "$tmp/full_$v" > "$tmp/a.csv"; csv_of "$mnt/$v" > "$tmp/b.csv"
    cmp -s "$tmp/a.csv" "$tmp/b.csv" || fail "disk full ($v): the resumed run differs from the uninterrupted one"
    no_temps "$mnt/$v" "disk full ($v), resumed"
    rm -rf "${mnt:?}/$v"
  done
  # A calibration's fatigue runs on a full disk: the machine's failure (exit 4), not the solver's.
  mount -o remount,size=64k "$mnt" || fail "remount"
  refused 4 "No space left on device" "$exe" calibrate-fatigue "$scene" --out "$mnt/cal" --quiet \
    --set geometry.nx=100 --set geometry.ny=20 --set fatigue.eps_inf=4747.2
  umount "$mnt"; mnt=""
else
  echo "faults: skipped the disk-full cases (mounting a tmpfs is not allowed here)"
fi

# --- concurrent runs, SIGKILL at random times, SIGINT, SIGTERM --------------------------------
# The paper's grid to 1 mm with a checkpoint every step: a second or two, much of it writing
# checkpoints, so a random kill lands inside one often.
long="--set fatigue.target_crack_extension=0.001 --set fatigue.fit_from=0.0002 --set output.checkpoint_every=1 --set output.vtu=true"
t_long0=$(date +%s.%N)
"$exe" run "$scene" --out "$tmp/long_full" $long --quiet || fail "the uninterrupted long run"
t_long=$(awk -v a="$t_long0" -v b="$(date +%s.%N)" 'BEGIN{print b - a}')
csv_of "$tmp/long_full" > "$tmp/long.csv"
# Stopped after its last checkpoint but before its summary: --resume ends it as it would have.
cp -r "$tmp/long_full" "$tmp/no_summary"
rm "$tmp/no_summary/summary.json" "$tmp/no_summary/.pdfatigue.lock"
"$exe" run "$scene" --out "$tmp/no_summary" $long --quiet --resume 2>"$tmp/err" \
  || fail "resume of a run stopped before its summary: $(cat "$tmp/err")"
[ -s "$tmp/no_summary/summary.json" ] || fail "resume of a run stopped before its summary wrote none"
csv_of "$tmp/no_summary" | cmp -s - "$tmp/long.csv" || fail "resume of a run stopped before its summary changed its records"
# With its summary the run is finished: --resume refuses and leaves the folder as it is.
refused 2 "nothing resumed" "$exe" run "$scene" --out "$tmp/no_summary" $long --quiet --resume
started() { i=0; while [ ! -s "$1/checkpoint.bin" ] && [ $i -lt 300 ]; do sleep 0.05; i=$((i + 1)); done; }

# The first run grows the crack 4 mm, so that it is still writing when the second one starts.
"$exe" run "$scene" --out "$tmp/busy" $long --set fatigue.target_crack_extension=0.004 --quiet &
first=$!
started "$tmp/busy"
refused 2 "being written by another pdfatigue run" "$exe" run "$scene" --out "$tmp/busy" $long --quiet
wait $first || fail "the first of two concurrent runs"
csv_of "$tmp/busy" | head -n "$(wc -l < "$tmp/long.csv")" | cmp -s - "$tmp/long.csv" \
  || fail "the first of two concurrent runs was disturbed"
no_temps "$tmp/busy" "concurrent runs"

# The kills land at fractions of what the uninterrupted run had left after its first checkpoint.
for frac in 0.1 0.3 0.5 0.75; do
  rm -rf "$tmp/kill"
  t0=$(date +%s.%N)
  "$exe" run "$scene" --out "$tmp/kill" $long --quiet &
  pid=$!
  started "$tmp/kill"
  delay=$(awk -v t="$t_long" -v a="$t0" -v b="$(date +%s.%N)" -v f="$frac" 'BEGIN{d = f * (t - (b - a)); printf "%.3f", (d > 0 ? d : 0)}')
  sleep $delay
  kill -KILL $pid 2>/dev/null
  wait $pid 2>/dev/null
  if [ $? -eq 0 ]; then  # the run ended before the kill (a fast machine): its folder is the full run
    csv_of "$tmp/kill" | cmp -s - "$tmp/long.csv" || fail "a run that ended before SIGKILL at +$delay s differs"
    echo "faults: the run ended before SIGKILL at +$delay s; that kill was not exercised"
    continue
  fi
  # The killed run may leave a temp file (one killed inside a checkpoint write does: the last one
  # is planted so that this case is certain); the resumed run removes them, reads the last
  # complete checkpoint and ends as the uninterrupted run.
  head -c 4096 "$tmp/kill/checkpoint.bin" > "$tmp/kill/.checkpoint.bin.$pid.tmp"
  "$exe" run "$scene" --out "$tmp/kill" $long --quiet --resume 2>"$tmp/err" || fail "resume after SIGKILL at +$delay s: $(cat "$tmp/err")"
  csv_of "$tmp/kill" | cmp -s - "$tmp/long.csv" || fail "run killed at +$delay s and resumed differs from the uninterrupted one"
  cmp -s "$tmp/kill/crack_path.csv" "$tmp/long_full/crack_path.csv" || fail "crack_path.csv after SIGKILL at +$delay s"
  no_temps "$tmp/kill" "SIGKILL at +$delay s, resumed"
done

for sig in INT TERM; do
  if [ $sig = INT ]; then want=130; else want=143; fi
  rm -rf "$tmp/sig"
  "$exe" run "$scene" --out "$tmp/sig" $long --quiet 2>"$tmp/err" &
  pid=$!
  started "$tmp/sig"
  sleep 0.3
  kill -$sig $pid
  wait $pid
  rc=$?
  if [ $rc -eq 0 ]; then  # the run was done before the signal arrived
    echo "faults: the run ended before SIG$sig; the signal case was not exercised"
    continue
  fi
  [ $rc -eq $want ] || fail "SIG$sig: exit $rc, expected $want ($(cat "$tmp/err"))"
  grep -q -- "--resume" "$tmp/err" || fail "SIG$sig: no resume hint: $(cat "$tmp/err")"
  grep -q '"stop_reason": "interrupted"' "$tmp/sig/summary.json" || fail "SIG$sig: summary.json"
  [ "$(tail -1 "$tmp/sig/crack_growth.csv" | cut -d, -f1)" = "$(tail -1 "$tmp/sig/crack_path.csv" | cut -d, -f1)" ] \
    || fail "SIG$sig: crack_path.csv and crack_growth.csv end at different steps"
  no_temps "$tmp/sig" "SIG$sig"
  "$exe" run "$scene" --out "$tmp/sig" $long --quiet --resume || fail "resume after SIG$sig"
  csv_of "$tmp/sig" | cmp -s - "$tmp/long.csv" || fail "run stopped by SIG$sig and resumed differs"
done

# --- names that are not UTF-8 -----------------------------------------------------------------
odd=$(printf 'sc\377ne')
cp "$scene" "$tmp/$odd.toml"
"$exe" run "$tmp/$odd.toml" --out "$tmp/out_$odd" $fsmall --quiet 2>"$tmp/err" || fail "a scene name that is not UTF-8: $(cat "$tmp/err")"
[ -s "$tmp/out_$odd/summary.json" ] && tail -c 3 "$tmp/out_$odd/summary.json" | grep -q '}' || fail "non-UTF-8 name: summary.json"
grep -q '"stop_reason": "target_crack_extension"' "$tmp/out_$odd/summary.json" || fail "non-UTF-8 name: stop reason"
printf '[geometry]\nnx = -3\n' > "$tmp/$odd-bad.toml"
refused 2 "geometry.nx" "$exe" run "$tmp/$odd-bad.toml" --out "$tmp/out2_$odd"
[ ! -e "$tmp/out2_$odd" ] || fail "non-UTF-8 bad scene: output folder created"

echo "faults: ok"
