// Exceptions thrown by the library. Only main() turns them into exit codes.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace pdf {

// A scene, an override or a command-line value that cannot be accepted. The message names the
// file (or --set), the key, the value and the accepted range.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A quasi-static solve that did not converge: NaN/Inf, residual blow-up, a material point
// without a plane-stress state, or the iteration cap. The state it leaves is not a result.
// `bond`: the bond without a plane-stress state (det F <= 0) that ended the solve, if that is
// what ended it (kNoBond otherwise); the fatigue loop breaks such a bond (fatigue.hpp).
struct SolverError : std::runtime_error {
  static constexpr std::uint32_t kNoBond = 0xffffffffu;
  explicit SolverError(const std::string& what, std::uint32_t b = kNoBond, std::uint32_t inv = kNoBond)
      : std::runtime_error(what), bond(b), inverted(inv) {}
  std::uint32_t bond = kNoBond;      // the bond without a plane-stress state that stopped the solve
  std::uint32_t inverted = kNoBond;  // one that stopped an earlier attempt of it (a restart), if any
  // The bond to blame: this one, else an earlier attempt's.
  std::uint32_t blamed() const { return bond != kNoBond ? bond : inverted; }
};

// The machine failed the run: an output file could not be written (disk full, quota, I/O error)
// or memory ran out. main() exits with 4.
struct MachineError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A run stopped by SIGINT or SIGTERM after writing its checkpoint and summary; main() exits
// with 128 + signal (130, 143).
struct Interrupted : std::runtime_error {
  Interrupted(const std::string& what, int sig) : std::runtime_error(what), signal(sig) {}
  int signal;
};

}  // namespace pdf
