// The tangent-based solvers, newton and chord (solver.hpp): the assembled stiffness
// (tangent.hpp); for newton Eigen's sparse LU, for chord a band LU (band_lu.hpp) kept between
// solves.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <memory>


#include <fmt/format.h>

#include <Eigen/QR>
#include <Eigen/SparseLU>

#include "pdfatigue/solve/band_lu.hpp"
#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/model/kernel.hpp"
#include "pdfatigue/solve/solver.hpp"
#include "pdfatigue/solve/tangent.hpp"
#include "solve/chord_patch.hpp"
#include "solve/solver_detail.hpp"

namespace pdf {

using namespace solver_detail;

namespace {
// The force evaluation of the tangent solvers (newton, chord): forces at m.u, the relative
// residual (NaN, with the smallest bad bond in `bad`, when a bond has no plane-stress state),
// the reaction into r, and the kernel's time and bond count added to r. Constructing it starts
// a solve: the grips go to `lambda` and the shapes are refreshed, then the active bonds counted.
struct TangentEvaluation {
  TangentEvaluation(Model& model, SolveResult& result, double lambda)
      : m(model), r(result), sum((apply_grips(model, lambda, false), refresh_shapes(model), model.points())) {
    for (auto a : m.bs.active) active += a;
  }
  double operator()() {
    const auto tk = Clock::now();
    return finish(compute_forces(m), tk, active);
  }
  // The solve's first evaluation: only where bonds changed since the last one, if u is still
  // that evaluation's (compute_forces_since).
  double start() {
    const auto tk = Clock::now();
    std::size_t steps = 0;
    const ForceStatus fs = compute_forces_since(m, &steps);
    return finish(fs, tk, steps);
  }
  // The same after u changed on part of the sheet (compute_forces_of).
  double local(const std::vector<std::uint32_t>& owners, const std::vector<std::uint32_t>& rows) {
    const auto tk = Clock::now();
    const ForceStatus fs = compute_forces_of(m, owners, rows);
    std::size_t steps = 0;
    for (auto i : owners)
      for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e) steps += m.bs.active[e];
    return finish(fs, tk, steps);
  }
  // An evaluation begun at tk over `steps` bonds: its cost into r, then the residual (NaN and
  // `bad` when a bond had no plane-stress state).
  double finish(const ForceStatus& fs, Clock::time_point tk, std::size_t steps) {
    r.kernel_s += seconds_since(tk);
    r.bond_steps += steps;
    if (!fs.ok) {
      bad = fs.bad_bond;
      return NAN;
    }
    return relative_residual();
  }
  double relative_residual() {
    const Totals t = totals(m, sum);
    r.reaction_force = t.reaction_y;
    return std::sqrt(t.residual2) / force_scale(m, std::sqrt(t.reaction2));
  }
  Model& m;
  SolveResult& r;
  BlockSum<4> sum;
  std::size_t active = 0;
  std::uint32_t bad = 0;
};

}  // namespace

