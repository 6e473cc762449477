#include "pdfatigue/fatigue/fatigue_fit.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numeric>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/fatigue/fatigue.hpp"
#include "pdfatigue/fatigue/side_by_side.hpp"
#include "pdfatigue/solve/solver.hpp"

namespace pdf {

namespace fs = std::filesystem;

namespace {
using Clock = std::chrono::steady_clock;
}  // namespace


std::vector<double> simulated_rates(const Config& c, const std::vector<double>& loads, double A, double B,
                                    const std::vector<fs::path>& dirs, bool arrest_is_zero, double shift) {
  const int n = static_cast<int>(loads.size());
  std::vector<double> rates(n, 0.0);
  run_side_by_side(n, [&](int k) {
    const double lam = loads[k];
    try {
      Config r = c;
      r.loading.lambda_bulk = lam;
      r.geometry.notch_length += shift * c.dx();
      r.fatigue.enabled = true;
      r.fatigue.A = A;
      r.fatigue.B = B;
      r.fatigue.target_crack_extension = c.calibration.fit_extension;
      r.fatigue.max_cycles = 1e300;
      r.output.vtu = false;
      r.output.checkpoint_every = 0;
      FatigueOutput out;
      if (!dirs.empty()) {
        out.dir = dirs[k];
        fs::create_directories(out.dir);
      }
      Model m = build_model(r);
      const FatigueRun run = run_fatigue(m, out);
      const double da = run.records.back().da;
      if (run.stop == StopReason::arrested && arrest_is_zero) {
        rates[k] = 0.0;
        return;
      }
      if (run.stop == StopReason::arrested)
        throw SolverError(fmt::format("the crack arrested at da = {:.3g} mm (no phase-II bond above fatigue.eps_inf "
                                      "= {:g} J/m^3): the load is below the model's threshold",
                                      1e3 * da, r.fatigue.eps_inf));
      rates[k] = fit_rate_mm_per_cycle(run.records, r.fatigue.fit_from);
      if (!(rates[k] > 0.0))
        throw SolverError(fmt::format("no growth rate over da >= fatigue.fit_from = {:g} mm (da reached {:.3g} mm)",
                                      1e3 * r.fatigue.fit_from, 1e3 * da));
    } catch (const InputError& e) {
      throw InputError(fmt::format("fatigue run at lambda_bulk {:g}: {}", lam, e.what()));
    } catch (const MachineError&) {
      throw;  // a full disk or no memory stays the machine's failure (exit 4), not the solver's
    } catch (const Interrupted&) {
      throw;
    } catch (const std::exception& e) {
      throw SolverError(fmt::format("fatigue run at lambda_bulk {:g} (A = {:.6g}, B = {:.6g}): {}", lam, A, B, e.what()));
    }
  });
  return rates;
}

namespace {
// The variance of a predicted log rate at `lambda` that the fit's uncertainty gives: A and B are
// correlated (A is fitted for each B), so log rate_p = log A(B) + s_p(B) moves with B by its
// slope less the fit loads' mean slope (the slope at lambda interpolated linearly in the load
// between the fit loads', extrapolated beyond them), and with the fit loads' mean roughness.
double prediction_variance(const std::vector<double>& fit_loads, const PowerLawFit& f, double lambda) {
  const std::size_t n = fit_loads.size();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return fit_loads[a] < fit_loads[b]; });
  std::size_t j = 0;
  while (j + 2 < n && lambda > fit_loads[order[j + 1]]) ++j;
  const double l0 = fit_loads[order[j]], l1 = fit_loads[order[j + 1]];
  const double s0 = f.slopes[order[j]], s1 = f.slopes[order[j + 1]];
  const double slope = s0 + (s1 - s0) * (lambda - l0) / (l1 - l0);
  double mean = 0.0, var = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    mean += f.slopes[i] / static_cast<double>(n);
    var += f.rate_sigma(i) * f.rate_sigma(i) / static_cast<double>(n * n);
  }
  const double dB = (slope - mean) * f.B_spread;
  return var + dB * dB;
}
}  // namespace

