// The assembled stiffness K = -df/du (tangent.hpp) against central differences of the kernel's
// forces, and the Newton solver against ADR.
#include <doctest/doctest.h>

#include <cmath>
#include <random>
#include <string>

#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/model/kernel.hpp"
#include "pdfatigue/solve/solver.hpp"
#include "pdfatigue/solve/tangent.hpp"
#include "small_sheet.hpp"

namespace {
// f over the free dofs at u + h v.
Eigen::VectorXd forces_along(pdf::Model& m, const pdf::Stiffness& S, const std::vector<pdf::Vec2>& u,
                             const Eigen::VectorXd& v, double h) {
  for (std::size_t i = 0; i < m.points(); ++i)
    m.u[i] = S.dof(i) >= 0 ? pdf::Vec2(u[i] + h * v.segment<2>(S.dof(i))) : u[i];
  REQUIRE(pdf::compute_forces(m).ok);
  Eigen::VectorXd f(S.size());
  for (std::size_t i = 0; i < m.points(); ++i)
    if (S.dof(i) >= 0) f.segment<2>(S.dof(i)) = m.f[i];
  return f;
}
}  // namespace

TEST_CASE("stiffness: K v matches central differences of the forces on a loaded notched sheet with broken bonds") {
  pdf::Config c = small_notched_sheet();
  c.loading.lambda_bulk = 1.6;
  pdf::Model m = pdf::build_model(c);
  pdf::solve_initial(m);
  // Break a few bonds ahead of the tip so depleted families and zero members are in the test.
  int broken = 0;
  for (std::uint32_t e = 0; e < m.bonds.size() && broken < 6; ++e) {
    const auto i = m.bonds.nbr[m.bonds.rev[e]], j = m.bonds.nbr[e];
    const pdf::Vec2 a = m.cloud.X[i], b = m.cloud.X[j];
    if (a.x() > 0.008 && a.x() < 0.0095 && (a.y() - c.crack_line_y()) * (b.y() - c.crack_line_y()) < 0)
      broken += pdf::break_bond(m, e);
  }
  REQUIRE(broken == 6);
  pdf::refresh_shapes(m);
  // A non-affine state: the equilibrium plus a smooth random perturbation.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (std::size_t i = 0; i < m.points(); ++i)
    if (m.is_free(i)) m.u[i] += 2e-5 * pdf::Vec2(U(rng), U(rng));
  REQUIRE(pdf::compute_forces(m).ok);
  pdf::Stiffness S(m);
  REQUIRE(S.assemble(m));
  const std::vector<pdf::Vec2> u = m.u;
  for (int trial = 0; trial < 3; ++trial) {
    Eigen::VectorXd v(S.size());
    for (int k = 0; k < v.size(); ++k) v[k] = 1e-5 * U(rng);
    const double h = 1e-3;
    const Eigen::VectorXd df = (forces_along(m, S, u, v, h) - forces_along(m, S, u, v, -h)) / (2.0 * h);
    const Eigen::VectorXd Kv = S.matrix() * v;
    const double err = (Kv + df).norm() / df.norm();
    CAPTURE(trial);
    CHECK(err < 1e-6);
  }
}

TEST_CASE("stiffness: rows of part of the sheet are K's in the columns whose family they hold") {
  pdf::Config c = small_notched_sheet();
  c.loading.lambda_bulk = 1.6;
  pdf::Model m = pdf::build_model(c);
  pdf::solve_initial(m);
  pdf::Stiffness whole(m), part(m);
  REQUIRE(part.assemble(m));  // K at the equilibrium; then u moves and part is assembled again on P + 1 hop
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (std::size_t i = 0; i < m.points(); ++i)
    if (m.is_free(i)) m.u[i] += 5e-5 * pdf::Vec2(U(rng), U(rng));
  REQUIRE(pdf::compute_forces(m).ok);
  REQUIRE(whole.assemble(m));
  // P: the points within 0.8 mm of a point ahead of the notch tip; rows: P and one family hop.
  const pdf::Vec2 at(0.0085, c.crack_line_y());
  std::vector<std::uint8_t> inP(m.points(), 0), inR(m.points(), 0);
  std::vector<std::uint32_t> rows;
  for (std::uint32_t i = 0; i < m.points(); ++i)
    if ((m.cloud.X[i] - at).norm() < 8e-4) inP[i] = 1;
  for (std::uint32_t i = 0; i < m.points(); ++i) {
    bool near = inP[i];
    for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1] && !near; ++e) near = inP[m.bonds.nbr[e]];
    if (near) {
      inR[i] = 1;
      rows.push_back(i);
    }
  }
  REQUIRE(part.assemble_rows_of(m, rows));
  const auto W = whole.rows(), Pr = part.rows();
  std::vector<std::uint32_t> point_of(whole.size());
  for (std::uint32_t i = 0; i < m.points(); ++i)
    if (whole.dof(i) >= 0) point_of[whole.dof(i)] = point_of[whole.dof(i) + 1] = i;
  double scale = 0.0, in_p = 0.0, in_row_p = 0.0;
  int checked = 0;
  for (int r = 0; r < whole.size(); ++r) {
    if (!inR[point_of[r]]) continue;
    for (int k = W.outerIndexPtr()[r]; k < W.outerIndexPtr()[r + 1]; ++k) {
      const double d = std::abs(W.valuePtr()[k] - Pr.valuePtr()[k]);  // the same pattern
      scale = std::max(scale, std::abs(W.valuePtr()[k]));
      if (inP[point_of[W.innerIndexPtr()[k]]]) in_p = std::max(in_p, d), ++checked;
      if (inP[point_of[r]]) in_row_p = std::max(in_row_p, d);
    }
  }
  REQUIRE(checked > 100);
  CHECK(in_p <= 1e-14 * scale);     // every row of R in the columns of P
  CHECK(in_row_p <= 1e-14 * scale); // the rows of P in every column
}

