// The fit of the fatigue law's B and A on any simulator (fatigue_fit.hpp, fit_power_law): the
// roughness over notch shifts, the smooth model of log rate against B, the averaging over the
// shifts where the rates are rough, and the acceptance of an evaluated B.
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "pdfatigue/fatigue/fatigue_fit.hpp"
#include "pdfatigue/model/errors.hpp"

namespace pdf {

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

// The smooth model of the simulated log rates: per fit load, s_i(B) = c0_i + c1_i B, a
// weighted least-squares line through every evaluation, weight 1 / (1 + ((B_k - Bc) / h)^2)
// around the current estimate Bc. h is three spreads of B where the rates are rough (the line
// then averages over the roughness: a different bond breaking first as B moves), and shrinks to
// 10 x calibration.fit_tolerance x Bc where they are smooth (the line is then a local secant and the fit exact).
struct SmoothModel {
  std::vector<std::array<double, 2>> coef;  // per load: c0, c1
  double value(std::size_t i, double B) const { return coef[i][0] + coef[i][1] * B; }
  double slope(std::size_t i, double) const { return coef[i][1]; }
};

SmoothModel smooth_model(const std::vector<FitEvaluation>& h, std::size_t n, double Bc, double width) {
  SmoothModel m;
  m.coef.assign(n, {0.0, 0.0});
  double sw = 0.0, sb = 0.0;
  std::vector<double> w;
  for (const auto& e : h) {
    const double x = width > 0.0 ? (e.B - Bc) / width : 0.0;
    w.push_back(1.0 / (1.0 + x * x));
    sw += w.back();
    sb += w.back() * e.B;
  }
  const double mb = sb / sw;
  double sbb = 0.0;
  for (std::size_t k = 0; k < h.size(); ++k) sbb += w[k] * (h[k].B - mb) * (h[k].B - mb);
  for (std::size_t i = 0; i < n; ++i) {
    double ms = 0.0, sbs = 0.0;
    for (std::size_t k = 0; k < h.size(); ++k) ms += w[k] * std::log(h[k].rates[i]) / sw;
    for (std::size_t k = 0; k < h.size(); ++k) sbs += w[k] * (h[k].B - mb) * (std::log(h[k].rates[i]) - ms);
    const double c1 = sbb > 0.0 ? sbs / sbb : 0.0;
    m.coef[i] = {ms - c1 * mb, c1};
  }
  return m;
}

// The model's misfit at B: sum of squares of y_i - s_i(B) - log A(B), A at its best.
double model_misfit(const SmoothModel& m, const std::vector<double>& y, double B) {
  const std::size_t n = y.size();
  double mean = 0.0;
  for (std::size_t i = 0; i < n; ++i) mean += (y[i] - m.value(i, B)) / static_cast<double>(n);
  double S = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = y[i] - m.value(i, B) - mean;
    S += r * r;
  }
  return S;
}
}  // namespace

namespace {
// The fit of fit_power_law as named steps: evaluations kept in `fit.history`.
//   1. The roughness: at B0, one evaluation per notch shift (FitControl::shifts); the spread of
//      each fit load's log rate over them is that load's roughness sigma_i.
//   2. A coarse bracket: the next evaluation at half (or twice) B0.
//   3. The smooth model through every evaluation; its best B (the minimum of the model misfit
//      over [B_min, B_max]) is evaluated next, until it moves by less than the larger of
//      tolerance x B and half its spread, inside the range evaluated.
//   4. Accepted when the evaluation nearest B matches every fit load within the larger of
//      3 sigma_i and the tolerance, at that evaluation's B (finish); the spread of B is sqrt(sum c_i^2 sigma_i^2)
//      / sum c_i^2 with c_i the model's slopes less their mean, that of log A follows.
//   Averaging: once the spread of B at step 3 exceeds max_B_spread x B, every point of the model
//   is the mean log rate over all the shifts at its B (the last B evaluated completed first),
//   sigma_i is pooled over every B's shifts and the points' roughness is sigma_i / sqrt(shifts).
class PowerLawFitter {
 public:
  PowerLawFitter(const std::function<std::vector<double>(double, int)>& simulate, const std::vector<double>& measured,
                 const FitControl& ctl)
      : simulate_(simulate), ctl_(ctl), n_(measured.size()) {
    for (const double r : measured) y_.push_back(std::log(r));
  }

