// eps_inf as data (fatigue_fit.hpp, fit_power_law_threshold): golden sections over the
// threshold, each trial a fit of A and B by fit_power_law.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "pdfatigue/fatigue/fatigue_fit.hpp"
#include "pdfatigue/model/errors.hpp"

namespace pdf {

ThresholdFit fit_power_law_threshold(const ThresholdSimulator& simulate, const std::vector<double>& measured,
                                     const FitControl& ctl, double eps_start, double eps_max, int outer) {
  ThresholdFit out;
  out.eps_start = eps_start;
  FitControl c = ctl;
  std::vector<PowerLawFit> fits;  // per scan entry (empty where it failed)
  auto at = [&](double e) -> double {
    ThresholdEvaluation t;
    t.eps_inf = e;
    PowerLawFit f;
    try {
      f = fit_power_law([&](double B, int shift) { return simulate(B, e, shift); }, measured, c);
      t.misfit = f.misfit;
      t.A = f.A;
      t.B = f.B;
      if (c.roughness.empty()) c.roughness = f.roughness;  // measured once
      if (c.average == 0) c.average = f.averaged;          // decided once
      c.B0 = f.B;  // the next fit starts here
    } catch (const SolverError& x) {
      t.failure = x.what();
    }
    out.scan.push_back(t);
    fits.push_back(f);
    return t.misfit;
  };
  at(eps_start);
  out.start_fitted = std::isfinite(out.scan[0].misfit);
  out.at_start = fits[0];
  // Golden sections over [0, eps_max].
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double a = 0.0, b = eps_max;
  double x1 = b - g * (b - a), x2 = a + g * (b - a);
  double f1 = at(x1), f2 = at(x2);
  for (int k = 2; k < outer; ++k) {
    if (f1 <= f2) {
      b = x2, x2 = x1, f2 = f1;
      x1 = b - g * (b - a);
      f1 = at(x1);
    } else {
      a = x1, x1 = x2, f1 = f2;
      x2 = a + g * (b - a);
      f2 = at(x2);
    }
  }
  std::size_t best = 0;
  for (std::size_t k = 1; k < out.scan.size(); ++k)
    if (out.scan[k].misfit < out.scan[best].misfit) best = k;
  if (!std::isfinite(out.scan[best].misfit)) {
    std::string why;
    for (const auto& t : out.scan) why += fmt::format("\n  eps_inf {:.5g}: {}", t.eps_inf, t.failure);
    throw SolverError(fmt::format("eps_inf fit: no eps_inf in [0, {:.5g}] J/m^3 gives a fit of A and B:{}", eps_max, why));
  }
  out.eps_inf = out.scan[best].eps_inf;
  out.fit = fits[best];
  // The curvature: a least-squares parabola through the (up to) five evaluations nearest the best.
  std::vector<std::size_t> near;
  for (std::size_t k = 0; k < out.scan.size(); ++k)
    if (std::isfinite(out.scan[k].misfit)) near.push_back(k);
  std::sort(near.begin(), near.end(), [&](std::size_t p, std::size_t q) {
    return std::abs(out.scan[p].eps_inf - out.eps_inf) < std::abs(out.scan[q].eps_inf - out.eps_inf);
  });
  if (near.size() > 5) near.resize(5);
  double half = 0.5 * (b - a);
  double spread = half;
  if (near.size() >= 3) {
    // misfit = c0 + c1 d + c2 d^2 with d = eps - eps_best, by the normal equations.
    double S[5] = {0, 0, 0, 0, 0}, T[3] = {0, 0, 0};
    for (const std::size_t k : near) {
      const double d = (out.scan[k].eps_inf - out.eps_inf) / eps_max, y = out.scan[k].misfit;
      double p = 1.0;
      for (int q = 0; q < 5; ++q) S[q] += p, p *= d;
      T[0] += y, T[1] += y * d, T[2] += y * d * d;
    }
    const Eigen::Matrix3d M{{S[0], S[1], S[2]}, {S[1], S[2], S[3]}, {S[2], S[3], S[4]}};
    const Eigen::Vector3d coef = M.fullPivLu().solve(Eigen::Vector3d(T[0], T[1], T[2]));
    double var = 0.0;
    for (std::size_t i = 0; i < out.fit.roughness.size(); ++i)
      var += out.fit.rate_sigma(i) * out.fit.rate_sigma(i) / static_cast<double>(out.fit.roughness.size());
    if (coef[2] > 0.0 && var > 0.0) spread = std::max(spread, eps_max * std::sqrt(var / coef[2]));
  }
  out.eps_inf_spread = spread;
  return out;
}

}  // namespace pdf
