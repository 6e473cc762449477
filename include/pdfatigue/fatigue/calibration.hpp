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
  int bonds_torn = 0;         // bonds torn for want of an equilibrium (fatigue.break_inverted)
};

struct StudyResult {
  std::vector<TipRecord> records;
  int initial_solver_iterations = 0;
  double wall_s = 0.0;
  std::size_t bond_steps = 0;
  double kernel_s = 0.0;
  std::string stopped;  // with keep_partial: why the study ended before its target (else empty)
};

// keep_partial: a solve that fails or an iteration limit ends the study with the records so far
// and the reason in `stopped`, instead of throwing.
StudyResult tip_stretch_study(Model& m, const CalibrationConfig& opt,
                              const std::function<void(const TipRecord&)>& progress = {}, bool keep_partial = false);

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

// The study on a fresh model of the scene at `lambda_bulk`.
StudyResult tip_stretch_at(const Config& c, double lambda_bulk,
                           const std::function<void(const TipRecord&)>& progress = {}, bool keep_partial = false);

// The crack-tip energy eps(lambda_tip) (Sec. 5.2) of a study: the periodic mean of its tip
// stretches (returned in *pm if given) put into mu/2 (l^2 + 2/l - 3) [J/m^3].
double tip_energy(const Config& c, const StudyResult& s, PeriodicMean* pm = nullptr);

// Fast fracture: the bond energy at which a crack at this study's load can no longer arrest -
// the smallest, over the steady iterations (from the tip stretch's transient end, periodic_mean),
// of the largest bond energy at the tip (TipRecord::max_stretch) [J/m^3]. A crack at a load whose
// trough is at or above eps_c finds a bond at or above it in every configuration of its lattice
// period and runs; below, it arrests in the coolest one. `periods` (if given) returns how many
// whole lattice periods the steady part holds (fewer than 3: not a measurement).
double trough_energy(const Config& c, const StudyResult& s, int* periods = nullptr);

// material.fracture_energy Gamma as fatigue.eps_c: the trough energy of the crack-tip study at
// the load lambda_c where H W(lambda_c) = Gamma (Eq. 2-3), as the paper turns G0 into eps_inf
// at the threshold load. Where that study does not hold 3 steady lattice periods on the grid
// (its solves fail at such loads), eps_c is extrapolated linearly in G from the two highest of
// the studies at G = 0.75, 0.5 and 0.3 Gamma that do (run side by side); `how` says which.
// Throws InputError (the toughness is beyond this grid: set fatigue.eps_c) if fewer than two do.
struct CriticalEnergy {
  double fracture_energy = 0.0;  // Gamma [J/m^2]
  double lambda_c = 0.0;         // H W(lambda_c) = Gamma
  double eps_c = 0.0;            // [J/m^3]
  bool extrapolated = false;
  struct Point {
    double lambda_bulk, G, trough;  // G = H W(lambda_bulk) [J/m^2], trough_energy [J/m^3]
    int periods;
    std::string stopped;
  };
  std::vector<Point> studies;  // every study run (lambda_c's first, when it was run)
  std::string how;             // one line: how eps_c was found
  double wall_s = 0.0;
};
CriticalEnergy critical_energy(const Config& c, double fracture_energy,
                               const std::function<void(double, const TipRecord&)>& progress = {});
// The extrapolation alone (what critical_energy falls back on), for comparing the two.
CriticalEnergy critical_energy_extrapolated(const Config& c, double fracture_energy,
                                            const std::function<void(double, const TipRecord&)>& progress = {});

// Writes tip_stretch.csv for one study.
void write_tip_csv(const std::string& file, const StudyResult& s);

// Table 1 (Sec. 5.1-5.2): the study at the threshold load and at calibration.loads, side by side
// (side_by_side.hpp); eps_inf = the threshold row's tip energy; B and R^2 of the log-log fit
// da/dN = c (eps_tip - eps_inf)^B of the other rows with the experimental rates of Eq. 4.
// `progress(load, record)` (if set) sees every breaking iteration. The command `calibrate`
// (cli/commands.hpp) writes its files.
struct Table1Row {
  double lambda_bulk = 0.0, lambda_tip = 0.0;
  double eps_bulk = 0.0, eps_tip = 0.0;  // Eq. 2 and Sec. 5.2 [J/m^3]
  double dadN = 0.0;                     // Eq. 4 (corrected) [mm/cycle]
  PeriodicMean pm;
};
struct Table1Result {
  std::vector<Table1Row> rows;       // the threshold row first
  std::vector<StudyResult> studies;  // one per row
  double eps_inf = 0.0, B = 0.0, B_R2 = 0.0;  // B, R^2 NaN with fewer than two rows above it
  int parallel = 1, threads_per_load = 1;
};
Table1Result table1_study(const Config& c, const std::function<void(double, const TipRecord&)>& progress = {});

}  // namespace pdf
