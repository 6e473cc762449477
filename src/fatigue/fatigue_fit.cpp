#include "pdfatigue/fatigue/fatigue_fit.hpp"

#include <algorithm>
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

bool same_load(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(a)); }
// Loads equal to the 4 decimals of their run directories (lambda_1.6000).
bool same_to_4_decimals(double a, double b) { return fmt::format("{:.4f}", a) == fmt::format("{:.4f}", b); }

// The measured rate at `lambda` in `data`, or a negative number if there is none.
double measured_at(const std::vector<RatePoint>& data, double lambda) {
  for (const auto& d : data)
    if (same_load(d.lambda_bulk, lambda)) return d.dadN;
  return -1.0;
}

std::string loads_text(const std::vector<RatePoint>& data) {
  std::vector<double> l;
  for (const auto& d : data) l.push_back(d.lambda_bulk);
  return fmt::format("[{}]", fmt::join(l, ", "));
}
}  // namespace

std::vector<RatePoint> experiment_data(const Config& c) {
  std::vector<RatePoint> out;
  if (!c.calibration.experiment.empty()) {
    for (const auto& p : c.calibration.experiment) out.push_back({p[0], p[1]});
  } else {
    for (const double l : c.calibration.loads) out.push_back({l, experimental_rate(c, l)});
  }
  std::stable_sort(out.begin(), out.end(), [](const RatePoint& a, const RatePoint& b) { return a.lambda_bulk < b.lambda_bulk; });
  return out;
}

