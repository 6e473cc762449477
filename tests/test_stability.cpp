// Numerical stability: the time step beyond its limit, extreme loads and moduli, horizons,
// clusters of broken bonds, inverted deformations. Every case either converges with a finite
// state or stops with a SolverError that names what it hit; none produces NaN silently.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <string>

#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/model/kernel.hpp"
#include "pdfatigue/solve/solver.hpp"
#include "small_sheet.hpp"
#include "solve/solver_detail.hpp"

namespace {
bool finite_state(const pdf::Model& m) {
  for (std::size_t i = 0; i < m.points(); ++i)
    if (!std::isfinite(m.u[i].squaredNorm()) || !std::isfinite(m.f[i].squaredNorm())) return false;
  for (const auto& t : m.bs.t)
    if (!std::isfinite(t.squaredNorm())) return false;
  return true;
}

// The first solve with its recovery: "" if it converged (then within tolerance with a finite
// state, checked here), else the SolverError's message.
std::string solve_or_report(pdf::Model& m) {
  try {
    const auto s = pdf::solve_initial(m);
    CHECK(s.residual <= m.cfg.solver.tolerance);
    CHECK(finite_state(m));
    return "";
  } catch (const pdf::SolverError& e) {
    return e.what();
  }
}

// One solve from the affine field, no recovery: the SolverError message ("" if it converged).
std::string single_solve_message(const pdf::Config& c) {
  pdf::Model m = pdf::build_model(c);
  pdf::apply_grips(m, c.loading.lambda_bulk, true);
  try {
    pdf::solve_equilibrium(m, m.cfg.solver, c.loading.lambda_bulk);
  } catch (const pdf::SolverError& e) {
    return e.what();
  }
  return "";
}

// Every active bond's shape tensor passes the conditioning guard (model.hpp).
void check_guard(const pdf::Model& m) {
  int bad = 0;
  for (std::size_t e = 0; e < m.bonds.size(); ++e) {
    if (!m.bs.active[e]) continue;
    const pdf::Mat2 Ki = m.bs.kinv[e].full();
    const double tr = Ki.trace(), det = Ki.determinant();
    const double disc = std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
    const double lmax = 0.5 * tr + disc, lmin = 0.5 * tr - disc;
    bad += !(lmin > 0.0 && lmin >= m.cfg.peridynamics.min_shape_rcond * lmax * (1 - 1e-9)) || !std::isfinite(tr);
  }
  CHECK(bad == 0);
}
}  // namespace

TEST_CASE("stability: a step beyond the limit is detected, and the recovery restarts with more density") {
  pdf::Config c = small_notched_sheet();
  c.solver.density_safety = 0.05;  // a unit step far beyond the explicit stability limit
  const std::string msg = single_solve_message(c);
  CHECK(msg.find("diverged") != std::string::npos);
  // 0.3 x the bound: diverges at first, converges after restarts with 0.6 / 1.2 x.
  c.solver.density_safety = 0.3;
  pdf::Model m2 = pdf::build_model(c);
  pdf::apply_grips(m2, c.loading.lambda_bulk, true);
  int restarts = 0;
  const auto s = pdf::solve_with_recovery(m2, m2.u, c.loading.lambda_bulk, 0, restarts);
  CHECK(s.residual <= c.solver.tolerance);
  CHECK(finite_state(m2));
  CHECK(restarts >= 1);  // it did diverge first: the recovery, not the first attempt, converged
  CHECK(restarts <= 3);
}

