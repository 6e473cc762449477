// Fatigue crack growth by bond remaining life (paper Sec. 4 and 5.3, Fig. 6).
//
// State: one remaining life phi per bond pair (Eq. 14; stored on both directions, always equal),
// starting at 1, never increasing; the cycle count N (real valued).
//
// A is a unit of time: the loop runs on rates per unit A, (eps - eps_inf)^B, and on cycles
// times A, and divides by A only to report N and dN. So which bonds break, in which order, and
// every life do not depend on A at all, and N (hence da/dN) is exactly proportional to 1/A (A).
// The fatigue-law fit (fatigue_fit.hpp) relies on this.
//
// One fatigue step, from an equilibrium at the current load:
//   1. every candidate pair - intact, both end points in the sheet (not grips), at least one
//      direction carrying force (as in the crack-tip study), stretched (l > 1) - that is in
//      phase II and whose bond energy eps = mu/2 (l^2 + 2/l - 3) (l: current bond stretch,
//      Sec. 5.2) exceeds eps_inf has the rate r = A (eps - eps_inf)^B and remaining cycles phi / r (Eq. 18);
//   2. dN = the k-th smallest remaining cycles (k = fatigue.bonds_per_step; ties by bond
//      index); N += dN; every pair with remaining cycles <= dN breaks (phi = 0; at least k
//      pairs, more on exact ties), every other rate-carrying pair loses r dN of its life;
//   3. re-solve from the previous equilibrium (solve_with_recovery), record, repeat.
// Block loading (loading.blocks, loading.repeat): a step never jumps past the end of its block.
// When the k-th smallest remaining cycles reach past it, the step's jump is the rest of the
// block: every rate-carrying pair loses r dN, the pairs whose remaining cycles end within it
// (if any) break, and the re-solve is at the next block's load, from the last equilibrium scaled
// as the grips' displacement is, (lambda' - 1) / (lambda - 1) (from zero after a block at 1);
// at the same load and with nothing broken there is no re-solve. A block in which no pair is
// above eps_inf elapses with no growth; only a whole pass of the history without one is an
// arrest. The run ends when the history does ("end_of_loading"), at the last block's load. Constant loading is one block without end: bit for bit the
// same steps.
// Torn ligaments (fatigue.break_inverted): when a re-solve fails, even by continuation, because
// a bond's bond-associated F has det F <= 0 (no plane-stress state: a thin ligament between a
// crack and a free surface, another crack or a hole, turned inside out), that bond pair breaks
// as part of the step and the step is solved again from the last equilibrium, up to 8 pairs
// per step. A run that needs none of it is unchanged. Without it such a run stops with the
// solver's error.
// Phase II (Sec. 4): a pair is in phase II when one of its end points, or a member of one end
// point's family, has damage D >= D0. Damage only grows, so the phase-II set only grows; it is
// kept incrementally from the points whose damage crossed D0.
//
// Crack extension da: the growth of the cracks' total path length (crack_paths.hpp), so da = 0
// for the pre-notches; DIR/crack_path.csv has every tip's position and length per step.
//
// Single Model, called from outside any parallel region; the solves inside use OpenMP. The
// sequence of broken bonds and every recorded number are identical for any thread count.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdfatigue/model/model.hpp"
#include "pdfatigue/solve/solver.hpp"

namespace pdf {

struct FatigueRecord {
  int step = 0;
  int bonds_broken = 0;      // pairs broken in this step
  int solver_iterations = 0; // of the re-solve that followed (the converged solve or cuts only)
  int restarts = 0;          // density restarts of that re-solve, plus failed cuts of its continuation
  double cycles = 0.0;       // N after this step's jump
  double dN = 0.0;           // the jump
  double da = 0.0;           // crack extension after breaking [m]
  double mean_stretch = 0.0; // mean stretch of the pairs broken (before breaking)
  double residual = 0.0;     // of the re-solve
  double wall_s = 0.0;       // since the start of the run
  int continuation_cuts = 0; // cuts of the continuation fallback (solver.hpp), 0 if not needed
  double lambda_bulk = 0.0;  // the load this step's cycles were spent at (its re-solve is at the
                             // next block's load when the step ends a block)
  bool block_end = false;    // the step ends a block (its jump is the rest of the block)
  int bonds_broken_inverted = 0;  // of bonds_broken: pairs broken for having no plane-stress state
};

class FatigueState {
 public:
  // Lives at 1, N = 0; phase II from the model's current damage (the pre-notch).
  explicit FatigueState(const Model& m);

  // Step 1-2 of the loop on the model's current (equilibrium) state: breaks bonds in `m` and
  // returns the record (solver fields left 0). false: the crack is arrested - no pair in phase
  // II above eps_inf, at constant loading now, under blocks in every block of a whole pass of the
  // history; nothing changed.
  bool advance(Model& m, FatigueRecord& rec);

  // Breaks the pair of bond b, whose bond-associated F has no plane-stress state in any
  // equilibrium the solver could reach (fatigue.break_inverted), and adds it to last_broken().
  // False (nothing changed) if b is not an intact bond between two sheet points.
  bool break_inverted(Model& m, std::uint32_t b);

  // Block loading (loading.blocks): the load now (lambda_bulk at constant loading), and whether
  // the history has ended (never at constant loading).
  double load() const;
  bool history_done() const;

