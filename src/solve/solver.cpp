// The relaxation solvers (adr, damped_explicit), the recovery around every solver (density
// restarts, continuation) and the dispatch to newton and chord (src/solve/solver_tangent.cpp).
#include "pdfatigue/solve/solver.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>

#include <fmt/format.h>

#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/model/kernel.hpp"
#include "pdfatigue/model/reduce.hpp"
#include "solve/solver_detail.hpp"

namespace pdf {

using namespace solver_detail;

namespace solver_detail {
double force_scale(const Model& m, double reaction) {
  return std::max(reaction, 1e-6 * m.mat.mu * m.cfg.geometry.length);
}

std::string no_state_message(const Model& m, std::uint32_t b, int it, const char* method) {
  const std::uint32_t i = m.bonds.nbr[m.bonds.rev[b]];
  const Mat2 F = bond_deformation_gradient(m, b);
  return fmt::format("solver ({}) diverged at iteration {}: bond {} of point {} at ({:.4g}, {:.4g}) mm has "
                     "det F = {:.3g}, no plane-stress state", method, it, b, i, 1e3 * m.cloud.X[i].x(),
                     1e3 * m.cloud.X[i].y(), F.determinant());
}

Totals totals(Model& m, BlockSum<4>& sum) {
  const auto t = sum([&](std::size_t i, std::array<double, 4>& acc) {
    const Vec2 F = m.f[i] * m.cloud.volume[i];
    if (m.cloud.kind[i] == PointKind::free) acc[0] += F.squaredNorm();
    else if (m.cloud.kind[i] == PointKind::grip_top) {
      acc[1] += F.x();
      acc[2] += F.y();
    } else if (!std::isfinite(F.x() + F.y())) acc[0] += F.squaredNorm();
    if (!std::isfinite(m.u[i].x() + m.u[i].y())) acc[3] += 1.0;
  });
  Totals o;
  o.residual2 = t[0] + (t[3] > 0 ? NAN : 0.0);
  o.reaction_y = -t[2];
  o.reaction2 = t[1] * t[1] + t[2] * t[2];
  return o;
}

void RelaxationGuard::check(int it, double res, bool ramping) {
  if (!ramping) {
    best = std::min(best, res);
    if (res < 0.99 * stall_ref) {
      stall_ref = res;
      stall_it = it;
    }
    neutral = res > 2.0 * best && std::abs(res - last[1]) <= 1e-4 * res ? neutral + 1 : 0;
    last[1] = last[0];
    last[0] = res;
    if (neutral >= std::min(kNeutralIterations, opt.stall_iterations))
      throw SolverError(fmt::format(
          "solver stalled at iteration {}: the residual {:.3g}, {:.3g} times its best {:.3g}, has repeated "
          "every two iterations for {} iterations (a step at the stability limit oscillates without "
          "converging: try a larger solver.density_safety)",
          it - 1, res, res / best, best, neutral));
    if (it - stall_it >= opt.stall_iterations)
      throw SolverError(fmt::format(
          "solver stalled at iteration {}: the residual has not dropped by 1 % in {} iterations "
          "(solver.stall_iterations, at most {} in a failing step's solves; best {:.3g}; a step at the stability limit "
          "oscillates without converging: try a larger solver.density_safety; or "
          "solver.tolerance {:g} is below what round-off allows)",
          it - 1, opt.stall_iterations, kFailingStepStall, best, opt.tolerance));
  }
  if (res > opt.divergence_factor * best)
    throw SolverError(fmt::format(
        "solver diverged at iteration {}: residual {:.3g} is {:.3g} times its best value "
        "{:.3g} (limit solver.divergence_factor = {:g}; try a larger solver.density_safety)",
        it - 1, res, res / best, best, opt.divergence_factor));
  if (it > opt.max_iterations + ramp)
    throw SolverError(fmt::format(
        "solver did not converge in solver.max_iterations = {} iterations: residual {:.3g} > "
        "solver.tolerance {:g}", opt.max_iterations, res, opt.tolerance));
}
}  // namespace solver_detail

namespace {
// |dP/dF| bound at F: the largest column norm of the tangent (material.hpp), floored at mu;
// 4 mu where F has no plane-stress state. `z0`: the bond's last plane-stress unknown z.
double tangent_bound(const NeoHookean& mat, const Mat2& F, double z0) {
  const double J = F.determinant();
  const PlaneStressState st = solve_plane_stress(mat, J, F.squaredNorm(), z0);
  if (st.status != MaterialStatus::ok) return 4.0 * mat.mu;
  return std::max(pk1_tangent_bound(mat, Tensor2{F(0, 0), F(0, 1), F(1, 0), F(1, 1)}, J, st.z), mat.mu);
}

}  // namespace

std::vector<double> fictitious_density(Model& m, double safety) {
  const Bonds& B = m.bonds;
  const std::size_t nb = B.size(), n = m.points();
  std::vector<double> cs(nb, 0.0);  // C_b * S_b
#pragma omp parallel
  {
    std::array<Mat2, kMaxFamily> F;  // one owner's bonds: its family's bond vectors built once
#pragma omp for schedule(dynamic, 64)
    for (std::size_t i = 0; i < n; ++i) {
      point_deformation_gradients(m, i, F.data());
      for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e)
        if (m.bs.active[e]) cs[e] = tangent_bound(m.mat, F[e - B.offset[i]], m.bs.z[e]) * m.bs.stiff[e];
    }
  }
  std::vector<double> rho(n, 0.0);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    double s = 0.0;
    for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e)
      s += (cs[e] + cs[B.rev[e]]) * m.cloud.volume[B.nbr[e]];
    // The smallest positive value keeps isolated points (all bonds inactive) finite.
    rho[i] = safety * 0.5 * std::max(s, 1e-300);
  }
  return rho;
}