namespace {
// The final runs with the fitted law at every load with data: the fit loads (a check of A's
// closed form) and the predictions, these also at the notch shifts for their own roughness (and
// the fit loads too where the fit averaged over the shifts: then every load's rate is their
// mean). `runs` counts the fatigue runs.
std::vector<FitLoad> final_runs(const Config& cfg, const std::vector<RatePoint>& data, const PowerLawFit& fit,
                                int shifts, const fs::path& runs_dir, int& runs) {
  const bool averaged = fit.averaged > 1;
  const auto& cal = cfg.calibration;
  const double shift_dx = 1.0 / shifts;
  std::vector<FitLoad> out;
  std::vector<double> loads, predicted;
  std::vector<fs::path> dirs;
  for (const auto& d : data) {
    loads.push_back(d.lambda_bulk);
    if (!runs_dir.empty()) dirs.push_back(runs_dir / fmt::format("lambda_{:.4f}", d.lambda_bulk));
    bool is_fit = false;
    for (const double l : cal.fit_loads) is_fit = is_fit || same_load(l, d.lambda_bulk);
    if (!is_fit || averaged) predicted.push_back(d.lambda_bulk);
  }
  // The fit loads cannot arrest here (A does not change which bonds break); a prediction can.
  const std::vector<double> sim = simulated_rates(cfg, loads, fit.A, fit.B, dirs, true);
  runs += static_cast<int>(sim.size());
  std::vector<std::vector<double>> shifted;
  for (int k = 1; k < shifts && !predicted.empty(); ++k) {
    shifted.push_back(simulated_rates(cfg, predicted, fit.A, fit.B, {}, true, k * shift_dx));
    runs += static_cast<int>(predicted.size());
  }
  std::size_t p = 0;
  for (std::size_t k = 0; k < data.size(); ++k) {
    bool is_fit = false;
    for (const double l : cal.fit_loads) is_fit = is_fit || same_load(l, data[k].lambda_bulk);
    FitLoad fl{data[k].lambda_bulk, is_fit, data[k].dadN, sim[k], 0.0, 0.0};
    if (is_fit && !averaged) {
      for (std::size_t i = 0; i < cal.fit_loads.size(); ++i)
        if (same_load(cal.fit_loads[i], data[k].lambda_bulk)) fl.spread = fl.run_spread = fit.roughness[i];
      out.push_back(fl);
      continue;
    }
    // Its roughness over the shifts (arrested runs aside), with log A's spread; averaged, the
    // rate is the shifts' mean log rate (0 if one arrested) and its roughness sigma / sqrt(shifts).
    std::vector<double> logs;
    if (sim[k] > 0.0) logs.push_back(std::log(sim[k]));
    for (const auto& s : shifted)
      if (s[p] > 0.0) logs.push_back(std::log(s[p]));
    double var = 0.0, mean = 0.0;
    for (const double x : logs) mean += x / static_cast<double>(logs.size());
    if (logs.size() >= 2)
      for (const double x : logs) var += (x - mean) * (x - mean) / static_cast<double>(logs.size() - 1);
    const double var_run = var;  // of one run's log rate
    if (averaged) {
      fl.simulated = logs.size() == shifted.size() + 1 ? std::exp(mean) : 0.0;
      if (!logs.empty()) var /= static_cast<double>(logs.size());
    }
    if (is_fit) {
      for (std::size_t i = 0; i < cal.fit_loads.size(); ++i)
        if (same_load(cal.fit_loads[i], data[k].lambda_bulk)) {
          fl.spread = fit.rate_sigma(i);
          fl.run_spread = fit.roughness[i];
        }
    } else {
      const double pv = prediction_variance(cal.fit_loads, fit, data[k].lambda_bulk);
      fl.spread = std::sqrt(var + pv);
      fl.run_spread = std::sqrt(var_run + pv);
    }
    ++p;
    out.push_back(fl);
  }
  return out;
}
}  // namespace

FatigueFitResult fit_fatigue_law(const Config& scene, const fs::path& runs_dir, const FitProgress& progress,
                                 const ThresholdProgress& threshold_progress) {
  Config cfg = scene;
  const auto& cal = cfg.calibration;
  const std::vector<RatePoint> data = experiment_data(cfg);
  std::vector<double> measured;
  for (const double l : cal.fit_loads) measured.push_back(measured_at(data, l));
  FatigueFitResult out;
  FitControl ctl;
  ctl.a_trial = out.a_trial = cfg.fatigue.A;
  ctl.B0 = cfg.fatigue.B;
  ctl.tolerance = cal.fit_tolerance;
  ctl.max_B_spread = cal.max_B_spread;
  // One evaluation: the fit loads' rates at B with this eps_inf, the notch shifted by shift/shifts dx.
  auto simulate = [&](double B, double eps_inf, int shift) {
    Config c = cfg;
    c.fatigue.eps_inf = eps_inf;
    const auto t = Clock::now();
    std::vector<double> r = simulated_rates(c, cal.fit_loads, ctl.a_trial, B, {}, false, shift * (1.0 / ctl.shifts));
    out.runs += static_cast<int>(r.size());
    if (progress) progress(B, shift, r, std::chrono::duration<double>(Clock::now() - t).count());
    return r;
  };
  if (cal.fit_eps_inf) {
    check_threshold_start(cfg);
    const double e0 = cfg.fatigue.eps_inf;
    // Up to twice the static value, below eps_c (fast fracture must stay above the threshold).
    double e_max = 2.0 * e0;
    if (cfg.fatigue.eps_c > 0.0) e_max = std::min(e_max, 0.999 * cfg.fatigue.eps_c);
    double trial = NAN;
    auto sim = [&](double B, double e, int shift) {
      if (threshold_progress && !(trial == e)) threshold_progress(e);
      trial = e;
      return simulate(B, e, shift);
    };
    out.threshold = fit_power_law_threshold(sim, measured, ctl, e0, e_max);
    cfg.fatigue.eps_inf = out.threshold->eps_inf;
    out.fit = out.threshold->fit;
  } else {
    out.fit = fit_power_law([&](double B, int shift) { return simulate(B, cfg.fatigue.eps_inf, shift); }, measured, ctl);
  }
  out.eps_inf = cfg.fatigue.eps_inf;
  out.loads = final_runs(cfg, data, out.fit, ctl.shifts, runs_dir, out.runs);
  return out;
}

ThresholdEnergy threshold_energy(const Config& cfg, const std::function<void(const TipRecord&)>& progress) {
  ThresholdEnergy t;
  t.lambda_bulk = threshold_load(cfg);
  try {
    t.study = tip_stretch_at(cfg, t.lambda_bulk, progress);
  } catch (const std::exception& e) {
    throw SolverError(fmt::format("crack-tip study at the threshold load lambda_bulk {:.4f}: {}", t.lambda_bulk, e.what()));
  }
  t.eps_inf = tip_energy(cfg, t.study, &t.pm);
  return t;
}

}  // namespace pdf