  double cycles() const { return cycles_ / A_; }
  double life(std::uint32_t bond) const { return life_[bond]; }
  bool in_phase2(std::uint32_t bond) const { return phase2_flag_[bond] != 0; }
  const std::vector<std::uint8_t>& near() const { return near_; }
  const std::vector<std::uint32_t>& last_broken() const { return broken_; }  // by the last advance()
  std::size_t phase2_pairs() const { return phase2_.size(); }

  // Per point: smallest life over its intact bonds (0 if it has none); largest bond energy
  // density over its intact sheet bonds [J/m^3].
  std::vector<double> point_remaining_life(const Model& m) const;
  static std::vector<double> point_bond_energy_max(const Model& m);

  // The checkpoint's "fatigue" section (src/io/checkpoint.hpp): the complete state, so a resumed
  // run repeats the uninterrupted one bit for bit. load throws std::runtime_error on bytes that
  // do not fit the model.
  void save(std::string& out) const;
  void load(const char*& p, const char* end);

 private:
  void mark_near(const Model& m, std::uint32_t i);
  void update_damage(const Model& m, std::uint32_t i);
  // Lives 0, bonds broken, damage and phase II updated (in the order given; sorted by the caller).
  void break_pairs(Model& m, const std::vector<std::uint32_t>& pairs);

  std::vector<double> life_;               // per bond; a pair's two entries are equal
  std::vector<std::uint8_t> phase2_flag_;  // per bond, set on the pair's lower index
  std::vector<std::uint32_t> phase2_;      // pairs (lower bond index) in phase II
  std::vector<double> broken_volume_, family_volume_;
  std::vector<std::uint8_t> near_;         // point has D >= D0 or a family member has
  std::vector<std::uint8_t> over_;         // point has D >= D0
  double A_ = 1.0;       // fatigue.A: N = cycles_ / A_
  double lambda0_ = 1.0; // loading.lambda_bulk
  double cycles_ = 0.0;  // N times A
  int step_ = 0;
  // Block loading: the block index into the repeated history, the cycles (times A) spent in it,
  // and how many blocks in a row passed with no pair above eps_inf.
  std::vector<std::array<double, 2>> blocks_;
  std::uint64_t block_ = 0, history_blocks_ = 0;
  double in_block_ = 0.0;
  std::uint64_t idle_blocks_ = 0;
  std::vector<std::uint32_t> broken_;      // bonds (one per pair) broken by the last advance()
  // Scratch, reused every step.
  struct Candidate {
    double remaining, rate;
    std::uint32_t bond;
  };
  std::vector<Candidate> cand_;
};

struct FatigueRun {
  std::vector<FatigueRecord> records;
  std::string stop_reason;  // "target_crack_extension", "max_cycles", "arrested" or "end_of_loading"
  std::string solver_method;  // the method the re-solves use (solver.method, auto resolved)
  int initial_solver_iterations = 0;
  double wall_s = 0.0, kernel_s = 0.0;
  std::size_t bond_steps = 0;
  std::uint64_t factorizations = 0;  // chord's and newton's LU factorisations, all solves
  SolverState::Carried checkpoint_solver;  // what the last checkpoint written carried of the solver
};

// Least-squares slope of da [mm] against N over records with da >= from [m] (NaN if fewer than
// three such records or no spread in N).
double fit_rate_mm_per_cycle(const std::vector<FatigueRecord>& r, double from);

// N at the first record with da >= x [m]; NaN if never reached.
double cycles_at(const std::vector<FatigueRecord>& r, double x);

struct FatigueOutput {
  std::filesystem::path dir;  // empty: no files
  bool resume = false;        // continue from DIR/checkpoint.bin
  // Called with each step's record once it is recorded (and its checkpoint, if due, written):
  // the `run` command's progress line, and its hidden --test-kill-at-step, which kills the
  // process there (tests of resume).
  std::function<void(const FatigueRecord&)> after_step;
  // Test hook: the re-solve of this step is treated as failed, so the continuation fallback
  // solves it (tests of the continuation). -1: off.
  int fail_resolve_at_step = -1;
};

// The whole loop of a scene with fatigue.enabled: initial solve, steps until
// target_crack_extension, max_cycles or arrest; writes DIR/crack_growth.csv after every step,
// a VTU (time = N) every output.every steps and at the end, and DIR/checkpoint.bin every
// output.checkpoint_every steps and at the end (all atomically: temporary file, then rename).
// With `resume`, the run restarts from the checkpoint (which must come from the same scene;
// the stopping keys fatigue.target_crack_extension, max_cycles, max_steps and the [output]
// section may differ) and ends with exactly the records of an uninterrupted run (wall times
// aside).
FatigueRun run_fatigue(Model& m, const FatigueOutput& out);

// summary.json "results" of a fatigue run.
nlohmann::json fatigue_results(const Model& m, const FatigueRun& run);

// Eq. 15 after one trial run of the scene at its own A: A = A_trial * target / trial, with the
// trial's da/dN (over da >= fatigue.fit_from) and the experiment's (Eq. 4) at loading.lambda_bulk.
// Throws SolverError if the run gave no rate, InputError if the experiment predicts none.
struct RateCalibration {
  double A_trial = 0.0, trial = 0.0, target = 0.0, A = 0.0;  // rates in mm/cycle
};
RateCalibration calibrate_A(const Config& c, const FatigueRun& trial_run);

// The experimental rate of the corrected Eq. 4 at lambda_bulk [mm/cycle].
double experimental_rate(const Config& c, double lambda_bulk);

}  // namespace pdf
