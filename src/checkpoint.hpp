// Checkpoints of a fatigue run (private to src/fatigue.cpp): the complete state in raw bytes,
// so a resumed run repeats the uninterrupted one bit for bit. Layout: magic and format
// version, the scene identity (every key but the stopping keys and [output]), sizes, the run
// header, the records, u, z, the intact flags, FatigueState::save(), the PVD entries, and the
// origin of the chord solver's factor (a flag, then u, z and intact flags at the factorisation
// and the refactorisation rule's counts; solver.hpp's ChordOrigin). Same machine and build only (raw little-endian PODs).
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>

#include "pdfatigue/fatigue.hpp"
#include "pdfatigue/output.hpp"
#include "pdfatigue/solver.hpp"

namespace pdf {

struct RunHeader {  // no padding: stored as raw bytes
  double tip0 = 0.0, wall_offset = 0.0, kernel_s = 0.0;
  std::uint64_t bond_steps = 0;
  std::int32_t initial_solver_iterations = 0;
  std::int32_t reserved = 0;
};
static_assert(sizeof(RunHeader) == 40);

// Writes the checkpoint of the current step atomically; `chord` is carry_chord_factor(m).
void write_checkpoint(const std::filesystem::path& file, const Model& m, const FatigueState& st,
                      const FatigueRun& run, const RunHeader& h, const PvdSeries& pvd,
                      const ChordOrigin* chord);
// Restores model, state, records and series from `file`, and returns the chord factor's origin
// if the checkpoint carries one (for restore_chord_factor); throws InputError if it is missing,
// corrupt, of an older format or from another scene.
std::optional<ChordOrigin> read_checkpoint(const std::filesystem::path& file, Model& m, FatigueState& st,
                                           FatigueRun& run, RunHeader& h, PvdSeries& pvd);

}  // namespace pdf
