// The solvers' cost model, in one place (docs/scaling.md, "What auto picks"): the seconds of
// their operations on 2 vCPUs, from operation counts (docs/decisions.md, "When to
// refactorise"), and the iterations a fatigue re-solve takes, fitted to perf/grid_cost.sh (at
// 4c3f6b5; with the tip patch at 8c845e2, its one-hop width at 001b735). auto's choice of method (auto_cost.cpp) and chord's
// rules (solver_tangent.cpp) both count with them. They are models, not timings: what a solve
// does never depends on how fast this machine is.
#pragma once

#include <algorithm>
#include <cmath>

namespace pdf::solver_detail {

// A band factorisation (n p q multiply-adds), a force evaluation per bond, a chord iteration
// (a force evaluation and the two triangular solves).
inline double factorization_seconds(double n, double p, double q) { return 0.080e-9 * n * p * q; }
inline double force_seconds(double bonds) { return 17e-9 * bonds; }
inline double chord_iteration_seconds(double n, double p, double q, double bonds) {
  return force_seconds(bonds) + 0.17e-9 * n * (p + q);
}

// Iterations a re-solve: chord's and adr's at 5,400 points (the paper's 150 x 30 with its grips)
// and their growth per doubling of the points; with chord's tip patch and its local step
// (chord_patch.hpp, from 150 x 30) the same.
constexpr double kPaperPoints = 5400;
constexpr double kChordIterations = 3.86, kChordIterationsPerDoubling = 0.72;
constexpr double kAdrIterations = 29.2, kAdrIterationsPerDoubling = 1.8;
// With the patch (one hop): the main job's 777 iterations in 403 re-solves, and 347 in 112 at
// 600 x 120 to 1 mm (75,600 points, 3.8 doublings).
constexpr double kPatchIterations = 1.93, kPatchIterationsPerDoubling = 0.31;
inline double chord_iterations(double points, bool patch) {
  const double pts = std::max(points, 1.0);
  return patch ? std::max(1.0, kPatchIterations + kPatchIterationsPerDoubling * std::log2(pts / kPaperPoints))
               : std::max(2.0, kChordIterations + kChordIterationsPerDoubling * std::log2(pts / kPaperPoints));
}
inline double adr_iterations(double points) {
  return std::max(10.0, kAdrIterations + kAdrIterationsPerDoubling * std::log2(std::max(points, 1.0) / kPaperPoints));
}

// Chord's factorisations under the refactorisation rule cost sqrt(kFactorAgeing F) iterations a
// re-solve, F a factorisation's cost in iterations (fitted on the main job: docs/scaling.md).
// auto takes chord when it fits and costs at most
// kChordMargin of adr (the model's error at the grids measured, and chord's memory and first
// factorisation, which a per-re-solve cost does not see).
constexpr double kFactorAgeing = 0.095;
constexpr double kChordMargin = 0.75;
// A hard step costs adr this many normal re-solves: where a factorisation costs more, a chord
// solve that fails hands over to adr at once (auto's hand-over, solver_tangent.cpp).
constexpr double kHardAdrResolves = 10;

}  // namespace pdf::solver_detail