namespace solver_detail {
// Newton's method on f(u) = 0 with the assembled stiffness K = -df/du (tangent.hpp) and
// Eigen's sparse LU (COLAMD ordering); each step du = K^-1 f is halved until the residual
// drops (up to 10 times). At most min(max_iterations, 100) steps. PDF_TRACE prints the
// residual per step and the time split (assembly, factorisation, solve, kernel).
SolveResult solve_newton(Model& m, const SolverConfig& opt, double lambda) {
  const auto t0 = Clock::now();
  SolveResult r;
  TangentEvaluation evaluate(m, r, lambda);
  const std::size_t n = m.points();
  const char* trace_env = std::getenv("PDF_TRACE");
  std::uint32_t& bad = evaluate.bad;
  double res = evaluate();
  if (!std::isfinite(res)) throw SolverError(no_state_message(m, bad, 0, "newton"), bad);
  Stiffness S(m);
  Eigen::SparseLU<Eigen::SparseMatrix<double>, Eigen::COLAMDOrdering<int>> lu;
  bool analysed = false;
  Eigen::VectorXd rhs(S.size()), du;
  std::vector<Vec2> u0;
  double t_asm = 0, t_fact = 0, t_solve = 0;
  for (int it = 0;; ++it) {
    r.iterations = it;
    r.residual = res;
    if (trace_env) fmt::print(stderr, "  newton {:3d}  residual {:.3e}\n", it, res);
    if (res <= opt.tolerance) break;
    if (it >= std::min(opt.max_iterations, 100))
      throw SolverError(fmt::format("solver (newton) did not converge in {} steps: residual {:.3g} > "
                                    "solver.tolerance {:g}", it, res, opt.tolerance));
    auto ta = Clock::now();
    if (!S.assemble(m, &bad)) throw SolverError(no_state_message(m, bad, it, "newton"), bad);
    t_asm += seconds_since(ta);
    ta = Clock::now();
    if (!analysed) {
      lu.analyzePattern(S.matrix());
      analysed = true;
    }
    lu.factorize(S.matrix());
    if (lu.info() != Eigen::Success)
      throw SolverError(fmt::format("solver (newton): the stiffness matrix is singular at step {} ({})", it,
                                    lu.lastErrorMessage()));
    ++r.factorizations;
    t_fact += seconds_since(ta);
    for (std::size_t i = 0; i < n; ++i)
      if (S.dof(i) >= 0) rhs.segment<2>(S.dof(i)) = m.f[i];
    ta = Clock::now();
    du = lu.solve(rhs);
    t_solve += seconds_since(ta);
    u0 = m.u;
    double alpha = 1.0, res_new = NAN;
    for (int half = 0; half <= 10; ++half, alpha *= 0.5) {
      for (std::size_t i = 0; i < n; ++i)
        if (S.dof(i) >= 0) m.u[i] = u0[i] + alpha * du.segment<2>(S.dof(i));
      res_new = evaluate();
      if (std::isfinite(res_new) && res_new < res) break;
    }
    if (!(std::isfinite(res_new) && res_new < res)) {
      m.u = u0;
      evaluate();
      throw SolverError(fmt::format("solver (newton) stopped at iteration {}: no step along the Newton "
                                    "direction (down to 1/1024 of it) lowers the residual {:.3g}{}", it, res,
                                    std::isfinite(res_new) ? "" : " (the last trial had a bond without a plane-stress state)"));
    }
    res = res_new;
  }
  if (trace_env)
    fmt::print(stderr, "  newton: {} dofs, {} non-zeros, assemble {:.3f} s, factorize {:.3f} s, solve {:.3f} s, kernel {:.3f} s\n",
               S.size(), S.nonzeros(), t_asm, t_fact, t_solve, r.kernel_s);
  for (auto& x : m.v) x.setZero();
  r.wall_s = seconds_since(t0);
  return r;
}
}  // namespace solver_detail

std::vector<int> solver_detail::band_order(const Model& m, const Stiffness& S) {
  const std::vector<int> rank = band_ranks(m);
  std::vector<int> order(S.size());
  for (std::size_t i = 0; i < m.points(); ++i)
    if (S.dof(i) >= 0) {
      order[S.dof(i)] = 2 * rank[i];
      order[S.dof(i) + 1] = 2 * rank[i] + 1;
    }
  return order;
}

void solver_detail::factorize_chord(ChordFactor& C, const Model& m, int it, bool trace) {
  ++C.made;
  C.stale = true;
  C.carryable = false;
  std::uint32_t bad = 0;
  const auto ta = Clock::now();
  if (!C.S.assemble(m, &bad, false)) throw SolverError(no_state_message(m, bad, it, "chord"), bad);
  const double t_asm = seconds_since(ta);
  if (!C.analysed) {
    C.lu.analyse(C.S.rows(), band_order(m, C.S));
    C.analysed = true;
  }
  if (!C.lu.factorize(C.S.rows()))
    throw SolverError(fmt::format("solver (chord): the stiffness matrix is singular at iteration {} (no "
                                  "pivot at unknown {} of the band LU)", it, C.lu.pivot_row()));
  if (trace)
    fmt::print(stderr, "  chord: factorised K ({} non-zeros) at iteration {}: bands {} + {}, {:.0f} MB, assembly {:.3f} s\n",
               C.S.nonzeros(), it, C.lu.lower(), C.lu.upper(), C.lu.bytes() / 1e6, t_asm);
  C.stale = false;
  C.origin.solves = C.origin.iterations = C.origin.best = C.origin.first = 0;
  C.origin.du.clear();
  C.origin.dg.clear();
  C.last_intact = m.bs.intact;
  if (m.fading.empty()) {
    C.origin.u = m.u;
    C.origin.z = m.bs.z;
    C.origin.intact = m.bs.intact;
    C.carryable = true;
  }
}