  PowerLawFit fit() {
    const double B0 = std::clamp(ctl_.B0, ctl_.B_min, ctl_.B_max);
    const int shifts = fit_.shifts = std::max(1, ctl_.shifts);
    avg_ = ctl_.average >= 2 ? shifts : 1;
    if (ctl_.roughness.size() == n_ && avg_ == 1) {
      evaluate(B0, 0);
      fit_.roughness = ctl_.roughness;
    } else {
      evaluate_point(B0, shifts);
      roughness(shifts);
    }
    const double B1 = clamp_step(B0, 0.5 * B0);
    evaluate_point(B1 < B0 ? B1 : clamp_step(B0, 2.0 * B0), avg_);
    double previous = NAN, Bc = B0;
    for (;;) {
      update_points();
      // The spread from an unweighted line sets the width of the weighted one.
      const double spread0 = B_spread(smooth_model(pts_, n_, Bc, 0.0), Bc);
      const SmoothModel m = smooth_model(pts_, n_, Bc, std::max(3.0 * spread0, 10.0 * ctl_.tolerance * Bc));
      const double B = best_B(m);
      const double spread = B_spread(m, B);
      Bc = B;
      // Too rough for one run per point: from here every point averages over the shifts (the
      // last evaluation's B completed, so that the model has two points to start from).
      if (avg_ == 1 && ctl_.average == 0 && shifts >= 2 && spread > ctl_.max_B_spread * B) {
        avg_ = shifts;
        const double last = h().back().B;
        complete_point(h().front().B, avg_);  // B0 (a known roughness ran it at shift 0 alone)
        complete_point(last, avg_);
        previous = NAN;
        continue;
      }
      const double lo = min_B(), hi = max_B();
      const double close = std::max(ctl_.tolerance * B, 0.5 * spread);
      const bool inside = B >= lo - close && B <= hi + close;
      const bool edge = B <= ctl_.B_min * (1.0 + ctl_.tolerance) || B >= ctl_.B_max * (1.0 - ctl_.tolerance);
      if (edge && nearest_distance(B) <= ctl_.tolerance * B)
        throw SolverError(fmt::format("fatigue-law fit: no B in [{:g}, {:g}] matches the measured rate ratios ({})",
                                      ctl_.B_min, ctl_.B_max, history_text()));
      // Settled: B moved less than `close` since the last model (or lands on an evaluation), inside
      // the range evaluated, and the evaluation nearest it agrees with the model.
      const bool settled = std::isfinite(previous) && (std::abs(B - previous) <= close || nearest_distance(B) <= close);
      if (inside && settled && agrees(pts_[nearest(B)], m, B)) return finish(m, B, spread);
      previous = B;
      // The model's B, at most a factor 2 from the evaluation nearest it.
      evaluate_point(clamp_step(pts_[nearest(B)].B, B), avg_);
    }
  }

 private:
  std::vector<FitEvaluation>& h() { return fit_.history; }
  const std::vector<FitEvaluation>& h() const { return fit_.history; }

  std::string history_text() const {
    std::string t;
    for (const auto& e : fit_.history) t += fmt::format(" B {:.5g}{}: misfit {:.3e};", e.B, e.shift ? fmt::format(" (shift {})", e.shift) : "", e.misfit);
    return t;
  }

  // One point at B: its evaluations at the shifts 0 .. count - 1.
  void evaluate_point(double B, int count) {
    for (int k = 0; k < count; ++k) evaluate(B, k);
  }
  // The shifts 0 .. count - 1 that B does not have yet.
  void complete_point(double B, int count) {
    for (int k = 0; k < count; ++k) {
      bool done = false;
      for (const auto& e : h()) done = done || (e.B == B && e.shift == k);
      if (!done) evaluate(B, k);
    }
  }