TEST_CASE("newton: reaches ADR's equilibrium on the notched sheet") {
  pdf::Config c = small_notched_sheet();
  c.loading.lambda_bulk = 1.5;
  c.solver.tolerance = 1e-8;
  pdf::Model a = pdf::build_model(c);
  pdf::solve_initial(a);
  c.solver.method = pdf::SolverMethod::newton;
  pdf::Model n = pdf::build_model(c);
  const pdf::SolveResult s = pdf::solve_initial(n);
  CHECK(s.residual <= 1e-8);
  CHECK(s.iterations < 15);
  double du = 0.0, umax = 0.0;
  for (std::size_t i = 0; i < a.points(); ++i) {
    du = std::max(du, (a.u[i] - n.u[i]).norm());
    umax = std::max(umax, a.u[i].norm());
  }
  CHECK(du <= 1e-6 * umax);
}

namespace {
// Breaks the vertical bonds of length <= 2 dx that cross the crack line at x0 (3 pairs, the
// size of a fatigue step); returns how many pairs broke.
int break_across(pdf::Model& m, double x0) {
  const double yc = m.cfg.crack_line_y(), dx = m.cloud.dx;
  int broken = 0;
  for (std::uint32_t e = 0; e < m.bonds.size(); ++e) {
    const auto i = m.bonds.nbr[m.bonds.rev[e]], j = m.bonds.nbr[e];
    const pdf::Vec2 a = m.cloud.X[i], b = m.cloud.X[j];
    if (std::abs(a.x() - x0) < 0.25 * dx && std::abs(b.x() - a.x()) < 1e-3 * dx && (b - a).norm() < 2.01 * dx &&
        (a.y() - yc) * (b.y() - yc) < 0)
      broken += pdf::break_bond(m, e);
  }
  return broken;
}

double max_difference(const pdf::Model& a, const pdf::Model& b, double* umax) {
  double du = 0.0;
  *umax = 0.0;
  for (std::size_t i = 0; i < a.points(); ++i) {
    du = std::max(du, (a.u[i] - b.u[i]).norm());
    *umax = std::max(*umax, a.u[i].norm());
  }
  return du;
}
}  // namespace

TEST_CASE("chord: reaches ADR's equilibria as the crack grows, reusing the factorisation its SolverState keeps") {
  pdf::Config c = small_notched_sheet();
  c.loading.lambda_bulk = 1.5;
  c.solver.tolerance = 1e-8;
  pdf::Model a = pdf::build_model(c);
  pdf::solve_initial(a);
  c.solver.method = pdf::SolverMethod::chord;
  pdf::Model h = pdf::build_model(c);
  pdf::SolverState hs(c.solver);
  const pdf::SolveResult s0 = pdf::solve_initial(h, hs);
  CHECK(s0.residual <= 1e-8);
  CHECK(s0.factorizations >= 1);
  REQUIRE(hs.chord);
  double umax = 0.0;
  double du = max_difference(a, h, &umax);
  CHECK(du <= 1e-6 * umax);
  // Moving the state moves the factor; a fresh state has none.
  pdf::SolverState moved = std::move(hs);
  CHECK(moved.chord);
  hs = std::move(moved);
  CHECK(hs.chord);
  CHECK(!pdf::SolverState(c.solver).chord);
  // Three crack advances of one grid spacing each (3 bond pairs), re-solved from the last
  // equilibrium.
  int factorizations = s0.factorizations;
  // The first intact column ahead of the notch tip: the first grid x past notch_length.
  const double x_tip = (std::floor(c.geometry.notch_length / a.cloud.dx) + 0.5) * a.cloud.dx;
  for (int k = 0; k < 3; ++k) {
    const double x0 = x_tip + k * a.cloud.dx;
    REQUIRE(break_across(a, x0) == 3);
    REQUIRE(break_across(h, x0) == 3);
    int r = 0;
    pdf::solve_with_recovery(a, a.u, c.loading.lambda_bulk, 0, r);
    const pdf::SolveResult s = pdf::solve_with_recovery(h, hs, h.u, c.loading.lambda_bulk, 0, r);
    CAPTURE(k);
    CHECK(s.residual <= 1e-8);
    du = max_difference(a, h, &umax);
    CHECK(du <= 1e-6 * umax);
    factorizations += s.factorizations;
  }
  // The factor of an earlier state preconditions the later ones: fewer factorisations than solves.
  CHECK(factorizations < 4);
}

