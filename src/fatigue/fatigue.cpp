#include "pdfatigue/fatigue/fatigue.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <optional>

#include <fmt/format.h>

#include "pdfatigue/fatigue/crack_paths.hpp"
#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/model/material.hpp"
#include "pdfatigue/io/output.hpp"
#include "pdfatigue/model/paper.hpp"
#include "pdfatigue/solve/solver.hpp"
#include "fatigue/run_files.hpp"

namespace pdf {

namespace fs = std::filesystem;

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace

double fit_rate_mm_per_cycle(const std::vector<FatigueRecord>& r, double from) {
  double n = 0, sx = 0, sy = 0;
  for (const auto& x : r)
    if (x.da >= from) {
      n += 1;
      sx += x.cycles;
      sy += 1e3 * x.da;
    }
  if (n < 3) return NAN;
  const double mx = sx / n, my = sy / n;
  double sxx = 0, sxy = 0;
  for (const auto& x : r)
    if (x.da >= from) {
      sxx += (x.cycles - mx) * (x.cycles - mx);
      sxy += (x.cycles - mx) * (1e3 * x.da - my);
    }
  return sxx > 0 ? sxy / sxx : NAN;
}

double cycles_at(const std::vector<FatigueRecord>& r, double x) {
  for (const auto& rec : r)
    if (rec.da >= x) return rec.cycles;
  return NAN;
}

double experimental_rate(const Config& c, double lam) {
  const double W = 0.5 * c.material.shear_modulus * (lam * lam + 1.0 / (lam * lam) - 2.0);  // Eq. 2
  const double G = c.geometry.height * W;                                                  // Eq. 3
  return std::max(0.0, c.calibration.rate_slope * (G - c.calibration.fatigue_threshold));  // Eq. 4
}

namespace {
// At most this many bonds per step broken for having no plane-stress state (fatigue.break_inverted).
constexpr int kMaxInvertedPerStep = 8;

// One fatigue run (run_fatigue): the order of work of the life; the files behind RunFiles.
// Not reusable.
class FatigueLoop {
 public:
  FatigueLoop(Model& m, const FatigueOutput& out)
      : m_(m), out_(out), fc_(m.cfg.fatigue), lambda_(m.cfg.loading.lambda_bulk), st_(m), cracks_(m),
        solver_(m.cfg.solver), files_(m, out.dir) {}

  FatigueRun run() {
    run_.solver_method = method_name(resolve_method(m_, solver_, solver_.options()));
    if (out_.resume) files_.resume(parts());
    else start();
    lambda_ = st_.load();
    u_eq_ = m_.u;
    int last_snapshot = run_.records.back().step;
    run_.stop_reason = finished(run_.records.back());
    for (int step = run_.records.back().step + 1; run_.stop_reason.empty(); ++step) {
      if (!advance(step)) break;
      const FatigueRecord& r = run_.records.back();
      run_.stop_reason = finished(r);
      if (step % m_.cfg.output.every == 0 || !run_.stop_reason.empty()) {
        files_.snapshot(r, m_, st_, lambda_);
        last_snapshot = step;
      }
      const int ce = m_.cfg.output.checkpoint_every;
      if (ce > 0 && step % ce == 0 && run_.stop_reason.empty()) files_.checkpoint(parts());
      if (out_.after_step) out_.after_step(r);
    }
    if (last_snapshot != run_.records.back().step) files_.snapshot(run_.records.back(), m_, st_, lambda_);
    files_.checkpoint(parts());
    run_.wall_s = files_.wall_offset() + since(t0_);
    return std::move(run_);
  }

 private:
  RunParts parts() { return {m_, st_, run_, cracks_, solver_}; }

  // The first solve, recorded as step 0.
  void start() {
    FatigueRecord r0;
    const SolveResult s = solve_initial(m_, solver_, &r0.restarts);
    r0.solver_iterations = run_.initial_solver_iterations = s.iterations;
    r0.residual = s.residual;
    add_cost(s);
    r0.lambda_bulk = lambda_;
    record(r0);
    files_.snapshot(r0, m_, st_, lambda_);
  }