void check_fit_input(const Config& c) {
  const auto& cal = c.calibration;
  const std::string& src = c.source;
  if (c.geometry.notch_length <= 0.0)
    throw InputError(fmt::format("{}: the fatigue-law fit needs a notched sheet; key geometry.notch_length = 0; "
                                 "accepted: (0, {:g})", src, c.geometry.length));
  const bool table = !cal.experiment.empty();
  const char* data_key = table ? "calibration.experiment" : "calibration.loads";
  const std::vector<RatePoint> data = experiment_data(c);
  const double lam_th = threshold_load(c);
  for (std::size_t k = 0; k < data.size(); ++k) {
    const RatePoint& d = data[k];
    if (k > 0 && same_to_4_decimals(d.lambda_bulk, data[k - 1].lambda_bulk))
      throw InputError(fmt::format("{}: key {} holds the load {:g} twice (to 4 decimals: {:g}); accepted: each load "
                                   "once, distinct to 4 decimals", src, data_key, d.lambda_bulk, data[k - 1].lambda_bulk));
    if (d.lambda_bulk <= lam_th)
      throw InputError(fmt::format(
          "{}: key {} holds the load {:g}, at or below the threshold load {:.4g} (calibration.threshold_load, or where "
          "G = calibration.fatigue_threshold): no fatigue growth to fit or predict there; accepted: loads above {:.4g}",
          src, data_key, d.lambda_bulk, lam_th, lam_th));
    if (!(d.dadN > 0.0))
      throw InputError(fmt::format(
          "{}: key {}: the rate at the load {:g} is {:g} mm/cycle; accepted: rates > 0{}", src, data_key, d.lambda_bulk,
          d.dadN, table ? "" : " (Eq. 4 gives none at or below the threshold: raise the load or lower calibration.fatigue_threshold)"));
  }
  // The law (Eq. 14) makes the rate rise with the load (the tip energy does): data that fall
  // contradict it, and no A, B can fit them.
  std::vector<RatePoint> by_load = data;
  std::sort(by_load.begin(), by_load.end(), [](const RatePoint& a, const RatePoint& b) { return a.lambda_bulk < b.lambda_bulk; });
  for (std::size_t k = 1; k < by_load.size(); ++k)
    if (!(by_load[k].dadN > by_load[k - 1].dadN))
      throw InputError(fmt::format(
          "{}: key {}: the rate at lambda_bulk {:g} ({:g} mm/cycle) is not above the rate at {:g} ({:g} mm/cycle); the "
          "fatigue law makes the rate rise with the load, so no A and B fit these data; accepted: rates rising with "
          "lambda_bulk", src, data_key, by_load[k].lambda_bulk, by_load[k].dadN, by_load[k - 1].lambda_bulk,
          by_load[k - 1].dadN));
  const auto& fl = cal.fit_loads;
  const std::string fl_text = fmt::format("[{}]", fmt::join(fl, ", "));
  if (fl.size() < 2)
    throw InputError(fmt::format("{}: key calibration.fit_loads = {} has {} load; accepted: at least two loads, "
                                 "each with data in {} (loads {})", src, fl_text, fl.size(), data_key, loads_text(data)));
  for (std::size_t i = 0; i < fl.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j)
      if (same_load(fl[i], fl[j]))
        throw InputError(fmt::format("{}: key calibration.fit_loads = {} holds the load {:g} twice; accepted: "
                                     "distinct loads", src, fl_text, fl[i]));
    if (measured_at(data, fl[i]) < 0.0)
      throw InputError(fmt::format("{}: key calibration.fit_loads = {} holds the load {:g}, which has no data; "
                                   "accepted: loads of {} ({})", src, fl_text, fl[i], data_key, loads_text(data)));
  }
  const double ligament = c.geometry.length - c.geometry.notch_length;
  if (cal.fit_extension > ligament)
    throw InputError(fmt::format("{}: key calibration.fit_extension = {:g} m is longer than the ligament; "
                                 "accepted: (fatigue.fit_from = {:g}, {:g}]", src, cal.fit_extension, c.fatigue.fit_from,
                                 ligament));
  // calibrated.toml is this scene as a fatigue scene: its own stopping keys must allow that.
  if (c.fatigue.target_crack_extension > ligament || c.fatigue.fit_from >= c.fatigue.target_crack_extension)
    throw InputError(fmt::format("{}: key fatigue.target_crack_extension = {:g} m with fatigue.fit_from = {:g} m makes no "
                                 "fatigue scene for calibrated.toml; accepted: fit_from < target_crack_extension <= {:g} "
                                 "(the ligament)", src, c.fatigue.target_crack_extension, c.fatigue.fit_from, ligament));
  if (cal.fit_extension <= c.fatigue.fit_from)
    throw InputError(fmt::format("{}: key calibration.fit_extension = {:g} m leaves no window for the rate; "
                                 "accepted: above fatigue.fit_from = {:g} m, up to {:g}", src, cal.fit_extension,
                                 c.fatigue.fit_from, ligament));
}

namespace {
// res_i = y_i - s_i - mean(y - s): the log misfit with A at its best; returns mean(y - s), i.e.
// log(A / a_trial).
double log_misfit(const std::vector<double>& y, const std::vector<double>& rates, std::vector<double>& res) {
  const std::size_t n = y.size();
  res.resize(n);
  double m = 0.0;
  for (std::size_t i = 0; i < n; ++i) m += y[i] - std::log(rates[i]);
  m /= static_cast<double>(n);
  for (std::size_t i = 0; i < n; ++i) res[i] = y[i] - std::log(rates[i]) - m;
  return m;
}

// c_i: the slope ds_i/dB of a straight line through every evaluation, minus the mean slope (A
// absorbs a common slope).
std::vector<double> relative_slopes(const std::vector<FitEvaluation>& h, std::size_t n) {
  const double nb = static_cast<double>(h.size());
  double mB = 0.0, sbb = 0.0;
  for (const auto& e : h) mB += e.B / nb;
  for (const auto& e : h) sbb += (e.B - mB) * (e.B - mB);
  std::vector<double> c(n, 0.0);
  double mc = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    double ms = 0.0;
    for (const auto& e : h) ms += std::log(e.rates[i]) / nb;
    for (const auto& e : h) c[i] += (e.B - mB) * (std::log(e.rates[i]) - ms) / sbb;
    mc += c[i] / static_cast<double>(n);
  }
  for (double& x : c) x -= mc;
  return c;
}