SolveResult evaluate_residual(Model& m) {
  BlockSum<4> sum(m.points());
  const ForceStatus fs = compute_forces(m);
  const Totals t = totals(m, sum);
  SolveResult r;
  r.reaction_force = t.reaction_y;
  r.residual = std::sqrt(t.residual2) / force_scale(m, std::sqrt(t.reaction2));
  if (!fs.ok) r.residual = NAN;
  return r;
}

namespace {
SolveResult relax(Model& m, const SolverConfig& opt, SolverMethod kind, double lambda, int ramp, int hand_off = 0,
                  bool* handed = nullptr);

// A failing step's solve (auto_adr) where auto plans chord for the sheet: adr from the last
// equilibrium gets past the large first moves that chord fails on, but crawls where the
// ligament left is soft (a factor of two in ~200 iterations); after `hand_off` iterations
// (solver.chord_after) chord takes over there with a fresh factorisation, and if chord fails,
// adr starts again from the state it handed over (at rest, with its guard's counts anew; a failed
// chord attempt's factorisation is counted in the result, not its iterations;
// docs/hard_steps.md, "Hard steps: chord after adr").
SolveResult adr_then_chord(Model& m, SolverState& st, const SolverConfig& opt, double lambda, int hand_off) {
  bool handed = false;
  SolveResult a = relax(m, opt, SolverMethod::adr, lambda, 0, hand_off, &handed);
  if (!handed) {
    a.energy = evaluated_strain_energy(m);
    return a;
  }
  const bool trace = std::getenv("PDF_TRACE") != nullptr;
  const std::vector<Vec2> u_handed = m.u;
  const std::uint64_t made = st.chord ? st.chord->made : 0;
  SolveResult r;
  try {
    // One fresh factorisation at adr's state (K0 of the state before the tear would only lag),
    // and no more: where chord does not converge on it, adr, which was converging, takes the
    // solve back (auto's early hand-over, solver_tangent.cpp, with no cost threshold).
    SolverConfig chord = opt;
    chord.method = SolverMethod::automatic;
    chord.hand_over_from_s = 0.0;
    if (st.chord) st.chord->stale = true;
    r = solve_chord(m, st, chord, lambda);
    r.method = SolverMethod::chord;
    if (trace) fmt::print(stderr, "  adr handed over to chord at iteration {}: converged\n", a.iterations);
  } catch (const SolverError& e) {
    if (trace) fmt::print(stderr, "  adr handed over to chord at iteration {}: {}\n", a.iterations, e.what());
    m.u = u_handed;
    for (auto& v : m.v) v.setZero();
    SolverConfig rest = opt;  // solver.max_iterations is the solve's, not each relaxation's
    rest.max_iterations = std::max(1, opt.max_iterations - a.iterations);
    r = relax(m, rest, SolverMethod::adr, lambda, 0);
    r.method = SolverMethod::adr;
    r.factorizations += static_cast<int>(st.chord ? st.chord->made - made : 0);  // chord's, which failed
  }
  r.iterations += a.iterations;
  r.kernel_s += a.kernel_s;
  r.bond_steps += a.bond_steps;
  r.wall_s += a.wall_s;
  r.energy = evaluated_strain_energy(m);  // both end on a force evaluation at their u
  return r;
}
}  // namespace

