// Crack-tip stretch calibration (paper Sec. 5.1-5.2, Table 1).
//
// The study: at equilibrium under lambda_bulk, break the n active intact bonds of largest
// stretch (bonds between sheet points; ties broken by bond index), re-solve from the previous
// equilibrium, repeat until the tip has advanced target_advance. Recorded per iteration: the
// mean stretch of the n bonds broken (measured at the equilibrium before they break) - the
// "crack-tip stretch" - and the tip position (model.hpp crack_tip_x) after breaking.
//
// A solve that diverges is retried from the last equilibrium with twice the fictitious density
// (up to 3 times, i.e. 8x), then reported. Not thread safe on one Model; separate Models may
// run concurrently.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdfatigue/model/model.hpp"

namespace pdf {

struct TipRecord {
  int iteration = 0;
  double tip_stretch = 0.0;  // mean stretch of the bonds broken in this iteration
  double max_stretch = 0.0;  // largest of them
  double tip_x = 0.0;        // crack tip after breaking [m]
  int bonds_broken = 0;
  int solver_iterations = 0;  // of the re-solve that followed
  int retries = 0;            // divergence recoveries in that re-solve
};

struct StudyResult {
  std::vector<TipRecord> records;
  int initial_solver_iterations = 0;
  double wall_s = 0.0;
  std::size_t bond_steps = 0;
  double kernel_s = 0.0;
};

StudyResult tip_stretch_study(Model& m, const CalibrationConfig& opt,
                              const std::function<void(const TipRecord&)>& progress = {});

// Mean over whole periods after the initial transient.
//  period:    from the tip positions - the number of iterations per dx of crack advance over
//             the second half of the run (the fluctuation's period is the lattice: one dx), and
//             rounded to whole iterations;
//  transient: ends at the first window (one period long) whose mean lies within
//             max(3 sigma, 2 %) of the mean of the last half's whole periods (sigma: the std
//             of those period means);
//  mean:      over whole periods from the transient's end; spread: std of the period means.
struct PeriodicMean {
  int period = 0;
  int transient_end = 0;  // first iteration counted (0-based index into the series)
  int periods = 0;
  double mean = 0.0;
  double spread = 0.0;
};
PeriodicMean periodic_mean(const std::vector<double>& series, int period);
int lattice_period(const std::vector<TipRecord>& r, double dx);

// Stretch at which G = H W(lambda) (Eq. 2-3) equals g_threshold.
double threshold_stretch(double mu, double height, double g_threshold);

// The threshold row's load: calibration.threshold_load, or where H W = fatigue_threshold.
double threshold_load(const Config& c);

// The study on a fresh model of the scene at `lambda_bulk` (progress on stderr unless quiet).
StudyResult tip_stretch_at(const Config& c, double lambda_bulk, bool quiet);

// The crack-tip energy eps(lambda_tip) (Sec. 5.2) of a study: the periodic mean of its tip
// stretches (returned in *pm if given) put into mu/2 (l^2 + 2/l - 3) [J/m^3].
double tip_energy(const Config& c, const StudyResult& s, PeriodicMean* pm = nullptr);

// Writes tip_stretch.csv for one study.
void write_tip_csv(const std::string& file, const StudyResult& s);

// `pdfatigue calibrate`: the threshold load and calibration.loads, Table 1, eps_inf and B.
struct CalibrateOptions {
  std::string scene;
  std::string out;
  std::vector<std::string> overrides;
  bool quiet = false;
};
nlohmann::json calibrate(const CalibrateOptions& opt);

}  // namespace pdf
