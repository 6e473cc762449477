// Fitting the fatigue law (Eq. 14) to measured crack growth rates, and predicting other loads.
//
// The model's crack growth rate at a load is what a fatigue run of the scene gives: da/dN_sim
// = least-squares slope of da against N over fatigue.fit_from <= da <= calibration.fit_extension.
// Its structure (fatigue.hpp): A only sets the unit of N, so da/dN_sim(A, B) = A g(B) exactly,
// with g the rate per unit A. So B alone is found from rate ratios, and A in closed form:
//
//   s_i(B) = log g_i(B) at the fit loads i, y_i = log of the measured rate;
//   for a given B, the best log A = mean_i (y_i - s_i(B))   (exact for two loads);
//   B minimises sum_i (y_i - s_i(B) - log A(B))^2  (for two loads: the root of s_1 - s_2 = y_1 - y_2).
//
// The simulated rate of a discrete lattice is rough: as B moves a different bond breaks first,
// and the rate jumps by a few 0.1 % to a few % (more on coarse grids), so the rate ratios need not
// change monotonically with B and a root search on them can step the wrong way. So the fit
// measures that roughness and smooths over it (fit_power_law's class comment in
// fatigue_fit.cpp):
//   1. the roughness sigma_i of each fit load's log rate: its spread over FitControl::shifts
//      runs at B0 whose notch tips are shifted by k/shifts of dx (k = 0 .. shifts - 1), so that
//      the lattice meets the crack at different phases;
//   2. a coarse bracket (B0 and half or twice it), then a smooth model of log rate against B
//      through every evaluation (a least-squares line, a parabola from four distinct B), whose
//      best B is evaluated next until it settles within the larger of calibration.fit_tolerance
//      x B and half its spread;
//   3. accepted when the evaluation nearest the model's B matches every fit load within the
//      larger of 3 sigma_i and the tolerance; B is that evaluation's (of the scene's own notch)
//      and A in closed form from its rates, so the final runs repeat a run the fit has seen.
// B's spread is sqrt(sum_i c_i^2 sigma_i^2) / sum_i c_i^2 (c_i: the model's slopes ds_i/dB less
// their mean), log A's sqrt(sum sigma_i^2 / n^2 + (mean slope x B's spread)^2): one standard
// deviation each, from the roughness alone.
// Where the lattice is rough (B's spread above calibration.max_B_spread x B with one run per
// evaluation), the rate of the scene's own notch is not the gel's: a notch shifted by a third of
// dx can grow a few per cent faster over the whole window (100 x 20: 7-9 % at 1.55, over a window
// of 4 mm and of 8 mm alike). Then every evaluation runs all the shifts and the fit uses their
// mean log rate (the rate averaged over the lattice's phases), whose roughness is sigma_i /
// sqrt(shifts), sigma_i pooled over every evaluation's shifts. One evaluation = one fatigue run per fit load, run
// side by side (side_by_side.hpp); every run is deterministic on any thread count, so the fit
// is too.
//
// eps_inf stays the scene's (the static crack-tip threshold, `calibrate` or calibrate-all), unless
// calibration.fit_eps_inf: then fit_power_law_threshold searches eps_inf too (its comment).
#pragma once

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdfatigue/fatigue/calibration.hpp"
#include "pdfatigue/model/config.hpp"

namespace pdf {

// One measured rate: da/dN [mm/cycle] at lambda_bulk.
struct RatePoint {
  double lambda_bulk = 0.0, dadN = 0.0;
};

// The scene's measured rates: calibration.experiment, or Eq. 4 (corrected) at calibration.loads
// when it is empty. Sorted by load (fit_input.cpp, with the checks below).
std::vector<RatePoint> experiment_data(const Config& c);

// Two loads are the same within round-off.
inline bool same_load(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(a)); }
// The measured rate at `lambda` in `data`, or a negative number if there is none.
double measured_at(const std::vector<RatePoint>& data, double lambda);

// Refuses (InputError naming the file, the key and what is accepted) calibration input the fit
// cannot use: fewer than two fit loads, a fit load twice or without data, data at or below the
// threshold load (calibration.threshold_load, or where G = fatigue_threshold), a load twice in
// the data, an Eq. 4 rate that is not positive, a window that is empty or longer than the
// ligament, no notch.
void check_fit_input(const Config& c);