SolveResult solve_with_recovery(Model& m, SolverState& st, const std::vector<Vec2> u_eq, double lambda, int ramp,
                                int& restarts, int max_restarts, bool auto_adr, bool tear_repeated) {
  SolverConfig opt = st.options();
  // adr hands over to chord where auto plans chord and a fresh factorisation is cheap (not
  // where auto's own hand-over keeps failing chord solves from refactorising: 450 x 90 and up),
  // judged by the model's band, not by a factor in `st` (which a resume may not have yet).
  auto cheap_factor = [&] {
    const BandShape b = chord_band(m);
    const double n = static_cast<double>(b.n), w = static_cast<double>(b.band);
    return !factorization_too_dear(n, w, w, m, opt);
  };
  const int hand_off = auto_adr && ramp <= 0 && opt.chord_after > 0 && opt.method == SolverMethod::automatic &&
                               resolve_method(m, st, opt, ramp) == SolverMethod::chord && cheap_factor()
                           ? opt.chord_after
                           : 0;
  if (auto_adr && opt.method == SolverMethod::automatic) opt.method = SolverMethod::adr;
  if (auto_adr) opt.stall_iterations = std::min(opt.stall_iterations, kFailingStepStall);
  int fallback = 0;         // 1 once auto's chord failed and adr took over
  std::string chord_error;  // what chord said then
  std::uint32_t inverted = SolverError::kNoBond;  // the last bond an attempt found inverted
  // The bond the attempt before this one stopped at, its fictitious density and whether it was
  // auto's chord (tear_repeated).
  std::uint32_t previous = SolverError::kNoBond;
  double previous_density = 0.0;
  bool previous_chord = false;
  for (restarts = 0;; ++restarts) {
    const bool by_chord =
        tear_repeated && opt.method == SolverMethod::automatic && resolve_method(m, st, opt, ramp) == SolverMethod::chord;
    try {
      if (hand_off > 0 && opt.method == SolverMethod::adr) return adr_then_chord(m, st, opt, lambda, hand_off);
      return solve_equilibrium(m, st, opt, lambda, ramp);
    } catch (const SolverError& e) {
      if (std::getenv("PDF_TRACE")) fmt::print(stderr, "  recovery after restart {}: {}\n", restarts, e.what());
      if (tear_repeated && e.bond != SolverError::kNoBond && e.bond == previous &&
          (opt.density_safety > previous_density || previous_chord != by_chord))
        throw SolverError(fmt::format("{} (as in the attempt before it, {}: the bond tears)", e.what(),
                                      previous_chord != by_chord ? "by chord" : "with half the fictitious density"),
                          e.bond, e.bond);
      previous = e.bond;
      previous_density = opt.density_safety;
      previous_chord = by_chord;
      if (e.blamed() != SolverError::kNoBond) inverted = e.blamed();
      m.u = u_eq;
      for (auto& v : m.v) v.setZero();
      const SolverMethod kind = resolve_method(m, st, opt, ramp);
      if (kind == SolverMethod::chord && opt.method == SolverMethod::automatic) {
        opt.method = SolverMethod::adr;  // auto: this solve again by adr, from the same start
        fallback = 1;
        chord_error = e.what();
        continue;
      }
      if (uses_tangent(kind)) throw SolverError(e.what(), e.bond, inverted);  // no fictitious density to raise
      if (restarts - fallback == max_restarts)
        throw SolverError(fmt::format("{} (after {} restarts from the last equilibrium with up to "
                                      "{:g}x the fictitious density{})",
                                      e.what(), max_restarts, opt.density_safety / st.options().density_safety,
                                      fallback ? "; solver.method = auto had tried chord first: " + chord_error : ""),
                          e.bond, inverted);
      opt.density_safety *= 2.0;
    }
  }
}

