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
// B is the root of phi(B) = sum_i res_i(B) c_i (res_i = y_i - s_i - log A(B), c_i = ds_i/dB
// minus its mean, so phi = -1/2 dS/dB). The slopes c_i come from a straight line through every
// (B, s_i) evaluated so far (s_i is close to linear in B, g ~ (d eps)^B), so the small jumps of
// a discrete crack's rate (a few 0.1 % as B changes) do not steer the steps; for two loads phi
// is proportional to the misfit of the rate ratio, whatever the slopes. Secant steps bracket
// the root, then Illinois regula falsi (slopes frozen) narrows the bracket until it, or the
// next step, is within calibration.fit_tolerance of B (the bracket end of smaller |phi| is the
// fit), or until an evaluation matches every fit load's measured rate within that tolerance
// (with A at its best; for two loads this is the usual end). The simulated rates jump by a few
// 0.1 % as B moves (the crack advances by whole bonds), so a tolerance below that only costs
// evaluations. One evaluation = one
// fatigue run per fit load, run side by side (side_by_side.hpp); every run is deterministic on
// any thread count, so the fit is too.
//
// eps_inf stays the scene's (the static crack-tip threshold, `calibrate` or calibrate-all).
#pragma once

#include <filesystem>
#include <functional>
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
// when it is empty. Sorted by load.
std::vector<RatePoint> experiment_data(const Config& c);

// Refuses (InputError naming the file, the key and what is accepted) calibration input the fit
// cannot use: fewer than two fit loads, a fit load twice or without data, data at or below the
// threshold load (calibration.threshold_load, or where G = fatigue_threshold), a load twice in
// the data, an Eq. 4 rate that is not positive, a window that is empty or longer than the
// ligament, no notch.
void check_fit_input(const Config& c);

// One evaluation of the fit: B, the simulated rates at the fit loads with A = a_trial, the
// sum of squares of the log misfit (A at its best for this B).
struct FitEvaluation {
  double B = 0.0;
  std::vector<double> rates;
  double misfit = 0.0;
};
struct PowerLawFit {
  double A = 0.0, B = 0.0;  // B of the best evaluation, A in closed form from its rates
  int best = 0;             // index into history
  std::vector<FitEvaluation> history;
};
struct FitControl {
  double a_trial = 1.0;     // A of the simulations (the rates scale with it exactly)
  double B0 = 1.0;          // start; the second evaluation is at 0.8 B0
  double tolerance = 5e-3;  // stop when the bracket on B is narrower than this share of B, or
                            // every fit load's rate is matched within this share
  int max_evaluations = 16;
  double B_min = 0.02, B_max = 10.0;
};
// The fit itself, on any simulator: simulate(B) returns the rates at the fit loads for A =
// a_trial. Throws SolverError if the rates do not depend on B or the fit has not converged in
// max_evaluations or no B in [B_min, B_max] fits (the message lists the evaluations).
PowerLawFit fit_power_law(const std::function<std::vector<double>(double B)>& simulate,
                          const std::vector<double>& measured, const FitControl& ctl);

// The scene's simulated da/dN [mm/cycle] at each load for the fatigue law (A, B): one fatigue
// run of calibration.fit_extension per load, side by side, with no files unless `dirs` names a
// directory per load (crack_growth.csv and checkpoint.bin). A run that fails or gives no rate
// throws SolverError naming its load; so does one that arrests, unless `arrest_is_zero`, when
// its rate is 0.
std::vector<double> simulated_rates(const Config& c, const std::vector<double>& loads, double A, double B,
                                    const std::vector<std::filesystem::path>& dirs = {}, bool arrest_is_zero = false);

// The whole fit on a scene (check_fit_input first): A and B fitted at calibration.fit_loads
// (eps_inf as the scene has it), then one final run per load with data at the fitted law, the
// fit loads as a check and the others as predictions (a prediction that arrests is a rate of 0); with `runs_dir`, each final run writes
// runs_dir/lambda_<load>/crack_growth.csv. `progress` (if set) is told each evaluation: B, the
// rates at A = a_trial and its wall seconds. The commands calibrate-fatigue and calibrate-all
// (cli/commands.hpp) write its files.
struct FitLoad {
  double lambda_bulk = 0.0;
  bool fit = false;        // a fit load (else predicted)
  double measured = 0.0;   // da/dN of the experiment [mm/cycle]
  double simulated = 0.0;  // da/dN of the fitted law's run [mm/cycle]; 0 if it arrested
};
struct FatigueFitResult {
  PowerLawFit fit;
  std::vector<FitLoad> loads;  // every load with data, by load
  double a_trial = 0.0;
  int runs = 0;                // fatigue runs in all
};
using FitProgress = std::function<void(double B, const std::vector<double>& rates, double seconds)>;
FatigueFitResult fit_fatigue_law(const Config& c, const std::filesystem::path& runs_dir, const FitProgress& progress = {});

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