// phi = sum_i res_i c_i, i.e. -1/2 dS/dB with the slopes c: zero at the fitted B.
double stationarity(const FitEvaluation& e, const std::vector<double>& y, const std::vector<double>& c) {
  std::vector<double> res;
  log_misfit(y, e.rates, res);
  double phi = 0.0;
  for (std::size_t i = 0; i < y.size(); ++i) phi += res[i] * c[i];
  return phi;
}
}  // namespace

namespace {
// The fit of fit_power_law as named steps: evaluations kept in `fit.history`.
class PowerLawFitter {
 public:
  PowerLawFitter(const std::function<std::vector<double>(double)>& simulate, const std::vector<double>& measured,
                 const FitControl& ctl)
      : simulate_(simulate), ctl_(ctl), n_(measured.size()) {
    for (const double r : measured) y_.push_back(std::log(r));
  }

  PowerLawFit fit() {
    evaluate(std::clamp(ctl_.B0, ctl_.B_min, ctl_.B_max));
    if (matched(h().back())) return finish(0);
    // The second evaluation 20 % below the first (above it when the first is at B_min).
    const double B1 = clamp_step(h()[0].B, 0.8 * h()[0].B);
    evaluate(B1 < h()[0].B ? B1 : clamp_step(h()[0].B, 1.25 * h()[0].B));
    if (matched(h().back())) return finish(1);
    std::size_t lo = 0, hi = 0;
    if (bracket(lo, hi)) return finish(h().size() - 1);
    return narrow(lo, hi);
  }

 private:
  std::vector<FitEvaluation>& h() { return fit_.history; }

  std::string history_text() const {
    std::string t;
    for (const auto& e : fit_.history) t += fmt::format(" B {:.5g}: misfit {:.3e};", e.B, e.misfit);
    return t;
  }

  const FitEvaluation& evaluate(double B) {
    if (static_cast<int>(h().size()) >= ctl_.max_evaluations)
      throw SolverError(fmt::format("fatigue-law fit: B has not settled within {} evaluations ({} next B {:.5g}); "
                                    "raise calibration.fit_tolerance or lengthen calibration.fit_extension",
                                    ctl_.max_evaluations, history_text(), B));
    FitEvaluation e;
    e.B = B;
    e.rates = simulate_(B);
    if (e.rates.size() != n_) throw std::logic_error("fit_power_law: simulate returned the wrong number of rates");
    for (const double r : e.rates)
      if (!(r > 0.0) || !std::isfinite(r))
        throw SolverError(fmt::format("fatigue-law fit: a simulated rate at B = {:g} is {:g}, not a positive number", B, r));
    std::vector<double> res;
    log_misfit(y_, e.rates, res);
    for (const double r : res) e.misfit += r * r;
    h().push_back(e);
    return h().back();
  }

  std::vector<double> slopes() {
    std::vector<double> c = relative_slopes(h(), n_);
    double cc = 0.0;
    for (const double x : c) cc += x * x;
    if (!(cc > 1e-12))
      throw SolverError(fmt::format("fatigue-law fit: the simulated rate ratios do not change with B ({}), so B "
                                    "cannot be fitted: are the fit loads distinct enough?", history_text()));
    return c;
  }

  double clamp_step(double from, double to) const {
    return std::clamp(to, std::max(ctl_.B_min, 0.5 * from), std::min(ctl_.B_max, 2.0 * from));
  }

  // Every fit load's rate (A at its best) within the tolerance of the measured one.
  bool matched(const FitEvaluation& e) const {
    std::vector<double> res;
    log_misfit(y_, e.rates, res);
    for (const double r : res)
      if (std::abs(r) > std::log1p(ctl_.tolerance)) return false;
    return true;
  }

  // The largest relative error of an evaluation's rates at the fit loads (A at its best).
  double worst_error(const FitEvaluation& e) const {
    std::vector<double> res;
    log_misfit(y_, e.rates, res);
    double w = 0.0;
    for (const double r : res) w = std::max(w, std::abs(std::expm1(-r)));
    return w;
  }