// With calibration.fit_eps_inf, the start of the search (fatigue.eps_inf) must be positive:
// InputError naming both keys otherwise. calibrate-all sets it from its crack-tip study first.
void check_threshold_start(const Config& c);

// One evaluation of the fit: B, the simulated rates at the fit loads with A = a_trial, the
// sum of squares of the log misfit (A at its best for this B).
struct FitEvaluation {
  double B = 0.0;
  int shift = 0;  // the notch shift of this evaluation (0: the scene's notch)
  std::vector<double> rates;
  double misfit = 0.0;
};
struct PowerLawFit {
  double A = 0.0, B = 0.0;      // B of the smooth model, A in closed form from the model at B
  double B_spread = 0.0;        // one standard deviation of B from the rates' roughness
  double log_A_spread = 0.0;    // ... of log A
  std::vector<double> roughness;  // per fit load: sigma_i, the spread of its log rate over the shifts
  std::vector<double> slopes;     // per fit load: the model's d log rate / dB at B
  int shifts = 1;                 // notch shifts at B0: evaluation shift k moved the notch k/shifts dx
  int averaged = 1;               // shifts averaged per point of the fit (1 or shifts)
  int best = 0;                   // index into history: the evaluation (shift 0) nearest B
  double misfit = 0.0;            // of the accepted point: sum of squared log misfits at the fit loads
  // One standard deviation of the fitted (averaged) log rate at fit load i.
  double rate_sigma(std::size_t i) const { return roughness[i] / std::sqrt(static_cast<double>(averaged)); }
  std::vector<FitEvaluation> history;
};
struct FitControl {
  double a_trial = 1.0;     // A of the simulations (the rates scale with it exactly)
  double B0 = 1.0;          // start; the coarse bracket's second evaluation is at half (or twice) B0
  double tolerance = 5e-3;  // B settles within this share of B; the floor of the match at the fit loads
  int shifts = 3;           // notch shifts at B0 that measure the roughness (1: none, sigma = 0)
  int max_evaluations = 16;  // points of the fit (an averaged point counts once)
  double B_min = 0.02, B_max = 10.0;
  // Average every evaluation over the shifts: 0 = once B's spread exceeds max_B_spread x B,
  // 1 = never, >= 2 = from the start.
  int average = 0;
  double max_B_spread = 0.10;
  // Known roughness sigma_i (one per fit load): no shifted evaluations, the first is at B0 alone.
  std::vector<double> roughness;
};
// The fit itself, on any simulator: simulate(B, shift) returns the rates at the fit loads for
// A = a_trial with the notch shifted by shift/shifts of dx. Throws SolverError if the rates do
// not depend on B, the fit has not converged in max_evaluations, no B in [B_min, B_max] fits,
// or the evaluation at the model's B misses the measured rates by more than their roughness
// (the message lists the evaluations).
PowerLawFit fit_power_law(const std::function<std::vector<double>(double B, int shift)>& simulate,
                          const std::vector<double>& measured, const FitControl& ctl);
// The same with a simulator that has no shifts (sigma = 0: the tolerance alone is the match).
PowerLawFit fit_power_law(const std::function<std::vector<double>(double B)>& simulate,
                          const std::vector<double>& measured, const FitControl& ctl);

// eps_inf as data (calibration.fit_eps_inf, at least three fit loads): the rates per unit A
// depend on B and eps_inf, so for each trial eps_inf the fit above gives B, A and the misfit left
// (the sum of squared log residuals at the fit loads); eps_inf minimises that misfit, by golden
// sections over [0, eps_max] (`outer` evaluations after the one at eps_start, each fit warm
// started at the last B, the roughness measured once, at the first eps_inf that fits). An
// eps_inf at which the fit fails (a fit load arrests: eps_inf above its tip energy; no B fits)
// counts as an infinite misfit. eps_inf's spread: from the curvature k of a parabola through the
// best evaluations, sqrt(mean sigma_i^2 / k) (the eps_inf at which the misfit rises by one
// roughness squared), at least the final bracket's half width.
struct ThresholdEvaluation {
  double eps_inf = 0.0, misfit = INFINITY, A = 0.0, B = 0.0;  // misfit infinite where the fit failed
  std::string failure;                                           // why, then
};
struct ThresholdFit {
  double eps_start = 0.0;           // the scene's (static) eps_inf
  PowerLawFit at_start;             // the fit there (empty history if it failed)
  bool start_fitted = false;
  double eps_inf = 0.0, eps_inf_spread = 0.0;
  PowerLawFit fit;                  // the fit at eps_inf
  std::vector<ThresholdEvaluation> scan;  // in order of evaluation, the start first
};
using ThresholdSimulator = std::function<std::vector<double>(double B, double eps_inf, int shift)>;
ThresholdFit fit_power_law_threshold(const ThresholdSimulator& simulate, const std::vector<double>& measured,
                                     const FitControl& ctl, double eps_start, double eps_max, int outer = 10);

