// Force kernel: per-bond deformation gradient, stress and force density (Eq. 7, 9, 12), then
// per-point force (Eq. 6), on the CSR layout of bonds.hpp.
//
//   F_xi = [sum_{m in BAF, intact} w_m V_m (y_m - y_i) (x) xi_m] K_xi^-1          (Eq. 7)
//   t_xi = 1/2 (phi_xi/phi) w P(F_xi) K_xi^-1 xi  = P(F_xi) a_xi                    (Eq. 9)
//   f_i  = sum_j (t_ij - t_ji) V_j                                                   (Eq. 6)
//
// Per owner, one prefix sum of (u_m - u_i) (x) g_m over its family; a bond's sum over its
// bond-associated family is then a difference of prefix sums per run (bonds.hpp), and
// F = I + (that sum) K^-1, since the same sum over y - y_i = xi + u - u_i gives K + it.
//
// Owner computes: point i writes only its own bonds' t (pass 1) and its own f (pass 2), so the
// loops need no atomics and every sum runs in a fixed order: results are bitwise identical for
// any OMP_NUM_THREADS. No allocation. Call from outside any parallel region.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "pdfatigue/model/model.hpp"

namespace pdf {

struct ForceStatus {
  bool ok = true;
  // Smallest bond index whose F had no plane-stress state (J <= 0 or no convergence).
  std::uint32_t bad_bond = std::numeric_limits<std::uint32_t>::max();
};

// Wall time of the two passes, accumulated (for `pdfatigue bench`).
struct ForceTiming {
  double bond_pass_s = 0.0;   // pass 1: F, P, t per bond
  double point_pass_s = 0.0;  // pass 2: f per point
};

// Pass 1 + pass 2 (pass 1 also leaves each point's mean W(F_xi) over its active bonds in m.w).
// On failure t of the bad bonds is zero and status.ok is false.
ForceStatus compute_forces(Model& m, ForceTiming* timing = nullptr);

// The same passes on part of the sheet: pass 1 for the bonds of `owners`, then pass 2 for the
// points in `rows`; everything else keeps what the last evaluation left. After u changed only
// on a set P of points, owners = rows = P and one family hop around it give every point's f at
// the new u: a bond's F reads u at its owner and its bond-associated members, which lie in both
// ends' families, so only bonds with both ends within a hop of P change (the other bonds' z are
// not refined again, so f can differ from compute_forces' in the last bits). Per point the same
// operations as compute_forces: any thread count gives the same bits.
ForceStatus compute_forces_of(Model& m, const std::vector<std::uint32_t>& owners,
                              const std::vector<std::uint32_t>& rows);

// compute_forces where the last whole evaluation (compute_forces) was at this u bit for bit and
// only the bonds of a few points changed since (refresh_shapes after break_bond, fade_bond,
// fade_force: Model::changed_since_forces): compute_forces_of on those points as owners and
// one family hop as rows (a bond's t depends on its owner's bonds alone; f_i on i's bonds and
// the reverse ones). f then equals compute_forces' to the last bits (the other bonds' z are not
// refined again). The re-solve after a fatigue step starts with it: a few hundred points
// instead of the sheet. Otherwise (u moved, no evaluation, too many changed), compute_forces.
// `bond_steps`, if given, receives the number of bonds evaluated.
ForceStatus compute_forces_since(Model& m, std::size_t* bond_steps = nullptr);

// The state a whole evaluation left at this u and z, without refining z: t = P(F, z) a, f and
// w, to the bit, and the record compute_forces_since starts from. For a resumed run (the
// checkpoint holds u and z, not t): it then goes on as the uninterrupted run did.
void restore_forces(Model& m);

// F_xi of one bond at the current displacement (Eq. 7); zero if the bond is inactive.
Mat2 bond_deformation_gradient(const Model& m, std::uint32_t b);

// F_xi of every bond of point i (F[k] for bond offset[i] + k; zero if inactive), building the
// owner's current bond vectors once. F must hold offset[i+1] - offset[i] entries.
void point_deformation_gradients(const Model& m, std::size_t i, Mat2* F);

// Strain energy of the sheet per unit thickness [J/m]: sum over free points of V_i times the mean
// of W(F_xi) over their active bonds (the strain_energy_density of point_stress_fields). The
// fatigue loop's energy release rate G = -dPi/da at fixed grips (fatigue.hpp) reads it after
// every re-solve; one pass over the bonds, the same on any number of threads.
double sheet_strain_energy(const Model& m);

// The same sum from the last force evaluation (compute_forces, compute_forces_of), which
// leaves every point's mean W(F_xi) over its active bonds in m.w: O(points) instead of a pass
// over the bonds. Equals sheet_strain_energy to round-off (z of one more Newton step there)
// when that evaluation was at the current u and bond state; a solve ends on an evaluation at
// its u, so SolveResult::energy is this (solver.hpp).
double evaluated_strain_energy(const Model& m);

// Point fields for output: the bond-averaged P (over active bonds) and the average of the
// bonds' W(F_xi) [J/m^3]. Slow path (allocates); not for the step loop.
void point_stress_fields(const Model& m, std::vector<Mat2>& P, std::vector<double>& W);

// Mean F_xi over the active bonds of free points inside the box given as fractions of the
// sheet ([fx0, fx1] of length, [fy0, fy1] of height): the measured "far field".
Mat2 mean_deformation(const Model& m, double fx0, double fx1, double fy0, double fy1);

}  // namespace pdf