SolveResult solve_by_continuation(Model& m, SolverState& st, std::vector<Vec2> u_eq, double lambda,
                                  const std::vector<std::uint32_t>& bonds, int& restarts) {
  const int cuts = st.options().continuation_steps;
  if (cuts <= 0) throw SolverError("solve_by_continuation: solver.continuation_steps = 0 (off)");
  if (bonds.empty()) throw SolverError("solve_by_continuation: no bonds to fade");
  SolveResult total;
  restarts = 0;
  m.u = u_eq;
  for (auto& v : m.v) v.setZero();
  // The bonds that breaking `bonds` deactivates (their family drops below min_family_fraction)
  // lose their force gradually as well.
  for (const std::uint32_t b : bonds) fade_bond(m, b, 1.0);
  refresh_shapes(m);
  const std::vector<std::uint8_t> before = m.bs.active;
  for (const std::uint32_t b : bonds) fade_bond(m, b, 0.0);
  refresh_shapes(m);
  std::vector<std::uint32_t> lost;
  for (std::uint32_t e = 0; e < m.bonds.size(); ++e)
    if (before[e] && !m.bs.active[e] && m.bs.intact[e]) lost.push_back(e);
  auto set_share = [&](double s) {
    for (const std::uint32_t b : bonds) fade_bond(m, b, s);
    for (const std::uint32_t e : lost) fade_force(m, e, s);
  };

  const double ds0 = 1.0 / cuts, ds_min = ds0 * st.options().continuation_min_cut;
  double s = 1.0, ds = ds0;
  auto give_up = [&] {  // leave the bonds broken and the shapes consistent
    set_share(0.0);
    refresh_shapes(m);
  };
  try {
    while (s > 0.0) {
      const double next = ds >= s - 1e-12 ? 0.0 : s - ds;
      set_share(next);
      try {
        int r = 0;
        const SolveResult part = solve_with_recovery(m, st, u_eq, lambda, 0, r, 1, true);
        restarts += r;
        total.iterations += part.iterations;
        total.kernel_s += part.kernel_s;
        total.bond_steps += part.bond_steps;
        total.factorizations += part.factorizations;
        total.method = part.method;
        total.wall_s += part.wall_s;
        total.residual = part.residual;
        total.reaction_force = part.reaction_force;
        total.energy = part.energy;
        ++total.cuts;
        u_eq = m.u;
        s = next;
      } catch (const SolverError& e) {
        ++restarts;
        set_share(s);  // back to the last equilibrium
        if (ds * 0.5 < ds_min)
          throw SolverError(fmt::format("{}; continuation (solver.continuation_steps = {}: {} bonds faded, {} "
                                        "bonds deactivated with them) found no equilibrium between bond share "
                                        "{:.4g} and {:.4g}", e.what(), cuts, bonds.size(), lost.size(), s, next),
                            e.bond, e.inverted);
        ds *= 0.5;
      }
    }
  } catch (...) {
    give_up();
    throw;
  }
  return total;
}

SolveResult solve_initial(Model& m, SolverState& st, int* restarts) {
  const int ramp = m.cfg.loading.ramp_iterations;
  apply_grips(m, ramp > 0 ? 1.0 : m.cfg.loading.lambda_bulk, true);
  int r = 0;
  const SolveResult s = solve_with_recovery(m, st, m.u, m.cfg.loading.lambda_bulk, ramp, r);
  if (restarts) *restarts = r;
  return s;
}

