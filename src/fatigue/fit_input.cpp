// The fatigue-law fit's input (fatigue_fit.hpp): the measured rates of a scene, and the
// refusals of calibration input the fit cannot use.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "pdfatigue/fatigue/fatigue.hpp"
#include "pdfatigue/fatigue/fatigue_fit.hpp"
#include "pdfatigue/model/errors.hpp"

namespace pdf {

namespace {
// The largest horizon the fatigue-law fit accepts, as a share of the sheet's height.
constexpr double kMaxHorizonShare = 0.16;

// Loads equal to the 4 decimals of their run directories (lambda_1.6000).
bool same_to_4_decimals(double a, double b) { return fmt::format("{:.4f}", a) == fmt::format("{:.4f}", b); }

std::string loads_text(const std::vector<RatePoint>& data) {
  std::vector<double> l;
  for (const auto& d : data) l.push_back(d.lambda_bulk);
  return fmt::format("[{}]", fmt::join(l, ", "));
}
}  // namespace

double measured_at(const std::vector<RatePoint>& data, double lambda) {
  for (const auto& d : data)
    if (same_load(d.lambda_bulk, lambda)) return d.dadN;
  return -1.0;
}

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
  // On a sheet whose height is only a few horizons the tip's field spans the sheet: the simulated
  // rates there belong to the grid (100 x 20, delta = 0.15 H, is the coarsest the sweep of
  // perf/calibration_grids.sh fits).
  if (c.delta() > kMaxHorizonShare * c.geometry.height)
    throw InputError(fmt::format(
        "{}: the horizon ({:.3g} mm = peridynamics.horizon_factor {:g} x dx) is {:.0f} % of geometry.height, more than the "
        "fatigue-law fit accepts ({:.0f} %: the crack tip's field would span the sheet); accepted: geometry.ny >= {} at "
        "this horizon_factor (with geometry.nx scaled alike)",
        src, 1e3 * c.delta(), c.peridynamics.horizon_factor, 100.0 * c.delta() / c.geometry.height, 100.0 * kMaxHorizonShare,
        static_cast<int>(std::ceil(c.peridynamics.horizon_factor / kMaxHorizonShare - 1e-9))));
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
  if (cal.fit_eps_inf && fl.size() < 3)
    throw InputError(fmt::format("{}: key calibration.fit_eps_inf = true fits eps_inf, A and B, but calibration.fit_loads = "
                                 "{} has {} loads; accepted: at least three fit loads, each with data in {} (loads {})",
                                 src, fl_text, fl.size(), data_key, loads_text(data)));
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

void check_threshold_start(const Config& c) {
  if (c.calibration.fit_eps_inf && !(c.fatigue.eps_inf > 0.0))
    throw InputError(fmt::format("{}: key calibration.fit_eps_inf = true searches eps_inf in [0, 2 x fatigue.eps_inf], "
                                 "but fatigue.eps_inf = {:g}; accepted: fatigue.eps_inf > 0 (calibrate writes one)",
                                 c.source, c.fatigue.eps_inf));
}

}  // namespace pdf