  PowerLawFit finish(std::size_t k) {
    fit_.best = static_cast<int>(k);
    std::vector<double> res;
    fit_.B = h()[k].B;
    fit_.A = ctl_.a_trial * std::exp(log_misfit(y_, h()[k].rates, res));
    return fit_;
  }

  // 1. Secant steps through the two evaluations closest to the root of phi until two of them
  // bracket it (lo, hi: indices into the history), or one is on it (lo = hi). True when an
  // evaluation matched the rates on the way (then the last one is the fit).
  bool bracket(std::size_t& lo, std::size_t& hi) {
    for (;;) {
      c_ = slopes();
      std::vector<double> phi(h().size());
      for (std::size_t k = 0; k < h().size(); ++k) phi[k] = stationarity(h()[k], y_, c_);
      std::vector<std::size_t> order(h().size());
      std::iota(order.begin(), order.end(), 0);
      std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return h()[a].B < h()[b].B; });
      double best_gap = INFINITY;
      for (std::size_t k = 0; k + 1 < order.size(); ++k) {
        const std::size_t a = order[k], b = order[k + 1];
        if ((phi[a] <= 0.0) == (phi[b] <= 0.0)) continue;
        const double gap = std::min(std::abs(phi[a]), std::abs(phi[b]));
        if (gap < best_gap) best_gap = gap, lo = a, hi = b;
      }
      if (std::isfinite(best_gap)) return false;
      std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return std::abs(phi[a]) < std::abs(phi[b]); });
      const FitEvaluation &e1 = h()[order[0]], &e2 = h()[order[1]];
      const double p1 = phi[order[0]], p2 = phi[order[1]];
      const double Bnew = p1 == 0.0 ? e1.B : clamp_step(e1.B, e1.B - p1 * (e1.B - e2.B) / (p1 - p2));
      bool seen = false;
      for (const auto& e : h()) seen = seen || std::abs(e.B - Bnew) <= ctl_.tolerance * e.B;
      if (seen && (Bnew == ctl_.B_min || Bnew == ctl_.B_max))
        throw SolverError(fmt::format("fatigue-law fit: no B in [{:g}, {:g}] matches the measured rate ratios ({})",
                                      ctl_.B_min, ctl_.B_max, history_text()));
      if (seen && std::abs(p1) <= 1e-12) {  // the secant step lands on an evaluation at the root
        lo = hi = order[0];
        return false;
      }
      if (seen)  // no bracket and no step left: the rates jump more with B than the tolerance allows
        throw SolverError(fmt::format(
            "fatigue-law fit: no B matches the measured rates within calibration.fit_tolerance = {:g} ({} the "
            "simulated rate ratios do not change monotonically with B at this resolution); the best, B = {:.5g}, "
            "matches within {:.2g} %: raise calibration.fit_tolerance above that to accept it, or lengthen "
            "calibration.fit_extension", ctl_.tolerance, history_text(), e1.B, 100.0 * worst_error(e1)));
      if (matched(evaluate(Bnew))) return true;
    }
  }

  // 2. Illinois regula falsi inside the bracket, with the slopes frozen, until the bracket or
  // the next step is within the tolerance of B, or an evaluation matches the rates.
  PowerLawFit narrow(std::size_t lo, std::size_t hi) {
    double pa = stationarity(h()[lo], y_, c_), pb = stationarity(h()[hi], y_, c_);
    int side = 0;
    while (std::abs(h()[hi].B - h()[lo].B) > ctl_.tolerance * std::min(h()[lo].B, h()[hi].B) && pa != 0.0 && pb != 0.0) {
      double Bnew = (h()[lo].B * pb - h()[hi].B * pa) / (pb - pa);
      // A step closer than half the tolerance to an end moves that far into the bracket, so the
      // bracket shrinks by at least that much per evaluation.
      const double a = std::min(h()[lo].B, h()[hi].B), b = std::max(h()[lo].B, h()[hi].B);
      const double step = 0.5 * ctl_.tolerance * a;
      Bnew = std::clamp(Bnew, a + step, b - step);
      if (matched(evaluate(Bnew))) return finish(h().size() - 1);
      const std::size_t k = h().size() - 1;
      const double p = stationarity(h()[k], y_, c_);
      if ((p <= 0.0) == (pb <= 0.0)) {
        hi = k, pb = p;
        if (side == -1) pa *= 0.5;
        side = -1;
      } else {
        lo = k, pa = p;
        if (side == +1) pb *= 0.5;
        side = +1;
      }
    }
    return finish(std::abs(stationarity(h()[lo], y_, c_)) <= std::abs(stationarity(h()[hi], y_, c_)) ? lo : hi);
  }

  const std::function<std::vector<double>(double)>& simulate_;
  const FitControl& ctl_;
  const std::size_t n_;
  std::vector<double> y_;  // log of the measured rates
  std::vector<double> c_;  // the slopes phi is taken with
  PowerLawFit fit_;
};
}  // namespace

