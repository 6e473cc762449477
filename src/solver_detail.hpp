// Private to the solvers (src/solver.cpp: the relaxations and the recovery; src/solver_tangent.cpp:
// newton and chord): what they share.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <string>

#include "pdfatigue/model.hpp"
#include "pdfatigue/reduce.hpp"
#include "pdfatigue/solver.hpp"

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

struct Totals {
  double residual2 = 0, reaction_y = 0, reaction2 = 0;
};
// Squared net force on free points (NaN if the state is not finite) and the top grip's
// reaction, from m.f (deterministic block sums).
Totals totals(Model& m, BlockSum<4>& sum);

// The tangent-based solvers (solver_tangent.cpp); solve_equilibrium dispatches to them.
SolveResult solve_newton(Model& m, const SolverConfig& opt, double lambda);
SolveResult solve_chord(Model& m, const SolverConfig& opt, double lambda);

}  // namespace pdf::solver_detail