TEST_CASE("stability: loads up to 3, K/mu 10 to 1e4 and horizons 3.015, 4.015 converge; 2.015 reports an inverted bond") {
  // Each case's outcome is asserted. delta = 2.015 dx leaves 12-member families, too few for the
  // bond-associated F at a notch face: a face bond turns inside out, which adr reports (after its
  // density restarts) as a bond with no plane-stress state.
  struct Case {
    double lambda, k_over_mu, hf;
    const char* expect;  // "" = converges, else a part of the expected SolverError message
  };
  const Case cases[] = {{1.0, 50, 3.015, ""},  {2.0, 50, 3.015, ""},  {3.0, 50, 3.015, ""},
                        {1.65, 10, 3.015, ""}, {1.65, 1e4, 3.015, ""}, {1.65, 50, 4.015, ""},
                        {1.65, 50, 2.015, "no plane-stress state"}};
  for (const auto& k : cases) {
    CAPTURE(k.lambda);
    CAPTURE(k.k_over_mu);
    CAPTURE(k.hf);
    pdf::Config c = small_notched_sheet();
    c.loading.lambda_bulk = k.lambda;
    c.material.bulk_modulus = k.k_over_mu * c.material.shear_modulus;
    c.peridynamics.horizon_factor = k.hf;
    pdf::Model m = pdf::build_model(c);
    const std::string msg = solve_or_report(m);
    if (std::string(k.expect).empty()) {
      CHECK_MESSAGE(msg.empty(), msg);
    } else {
      CHECK_MESSAGE(msg.find(k.expect) != std::string::npos, msg);
      CHECK(msg.find("after 3 restarts") != std::string::npos);
    }
  }
}

TEST_CASE("stability: clusters of broken bonds keep the shape guard and a finite state") {
  pdf::Config c = small_notched_sheet();
  c.geometry.notch_length = 0.0;
  c.loading.lambda_bulk = 1.4;
  SUBCASE("random 30 % of the bonds") {
    pdf::Model m = pdf::build_model(c);
    cut_random_bonds(m, 0.3, 7);
    check_guard(m);
    // Outcome: a sheet with 30 % of its bonds cut at random still carries load and converges.
    const std::string msg = solve_or_report(m);
    CHECK_MESSAGE(msg.empty(), msg);
  }
  SUBCASE("a whole family and a line of families") {
    pdf::Model m = pdf::build_model(c);
    for (std::uint32_t i = 0; i < m.points(); ++i) {
      const double x = m.cloud.X[i].x(), y = m.cloud.X[i].y();
      const bool centre = std::abs(x - 0.005) < 0.2e-3 && std::abs(y - 0.002) < 0.2e-3;
      const bool line = std::abs(y - 0.002) < 0.2e-3 && x > 0.010 && x < 0.015;
      if (centre || line)
        for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e) pdf::break_bond(m, e);
    }
    pdf::refresh_shapes(m);
    check_guard(m);
    CHECK(solve_or_report(m).empty());
  }
}

TEST_CASE("stability: a bond inverted at twice the density ends the restarts (tear_repeated); errors keep it") {
  // delta = 2.015 dx (above): every attempt stops at a face bond without a plane-stress state.
  // Without tear_repeated the recovery doubles the density three times; with it, the first
  // attempt at twice the density of one that stopped at the same bond ends it. Either error
  // names the bond in `inverted` too, which the fatigue loop tears when the last attempt named
  // none (fatigue.cpp, resolve_once).
  struct Outcome {
    int restarts = -1;
    std::uint32_t bond = pdf::SolverError::kNoBond, inverted = pdf::SolverError::kNoBond;
    std::string what;
  };
  auto solve = [](bool tear_repeated) {
    pdf::Config c = small_notched_sheet();
    c.peridynamics.horizon_factor = 2.015;
    pdf::Model m = pdf::build_model(c);
    pdf::apply_grips(m, c.loading.lambda_bulk, true);
    pdf::SolverState st(c.solver);
    Outcome o;
    try {
      pdf::solve_with_recovery(m, st, m.u, c.loading.lambda_bulk, 0, o.restarts, 3, false, tear_repeated);
    } catch (const pdf::SolverError& e) {
      o.bond = e.bond;
      o.inverted = e.inverted;
      o.what = e.what();
    }
    return o;
  };
  const Outcome all = solve(false), early = solve(true);
  MESSAGE("restarts without / with tear_repeated: ", all.restarts, " / ", early.restarts);
  REQUIRE(all.bond != pdf::SolverError::kNoBond);
  CHECK(all.what.find("after 3 restarts") != std::string::npos);
  CHECK(all.inverted == all.bond);
  REQUIRE(early.bond != pdf::SolverError::kNoBond);
  CHECK(early.what.find("as in the attempt before it") != std::string::npos);
  CHECK(early.restarts < all.restarts);
  CHECK(early.restarts >= 1);  // never on the first attempt
  CHECK(early.inverted == early.bond);
  // An error that names no bond blames the earlier attempt's.
  const pdf::SolverError later("diverged: residual grew", pdf::SolverError::kNoBond, 7);
  CHECK(later.blamed() == 7);
  CHECK(pdf::SolverError("x").blamed() == pdf::SolverError::kNoBond);
}

