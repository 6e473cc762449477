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
// Torn ligaments (fatigue.break_inverted): see "The end of a life" below; a run that needs none
// of it is unchanged, and without it such a run stops with the solver's error.
// The end of a life (separation.hpp): after every step's breaking (and every torn bond) the bonds
// that carry force are checked for a path joining the two grips. Material joined to neither grip
// becomes a fragment (out of the solve, its last ties cut: bonds_broken_fragment), and so does a
// piece that hangs on a hinge of at most fatigue.hinge_links pairs. When no path is left, or the
// grips are joined through such a hinge only (its pairs break, counted as fragment), the sheet
// is in two pieces: one bounded relaxation lets the pieces hang from their
// grips, the step is recorded and the run ends "separated" with cycles_to_failure = N. A re-solve
// that finds no equilibrium, even by continuation, tears the bond to blame (the one with
// det F <= 0, without a continuation; else the most stretched phase-II pair) and solves again,
// at most 512 per step; only then does the run end "solver_failed", its records still returned.
// Fast fracture (fatigue.eps_c > 0): after every equilibrium (the first loading included; during a
// cycle jump the energies are frozen, so only a re-solve can pass it) the pairs at a bond energy
// >= eps_c break, the most stretched calibration.bonds_per_iteration at a time, and the step is
// solved again, at the same N, until none is left (eps_c from material.fracture_energy:
// calibration.hpp critical_energy; a monotonic ramp of the load: ramp.hpp). An
// avalanche that separates the sheet or grows the cracks by more than 2 delta is fast fracture
// ("fast_fracture", at N = 0 if on the first loading); one that arrests is a pop-in and the life
// goes on. Eq. 14 does not speed up as a bond's energy approaches eps_c, so lives close to the
// toughness are not conservative.
// Holes: a crack that reaches a hole's rim (a rim point at D >= D0) has entered it: the whole rim
// is then crack face (phase II around it) and the crack goes on from the far side by the same law.
// G per step: the sheet's strain energy Pi at each equilibrium (sheet_strain_energy); G is the
// energy released per unit of growth, (Pi_k - Pi) / (da - da_k), against the latest record at the
// same load at least 4 delta of growth earlier (NaN before).
// fatigue.stop = "separation" runs until the life ends (target_crack_extension is then no stop).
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
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <csignal>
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
  int bonds_broken_inverted = 0;  // of bonds_broken: pairs torn (no plane-stress state, or no
                                  // equilibrium at all: fatigue.break_inverted)
  int bonds_broken_fragment = 0;  // of bonds_broken: pairs cut to take a fragment out of the solve
  int bonds_broken_fast = 0;      // of bonds_broken: pairs at or above fatigue.eps_c (fast fracture)
  double energy = 0.0;            // strain energy of the sheet at the re-solve's equilibrium [J/m]
  double G = NAN;                 // energy release rate -dPi/da at fixed grips [J/m^2] (fatigue.hpp)
  double reaction = 0.0;          // grip reaction at that equilibrium [N/m]
};