  // A B and shift evaluated before are not run again (the runs are deterministic): the record
  // is repeated, so that it weighs in the model again.
  const FitEvaluation& evaluate(double B, int shift) {
    if (static_cast<int>(h().size()) >= ctl_.max_evaluations * avg_)
      throw SolverError(fmt::format("fatigue-law fit: B has not settled within {} evaluations{} ({} next B {:.5g}); "
                                    "raise calibration.fit_tolerance or lengthen calibration.fit_extension",
                                    h().size(), avg_ > 1 ? fmt::format(" (up to {} points averaged over {} notch shifts)", ctl_.max_evaluations, avg_) : "",
                                    history_text(), B));
    for (std::size_t j = 0; j < h().size(); ++j)
      if (h()[j].B == B && h()[j].shift == shift) {
        h().push_back(FitEvaluation(h()[j]));
        return h().back();
      }
    FitEvaluation e;
    e.B = B;
    e.shift = shift;
    e.rates = simulate_(B, shift);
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

  // sigma_i: the sample standard deviation of log rate over the shifts of a B, pooled over every
  // B that has them all (B0 alone until the fit averages).
  void roughness(int shifts) {
    fit_.roughness.assign(n_, 0.0);
    if (shifts < 2) return;
    const std::vector<std::vector<std::size_t>> groups = complete_groups(shifts, true);
    for (std::size_t i = 0; i < n_; ++i) {
      double ss = 0.0;
      for (const auto& g : groups) {
        double mean = 0.0;
        for (const std::size_t k : g) mean += std::log(h()[k].rates[i]) / shifts;
        for (const std::size_t k : g) {
          const double d = std::log(h()[k].rates[i]) - mean;
          ss += d * d;
        }
      }
      fit_.roughness[i] = std::sqrt(ss / (static_cast<double>(groups.size()) * (shifts - 1)));
    }
  }

  // The evaluations (indices into history, by shift) of every B that has all `shifts` shifts, in
  // the order of their evaluation at shift 0 (a B once if `unique`, else as often as repeated).
  std::vector<std::vector<std::size_t>> complete_groups(int shifts, bool unique = false) const {
    std::vector<std::vector<std::size_t>> groups;
    for (std::size_t j = 0; j < h().size(); ++j) {
      if (h()[j].shift != 0) continue;
      bool seen = false;
      for (std::size_t k = 0; k < j; ++k) seen = seen || (h()[k].B == h()[j].B && h()[k].shift == 0);
      if (unique && seen) continue;
      std::vector<std::size_t> g(static_cast<std::size_t>(shifts), h().size());
      for (std::size_t k = 0; k < h().size(); ++k)
        if (h()[k].B == h()[j].B && h()[k].shift < shifts) g[static_cast<std::size_t>(h()[k].shift)] = k;
      if (std::find(g.begin(), g.end(), h().size()) == g.end()) groups.push_back(g);
    }
    return groups;
  }

  // The points the model goes through: every evaluation, or, averaging, one point per B with
  // all the shifts (once, however often it was run), at their mean log rate (roughness pooled
  // over them).
  void update_points() {
    if (avg_ == 1) {
      pts_ = h();
      return;
    }
    roughness(avg_);
    pts_.clear();
    for (const auto& g : complete_groups(avg_, true)) {
      FitEvaluation p;
      p.B = h()[g[0]].B;
      p.rates.assign(n_, 0.0);
      for (std::size_t i = 0; i < n_; ++i) {
        double mean = 0.0;
        for (const std::size_t k : g) mean += std::log(h()[k].rates[i]) / avg_;
        p.rates[i] = std::exp(mean);
      }
      std::vector<double> res;
      log_misfit(y_, p.rates, res);
      for (const double r : res) p.misfit += r * r;
      pts_.push_back(p);
    }
  }

  double sigma(std::size_t i) const { return fit_.roughness[i] / std::sqrt(static_cast<double>(avg_)); }

  double min_B() const {
    double b = INFINITY;
    for (const auto& e : pts_) b = std::min(b, e.B);
    return b;
  }
  double max_B() const {
    double b = -INFINITY;
    for (const auto& e : pts_) b = std::max(b, e.B);
    return b;
  }
  std::size_t nearest(double B) const {
    std::size_t k = 0;
    for (std::size_t j = 1; j < pts_.size(); ++j)
      if (std::abs(pts_[j].B - B) < std::abs(pts_[k].B - B)) k = j;
    return k;
  }
  double nearest_distance(double B) const { return std::abs(pts_[nearest(B)].B - B); }

  double clamp_step(double from, double to) const {
    return std::clamp(to, std::max(ctl_.B_min, 0.5 * from), std::min(ctl_.B_max, 2.0 * from));
  }

  // The model's slopes less their mean at B (A absorbs a common slope).
  std::vector<double> relative_slopes(const SmoothModel& m, double B) const {
    std::vector<double> c(n_);
    double mean = 0.0;
    for (std::size_t i = 0; i < n_; ++i) mean += (c[i] = m.slope(i, B)) / static_cast<double>(n_);
    for (double& x : c) x -= mean;
    return c;
  }

  // The minimum of the model misfit over [B_min, B_max]: a scan of 400 points in log B, then
  // golden sections around the best.
  double best_B(const SmoothModel& m) const {
    const std::vector<double> c = relative_slopes(m, pts_[0].B);
    double cc = 0.0;
    for (const double x : c) cc += x * x;
    if (!(cc > 1e-12))
      throw SolverError(fmt::format("fatigue-law fit: the simulated rate ratios do not change with B ({}), so B "
                                    "cannot be fitted: are the fit loads distinct enough?", history_text()));
    const double l0 = std::log(ctl_.B_min), l1 = std::log(ctl_.B_max);
    constexpr int kScan = 400;
    int best = 0;
    double Sbest = INFINITY;
    for (int k = 0; k <= kScan; ++k) {
      const double S = model_misfit(m, y_, std::exp(l0 + (l1 - l0) * k / kScan));
      if (S < Sbest) Sbest = S, best = k;
    }
    double a = l0 + (l1 - l0) * std::max(0, best - 1) / kScan, b = l0 + (l1 - l0) * std::min(kScan, best + 1) / kScan;
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    for (int it = 0; it < 80; ++it) {
      const double x1 = b - g * (b - a), x2 = a + g * (b - a);
      if (model_misfit(m, y_, std::exp(x1)) <= model_misfit(m, y_, std::exp(x2))) b = x2;
      else a = x1;
    }
    return std::exp(0.5 * (a + b));
  }

  double B_spread(const SmoothModel& m, double B) const {
    const std::vector<double> c = relative_slopes(m, B);
    double cc = 0.0, cs = 0.0;
    for (std::size_t i = 0; i < n_; ++i) {
      cc += c[i] * c[i];
      cs += c[i] * c[i] * sigma(i) * sigma(i);
    }
    return cc > 0.0 ? std::sqrt(cs) / cc : 0.0;
  }

  double allowed(std::size_t i) const { return std::max(3.0 * sigma(i), std::log1p(ctl_.tolerance)); }

  // The evaluation's log misfit at every fit load (A at its best) within allowed() of the
  // model's at B: the model describes the rates there.
  bool agrees(const FitEvaluation& e, const SmoothModel& m, double B) const {
    std::vector<double> res, rm(n_);
    log_misfit(y_, e.rates, res);
    double mean = 0.0;
    for (std::size_t i = 0; i < n_; ++i) mean += (y_[i] - m.value(i, B)) / static_cast<double>(n_);
    for (std::size_t i = 0; i < n_; ++i) rm[i] = y_[i] - m.value(i, B) - mean;
    // The evaluation sits at its own B: compare at it through the model's slopes.
    const std::vector<double> c = relative_slopes(m, B);
    for (std::size_t i = 0; i < n_; ++i)
      if (std::abs(res[i] - (rm[i] - c[i] * (e.B - B))) > allowed(i)) return false;
    return true;
  }

  // Accepts the evaluation (of the scene's own notch) nearest the model's best B, which agrees
  // with the model within the roughness: its B, and A from its own rates, so that the fit's final
  // runs repeat an evaluation instead of running a B the fit has not seen, where the rate can
  // jump (another bond breaking first) by more than the roughness measured at B0 (200 x 40 at a
  // fixed horizon: a fit load 7 % off, docs/validation.md).
  PowerLawFit finish(const SmoothModel& m, double B_model, double spread) {
    std::size_t k = nearest(B_model);
    for (std::size_t j = 0; j < pts_.size(); ++j)
      if (pts_[j].shift == 0 && (pts_[k].shift != 0 || std::abs(pts_[j].B - B_model) < std::abs(pts_[k].B - B_model))) k = j;
    const FitEvaluation& e = pts_[k];
    bool grows = e.shift == 0;
    for (const double r : e.rates) grows = grows && r > 0.0;
    const double B = grows ? e.B : B_model;
    // Two loads fix A and B exactly: the model must reach the measured rate ratio (more loads
    // leave the data's own misfit, which is reported).
    if (n_ == 2) {
      double mean = 0.0;
      for (std::size_t i = 0; i < n_; ++i) mean += (y_[i] - m.value(i, B)) / 2.0;
      const double r = y_[0] - m.value(0, B) - mean;
      if (std::abs(r) > std::min(allowed(0), allowed(1)))
        throw SolverError(fmt::format(
            "fatigue-law fit: no B matches the measured rate ratio: the simulated ratios come closest at B = {:.5g}, "
            "{:.2g} % off, more than three times their roughness and calibration.fit_tolerance = {:g} ({})", B,
            100.0 * std::abs(std::expm1(2.0 * r)), ctl_.tolerance, history_text()));
    }
    fit_.best = 0;
    for (std::size_t j = 0; j < h().size(); ++j)
      if (h()[j].B == e.B && h()[j].shift == 0) {
        fit_.best = static_cast<int>(j);
        break;
      }
    fit_.misfit = e.misfit;
    fit_.averaged = avg_;
    fit_.B = B;
    fit_.B_spread = spread;
    double mean = 0.0, slope = 0.0, var = 0.0;
    for (std::size_t i = 0; i < n_; ++i) {
      mean += (y_[i] - (grows ? std::log(e.rates[i]) : m.value(i, B))) / static_cast<double>(n_);
      slope += m.slope(i, B) / static_cast<double>(n_);
      var += sigma(i) * sigma(i) / static_cast<double>(n_ * n_);
    }
    fit_.A = ctl_.a_trial * std::exp(mean);
    fit_.log_A_spread = std::sqrt(var + slope * slope * spread * spread);
    fit_.slopes.resize(n_);
    for (std::size_t i = 0; i < n_; ++i) fit_.slopes[i] = m.slope(i, B);
    return fit_;
  }

  const std::function<std::vector<double>(double, int)>& simulate_;
  const FitControl& ctl_;
  const std::size_t n_;
  std::vector<double> y_;  // log of the measured rates
  PowerLawFit fit_;
  int avg_ = 1;                     // shifts averaged per point
  std::vector<FitEvaluation> pts_;  // the points of the model (update_points)
};
}  // namespace

PowerLawFit fit_power_law(const std::function<std::vector<double>(double, int)>& simulate,
                          const std::vector<double>& measured, const FitControl& ctl) {
  return PowerLawFitter(simulate, measured, ctl).fit();
}

PowerLawFit fit_power_law(const std::function<std::vector<double>(double)>& simulate, const std::vector<double>& measured,
                          const FitControl& ctl) {
  FitControl one = ctl;
  one.shifts = 1;
  return PowerLawFitter([&](double B, int) { return simulate(B); }, measured, one).fit();
}

}  // namespace pdf