TEST_CASE("stability: an inverted deformation is reported by the kernel, never NaN") {
  pdf::Config c = small_notched_sheet();
  pdf::Model m = pdf::build_model(c);
  for (std::size_t i = 0; i < m.points(); ++i) m.u[i] = pdf::Vec2(-2.0 * m.cloud.X[i].x(), 0.0);  // x -> -x
  const auto st = pdf::compute_forces(m);
  CHECK_FALSE(st.ok);
  CHECK(st.bad_bond < m.bonds.size());
  CHECK(finite_state(m));
  std::string msg;
  try {
    pdf::solve_equilibrium(m, m.cfg.solver, c.loading.lambda_bulk);
  } catch (const pdf::SolverError& e) {
    msg = e.what();
  }
  CHECK(msg.find("det F") != std::string::npos);
}

TEST_CASE("stability: a step that oscillates at the limit is reported as stalled; the recovery converges") {
  // lambda 3 from the affine field at 0.5 x the density bound: the notch mouth settles into a
  // neutral oscillation (residual constant at 3.5e-2, ADR damping at its cap), neither
  // converging nor diverging.
  pdf::Config c = small_notched_sheet();
  c.loading.lambda_bulk = 3.0;
  c.solver.density_safety = 0.5;
  c.solver.stall_iterations = 2000;
  const std::string msg = single_solve_message(c);
  CHECK(msg.find("stalled") != std::string::npos);
  pdf::Model m2 = pdf::build_model(c);
  int restarts = 0;
  const auto s = pdf::solve_initial(m2, &restarts);
  CHECK(restarts >= 1);
  CHECK(s.residual <= c.solver.tolerance);
  CHECK(finite_state(m2));
}

TEST_CASE("stability: in a failing step's solves (auto_adr) a stall is called after 1,000 iterations") {
  // A tolerance below what round-off allows, with solver.stall_iterations 5,000 (the default): a
  // solve of its own stalls 5,000 iterations after its last 1 % gain; the same solve as a failing
  // step's (auto_adr, no restarts) 1,000 after it.
  pdf::Config c = small_notched_sheet();
  c.solver.method = pdf::SolverMethod::adr;
  c.solver.tolerance = 1e-30;
  c.solver.stall_iterations = 5000;
  auto stall_iteration = [&](bool failing) {
    pdf::Model m = pdf::build_model(c);
    pdf::apply_grips(m, c.loading.lambda_bulk, true);
    int restarts = 0;
    try {
      if (failing) pdf::solve_with_recovery(m, m.u, c.loading.lambda_bulk, 0, restarts, 0, true);
      else pdf::solve_equilibrium(m, m.cfg.solver, c.loading.lambda_bulk);
    } catch (const pdf::SolverError& e) {
      const std::string w = e.what();
      const auto at = w.find("stalled at iteration ");
      REQUIRE(at != std::string::npos);
      return std::stoi(w.substr(at + 21));
    }
    return -1;
  };
  const int own = stall_iteration(false), failing = stall_iteration(true);
  MESSAGE("stalled at ", own, " and ", failing);
  CHECK(own >= 5000);
  CHECK(failing >= pdf::solver_detail::kFailingStepStall);
  CHECK(failing < own - 3000);
}