SolveResult solve_equilibrium(Model& m, const SolverConfig& opt, double lambda, int ramp) {
  SolverState st(m.cfg.solver);
  return solve_equilibrium(m, st, opt, lambda, ramp);
}
SolveResult solve_initial(Model& m, int* restarts) {
  SolverState st(m.cfg.solver);
  return solve_initial(m, st, restarts);
}
SolveResult solve_with_recovery(Model& m, std::vector<Vec2> u_eq, double lambda, int ramp, int& restarts,
                                int max_restarts, bool auto_adr) {
  SolverState st(m.cfg.solver);
  return solve_with_recovery(m, st, std::move(u_eq), lambda, ramp, restarts, max_restarts, auto_adr);
}

SolverMethod resolve_method(const Model& m, SolverState& st, const SolverConfig& opt, int ramp) {
  if (opt.method != SolverMethod::automatic) return opt.method;
  if (ramp > 0) return SolverMethod::adr;
  if (st.auto_choice == SolverMethod::automatic) {
    const AutoCost a = auto_cost(m, opt);
    st.auto_choice = a.choice;
  }
  return st.auto_choice;
}

namespace {
// The grip stretch the model starts at, read back from a top grip point.
double grip_stretch(const Model& m, double fallback) {
  for (std::size_t i = 0; i < m.points(); ++i)
    if (m.cloud.kind[i] == PointKind::grip_top) return 1.0 + m.u[i].y() / (m.cloud.X[i].y() - 0.5 * m.cfg.geometry.height);
  return fallback;
}

// PDF_TRACE's line for iteration `it`: residual, reaction, damping and the worst free point.
void trace_relaxation(const Model& m, int it, double res, const Totals& t, double c, const std::vector<double>& rho) {
  std::size_t worst = 0;
  double fw = -1.0;
  for (std::size_t i = 0; i < m.points(); ++i)
    if (m.is_free(i) && m.f[i].squaredNorm() > fw) fw = m.f[worst = i].squaredNorm();
  const double scale = force_scale(m, std::sqrt(t.reaction2));
  fmt::print(stderr, "  iteration {:7d}  residual {:.3e}  reaction {:.5g} N/m  c {:.3e}  worst point {} at ({:.3f}, {:.3f}) mm |f| {:.3e} rho {:.3e}\n",
             it, res, t.reaction_y, c, worst, 1e3 * m.cloud.X[worst].x(), 1e3 * m.cloud.X[worst].y(),
             m.f[worst].norm() * m.cloud.volume[worst] / scale, rho[worst]);
}

// ADR's damping (Kilic and Madenci 2010): 2 sqrt of the Rayleigh quotient of the diagonal local
// stiffness -(f - f_prev) / (rho v) over this solve's displacement change, capped at 1.99.
double adr_damping(const Model& m, const std::vector<Vec2>& f_prev, const std::vector<Vec2>& u_start,
                   const std::vector<double>& rho, BlockSum<2>& rq) {
  const auto q = rq([&](std::size_t i, std::array<double, 2>& acc) {
    if (!m.is_free(i)) return;
    for (int d = 0; d < 2; ++d) {
      const double vi = m.v[i][d];
      if (vi == 0.0) continue;
      const double k = -(m.f[i][d] - f_prev[i][d]) / (rho[i] * vi);
      const double du = m.u[i][d] - u_start[i][d];
      acc[0] += du * k * du;
      acc[1] += du * du;
    }
  });
  return (q[0] > 0.0 && q[1] > 0.0) ? std::min(2.0 * std::sqrt(q[0] / q[1]), 1.99) : 0.0;
}

// The central-difference update of solver.hpp on free points (from rest when `first`).
void relaxation_step(Model& m, const std::vector<double>& rho, bool adr, double c_adr, double c_fixed, bool first,
                     std::vector<Vec2>& f_prev) {
  const std::size_t n = m.points();
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (!m.is_free(i)) continue;
    const Vec2 a = m.f[i] / rho[i];
    if (first) {
      m.v[i] = 0.5 * a;  // v^{1/2} from rest
    } else {
      const double c = adr ? c_adr : c_fixed / rho[i];
      m.v[i] = ((2.0 - c) * m.v[i] + 2.0 * a) / (2.0 + c);
    }
    m.u[i] += m.v[i];
    f_prev[i] = m.f[i];
  }
}

