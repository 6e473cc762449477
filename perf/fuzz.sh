#!/bin/sh
# Fuzz the scene parser (pdf::load_scene_from_string) with libFuzzer + ASan + UBSan.
#
# Builds tests/fuzz/fuzz_scene.cpp together with src/model/config.cpp and config_schema.cpp directly with clang++ (the
# project's CMake build is not touched), seeds a corpus from input/*.toml and fuzzes for
# FUZZ_SECONDS. Prints the number of executions, coverage and any crash/leak/timeout/oom file.
#
#   FUZZ_SECONDS  fuzzing time in seconds              (default 60)
#   FUZZ_BUILD    build, corpus and artifact directory (default /tmp/pdf-fuzz)
#   FUZZ_CXX      compiler                             (default clang++)
#   FUZZ_KEEP_GOING=1  fork mode: keep fuzzing after a crash (each one saved as an artifact)
#   FUZZ_ARGS     extra libFuzzer flags, e.g. "-seed=1 -max_len=8192"
#   FUZZ_KEEP_KNOWN=1  make the known toml++ 3.3.0 bugs fatal (see below and
#                 tests/fuzz/fuzz_scene.cpp); the run then stops on them within seconds
#
# Exit status: 0 when the run found nothing, 1 when it left a crash/leak/timeout/oom artifact
# (or libFuzzer failed), 2 on a setup or build error.
# Run a single input again: $FUZZ_BUILD/fuzz_scene $FUZZ_BUILD/artifacts/<run>/crash-...
set -u
. "$(dirname "$0")/lib.sh"
root=$(pwd)
seconds=${FUZZ_SECONDS:-60}
build=${FUZZ_BUILD:-/tmp/pdf-fuzz}
cxx=${FUZZ_CXX:-clang++}

apt_install() { perf_apt "$@"; }

# --- toolchain -----------------------------------------------------------------------------
if ! command -v "$cxx" >/dev/null 2>&1; then
  apt_install clang || exit 2
fi
missing=""
for p in libtomlplusplus-dev nlohmann-json3-dev libfmt-dev; do
  dpkg-query -W -f='${Status}\n' "$p" 2>/dev/null | grep -q 'install ok installed' || missing="$missing $p"
done
# shellcheck disable=SC2086
[ -z "$missing" ] || apt_install $missing || exit 2

mkdir -p "$build/obj" "$build/corpus" "$build/seeds" || exit 2
artifacts="$build/artifacts/$(date +%Y%m%d-%H%M%S)"  # one directory per run
mkdir -p "$artifacts" || exit 2

# libFuzzer's runtime lives in libclang-rt-*-dev on Debian; check that it links.
probe="$build/obj/probe.cpp"
printf '%s\n' '#include <cstdint>' '#include <cstddef>' \
  'extern "C" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }' >"$probe"
if ! "$cxx" -fsanitize=fuzzer,address,undefined "$probe" -o "$build/obj/probe" 2>/dev/null; then
  apt_install libclang-rt-dev || exit 2
  "$cxx" -fsanitize=fuzzer,address,undefined "$probe" -o "$build/obj/probe" || {
    echo "fuzz.sh: $cxx cannot link -fsanitize=fuzzer" >&2; exit 2; }
fi