PowerLawFit fit_power_law(const std::function<std::vector<double>(double)>& simulate, const std::vector<double>& measured,
                          const FitControl& ctl) {
  return PowerLawFitter(simulate, measured, ctl).fit();
}

std::vector<double> simulated_rates(const Config& c, const std::vector<double>& loads, double A, double B,
                                    const std::vector<fs::path>& dirs, bool arrest_is_zero) {
  const int n = static_cast<int>(loads.size());
  std::vector<double> rates(n, 0.0);
  run_side_by_side(n, [&](int k) {
    const double lam = loads[k];
    try {
      Config r = c;
      r.loading.lambda_bulk = lam;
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
    } catch (const std::exception& e) {
      throw SolverError(fmt::format("fatigue run at lambda_bulk {:g} (A = {:.6g}, B = {:.6g}): {}", lam, A, B, e.what()));
    }
  });
  return rates;
}

FatigueFitResult fit_fatigue_law(const Config& cfg, const fs::path& runs_dir, const FitProgress& progress) {
  const auto& cal = cfg.calibration;
  const std::vector<RatePoint> data = experiment_data(cfg);
  std::vector<double> measured;
  for (const double l : cal.fit_loads) measured.push_back(measured_at(data, l));
  FatigueFitResult out;
  FitControl ctl;
  ctl.a_trial = out.a_trial = cfg.fatigue.A;
  ctl.B0 = cfg.fatigue.B;
  ctl.tolerance = cal.fit_tolerance;
  auto simulate = [&](double B) {
    const auto t = Clock::now();
    std::vector<double> r = simulated_rates(cfg, cal.fit_loads, ctl.a_trial, B);
    out.runs += static_cast<int>(r.size());
    if (progress) progress(B, r, std::chrono::duration<double>(Clock::now() - t).count());
    return r;
  };
  out.fit = fit_power_law(simulate, measured, ctl);
  // Final runs with the fitted law at every load with data: the fit loads (a check of A's closed
  // form) and the predictions.
  std::vector<double> loads;
  std::vector<fs::path> dirs;
  for (const auto& d : data) {
    loads.push_back(d.lambda_bulk);
    if (!runs_dir.empty()) dirs.push_back(runs_dir / fmt::format("lambda_{:.4f}", d.lambda_bulk));
  }
  // The fit loads cannot arrest here (A does not change which bonds break); a prediction can.
  const std::vector<double> sim = simulated_rates(cfg, loads, out.fit.A, out.fit.B, dirs, true);
  out.runs += static_cast<int>(sim.size());
  for (std::size_t k = 0; k < data.size(); ++k) {
    bool is_fit = false;
    for (const double l : cal.fit_loads) is_fit = is_fit || same_load(l, data[k].lambda_bulk);
    out.loads.push_back({data[k].lambda_bulk, is_fit, data[k].dadN, sim[k]});
  }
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