// adr and damped_explicit (solver.hpp).
SolveResult relax(Model& m, const SolverConfig& opt, SolverMethod kind, double lambda, int ramp, int hand_off,
                  bool* handed) {
  const auto t0 = Clock::now();
  const double lambda0 = grip_stretch(m, lambda);
  if (ramp <= 0) apply_grips(m, lambda, false);
  refresh_shapes(m);
  const std::size_t n = m.points();
  const std::vector<double> rho = fictitious_density(m, opt.density_safety);
  const bool adr = kind == SolverMethod::adr;
  const double c_fixed = opt.damping_factor * m.mat.mu / (m.cloud.dx * m.cloud.dx);
  std::vector<Vec2> f_prev(n, Vec2::Zero());
  const std::vector<Vec2> u_start = m.u;  // ADR's Rayleigh quotient uses the change in this solve
  BlockSum<4> sum(n);
  BlockSum<2> rq(n);
  std::size_t active = 0;
  for (auto a : m.bs.active) active += a;

  SolveResult r;
  r.method = kind;
  auto forces = [&](int it) {
    const auto tk = Clock::now();
    const ForceStatus fs = compute_forces(m);
    r.kernel_s += seconds_since(tk);
    r.bond_steps += active;
    if (!fs.ok)
      throw SolverError(no_state_message(m, fs.bad_bond, it, method_name(kind)) +
                        " (try a larger solver.density_safety)", fs.bad_bond);
  };

  forces(0);
  const char* trace_env = std::getenv("PDF_TRACE");
  const int trace = trace_env ? std::max(1, std::atoi(trace_env)) : 0;
  RelaxationGuard guard(opt, ramp);
  double c_adr = 0.0;
  for (int it = 1;; ++it) {
    const Totals t = totals(m, sum);
    const double res = std::sqrt(t.residual2) / force_scale(m, std::sqrt(t.reaction2));
    r.iterations = it - 1;
    r.residual = res;
    r.reaction_force = t.reaction_y;
    if (!std::isfinite(res))
      throw SolverError(fmt::format("solver diverged at iteration {}: NaN or Inf in the state", it - 1));
    if (trace && (it - 1) % trace == 0) trace_relaxation(m, it - 1, res, t, c_adr, rho);
    const bool ramping = it <= ramp;
    if (ramping) apply_grips(m, lambda0 + (lambda - lambda0) * it / ramp, false);
    else if (res <= opt.tolerance) break;
    guard.check(it, res, ramping);
    if (hand_off > 0 && !ramping && it - 1 >= hand_off) {
      *handed = true;
      break;
    }
    if (adr && it > 1) c_adr = adr_damping(m, f_prev, u_start, rho, rq);
    relaxation_step(m, rho, adr, c_adr, c_fixed, it == 1, f_prev);
    forces(it);
  }
  // Leave the model at rest at equilibrium.
  for (auto& x : m.v) x.setZero();
  r.wall_s = seconds_since(t0);
  return r;
}
}  // namespace

SolveResult solve_equilibrium(Model& m, SolverState& st, const SolverConfig& opt, double lambda, int ramp) {
  const SolverMethod kind = resolve_method(m, st, opt, ramp);
  SolveResult r = !uses_tangent(kind)              ? relax(m, opt, kind, lambda, ramp)
                  : kind == SolverMethod::newton ? solve_newton(m, opt, lambda)
                                                 : solve_chord(m, st, opt, lambda);
  r.method = kind;
  r.energy = evaluated_strain_energy(m);  // every method ends on a force evaluation at its u
  return r;
}

}  // namespace pdf
