// Private to the solvers (src/solve/solver.cpp: the relaxations and the recovery; src/solve/solver_tangent.cpp:
// newton and chord): what they share.
#pragma once

#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "pdfatigue/solve/band_lu.hpp"
#include "pdfatigue/model/model.hpp"
#include "pdfatigue/model/reduce.hpp"
#include "pdfatigue/solve/solver.hpp"
#include "pdfatigue/solve/tangent.hpp"
#include "solve/cost_model.hpp"

namespace pdf::solver_detail {

using Clock = std::chrono::steady_clock;
inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Force scale of the convergence test: the grip reaction, floored at 1e-6 mu L (the reaction
// of a strain of about 1e-6), so an unloaded sheet (lambda_bulk = 1) converges too.
double force_scale(const Model& m, double reaction);

// The message for bond b without a plane-stress state at iteration `it` of `method`.
std::string no_state_message(const Model& m, std::uint32_t b, int it, const char* method);

// The failure rules of a relaxation (solver.hpp): divergence against the best residual, a stall
// of the best residual, the iteration cap. `check` throws SolverError when one is hit.
// A stall is also found early where it shows as a neutral oscillation: the residual repeating
// with period two (within 0.01 %) for kNeutralIterations iterations in a row while more than
// twice its best. Such a relaxation does not come back (a point at the stability limit flapping,
// or frozen with the damping at its cap; the traces are in docs/hard_steps.md); the
// restart with twice the density that a stall leads to is then taken at once.
constexpr int kNeutralIterations = 200;
// In the solves of a step that is failing (solve_with_recovery's `auto_adr`: the continuation's
// cuts and, in the fatigue loop and the ramp, the re-solves after a bond tore) a relaxation that
// has not gained 1 % in this many iterations has stalled, whatever solver.stall_iterations (when
// larger) says: there a stall is a point pinned by a nearly inverted bond's stiffness (a
// fictitious density 1e4 x the sheet's) with the residual flat for thousands of iterations, and
// what follows it (a tear) is the same after 1,000 as after 5,000 (docs/hard_steps.md, "Hard
// steps: the failing step's stall").
constexpr int kFailingStepStall = 1000;
struct RelaxationGuard {
  const SolverConfig& opt;
  int ramp;
  double best = HUGE_VAL;
  double stall_ref = HUGE_VAL;  // residual at the last 1 % gain on it, and that iteration
  int stall_it;
  double last[2] = {NAN, NAN};  // the residuals of the two iterations before
  int neutral = 0;              // iterations in a row of a neutral oscillation
  RelaxationGuard(const SolverConfig& o, int r) : opt(o), ramp(r), stall_it(r) {}

  // Throws SolverError when a rule is hit at iteration `it` (residual `res`; none while ramping
  // but the divergence and the cap).
  void check(int it, double res, bool ramping);
};

struct Totals {
  double residual2 = 0, reaction_y = 0, reaction2 = 0;
};
// Squared net force on free points (NaN if the state is not finite) and the top grip's
// reaction, from m.f (deterministic block sums).
Totals totals(Model& m, BlockSum<4>& sum);


// The band ordering: free points by their grid column along the longer side of the sheet, then
// by the coordinate across it; rank[i] is free point i's place (-1: held) (auto_cost.cpp).
std::vector<int> band_ranks(const Model& m);
// Sorts `points` into that order within the box [lo, hi] (its longer side sets "along").
void band_sort(const Model& m, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi,
               std::vector<std::uint32_t>& points);
// BandLU's ordering of S's unknowns from band_ranks (x and y of a point stay adjacent).
std::vector<int> band_order(const Model& m, const Stiffness& S);

// The tangent-based solvers (solver_tangent.cpp); solve_equilibrium dispatches to them.
SolveResult solve_newton(Model& m, const SolverConfig& opt, double lambda);
SolveResult solve_chord(Model& m, SolverState& st, const SolverConfig& opt, double lambda);
// auto's hand-over rule (cost_model.hpp, kHardAdrResolves): a factorisation of this band costs
// at least what a hard step costs adr (or solver.hand_over_from_s, where that is set), so a
// failing solve does not refactorise: chord hands over to adr at once, and a failing step's
// adr does not hand over to chord (solver.cpp).
bool factorization_too_dear(double n, double p, double q, const Model& m, const SolverConfig& opt);

}  // namespace pdf::solver_detail

namespace pdf {

// What chord's factor K0 was computed from: u (every point), the plane-stress z the assembly
// started from, and the intact flags at the factorisation. K0 is a function of these alone
// (Stiffness::assemble, refresh_shapes), so a checkpoint that stores them lets a resumed run
// rebuild K0 to the bit (SolverState::load) instead of refactorising at the current state.
// With them go the counts the refactorisation rule keeps for K0 (solver_tangent.cpp): the
// solves made entirely on it, their iterations, and the fewest any of them took, and the
// Anderson history the next solve starts from: the last differences of the iterates (du) and
// of K0^-1 f (dg) over the free dofs, at most kAndersonDepth pairs, from the solves on K0.
struct ChordOrigin {
  std::vector<Vec2> u;
  std::vector<double> z;
  std::vector<std::uint8_t> intact;
  std::int64_t solves = 0, iterations = 0, best = 0;
  std::int64_t first = 0;  // iterations of the first kFirstSolves solves on it (the rule with the tip patch)
  std::vector<std::vector<double>> du, dg;
};

// The chord solver's state between solves (SolverState::chord): the stiffness pattern and one
// band LU factorisation of K at some earlier state.
struct ChordFactor {
  explicit ChordFactor(const Model& m) : S(m) {}
  Stiffness S;
  BandLU lu;
  bool analysed = false;
  bool stale = true;       // factorise at the start of the next solve
  ChordOrigin origin;      // the state lu was factorised at (when `carryable`), and the
                           // counts of the refactorisation rule (solve_chord)
  bool carryable = false;  // lu is a function of `origin` (no bond was fading)
  // The intact flags after the last solve on it (at the factorisation, or the model's on a
  // resume, which is that state): the tip patch's seeds are the bonds broken since.
  std::vector<std::uint8_t> last_intact;
  std::uint64_t made = 0;  // factorisations made on it (a failed solve's cost: solver.cpp)
};

namespace solver_detail {
constexpr int kAndersonDepth = 5;  // iterates chord mixes (and a checkpoint may carry)
constexpr int kFirstSolves = 8;    // the solves on a fresh factor whose mean the patched rule compares with

// Assembles K at m's state and factorises it into C (iteration `it` for the messages); records
// the origin. Throws SolverError (C is then stale).
void factorize_chord(ChordFactor& C, const Model& m, int it, bool trace);
}  // namespace solver_detail

}  // namespace pdf