namespace {
// What a factorisation costs in chord iterations (a force evaluation and a triangular solve),
// from the operation counts with per-operation costs measured on a 2-vCPU machine (the
// constants below; docs/decisions.md gives the measurement). Computed from sizes only, so the
// refactorisation rule, and with it the results, do not depend on timings or threads.
double factor_cost_in_iterations(const BandLU& lu, std::size_t active_bonds) {
  const double n = lu.size(), p = lu.lower(), q = lu.upper();
  return factorization_seconds(n, p, q) / chord_iteration_seconds(n, p, q, static_cast<double>(active_bonds));
}

constexpr int kRefactorAfter = 8;     // more iterations on one factor: refactorise for the next solve
constexpr int kPatience = 12;         // iterations without halving the residual: a fresh factor
constexpr int kMaxFreshFactors = 3;   // fresh factorisations within one solve before giving up
constexpr int kMaxChordIterations = 500;

// The chord iteration's vector work (gathers, differences, the history's copies) is split
// between the threads from this many dofs on (the paper's grid has 10,800; 600 x 120 151,000):
// element by element, so the same bits on any number of threads.
constexpr Eigen::Index kParallelDofs = 65536;

// d = a + s b (s = 0: d = a, b unread), element by element.
void axpby(double* d, const double* a, double s, const double* b, Eigen::Index n) {
  if (s == 0.0) {
#pragma omp parallel for schedule(static) if (n >= kParallelDofs)
    for (Eigen::Index i = 0; i < n; ++i) d[i] = a[i];
    return;
  }
#pragma omp parallel for schedule(static) if (n >= kParallelDofs)
  for (Eigen::Index i = 0; i < n; ++i) d[i] = a[i] + s * b[i];
}
void axpby(Eigen::VectorXd& dst, const double* a, double s, const double* b, Eigen::Index n) {
  dst.resize(n);
  axpby(dst.data(), a, s, b, n);
}
}  // namespace

namespace solver_detail {

// chord: modified Newton with Anderson acceleration. One band LU factorisation of K0 = K(u0) (the
// tangent of newton, at an earlier state u0) preconditions the fixed-point map
//   u <- u + g(u),   g(u) = K0^-1 f(u),
// whose error contracts by rho(I - K0^-1 K(u)); Anderson mixing (type II) over the last
// kAndersonDepth iterates, u+ = u + g - (dU + dG) gamma with gamma = argmin |g - dG gamma|,
// takes care of what K0 misses (the bonds broken since u0, the nonlinearity). A step that turns
// a bond inside out or more than doubles the residual is halved, up to 10 times.
// K0 outlives the solve (in the SolverState). It is rebuilt at the current state when there is
// none or it is stale: after a solve that took more than kRefactorAfter iterations on it (and
// more than a quarter of factor_cost_in_iterations: on large grids the cost rule decides), once
// the solves on it have taken a factorisation's worth of iterations more than the fewest any of
// them took (with the tip patch: more than the mean of the first kFirstSolves) (excess_iterations,
// factor_cost_in_iterations), after a failed solve (under auto where a factorisation costs more
// than kHardAdrResolves adr re-solves: after two, count_failure), or when it was made while bonds
// fade (a continuation cut); a checkpoint carries it (carry_chord_factor). Within a solve it is rebuilt (at
// the best state so far, with a new history) when the residual is NaN or tenfold above its best
// value after the halvings, or has not halved in kPatience iterations (with the tip patch the
// first such failure drops the patch and starts again on K0 alone); the kMaxFreshFactors-th
// such failure (under auto, where a factorisation costs more than kHardAdrResolves adr re-solves,
// the first, with no fresh factorisation: adr takes the solve over), or kMaxChordIterations (or solver.max_iterations), ends the solve with a
// SolverError. Fixed rules: divergence_factor and stall_iterations do not apply. An iteration
// is one force evaluation and one triangular solve, plus one evaluation per halving.
namespace {
// One chord solve (solve_chord) as named steps over its iterates.
class ChordSolve {
 public:
  ChordSolve(Model& m, SolverState& st, const SolverConfig& opt, double lambda)
      : m_(m), opt_(opt), evaluate_(m, r_, lambda), trace_(std::getenv("PDF_TRACE") != nullptr),
        C_(factor_of(st, m)), nd_(C_.S.size()) {}