// The scene's simulated da/dN [mm/cycle] at each load for the fatigue law (A, B): one fatigue
// run of calibration.fit_extension per load, side by side, with no files unless `dirs` names a
// directory per load (crack_growth.csv and checkpoint.bin). A run that fails or gives no rate
// throws SolverError naming its load; so does one that arrests, unless `arrest_is_zero`, when
// its rate is 0.
// `shift`: the notch tip moved by that many dx (geometry.notch_length), for the roughness.
std::vector<double> simulated_rates(const Config& c, const std::vector<double>& loads, double A, double B,
                                    const std::vector<std::filesystem::path>& dirs = {}, bool arrest_is_zero = false,
                                    double shift = 0.0);

// The whole fit on a scene (check_fit_input first): A and B fitted at calibration.fit_loads
// (eps_inf as the scene has it), then one final run per load with data at the fitted law, the
// fit loads as a check and the others as predictions (a prediction that arrests is a rate of 0); with `runs_dir`, each final run writes
// runs_dir/lambda_<load>/crack_growth.csv. `progress` (if set) is told each evaluation: B, its notch
// shift, the rates at A = a_trial and its wall seconds. The commands calibrate-fatigue and calibrate-all
// (cli/commands.hpp) write its files.
struct FitLoad {
  double lambda_bulk = 0.0;
  bool fit = false;        // a fit load (else predicted)
  double measured = 0.0;   // da/dN of the experiment [mm/cycle]
  double simulated = 0.0;  // da/dN of the fitted law's run [mm/cycle]; 0 if it arrested
  // One standard deviation of log simulated: a prediction's own roughness (its runs at the notch
  // shifts) with what the fit's uncertainty gives there (A and B correlated: the slope of log
  // rate in B at the load less the fit loads' mean, times B's spread, and the fit loads' mean
  // roughness); a fit load's roughness. Where the fit averaged over the notch shifts, `simulated`
  // is the shifts' mean and `spread` that of the mean (one run's over sqrt(shifts)).
  double spread = 0.0;
  // The same for one run of the scene's own notch (what a life run from calibrated.toml is):
  // `spread` unless the fit averaged.
  double run_spread = 0.0;
};
struct FatigueFitResult {
  PowerLawFit fit;
  double eps_inf = 0.0;            // of the law: the scene's, or fitted (threshold)
  std::optional<ThresholdFit> threshold;  // with calibration.fit_eps_inf
  std::vector<FitLoad> loads;  // every load with data, by load
  double a_trial = 0.0;
  int runs = 0;                // fatigue runs in all
};
using FitProgress = std::function<void(double B, int shift, const std::vector<double>& rates, double seconds)>;
using ThresholdProgress = std::function<void(double eps_inf)>;  // a new trial eps_inf
FatigueFitResult fit_fatigue_law(const Config& c, const std::filesystem::path& runs_dir, const FitProgress& progress = {},
                                 const ThresholdProgress& threshold_progress = {});

// eps_inf of the scene's grid: the crack-tip energy (tip_energy) of the crack-tip study at the
// threshold load (threshold_load). Throws SolverError naming the load if the study fails.
struct ThresholdEnergy {
  double lambda_bulk = 0.0;
  StudyResult study;
  PeriodicMean pm;
  double eps_inf = 0.0;
};
ThresholdEnergy threshold_energy(const Config& c, const std::function<void(const TipRecord&)>& progress = {});

}  // namespace pdf