TEST_CASE("stability: a failing step's adr solve hands over to chord after solver.chord_after iterations") {
  // The same solve as a failing step's (auto_adr: adr where auto plans chord) from the affine
  // field, after a chord solve at a lower load made chord's factor: with chord_after 0, adr to
  // the end; with chord_after 40, adr for 40 iterations and chord with a fresh factorisation
  // from there. Both end at the same equilibrium and the hand-over takes fewer iterations.
  // Where a factorisation costs more than a hard step costs adr (solver.hand_over_from_s 0
  // stands in for a large grid), adr goes to the end.
  pdf::Config c = small_notched_sheet();
  c.solver.method = pdf::SolverMethod::automatic;
  c.solver.tolerance = 1e-8;  // the two paths' end states then agree to ~1e-6 of u
  auto solve = [&](int chord_after, double hand_over_from_s = -1.0) {
    c.solver.chord_after = chord_after;
    c.solver.hand_over_from_s = hand_over_from_s;
    pdf::Model m = pdf::build_model(c);
    pdf::SolverState st(c.solver);
    pdf::apply_grips(m, 1.3, true);
    REQUIRE(pdf::solve_equilibrium(m, st, c.solver, 1.3).method == pdf::SolverMethod::chord);
    pdf::apply_grips(m, c.loading.lambda_bulk, true);
    int restarts = 0;
    const pdf::SolveResult s = pdf::solve_with_recovery(m, st, m.u, c.loading.lambda_bulk, 0, restarts, 0, true);
    CHECK(restarts == 0);
    CHECK(s.residual <= c.solver.tolerance);
    CHECK(finite_state(m));
    return std::make_pair(s, m.u);
  };
  const auto [adr, u_adr] = solve(0);
  const auto [handed, u_handed] = solve(40);
  MESSAGE("iterations adr alone / adr then chord: ", adr.iterations, " / ", handed.iterations);
  REQUIRE(adr.iterations > 40);
  CHECK(adr.method == pdf::SolverMethod::adr);
  CHECK(adr.factorizations == 0);
  CHECK(handed.method == pdf::SolverMethod::chord);
  CHECK(handed.factorizations == 1);  // one fresh factorisation and no more
  CHECK(handed.iterations > 40);
  CHECK(handed.iterations < adr.iterations);
  CHECK(handed.energy == doctest::Approx(adr.energy).epsilon(1e-5));
  double du = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < u_adr.size(); ++i) {
    du = std::max(du, (u_adr[i] - u_handed[i]).norm());
    scale = std::max(scale, u_adr[i].norm());
  }
  CHECK(du <= 1e-5 * scale);
  const auto [dear, u_dear] = solve(40, 0.0);
  CHECK(dear.method == pdf::SolverMethod::adr);
  CHECK(dear.iterations == adr.iterations);
}

TEST_CASE("stability: a hand-over whose chord fails leaves the solve to adr, which starts again from there") {
  // A tolerance below round-off: chord, handed the state after 40 adr iterations, cannot reach
  // it and gives up on its one fresh factorisation; adr starts again from the handed-over state
  // and stalls (a failing step's 1,000 iterations), so the error is adr's.
  pdf::Config c = small_notched_sheet();
  c.solver.method = pdf::SolverMethod::automatic;
  c.solver.chord_after = 40;
  pdf::Model m = pdf::build_model(c);
  pdf::SolverState st(c.solver);
  pdf::apply_grips(m, 1.3, true);
  REQUIRE(pdf::solve_equilibrium(m, st, c.solver, 1.3).method == pdf::SolverMethod::chord);
  REQUIRE(st.chord);
  const std::uint64_t made = st.chord->made;
  pdf::SolverConfig tight = c.solver;
  tight.tolerance = 1e-30;
  pdf::SolverState failing(tight);
  failing.chord = st.chord;
  pdf::apply_grips(m, c.loading.lambda_bulk, true);
  int restarts = 0;
  std::string what;
  try {
    pdf::solve_with_recovery(m, failing, m.u, c.loading.lambda_bulk, 0, restarts, 0, true);
  } catch (const pdf::SolverError& e) {
    what = e.what();
  }
  MESSAGE(what);
  CHECK(st.chord->made == made + 1);  // the hand-over's fresh factorisation, and no more
  CHECK(what.find("stalled") != std::string::npos);  // adr's rule, not chord's "did not converge"
  CHECK(what.find("chord") == std::string::npos);
  CHECK(finite_state(m));
}