  // Under auto, where a factorisation costs more than a hard re-solve by adr (kHardAdrResolves
  // normal ones; 450 x 90 and up on the paper's sheet), a solve that fails hands over to adr at
  // once, without a fresh factorisation, and K0 stays for the next solve: the failure counts
  // half a factorisation's worth of iterations towards the refactorisation rule
  // (count_failure), so a second one refactorises.
  void hand_over_early(bool automatic) {
    if (automatic && C_.lu.size() > 0 && factorization_too_dear(C_.lu.size(), C_.lu.lower(), C_.lu.upper(), m_, opt_))
      max_fresh_ = 0;
  }
  // The iterations K0's age has cost: beyond the fewest any solve on it took; with the tip patch
  // beyond the mean of its first kFirstSolves solves (the patch takes the tip, so a solve's
  // iterations vary with the bonds broken, 1 to ~10, more than with the factor's age: the fewest
  // would make every factor look old).
  double excess_iterations(const ChordOrigin& o) const {
    if (!patch_pays()) return static_cast<double>(o.iterations - o.solves * o.best);
    const double beyond = static_cast<double>(std::max<std::int64_t>(0, o.solves - kFirstSolves));
    return static_cast<double>(o.iterations - o.first) - beyond * static_cast<double>(o.first) / kFirstSolves;
  }

  void count_failure() {
    ChordOrigin& o = C_.origin;
    if (max_fresh_ > 0 || !C_.carryable || r_.factorizations > 0 || o.solves == 0) {
      C_.stale = true;  // a factor that failed this solve is not trusted with the next
      return;
    }
    const double F = factor_cost_in_iterations(C_.lu, evaluate_.active);
    o.iterations += static_cast<std::int64_t>(std::ceil(0.5 * F));  // excess only: not a solve, nor a first one
    if (excess_iterations(o) >= F) C_.stale = true;
  }

  // The patch (chord_patch.hpp) where a chord iteration is modelled to cost at least
  // solver.chord_patch_from_s (the paper's 150 x 30 and up): below, building it costs more than
  // the iterations it saves (docs/decisions.md, "The patch relaxed on its own first"). By all
  // bonds, as auto_cost counts, so the choice does not change within a factor's life as bonds break.
  bool patch_pays() const {
    if (opt_.chord_patch_hops <= 0 || C_.lu.size() == 0) return false;
    const double n = C_.lu.size(), p = C_.lu.lower(), q = C_.lu.upper();
    return chord_iteration_seconds(n, p, q, static_cast<double>(m_.bonds.size())) >= opt_.chord_patch_from_s;
  }

  SolveResult solve() {
    const auto t0 = Clock::now();
    res_ = evaluate_.start();
    if (!std::isfinite(res_)) throw SolverError(no_state_message(m_, evaluate_.bad, 0, "chord"), evaluate_.bad);
    if (C_.stale && res_ > opt_.tolerance) factorize(0);
    hand_over_early(opt_.method == SolverMethod::automatic);
    if (!C_.stale && r_.factorizations == 0 && C_.carryable && patch_pays()) {
      const auto tp = Clock::now();
      patch_.build(m_, C_.S, C_.last_intact, C_.origin.intact, opt_.chord_patch_hops);
      t_patch_ += seconds_since(tp);
    }
    start_history();
    relax_patch();
    try {
      iterate();
    } catch (...) {
      count_failure();
      throw;
    }
    keep_history_and_rule();
    if (trace_)
      fmt::print(stderr, "  chord: {} iterations, {} factorisations ({:.3f} s), triangular solves {:.3f} s, kernel {:.3f} s, patch {} points {:.3f} s, {} local steps\n",
                 r_.iterations, r_.factorizations, t_fact_, t_solve_, r_.kernel_s, patch_.points(), t_patch_, r_.local_steps);
    for (auto& x : m_.v) x.setZero();
    r_.factor_bytes = C_.lu.bytes();
    r_.wall_s = seconds_since(t0);
    return r_;
  }