// Why a fatigue run ended; one meaning each (summary.json "stop_reason", as named by stop_name).
enum class StopReason {
  none,            // running
  target,          // "target_crack_extension": the cracks grew fatigue.target_crack_extension
  max_cycles,      // "max_cycles": N passed fatigue.max_cycles (run-out)
  arrested,        // "arrested": no bond in phase II above eps_inf (below the threshold): the crack stopped
  end_of_loading,  // "end_of_loading": the block history ended
  separated,       // "separated": no force-carrying path joins the grips; the sheet is in two pieces
  fast_fracture,   // "fast_fracture": an avalanche of bonds at or above eps_c at constant N that
                   // separated the sheet or ran more than 2 delta (a shorter one is a pop-in)
  solver_failed,   // "solver_failed": no equilibrium found (the run stops with exit 3)
  max_steps,       // "max_steps": fatigue.max_steps steps were run (a run limit; --resume goes on)
  interrupted,     // "interrupted": SIGINT or SIGTERM; the checkpoint is written (--resume goes on)
};
const char* stop_name(StopReason r);
// The stop reasons that end a specimen's life: separated and fast_fracture.
inline bool is_failure(StopReason r) { return r == StopReason::separated || r == StopReason::fast_fracture; }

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

  // Breaks the pair carrying force with the largest bond energy among the phase-II pairs (at the
  // model's current state: the last equilibrium), when a re-solve finds no equilibrium and no
  // bond without a plane-stress state to blame (fatigue.break_inverted): the ligament cannot
  // carry the load. Adds it to last_broken(); false if there is none.
  bool tear_most_stretched(Model& m);
  // Fast fracture: of the pairs between two sheet points that carry force, are stretched and
  // have a bond energy >= eps_c at the model's current state, breaks the max_pairs most
  // stretched (ties: lower index; max_pairs <= 0: all); they become last_broken(). Returns how
  // many. An avalanche breaks calibration.bonds_per_iteration at a time, as the crack-tip study
  // that measured eps_c does, and solves again between them.
  int break_at_or_above(Model& m, double eps_c, int max_pairs);
  // Breaks `pairs` (lower bond index each, ascending) with the damage and phase-II bookkeeping,
  // without counting them as the step's broken bonds (a fragment's cut, separation.hpp).
  void cut(Model& m, const std::vector<std::uint32_t>& pairs) { break_pairs(m, pairs); }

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
  void mark_over(const Model& m, std::uint32_t i);
  void update_damage(const Model& m, std::uint32_t i);
  bool enter_stalled_holes(const Model& m);
  // Lives 0, bonds broken, damage and phase II updated (in the order given; sorted by the caller).
  void break_pairs(Model& m, const std::vector<std::uint32_t>& pairs);

  std::vector<double> life_;               // per bond; a pair's two entries are equal
  std::vector<std::uint8_t> phase2_flag_;  // per bond, set on the pair's lower index
  std::vector<std::uint32_t> phase2_;      // pairs (lower bond index) in phase II
  std::vector<double> broken_volume_, family_volume_;
  std::vector<std::uint8_t> near_;         // point has D >= D0 or a family member has
  std::vector<std::uint8_t> over_;         // point has D >= D0 (or is on the rim of a hole the crack entered)
  // Holes (geometry.hole): the free points on each one's rim (within 1.5 dx of its circle), and
  // whether a crack has entered it (a rim point reached D >= D0): its whole rim is then part of
  // the crack, in phase II like a crack face.
  std::vector<std::vector<std::uint32_t>> rims_;
  std::vector<std::int32_t> rim_of_;       // per point: the hole whose rim it is on, or -1
  std::vector<std::uint8_t> entered_;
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
  std::vector<std::uint32_t> kept_;  // advance: the intact pairs of phase2_ (swapped in)
};

struct FatigueRun {
  std::vector<FatigueRecord> records;
  StopReason stop = StopReason::none;
  std::string failure;      // solver_failed: what failed, where and at which step (one line first)
  double cycles_to_failure = NAN;  // N at separation or fast fracture (NaN otherwise)
  int pop_ins = 0;                 // avalanches at or above eps_c that arrested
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
// One standard deviation of log N for a life under c's loads, from fatigue.rate_spread (the
// law's spread of log da/dN at the loads calibrate-fatigue fitted and predicted; a load listed
// twice counts with its larger spread): linear in lambda_bulk between the listed loads, and
// beyond them growing at the end segment's rate of change whatever its sign (the law is
// extrapolated there); the largest over the loads the life sees (lambda_bulk and every
// block's). NaN without a spread.
// summary.json's cycles_to_failure_spread is N_f (exp(s) - 1).
double life_log_spread(const Config& c);

struct FatigueOutput {
  FatigueOutput() = default;
  explicit(false) FatigueOutput(std::filesystem::path d, bool r = false) : dir(std::move(d)), resume(r) {}
  std::filesystem::path dir;  // empty: no files
  bool resume = false;        // continue from DIR/checkpoint.bin
  // Called with each step's record once it is recorded (and its checkpoint, if due, written):
  // the `run` command's progress line, and its hidden --test-kill-at-step, which kills the
  // process there (tests of resume).
  std::function<void(const FatigueRecord&)> after_step;
  // Test hook: the re-solve of this step is treated as failed, so the continuation fallback
  // solves it (tests of the continuation). -1: off.
  int fail_resolve_at_step = -1;
  // With it: the step's first failure names a bond to blame, as a solve that found a bond inside
  // out does (bond 0, a grip point's, which cannot tear: the loop tears the most stretched
  // phase-II bond instead); the failures after a tear name none, as a stall does.
  bool fail_resolve_names_bond = false;
  // Test hook: every record's strain energy by a pass over the bonds (sheet_strain_energy)
  // instead of from the last solve's force evaluation (SolveResult::energy).
  bool energy_by_pass = false;
  // Set (to the signal number) by a signal handler: the loop ends after the step in progress
  // with StopReason::interrupted, its VTU and checkpoint written. Null: not watched.
  const volatile std::sig_atomic_t* interrupt = nullptr;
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