# --- build ---------------------------------------------------------------------------------
# toml++'s internal assertions (TOML_ASSERT / TOML_ASSERT_ASSUME) are compiled out of Debian's
# libtomlplusplus.so (NDEBUG, GCC: no-ops), and the 3.3.0 parser violates some of them on
# malformed input before reporting a normal parse_error, e.g. parse_key() on "[\nx]"
# (marzer/tomlplusplus PR #301) and parse_value() on "a = [}". So here a failed toml++
# assertion is reported once per site ("toml++ precondition violated") and parsing continues
# exactly as in the release library; ASan/UBSan still catch anything that goes wrong after it.
# FUZZ_KEEP_KNOWN=1 makes them fatal instead. (The other known toml++ bug, TOML_UNREACHABLE
# for some non-ASCII code points, is skipped by the target itself.)
hook="$build/obj/toml_assert_hook.h"
cat >"$hook" <<'EOF_HOOK'
#pragma once
#include <cstdio>
#include <cstdlib>
#include <cstring>
inline void pdf_fuzz_toml_assert(const char* expr, const char* file, int line) {
  if (std::getenv("PDF_FUZZ_KEEP_KNOWN")) {
    std::fprintf(stderr, "%s:%d: toml++ assertion failed: %s\n", file, line, expr);
    std::abort();
  }
  static struct { const char* file; int line; } seen[256];
  static int n = 0;
  for (int i = 0; i < n; ++i)
    if (seen[i].line == line && std::strcmp(seen[i].file, file) == 0) return;
  if (n < 256) seen[n++] = {file, line};
  std::fprintf(stderr, "%s:%d: toml++ precondition violated (not fatal, as in release builds): %s\n",
               file, line, expr);
}
#define TOML_ASSERT(expr) \
  ((expr) ? static_cast<void>(0) : pdf_fuzz_toml_assert(#expr, __FILE__, __LINE__))
EOF_HOOK
if [ -n "${FUZZ_KEEP_KNOWN:-}" ]; then
  PDF_FUZZ_KEEP_KNOWN=1
  export PDF_FUZZ_KEEP_KNOWN
fi

# toml++ is used header-only here (the project links Debian's libtomlplusplus.so), so the
# parser itself is instrumented for coverage and the sanitizers. _GLIBCXX_ASSERTIONS turns
# libstdc++ precondition violations (empty std::optional dereference, out-of-range []) into
# aborts; -fno-sanitize-recover makes every UBSan report a crash with a saved input.
flags="-std=c++20 -g -O1 -fno-omit-frame-pointer -fsanitize=fuzzer,address,undefined
  -fno-sanitize-recover=all -D_GLIBCXX_ASSERTIONS -include $hook"
echo "fuzz.sh: building $build/fuzz_scene with $("$cxx" --version | head -n 1)"
start=$(date +%s)
# shellcheck disable=SC2086,SC2015
"$cxx" $flags -I"$root/include" -I/usr/include/eigen3 -c "$root/src/model/config.cpp" -o "$build/obj/config.o" &&
  "$cxx" $flags -I"$root/include" -c "$root/src/model/config_schema.cpp" -o "$build/obj/config_schema.o" &&
  "$cxx" $flags -I"$root/include" -c "$root/tests/fuzz/fuzz_scene.cpp" -o "$build/obj/fuzz_scene.o" &&
  "$cxx" $flags "$build/obj/fuzz_scene.o" "$build/obj/config.o" "$build/obj/config_schema.o" -lfmt -o "$build/fuzz_scene" || {
  echo "fuzz.sh: build failed" >&2; exit 2; }
echo "fuzz.sh: built in $(($(date +%s) - start)) s"

# --- corpus and dictionary -------------------------------------------------------------------
rm -f "$build/seeds"/*
for f in input/*.toml; do
  [ -f "$f" ] && cp "$f" "$build/seeds/"
done
dict="$build/toml.dict"
{
  for t in '[' ']' '[[' ']]' '=' '.' ',' '{' '}' '"' "'" '"""' "'''" '#' 'true' 'false' \
           'inf' '-inf' 'nan' '+nan' '0x' '0o' '0b' '1e308' '-0.0' '9007199254740993' \
           '9223372036854775807' '-9223372036854775808' '1979-05-27T07:32:00Z' '07:32:00'; do
    printf '"%s"\n' "$(printf '%s' "$t" | sed 's/\\/\\\\/g; s/"/\\"/g')"
  done
  printf '"\\x0a"\n"\\x00"\n"\\\\u00e9"\n'
  # Section names and keys as they appear in the shipped scenes.
  sed -n 's/^[[:space:]]*\[\([A-Za-z_]*\)\].*/\1/p; s/^[[:space:]]*\([A-Za-z_0-9]*\)[[:space:]]*=.*/\1/p' \
    input/*.toml | sort -u | sed 's/.*/"&"/'
} >"$dict"

# --- fuzz ----------------------------------------------------------------------------------
echo "fuzz.sh: fuzzing for $seconds s (corpus $build/corpus, artifacts $artifacts)"
log="$build/fuzz.log"
rcfile="$build/fuzz.rc"
# New inputs go to corpus/ (kept between runs); seeds/ is read only.
mode=""
[ -n "${FUZZ_KEEP_GOING:-}" ] && mode="-fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1"
# shellcheck disable=SC2086
{ "$build/fuzz_scene" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -print_final_stats=1 -dict="$dict" -artifact_prefix="$artifacts/" $mode ${FUZZ_ARGS:-} \
    "$build/corpus" "$build/seeds" 2>&1; echo $? >"$rcfile"; } | tee "$log"
rc=$(cat "$rcfile")

echo
echo "=== fuzz.sh summary ==="
grep -E '^stat::number_of_executed_units|^stat::average_exec_per_sec|^stat::new_units_added|^stat::peak_rss_mb' "$log"
last=$(grep -E '^#[0-9]+' "$log" | tail -n 1)
[ -n "$last" ] && echo "last status: $last"
echo "corpus: $(find "$build/corpus" -type f | wc -l) inputs"
found=0
for a in "$artifacts"/crash-* "$artifacts"/leak-* "$artifacts"/timeout-* "$artifacts"/oom-* \
         "$artifacts"/slow-unit-*; do
  [ -f "$a" ] || continue
  found=$((found + 1))
  echo "artifact: $a ($(wc -c <"$a") bytes)"
  [ "$found" -le 5 ] && od -c "$a" | head -n 12
done
[ "$found" -gt 5 ] && echo "($found artifacts; contents of the first 5 shown)"
echo "distinct reports (count, message):"
grep -E '^SUMMARY:|runtime error:|Assertion .* failed|assertion failed|terminate called|what\(\):' "$log" |
  sed 's/^==[0-9]*== *//' | sort | uniq -c | sort -rn | head -n 20
echo "toml++ preconditions violated (third party, not fatal):"
grep 'toml++ precondition violated' "$log" | sed 's/ (not fatal.*): /: /' | sort -u
echo "first project frames:"
grep -E '#[0-9]+ 0x[0-9a-f]+ in pdf::' "$log" | sed 's/.* in //' | sort | uniq -c | sort -rn | head -n 10
if [ "$found" -eq 0 ] && [ "$rc" -eq 0 ]; then
  echo "no crashes"
  exit 0
fi
echo "libFuzzer exit status $rc"
exit 1