  // Steps 1-3 of fatigue.hpp: break, re-solve, record. False when the crack is arrested.
  bool advance(int step) {
    if (step > fc_.max_steps) {
      files_.checkpoint(parts());  // so `--resume --set fatigue.max_steps=...` loses nothing
      throw SolverError(fmt::format("fatigue: the crack grew only {:.3g} mm in fatigue.max_steps = {} steps "
                                    "(target {:.3g} mm)", 1e3 * run_.records.back().da, fc_.max_steps,
                                    1e3 * fc_.target_crack_extension));
    }
    FatigueRecord r;
    if (!st_.advance(m_, r)) {
      run_.stop_reason = "arrested";
      return false;
    }
    // The next block's load; the last block's own when the history has ended.
    const double next_load = st_.history_done() ? lambda_ : st_.load();
    if (r.block_end && next_load != lambda_) {
      change_load(next_load);
    } else if (r.block_end && r.bonds_broken == 0) {
      // Nothing changed (same load, no bond broken): the last equilibrium stands.
      u_eq_ = m_.u;
      r.residual = run_.records.back().residual;
      cracks_.add(m_, {});
      r.da = cracks_.extension();
      record(r);
      return true;
    }
    const SolveResult s = resolve(step, r);
    u_eq_ = m_.u;
    r.solver_iterations = s.iterations;
    r.residual = s.residual;
    cracks_.add(m_, st_.last_broken());
    r.da = cracks_.extension();
    add_cost(s);
    record(r);
    return true;
  }

  // A block change: the last equilibrium scaled as the grips are, (lambda' - 1) / (lambda - 1)
  // (exact for a linear sheet; the grips land on their new place), the start of the re-solve.
  void change_load(double next) {
    const double scale = (next - 1.0) / (lambda_ - 1.0);
    for (std::size_t i = 0; i < m_.points(); ++i) u_eq_[i] = lambda_ > 1.0 ? Vec2(scale * u_eq_[i]) : Vec2(Vec2::Zero());
    apply_grips(m_, next, false);
    for (std::size_t i = 0; i < m_.points(); ++i)
      if (m_.is_free(i)) m_.u[i] = u_eq_[i];
    u_eq_ = m_.u;
    lambda_ = next;
  }

  // The re-solve from the last equilibrium, by continuation if it fails (solver.hpp).
  SolveResult resolve(int step, FatigueRecord& r) {
    for (;;) {
      try {
        return resolve_once(step, r);
      } catch (const SolverError& e) {
        // A bond no equilibrium keeps in a plane-stress state (a ligament torn open, fatigue.hpp)
        // breaks, and the step is solved again from the last equilibrium.
        if (!fc_.break_inverted || r.bonds_broken_inverted >= kMaxInvertedPerStep || !st_.break_inverted(m_, e.bond))
          throw;
        ++r.bonds_broken_inverted;
        ++r.bonds_broken;
        m_.u = u_eq_;
        for (auto& v : m_.v) v.setZero();
      }
    }
  }

  SolveResult resolve_once(int step, FatigueRecord& r) {
    try {
      if (step == out_.fail_resolve_at_step) throw SolverError("re-solve skipped (test hook fail_resolve_at_step)");
      return solve_with_recovery(m_, solver_, u_eq_, lambda_, 0, r.restarts);
    } catch (const SolverError& e) {
      if (solver_.options().continuation_steps <= 0) throw;
      int more = 0;
      SolveResult s;
      try {
        s = solve_by_continuation(m_, solver_, u_eq_, lambda_, st_.last_broken(), more);
      } catch (const SolverError& c) {
        throw SolverError(fmt::format("fatigue step {}: {}; then: {}", step, e.what(), c.what()),
                          c.bond != SolverError::kNoBond ? c.bond : e.bond);
      }
      r.restarts += more;
      r.continuation_cuts = s.cuts;
      return s;
    }
  }

  const char* finished(const FatigueRecord& r) const {
    if (r.da >= fc_.target_crack_extension) return "target_crack_extension";
    if (r.cycles > fc_.max_cycles) return "max_cycles";
    if (st_.history_done()) return "end_of_loading";
    return "";
  }

  void add_cost(const SolveResult& s) {
    run_.kernel_s += s.kernel_s;
    run_.bond_steps += s.bond_steps;
    run_.factorizations += s.factorizations;
  }

  void record(FatigueRecord r) {
    r.wall_s = files_.wall_offset() + since(t0_);
    run_.records.push_back(r);
    files_.record(r, cracks_);
  }

