// The paper's published numbers that pdfatigue's outputs are compared with, in one place.
// They are reference values only: no computation uses them. Runs emit them into summary.json
// (fatigue runs: "paper_cycles_at_da_mm", "paper_A_per_kJ_per_m3"; `calibrate`: "paper" with
// Table 1), and viz/figures reads them from there. Units as printed in the paper.
#pragma once

namespace pdf::paper {

// Fig. 7 / 8: crack extension [mm] and the cycles at which the paper reaches it (lambda 1.65).
inline constexpr double kMilestonesMm[] = {5.0, 10.0, 15.0};
inline constexpr double kCyclesAtMilestone[] = {2564.0, 5211.0, 7782.0};

// Sec. 5.3: A after calibration [per kJ/m^3, B = 1]; Table 1's threshold energy [J/m^3].
inline constexpr double kA_per_kJ_per_m3 = 1.74e-3;
inline constexpr double kEpsInf = 7540.0;

// Table 1 as printed (eps in kJ/m^3, da/dN in 1e-4 mm/cycle). The threshold row is listed under
// both candidate threshold loads: the printed 1.495 and 1.395, where G = 7.03 J/m^2
// (docs/paper-errata.md).
struct Table1Row {
  double lambda_bulk, lambda_tip, eps_bulk, eps_tip, dadN;
};
inline constexpr Table1Row kTable1[] = {{1.395, 2.68, 0.70, 7.54, 0.0},   {1.495, 2.68, 0.70, 7.54, 0.0},
                                        {1.55, 3.42, 1.25, 14.20, 10.92}, {1.60, 3.63, 1.45, 16.41, 14.94},
                                        {1.65, 3.88, 1.67, 19.21, 19.18}};

}  // namespace pdf::paper