 private:
  static ChordFactor& factor_of(SolverState& st, const Model& m) {
    if (!st.chord) st.chord = std::make_shared<ChordFactor>(m);
    return *st.chord;
  }

  void factorize(int it) {
    const auto tf = Clock::now();
    factorize_chord(C_, m_, it, trace_);
    ++r_.factorizations;
    t_fact_ += seconds_since(tf);
  }
  void gather(const std::vector<Vec2>& a, Eigen::VectorXd& x) const {
    const auto n = static_cast<std::int64_t>(m_.points());
#pragma omp parallel for schedule(static) if (nd_ >= kParallelDofs)
    for (std::int64_t i = 0; i < n; ++i)
      if (C_.S.dof(i) >= 0) x.segment<2>(C_.S.dof(i)) = a[i];
  }
  void scatter(const Eigen::VectorXd& x) {
    const auto n = static_cast<std::int64_t>(m_.points());
#pragma omp parallel for schedule(static) if (nd_ >= kParallelDofs)
    for (std::int64_t i = 0; i < n; ++i)
      if (C_.S.dof(i) >= 0) m_.u[i] = x.segment<2>(C_.S.dof(i));
  }
  // x = y, element by element (split between the threads on large sheets).
  void copy(Eigen::VectorXd& x, const Eigen::VectorXd& y) const { axpby(x, y.data(), 0.0, nullptr, y.size()); }

  // The last kAndersonDepth differences of u and g; on a kept factor, the history of the solves
  // before this one: the crack-opening directions they found recur, and the mixing reuses them.
  void start_history() {
    for (std::size_t j = 0; j < C_.origin.du.size(); ++j) {
      axpby(dU_.emplace_back(), C_.origin.du[j].data(), 0.0, nullptr, nd_);
      axpby(dG_.emplace_back(), C_.origin.dg[j].data(), 0.0, nullptr, nd_);
    }
    u_.resize(nd_);
    gather(m_.u, u_);
    u_best_ = u_start_ = u_;
    best_ = gain_ref_ = res_;
    carried_ = dU_.size();
  }

  // Before the first global iteration, the patch relaxed on its own with the rest held
  // (ChordPatch::local_step), solver.chord_local_steps times, each followed by the forces of
  // the points it can reach; a step that does not lower the residual (or has a bond without a
  // plane-stress state) is undone and ends them. The solve then starts from there.
  void relax_patch() {
    if (patch_.empty() || opt_.chord_local_steps <= 0 || res_ <= opt_.tolerance) return;
    Eigen::VectorXd f(nd_);
    for (int j = 0; j < opt_.chord_local_steps; ++j) {
      gather(m_.f, f);
      Eigen::VectorXd u = u_;
      patch_.local_step(f, u);
      scatter(u);
      const double res = evaluate_.local(patch_.rows(), patch_.rows());
      if (trace_) fmt::print(stderr, "  chord local step {}: residual {:.3e} -> {:.3e}\n", j, res_, res);
      if (!(std::isfinite(res) && res < res_)) {
        scatter(u_);
        res_ = evaluate_.local(patch_.rows(), patch_.rows());
        break;
      }
      u_ = u;
      res_ = res;
      ++r_.local_steps;
      if (res_ <= opt_.tolerance) break;
    }
    u_best_ = u_start_ = u_;
    best_ = gain_ref_ = res_;
  }

  // The patched map failed: from the solve's start again with K0 alone and the carried history,
  // as a solve without a patch (the iterations so far still count for the refactorisation rule).
  void drop_patch() {
    patch_.clear();
    dU_.resize(carried_);
    dG_.resize(carried_);
    for (std::size_t j = 0; j < carried_; ++j) {
      dU_[j] = Eigen::Map<const Eigen::VectorXd>(C_.origin.du[j].data(), nd_);
      dG_[j] = Eigen::Map<const Eigen::VectorXd>(C_.origin.dg[j].data(), nd_);
    }
    u_prev_.resize(0);
    u_ = u_best_ = u_start_;
    scatter(u_);
    res_ = evaluate_();
    best_ = gain_ref_ = res_;
    since_gain_ = 0;
  }