TEST_CASE("chord: a solve that cannot converge throws, names the solver, and leaves the last equilibrium") {
  pdf::Config c = small_notched_sheet();
  c.loading.lambda_bulk = 1.5;
  c.solver.method = pdf::SolverMethod::chord;
  c.solver.max_iterations = 2;  // the first solve from the affine field needs more
  pdf::Model m = pdf::build_model(c);
  pdf::SolverState st(c.solver);
  const std::vector<pdf::Vec2> u0 = m.u;
  int r = 0;
  bool threw = false;
  try {
    pdf::solve_with_recovery(m, st, u0, c.loading.lambda_bulk, 0, r);
  } catch (const pdf::SolverError& e) {
    threw = true;
    CHECK(std::string(e.what()).find("chord") != std::string::npos);
  }
  CHECK(threw);
  CHECK(r == 0);  // no density restarts for chord
  CHECK(m.u == u0);
  // The factor of the failed solve is not reused: the next solve factorises again, and with
  // room to iterate it converges.
  c.solver.max_iterations = 200;
  const pdf::SolveResult s = pdf::solve_equilibrium(m, st, c.solver, c.loading.lambda_bulk);
  CHECK(s.factorizations >= 1);
  CHECK(s.residual <= c.solver.tolerance);
}

TEST_CASE("chord: refactorises once its solves' iterations beyond the fewest add up to a factorisation's cost") {
  // Crack advances re-solved at the default tolerance: replay the rule of solve_chord from the
  // results and check that each solve factorises exactly when the rule said so after the one
  // before (more than 8 iterations, or the excess reaching chord_refactor_iterations).
  pdf::Config c = small_notched_sheet();
  c.loading.lambda_bulk = 1.5;
  c.solver.method = pdf::SolverMethod::chord;
  pdf::Model h = pdf::build_model(c);
  pdf::SolverState hs(c.solver);
  pdf::SolveResult s = pdf::solve_initial(h, hs);
  REQUIRE(std::isfinite(pdf::chord_refactor_iterations(h, hs)));
  CHECK(pdf::chord_refactor_iterations(h, hs) > 1.0);
  const double x_tip = (std::floor(c.geometry.notch_length / h.cloud.dx) + 0.5) * h.cloud.dx;
  int solves = 0, best = 0, by_excess = 0, refactorised = 0, checked = 0;
  long iterations = 0;
  // After a solve that factorised, the rule counts only the iterations since its last
  // factorisation, which the result does not give when it took more than 8: then skip a check.
  bool known = s.iterations <= 8, stale = false;
  for (int k = 0; k < 12; ++k) {
    REQUIRE(break_across(h, x_tip + k * h.cloud.dx) == 3);
    int r = 0;
    s = pdf::solve_with_recovery(h, hs, h.u, c.loading.lambda_bulk, 0, r);
    CAPTURE(k);
    REQUIRE(s.residual <= c.solver.tolerance);
    if (known) {
      CHECK((s.factorizations > 0) == stale);
      ++checked;
    }
    refactorised += s.factorizations > 0;
    if (s.factorizations > 0) {
      solves = 0;
      iterations = 0;
      known = s.iterations <= 8;
      stale = false;
      continue;
    }
    best = solves == 0 ? s.iterations : std::min(best, s.iterations);
    ++solves;
    iterations += s.iterations;
    const double cost = pdf::chord_refactor_iterations(h, hs);  // this solve's active bonds
    const bool excess = static_cast<double>(iterations - static_cast<long>(solves) * best) >= cost;
    by_excess += excess && s.iterations <= 8;
    known = true;
    stale = excess || s.iterations > 8;
  }
  CHECK(checked >= 10);
  CHECK(by_excess >= 1);  // the rule, not the 8-iteration cap, made a refactorisation
  CHECK(refactorised < 12);
}

