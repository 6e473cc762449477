// The assembled stiffness K = -df/du (tangent.hpp) against central differences of the kernel's
// forces, and the Newton solver against ADR.
#include <doctest/doctest.h>

#include <cmath>
#include <random>

#include "pdfatigue/kernel.hpp"
#include "pdfatigue/solver.hpp"
#include "pdfatigue/tangent.hpp"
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

TEST_CASE("newton: reaches ADR's equilibrium on the notched sheet") {
  pdf::Config c = small_notched_sheet();
  c.loading.lambda_bulk = 1.5;
  c.solver.tolerance = 1e-8;
  pdf::Model a = pdf::build_model(c);
  pdf::solve_initial(a);
  c.solver.method = "newton";
  c.solver.method_kind = pdf::SolverMethod::newton;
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