  void iterate() {
    const int cap = std::min(opt_.max_iterations, kMaxChordIterations);
    Eigen::VectorXd f(nd_);
    for (int it = 0;; ++it) {
      r_.iterations = it;
      r_.residual = res_;
      if (trace_) fmt::print(stderr, "  chord {:3d}  residual {:.3e}\n", it, res_);
      if (res_ <= opt_.tolerance) return;
      if (it >= cap)
        throw SolverError(fmt::format("solver (chord) did not converge in {} iterations: residual {:.3g} > "
                                      "solver.tolerance {:g}", it, res_, opt_.tolerance));
      gather(m_.f, f);
      const auto ts = Clock::now();
      g_ = patch_.apply(C_.lu, f);
      t_solve_ += seconds_since(ts);
      step_with_backtracking(anderson_step());
      ++since_;
      track_progress();
      if (!std::isfinite(res_) || res_ > 10.0 * best_ || (since_gain_ >= kPatience && res_ > opt_.tolerance))
        restart_with_fresh_factor(it);
    }
  }

  // u + g, mixed with the history (Anderson type II): minus (dU + dG) gamma, gamma = argmin |g - dG gamma|.
  Eigen::VectorXd anderson_step() {
    Eigen::VectorXd u_new;
    axpby(u_new, u_.data(), 1.0, g_.data(), nd_);
    if (u_prev_.size() == 0) return u_new;
    axpby(dU_.emplace_back(), u_.data(), -1.0, u_prev_.data(), nd_);
    axpby(dG_.emplace_back(), g_.data(), -1.0, g_prev_.data(), nd_);
    if (static_cast<int>(dU_.size()) > kAndersonDepth) {
      dU_.erase(dU_.begin());
      dG_.erase(dG_.begin());
    }
    const int k = static_cast<int>(dG_.size());
    Eigen::MatrixXd Gm(nd_, k), Um(nd_, k);
    for (int j = 0; j < k; ++j) {
      axpby(Gm.col(j).data(), dG_[j].data(), 0.0, nullptr, nd_);
      axpby(Um.col(j).data(), dU_[j].data(), 0.0, nullptr, nd_);
    }
    const Eigen::VectorXd gamma = Gm.colPivHouseholderQr().solve(g_);
    u_new -= (Um + Gm) * gamma;
    return u_new;
  }

  // A step that turns a bond inside out or more than doubles the residual is halved (up to 10
  // times) towards the current iterate. The history keeps the iterates actually taken, which
  // is all Anderson mixing needs.
  void step_with_backtracking(const Eigen::VectorXd& u_new) {
    copy(u_prev_, u_);
    copy(g_prev_, g_);
    const double res_now = res_;
    copy(u_, u_new);
    scatter(u_);
    res_ = evaluate_();
    for (int half = 0; half < 10 && !(std::isfinite(res_) && res_ <= 2.0 * res_now); ++half) {
      u_ = u_prev_ + 0.5 * (u_ - u_prev_);
      scatter(u_);
      res_ = evaluate_();
    }
  }

  void track_progress() {
    if (std::isfinite(res_) && res_ < best_) {
      best_ = res_;
      u_best_ = u_;
    }
    if (std::isfinite(res_) && res_ < 0.5 * gain_ref_) {
      gain_ref_ = res_;
      since_gain_ = 0;
    } else {
      ++since_gain_;
    }
  }

  // Back to the best iterate with a fresh factor there and a new history; the
  // kMaxFreshFactors-th time ends the solve.
  void restart_with_fresh_factor(int it) {
    if (!patch_.empty() && max_fresh_ > 0) return drop_patch();
    if (fresh_ == max_fresh_)
      throw SolverError(fmt::format(
          "solver (chord) did not converge at iteration {}: residual {:.3g} (best {:.3g}) after {} fresh "
          "factorisations of the stiffness{}", it + 1, res_, best_, fresh_,
          std::isfinite(res_) ? "" : " (the last trial had a bond without a plane-stress state)"));
    u_ = u_best_;
    scatter(u_);
    res_ = evaluate_();
    factorize(it + 1);
    patch_.clear();
    ++fresh_;
    since_ = since_gain_ = 0;
    gain_ref_ = res_;
    dU_.clear();
    dG_.clear();
    u_prev_.resize(0);
  }