TEST_CASE("stability: a relaxation repeating every two iterations far above its best stalls at once") {
  // RelaxationGuard on residual sequences: a neutral period-two oscillation at 48 x the best
  // residual (inclined_notch_45's last ligament) is a stall after kNeutralIterations, not after
  // solver.stall_iterations; one close to its best, or a slow but steady fall, is not.
  pdf::SolverConfig opt;
  opt.stall_iterations = 5000;
  auto stalls_at = [&](const std::function<double(int)>& res) {
    pdf::solver_detail::RelaxationGuard g(opt, 0);
    for (int it = 1; it <= 4000; ++it) {
      try {
        g.check(it, res(it), false);
      } catch (const pdf::SolverError& e) {
        CHECK(std::string(e.what()).find("stalled") != std::string::npos);
        return it;
      }
    }
    return 0;
  };
  // Down to 1.6e-2 in 100 iterations, then up to about 0.78 and flapping between two values.
  auto flapping = [](double base) {
    return [base](int it) { return it <= 100 ? 0.7 * std::pow(0.0234, it / 100.0) : base * (it % 2 ? 1.0 : 1.004); };
  };
  // The first repeat is at iteration 103 (it compares with 101), the 200th at 302.
  CHECK(stalls_at(flapping(0.78)) == 102 + pdf::solver_detail::kNeutralIterations);
  // A residual drifting by 0.005 % every two iterations at 30 x its best counts as neutral too;
  // by 0.05 % it does not.
  auto drifting = [](double per_iteration) {
    return [per_iteration](int it) { return it <= 100 ? 0.7 * std::pow(0.0234, it / 100.0) : 0.5 * std::pow(1.0 - per_iteration, it - 100); };
  };
  CHECK(stalls_at(drifting(2.5e-5)) == 102 + pdf::solver_detail::kNeutralIterations);
  CHECK(stalls_at(drifting(2.5e-4)) == 0);
  CHECK(stalls_at(flapping(0.03)) == 0);  // 1.8 x its best: left to the 1 % rule (after 5000)
  CHECK(stalls_at(flapping(0.05)) == 102 + pdf::solver_detail::kNeutralIterations);  // 3 x its best
  // The same flapping with a 1 % amplitude between every second value: not neutral.
  CHECK(stalls_at([](int it) { return it <= 100 ? 0.7 * std::pow(0.0234, it / 100.0) : 0.78 * (1.0 + 0.01 * (it % 4)); }) == 0);
  CHECK(stalls_at([](int it) { return 0.7 * std::pow(0.999, it); }) == 0);  // a slow fall converges
}

