// What a fatigue run's records give (fatigue.hpp): the crack growth rate and the cycles at a crack
// length, Eq. 4's rate, the stop reasons' names, the life's spread, summary.json's results, and A
// calibrated by Eq. 15. The loop that makes the records is fatigue.cpp.
#include "pdfatigue/fatigue/fatigue.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include <fmt/format.h>

#include "pdfatigue/fatigue/separation.hpp"
#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/model/paper.hpp"
#include "pdfatigue/solve/solver.hpp"

namespace pdf {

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

const char* stop_name(StopReason r) {
  switch (r) {
    case StopReason::none: return "";
    case StopReason::target: return "target_crack_extension";
    case StopReason::max_cycles: return "max_cycles";
    case StopReason::arrested: return "arrested";
    case StopReason::end_of_loading: return "end_of_loading";
    case StopReason::separated: return "separated";
    case StopReason::fast_fracture: return "fast_fracture";
    case StopReason::solver_failed: return "solver_failed";
    case StopReason::max_steps: return "max_steps";
    case StopReason::interrupted: return "interrupted";
  }
  return "";
}

double life_log_spread(const Config& c) {
  if (c.fatigue.rate_spread.empty()) return NAN;
  // The listed loads in order, a load listed twice with its larger spread.
  std::vector<std::array<double, 2>> pts;
  auto sorted = c.fatigue.rate_spread;
  std::sort(sorted.begin(), sorted.end());
  for (const auto& p : sorted) {
    if (!pts.empty() && pts.back()[0] == p[0]) pts.back()[1] = std::max(pts.back()[1], p[1]);
    else pts.push_back(p);
  }
  auto at = [&](double l) {
    if (pts.size() == 1) return pts[0][1];
    std::size_t k = 0;
    while (k + 2 < pts.size() && l > pts[k + 1][0]) ++k;
    const auto &a = pts[k], &b = pts[k + 1];
    const double slope = (b[1] - a[1]) / (b[0] - a[0]);
    // Beyond the listed loads the spread only grows (the law is extrapolated there), at the
    // end segment's rate of change.
    if (l < a[0]) return a[1] + std::abs(slope) * (a[0] - l);
    if (l > b[0]) return b[1] + std::abs(slope) * (l - b[0]);
    return a[1] + slope * (l - a[0]);
  };
  double s = at(c.loading.lambda_bulk);
  for (const auto& b : c.loading.blocks) s = std::max(s, at(b[0]));
  return s;
}

namespace {
nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// Bond pairs broken over the run, by cause.
nlohmann::json broken_by_cause(const std::vector<FatigueRecord>& r) {
  int fat = 0, torn = 0, frag = 0, fast = 0;
  for (const auto& x : r) {
    torn += x.bonds_broken_inverted;
    frag += x.bonds_broken_fragment;
    fast += x.bonds_broken_fast;
    fat += x.bonds_broken - x.bonds_broken_inverted - x.bonds_broken_fragment - x.bonds_broken_fast;
  }
  return {{"fatigue", fat}, {"fast_fracture", fast}, {"torn", torn}, {"fragment", frag}};
}

// [min, max] of G per step over the records that have one (nulls without).
nlohmann::json g_range(const std::vector<FatigueRecord>& r) {
  double lo = INFINITY, hi = -INFINITY;
  for (const auto& x : r)
    if (std::isfinite(x.G)) {
      lo = std::min(lo, x.G);
      hi = std::max(hi, x.G);
    }
  return {finite_or_null(lo), finite_or_null(hi)};
}

// The G the fatigue law was calibrated on: Rivlin-Thomas H W(lambda) at the fit loads, with H
// the scene's own height if it is a pure-shear sheet (at least twice as long as high), else that
// of the 150 x 30 sheet of its dx (the calibration sheet, as for eps_c).
nlohmann::json calibrated_g_range(const Config& c) {
  const auto& geo = c.geometry;
  const double H = geo.length >= 2.0 * geo.height ? geo.height : 30.0 * c.dx();
  std::vector<double> loads;
  for (const auto& e : c.calibration.experiment) loads.push_back(e[0]);
  if (loads.empty()) loads = c.calibration.fit_loads;
  double lo = INFINITY, hi = -INFINITY;
  for (const double l : loads) {
    const double G = H * 0.5 * c.material.shear_modulus * (l * l + 1.0 / (l * l) - 2.0);
    lo = std::min(lo, G);
    hi = std::max(hi, G);
  }
  return {finite_or_null(lo), finite_or_null(hi)};
}
}  // namespace

nlohmann::json fatigue_results(const Model& m, const FatigueRun& run) {
  const FatigueConfig& fc = m.cfg.fatigue;
  const auto& r = run.records;
  const auto num = finite_or_null;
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
  res["stop_reason"] = stop_name(run.stop);
  res["cycles_to_failure"] = num(run.cycles_to_failure);
  // One standard deviation from the law's uncertainty (fatigue.rate_spread), in cycles.
  res["cycles_to_failure_spread"] = num(run.cycles_to_failure * std::expm1(life_log_spread(m.cfg)));
  if (!run.failure.empty()) res["failure"] = run.failure;
  res["pop_ins"] = run.pop_ins;
  res["fragment_points"] = count_fragments(m);
  res["bond_pairs_broken_by_cause"] = broken_by_cause(r);
  res["G_J_per_m2_range"] = g_range(r);
  res["G_calibrated_J_per_m2_range"] = calibrated_g_range(m.cfg);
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
    broken += x.bonds_broken - x.bonds_broken_fragment;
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
  if (!(c.target > 0.0))
    throw InputError(fmt::format("{}: at loading.lambda_bulk = {:g} the energy release rate is below "
                                 "calibration.fatigue_threshold: the experiment predicts no growth to calibrate against",
                                 cfg.source, cfg.loading.lambda_bulk));
  if (!(c.trial > 0.0) && run.stop == StopReason::arrested)
    throw InputError(fmt::format("{}: key loading.lambda_bulk = {:g}: the trial run's crack arrested at da = {:.3g} mm "
                                 "(no phase-II bond above fatigue.eps_inf: the model's threshold is above this load); "
                                 "accepted: a load above it, or a lower fatigue.eps_inf",
                                 cfg.source, cfg.loading.lambda_bulk, 1e3 * run.records.back().da));
  if (!(c.trial > 0.0))
    throw SolverError(fmt::format("{}: the trial run gave no steady crack growth to fit (stop: {}, da = {:.3g} mm); "
                                  "raise fatigue.target_crack_extension or lower fatigue.fit_from",
                                  cfg.source, stop_name(run.stop), 1e3 * run.records.back().da));
  c.A = c.A_trial * c.target / c.trial;  // Eq. 15
  return c;
}

}  // namespace pdf