  // The history goes with the factor to the next solve. A factor lags the crack more with every
  // bond broken since it was made: the next solve starts with a new one when this one needed
  // more than kRefactorAfter iterations, or when the iterations its solves took beyond the
  // fewest any of them took (with the tip patch: beyond the mean of the first kFirstSolves) add
  // up to what a factorisation costs (excess_iterations, factor_cost_in_iterations): past that,
  // refactorising is cheaper. A factor of a state with fading bonds (a continuation
  // cut) is not kept beyond its solve: it is of a transitional sheet, and a checkpoint could
  // not carry it.
  void keep_history_and_rule() {
    C_.last_intact = m_.bs.intact;
    ChordOrigin& o = C_.origin;
    o.du.resize(dU_.size());
    o.dg.resize(dG_.size());
    for (std::size_t j = 0; j < dU_.size(); ++j) {
      o.du[j].resize(static_cast<std::size_t>(nd_));
      o.dg[j].resize(static_cast<std::size_t>(nd_));
      axpby(o.du[j].data(), dU_[j].data(), 0.0, nullptr, nd_);
      axpby(o.dg[j].data(), dG_[j].data(), 0.0, nullptr, nd_);
    }
    if (r_.factorizations == 0) {
      o.best = o.solves == 0 ? since_ : std::min<std::int64_t>(o.best, since_);
      if (o.solves < kFirstSolves) o.first += since_;
      ++o.solves;
      o.iterations += since_;
      if (excess_iterations(o) >= factor_cost_in_iterations(C_.lu, evaluate_.active)) C_.stale = true;
    }
    // A solve of more than kRefactorAfter iterations refactorises for the next, unless a
    // factorisation costs more than four times those (large grids: the cost rule decides there).
    if (since_ > kRefactorAfter && since_ > 0.25 * factor_cost_in_iterations(C_.lu, evaluate_.active)) C_.stale = true;
    if (!C_.carryable) C_.stale = true;
  }

  Model& m_;
  const SolverConfig& opt_;
  SolveResult r_;
  TangentEvaluation evaluate_;
  const bool trace_;
  ChordFactor& C_;
  const int nd_;
  double t_fact_ = 0.0, t_solve_ = 0.0, t_patch_ = 0.0;
  ChordPatch patch_;
  std::vector<Eigen::VectorXd> dU_, dG_;
  Eigen::VectorXd u_, g_, u_prev_, g_prev_, u_best_, u_start_;
  std::size_t carried_ = 0;  // the history pairs carried from the solves before
  double res_ = 0.0, best_ = 0.0;
  double gain_ref_ = 0.0;  // the residual at the last halving of it (or the last factorisation)
  int since_ = 0, since_gain_ = 0, fresh_ = 0, max_fresh_ = kMaxFreshFactors;
};
}  // namespace

SolveResult solve_chord(Model& m, SolverState& st, const SolverConfig& opt, double lambda) {
  return ChordSolve(m, st, opt, lambda).solve();
}

bool factorization_too_dear(double n, double p, double q, const Model& m, const SolverConfig& opt) {
  const double from = opt.hand_over_from_s >= 0.0 ? opt.hand_over_from_s
                                                  : kHardAdrResolves * adr_iterations(static_cast<double>(m.points())) *
                                                        force_seconds(static_cast<double>(m.bonds.size()));
  return factorization_seconds(n, p, q) >= from;
}
}  // namespace solver_detail

double chord_refactor_iterations(const Model& m, const SolverState& st) {
  const ChordFactor* C = st.chord.get();
  if (!C || !C->analysed) return NAN;
  std::size_t active = 0;
  for (auto a : m.bs.active) active += a;
  return factor_cost_in_iterations(C->lu, active);
}

}  // namespace pdf