TEST_CASE("continuation: fading bonds out ends where breaking them at once does; share 1 restores a bond bit for bit") {
  pdf::Config c = small_notched_sheet();
  c.loading.lambda_bulk = 1.5;
  c.solver.tolerance = 1e-7;
  pdf::Model m = pdf::build_model(c);
  pdf::solve_initial(m);

  // The three most stretched intact pairs (ahead of the notch tip).
  std::vector<std::pair<double, std::uint32_t>> by_stretch;
  for (std::uint32_t e = 0; e < m.bonds.size(); ++e)
    if (m.bs.intact[e] && e < m.bonds.rev[e]) by_stretch.emplace_back(-pdf::bond_stretch(m, e), e);
  std::sort(by_stretch.begin(), by_stretch.end());
  const std::vector<std::uint32_t> bonds = {by_stretch[0].second, by_stretch[1].second, by_stretch[2].second};

  SUBCASE("share 1 after a break is the intact bond again") {
    pdf::Model r = m;
    for (auto b : bonds) pdf::break_bond(r, b);
    pdf::refresh_shapes(r);
    for (auto b : bonds) pdf::fade_bond(r, b, 1.0);
    pdf::refresh_shapes(r);
    CHECK(r.fading.empty());
    CHECK(r.bs.intact == m.bs.intact);
    CHECK(r.bs.active == m.bs.active);
    bool same = true;
    for (std::size_t e = 0; e < m.bonds.size(); ++e)
      same = same && r.bs.g[e] == m.bs.g[e] && r.bs.a[e] == m.bs.a[e] && r.bs.stiff[e] == m.bs.stiff[e] &&
             r.bs.kinv[e].xx == m.bs.kinv[e].xx && r.bs.kinv[e].xy == m.bs.kinv[e].xy && r.bs.kinv[e].yy == m.bs.kinv[e].yy;
    CHECK(same);
    // Share 1/2: half the weight as a member, about half the force (K loses part of itself too).
    for (auto b : bonds) pdf::fade_bond(r, b, 0.5);
    pdf::refresh_shapes(r);
    CHECK(r.fading.size() == 2 * bonds.size());
    // fade_force scales only the force of that direction.
    const std::uint32_t other = by_stretch[5].second;
    const pdf::Vec2 a_full = r.bs.a[other];
    pdf::fade_force(r, other, 0.25);
    pdf::refresh_shapes(r);
    CHECK(r.bs.a[other] == pdf::Vec2(0.25 * a_full));
    CHECK(r.bs.g[other] == m.bs.g[other]);
    pdf::fade_force(r, other, 1.0);
    pdf::refresh_shapes(r);
    CHECK(r.bs.a[other] == a_full);
    for (auto b : bonds) {
      CHECK(r.bs.intact[b] == 1);
      CHECK((r.bs.g[b] - 0.5 * m.bs.g[b]).norm() <= 1e-15 * m.bs.g[b].norm());
      const double ratio = r.bs.a[b].norm() / m.bs.a[b].norm();
      CHECK(ratio > 0.4);
      CHECK(ratio < 0.6);
    }
  }

  // Continuation against the single re-solve from the equilibrium of `m0`.
  auto compare = [&](const pdf::Model& m0) {
    const std::vector<pdf::Vec2> u0 = m0.u;
    pdf::Model d = m0;
    for (auto b : bonds) pdf::break_bond(d, b);
    pdf::solve_equilibrium(d, d.cfg.solver, c.loading.lambda_bulk);

    pdf::Model k = m0;
    for (auto b : bonds) pdf::break_bond(k, b);
    int restarts = -1;
    pdf::SolverState st(k.cfg.solver);
    const pdf::SolveResult s = pdf::solve_by_continuation(k, st, u0, c.loading.lambda_bulk, bonds, restarts);
    CHECK(s.cuts == c.solver.continuation_steps);
    CHECK(restarts == 0);
    CHECK(s.residual <= c.solver.tolerance);
    CHECK(k.fading.empty());
    CHECK(k.bs.intact == d.bs.intact);
    CHECK(k.bs.active == d.bs.active);
    bool same = true;  // the broken state itself, bit for bit
    for (std::size_t e = 0; e < k.bonds.size(); ++e)
      same = same && k.bs.g[e] == d.bs.g[e] && k.bs.a[e] == d.bs.a[e] && k.bs.stiff[e] == d.bs.stiff[e] &&
             k.bs.kinv[e].xx == d.bs.kinv[e].xx && k.bs.kinv[e].xy == d.bs.kinv[e].xy && k.bs.kinv[e].yy == d.bs.kinv[e].yy;
    CHECK(same);
    double du = 0.0, umax = 0.0;
    for (std::size_t i = 0; i < k.points(); ++i) {
      du = std::max(du, (k.u[i] - d.u[i]).norm());
      umax = std::max(umax, (d.u[i] - u0[i]).norm());  // what the breaking moved
    }
    CHECK(umax > 0.0);
    CHECK(du <= 1e-3 * umax);
  };

  SUBCASE("the continuation and the single re-solve reach the same equilibrium") { compare(m); }

  SUBCASE("under solver.method = auto, which picks chord here, the cuts are solved by adr") {
    pdf::Config ca = c;
    ca.solver.method = pdf::SolverMethod::automatic;
    pdf::Model k = pdf::build_model(ca);
    pdf::solve_initial(k);
    pdf::SolverState st(ca.solver);
    CHECK(pdf::resolve_method(k, st, k.cfg.solver) == pdf::SolverMethod::chord);
    const std::vector<pdf::Vec2> u0 = k.u;
    for (auto b : bonds) pdf::break_bond(k, b);
    int restarts = -1;
    const pdf::SolveResult s = pdf::solve_by_continuation(k, st, u0, c.loading.lambda_bulk, bonds, restarts);
    CHECK(s.method == pdf::SolverMethod::adr);
    CHECK(s.cuts == c.solver.continuation_steps);
    CHECK(s.residual <= c.solver.tolerance);
  }

  SUBCASE("... also when the breaking deactivates other bonds (min_family_fraction 0.9)") {
    pdf::Config c9 = c;
    c9.peridynamics.min_family_fraction = 0.9;
    pdf::Model m9 = pdf::build_model(c9);
    pdf::solve_initial(m9);
    pdf::Model probe = m9;
    for (auto b : bonds) pdf::break_bond(probe, b);
    pdf::refresh_shapes(probe);
    int lost = 0;
    for (std::size_t e = 0; e < m9.bonds.size(); ++e) lost += m9.bs.active[e] && !probe.bs.active[e] && probe.bs.intact[e];
    CHECK(lost > 0);
    compare(m9);
  }
}
