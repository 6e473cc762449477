// libFuzzer target for the scene parser: TOML text -> pdf::load_scene_from_string.
//
// Parsing and validation only; no model is built. A bad input must surface as
// pdf::InputError; any other exception escaping, a crash or a sanitizer report is a finding.
// Built and run by perf/fuzz.sh (clang++ -fsanitize=fuzzer,address,undefined).
#include <cstddef>
#include <cstdint>
#include <string>

#include "pdfatigue/config.hpp"
#include "pdfatigue/errors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const pdf::Config c = pdf::load_scene_from_string(text, "fuzz.toml");
    // Touch the derived values so an accepted scene is at least self-consistent.
    volatile double sink = c.dx() + c.delta() + c.crack_line_y();
    (void)sink;
  } catch (const pdf::InputError&) {
    // Expected for malformed or out-of-range scenes.
  }
  // Anything else (std::exception or not) propagates and libFuzzer reports it as a crash.
  return 0;
}