  Model& m_;
  const FatigueOutput& out_;
  const FatigueConfig& fc_;
  double lambda_;  // the load now (block loading changes it)
  const Clock::time_point t0_ = Clock::now();
  FatigueState st_;
  CrackPaths cracks_;
  SolverState solver_;  // the re-solves' solver, kept from step to step (chord's factor)
  FatigueRun run_;
  RunFiles files_;
  std::vector<Vec2> u_eq_;  // the last equilibrium
};
}  // namespace

FatigueRun run_fatigue(Model& m, const FatigueOutput& out) { return FatigueLoop(m, out).run(); }

nlohmann::json fatigue_results(const Model& m, const FatigueRun& run) {
  const FatigueConfig& fc = m.cfg.fatigue;
  const auto& r = run.records;
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  nlohmann::json res;
  nlohmann::json at = nlohmann::json::object(), paper = nlohmann::json::object(), rel = nlohmann::json::object();
  for (int k = 0; k < 3; ++k) {
    const std::string key = fmt::format("{:g}", paper::kMilestonesMm[k]);
    const double n = cycles_at(r, 1e-3 * paper::kMilestonesMm[k]);
    at[key] = num(n);
    paper[key] = paper::kCyclesAtMilestone[k];
    rel[key] = num(n / paper::kCyclesAtMilestone[k] - 1.0);
  }
  res["cycles_at_da_mm"] = at;
  res["paper_cycles_at_da_mm"] = paper;
  res["relative_difference_to_paper"] = rel;
  res["dadN_mm_per_cycle"] = num(fit_rate_mm_per_cycle(r, fc.fit_from));
  res["dadN_fit_from_mm"] = 1e3 * fc.fit_from;
  res["dadN_experiment_mm_per_cycle"] = experimental_rate(m.cfg, m.cfg.loading.lambda_bulk);
  res["final_cycles"] = r.back().cycles;
  res["final_crack_extension_mm"] = 1e3 * r.back().da;
  res["stop_reason"] = run.stop_reason;
  res["solver_method"] = run.solver_method;
  const AutoCost ac = auto_cost(m, m.cfg.solver);  // what auto decides by (solver.hpp)
  res["auto_cost"] = {{"chord_s", ac.chord_s}, {"adr_s", ac.adr_s}, {"factor_bytes", ac.factor_bytes},
                      {"model_bytes", ac.model_bytes}, {"memory_limit_bytes", ac.memory_limit}, {"fits", ac.fits},
                      {"choice", method_name(ac.choice)}};
  res["steps"] = static_cast<int>(r.size()) - 1;
  int broken = 0, iters = 0, restarts = 0, continued = 0;
  double stretch = 0.0;
  int nst = 0;
  for (const auto& x : r) {
    broken += x.bonds_broken;
    iters += x.solver_iterations;
    restarts += x.restarts;
    continued += x.continuation_cuts > 0;
    if (x.step > 0 && x.da >= fc.fit_from) {  // bond-weighted, over the fitted (steady) part
      stretch += x.mean_stretch * x.bonds_broken;
      nst += x.bonds_broken;
    }
  }
  res["bond_pairs_broken"] = broken;
  res["solver_iterations_total"] = iters;
  res["initial_solver_iterations"] = run.initial_solver_iterations;
  res["solver_restarts"] = restarts;
  res["factorizations_total"] = run.factorizations;
  res["steps_solved_by_continuation"] = continued;
  res["mean_stretch_of_broken_bonds"] = num(nst ? stretch / nst : NAN);
  res["A_per_kJ_per_m3"] = fc.A * std::pow(1e3, fc.B);
  res["paper_A_per_kJ_per_m3"] = paper::kA_per_kJ_per_m3;
  res["points"] = m.points();
  res["bonds"] = m.bonds.size();
  res["wall_s"] = run.wall_s;
  res["kernel_s"] = run.kernel_s;
  res["ns_per_bond_step"] = run.bond_steps ? 1e9 * run.kernel_s / static_cast<double>(run.bond_steps) : 0.0;
  return res;
}

RateCalibration calibrate_A(const Config& cfg, const FatigueRun& run) {
  RateCalibration c;
  c.A_trial = cfg.fatigue.A;
  c.trial = fit_rate_mm_per_cycle(run.records, cfg.fatigue.fit_from);
  c.target = experimental_rate(cfg, cfg.loading.lambda_bulk);
  if (!(c.trial > 0.0))
    throw SolverError(fmt::format("{}: the trial run gave no steady crack growth to fit (stop: {}, da = {:.3g} mm); "
                                  "raise fatigue.target_crack_extension or lower fatigue.fit_from",
                                  cfg.source, run.stop_reason, 1e3 * run.records.back().da));
  if (!(c.target > 0.0))
    throw InputError(fmt::format("{}: at loading.lambda_bulk = {:g} the energy release rate is below "
                                 "calibration.fatigue_threshold: the experiment predicts no growth to calibrate against",
                                 cfg.source, cfg.loading.lambda_bulk));
  c.A = c.A_trial * c.target / c.trial;  // Eq. 15
  return c;
}

}  // namespace pdf
