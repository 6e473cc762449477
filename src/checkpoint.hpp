// Checkpoints of a fatigue run (private to src/fatigue.cpp): the complete state, so a resumed run
// repeats the uninterrupted one bit for bit. Layout: a magic with the one format version, then
// named sections, each written and read by the component that owns its state:
//   "scene"   the scene identity (every key but the stopping keys and [output]) and the sizes;
//   "model"   save_model_state (model.hpp): u, z, the intact flags;
//   "run"     the run's header, its records and the PVD entries (this file);
//   "fatigue" FatigueState::save (fatigue.hpp): lives, phase II, damage bookkeeping, N;
//   "solver"  SolverState::save (solver.hpp): what chord's factor was computed from.
// Each section is its name, its length and its bytes; a reader refuses a section it does not
// expect, one that it does not consume exactly, and trailing bytes. Same machine and build
// only (raw little-endian values).
#pragma once

#include <filesystem>

#include "pdfatigue/fatigue.hpp"
#include "pdfatigue/output.hpp"
#include "pdfatigue/solver.hpp"

namespace pdf {

struct RunHeader {
  double tip0 = 0.0, wall_offset = 0.0, kernel_s = 0.0;
  std::uint64_t bond_steps = 0;
  std::int32_t initial_solver_iterations = 0;
};

// Writes the checkpoint of the current step atomically.
void write_checkpoint(const std::filesystem::path& file, const Model& m, const FatigueState& st,
                      const FatigueRun& run, const RunHeader& h, const PvdSeries& pvd, const SolverState& solver);
// Restores model, fatigue state, solver state (chord's factor rebuilt), records and series from
// `file`; throws InputError if it is missing, corrupt, of another format or from another scene.
void read_checkpoint(const std::filesystem::path& file, Model& m, FatigueState& st, FatigueRun& run, RunHeader& h,
                     PvdSeries& pvd, SolverState& solver);

}  // namespace pdf
