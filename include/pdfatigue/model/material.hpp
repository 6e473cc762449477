// Slightly compressible neo-Hookean material in 2D plane stress (paper Eq. 11-13, corrected).
//
// 3D energy (Eq. 11):  W = mu/2 (J3^(-2/3) tr C3 - 3) + K/8 (J3 - 1/J3)^2,
// with the in-plane 2x2 F, J = det F, C = F^T F, and C3 = diag(C, C33), J3 = J sqrt(C33).
// Plane stress eliminates C33 through dW/dC33 = 0 (Eq. 13 as corrected in docs/paper-errata.md):
//   mu J^(-2/3) (2/3 C33^(2/3) - 1/3 C33^(-1/3) tr C) + K/4 (C33 J^2 - C33^(-1) J^(-2)) = 0
// and the first Piola-Kirchhoff stress of the reduced energy is (Eq. 12, corrected)
//   P = mu J^(-2/3) C33^(-1/3) (F - C33 F^(-T)).
// Computed in z = C33^(1/3) J^(2/3) = J3^(2/3), which removes every cube root: Eq. 13 reads
//   g(z) = mu (2/3 z^2 / J^2 - trC / (3 z)) + K/4 (z^3 - z^-3) = 0
// and P = (mu / z) (F - z^3 J^-2 F^(-T)), W = mu/2 ((trC + C33) / z - 3) + K/8 (z^1.5 - z^-1.5)^2,
// with C33 = z^3 / J^2. z = 1 is the incompressible state (J3 = 1).
//
// Units: moduli in Pa, P and W in Pa = J/m^3. All functions are pure, allocation free and safe
// to call from any number of threads. Preconditions: mu > 0, K > 0. A deformation with J <= 0
// or non-finite entries has no plane-stress state; the functions report that through the
// returned status instead of producing NaN.
#pragma once

#include <algorithm>
#include <cfloat>
#include <cmath>

#include <Eigen/Dense>

namespace pdf {

using Mat2 = Eigen::Matrix2d;
using Vec2 = Eigen::Vector2d;

struct NeoHookean {
  double mu = 0.0;  // shear modulus [Pa]
  double K = 0.0;   // bulk modulus [Pa]
};

enum class MaterialStatus { ok, non_positive_jacobian, no_convergence };

struct PlaneStressState {
  double z = 1.0;  // z = C33^(1/3) J^(2/3): the unknown of the Newton iteration
  MaterialStatus status = MaterialStatus::ok;
  int iterations = 0;
  double c33(double J) const { return z * z * z / (J * J); }
};

// One evaluation of Eq. 13 (corrected) at z for J = det F and trC = tr(F^T F): g(z), 1 / g'(z),
// the Newton step d = g / g' and the Halley finish z - d (1 + d g'' / 2g'), whose error is
// O(d^3) ~ 1e-15 z for |d| <= 1e-5 z (`close`). Branch free, so a loop over bonds vectorises
// (src/model/kernel.cpp); J <= 0 gives meaningless numbers, which the callers test for first.
struct PlaneStressStep {
  double g, idg, d, halley;
  bool close;
};
inline PlaneStressStep plane_stress_step(const NeoHookean& m, double J, double trC, double z) {
  const double aJ = 2.0 / 3.0 * m.mu / (J * J), b = 0.25 * m.K, tc3 = m.mu * trC / 3.0;
  const double iz = 1.0 / z, z2 = z * z, iz3 = iz * iz * iz;
  PlaneStressStep s;
  s.g = aJ * z2 - tc3 * iz + b * (z2 * z - iz3);
  const double dg = 2.0 * aJ * z + tc3 * iz * iz + 3.0 * b * (z2 + iz3 * iz);
  s.idg = 1.0 / dg;
  s.d = s.g * s.idg;
  const double d2g = 2.0 * aJ - 2.0 * tc3 * iz3 + 6.0 * b * (z - 2.0 * iz3 * iz * iz);
  s.halley = z - s.d * (1.0 + 0.5 * s.d * d2g * s.idg);
  s.close = std::abs(s.d) <= 1e-5 * z;
  return s;
}

// The starting guess of solve_plane_stress: z0, or the incompressible z = 1 if z0 is <= 0 or
// not finite.
inline double plane_stress_start(double z0) { return (z0 > 0.0) & (z0 <= DBL_MAX) ? z0 : 1.0; }

// Solves Eq. 13 (corrected) for z, given J = det F and trC = tr(F^T F). g(z) is strictly
// increasing on z > 0 and runs from -inf to +inf, so the root is unique. Newton steps are kept
// inside a bracket that every evaluation shrinks; a step that leaves the bracket is replaced by
// bisection (or by halving/doubling while one side is still open). `z0` is the starting guess
// (the bond's previous z; see plane_stress_start). Close to the root (the usual case: z0 is the
// bond's z of the previous force evaluation) it finishes with the Halley step; the root may
// sit on a bracket end, so that is tested before bracketing.
inline PlaneStressState solve_plane_stress(const NeoHookean& m, double J, double trC, double z0) {
  PlaneStressState st;
  if (!(J > 0.0) || !std::isfinite(J) || !std::isfinite(trC)) {
    st.status = MaterialStatus::non_positive_jacobian;
    return st;
  }
  double lo = 0.0, hi = HUGE_VAL;
  double z = plane_stress_start(z0);
  for (int it = 1; it <= 100; ++it) {
    const PlaneStressStep s = plane_stress_step(m, J, trC, z);
    if (s.g == 0.0 || s.close) {
      st.z = s.g == 0.0 ? z : s.halley;
      st.iterations = it;
      return st;
    }
    if (s.g > 0.0) hi = z; else lo = z;
    double next = z - s.d;
    if (!(next > lo && next < hi)) {
      if (hi == HUGE_VAL) next = 2.0 * z;
      else if (lo == 0.0) next = 0.5 * z;
      else next = 0.5 * (lo + hi);
    }
    z = next;
  }
  st.z = z;
  st.status = MaterialStatus::no_convergence;
  st.iterations = 100;
  return st;
}

// A 2x2 tensor as four named scalars, for the force kernel's hot loop: the compiler keeps it
// in registers, where element-wise Eigen initialisers of a Mat2 go through the stack and stall
// on store forwarding.
struct Tensor2 {
  double xx, xy, yx, yy;
  double det() const { return xx * yy - xy * yx; }
  double squared_norm() const { return xx * xx + xy * xy + yx * yx + yy * yy; }
  Vec2 operator*(const Vec2& v) const { return Vec2(xx * v.x() + xy * v.y(), yx * v.x() + yy * v.y()); }
};

// First Piola-Kirchhoff stress (Eq. 12 corrected) at a solved state z, given J = det F:
// P = (mu / z) (F - z^3 J^-2 F^-T), with F^-T = [[F11, -F10], [-F01, F00]] / J.
// One division: with q = 1 / (z J^3), mu / z = mu J^3 q and C33 / J = z^3 / J^3 = z^4 q.
inline Tensor2 pk1_stress(const NeoHookean& m, const Tensor2& F, double J, double z) {
  const double J3 = J * J * J, z2 = z * z;
  const double q = 1.0 / (z * J3);
  const double a = m.mu * J3 * q, c = z2 * z2 * q;
  return {a * (F.xx - c * F.yy), a * (F.xy + c * F.yx), a * (F.yx + c * F.xy), a * (F.yy - c * F.xx)};
}

inline Mat2 pk1_stress(const NeoHookean& m, const Mat2& F, double J, double z) {
  const Tensor2 P = pk1_stress(m, Tensor2{F(0, 0), F(0, 1), F(1, 0), F(1, 1)}, J, z);
  Mat2 out;
  out << P.xx, P.xy, P.yx, P.yy;
  return out;
}

// The tangent dP/dF at F (solved state z), in closed form: D[k] = dP/dF_k for the components
// k = xx, xy, yx, yy of F. P = alpha F - beta cof F with alpha = mu / z, beta = mu z^2 / J^3 and
// cof F = J F^-T; z(F) follows from g(z; J, trC) = 0, so dz = -(g_J dJ + g_t dtrC) / g_z with
// dJ = cof F : dF, dtrC = 2 F : dF.
inline void pk1_tangent(const NeoHookean& m, const Tensor2& F, double J, double z, Tensor2 D[4]) {
  const double iJ = 1.0 / J, iz = 1.0 / z, z2 = z * z, iz3 = iz * iz * iz;
  const double alpha = m.mu * iz, beta = m.mu * z2 * iJ * iJ * iJ;
  const double trC = F.squared_norm();
  const double gz = 4.0 / 3.0 * m.mu * z * iJ * iJ + m.mu * trC / 3.0 * iz * iz + 0.75 * m.K * (z2 + iz3 * iz);
  const double gJ = -4.0 / 3.0 * m.mu * z2 * iJ * iJ * iJ, gt = -m.mu / 3.0 * iz;
  const Tensor2 C{F.yy, -F.yx, -F.xy, F.xx};  // cof F
  const double Fk[4] = {F.xx, F.xy, F.yx, F.yy}, Ck[4] = {C.xx, C.xy, C.yx, C.yy};
  // d(cof F)/dF_k for k = xx, xy, yx, yy: cof F = [[F_yy, -F_yx], [-F_xy, F_xx]].
  const Tensor2 dC[4] = {{0, 0, 0, 1}, {0, 0, -1, 0}, {0, -1, 0, 0}, {1, 0, 0, 0}};
  for (int k = 0; k < 4; ++k) {
    const double dz = -(gJ * Ck[k] + gt * 2.0 * Fk[k]) / gz;
    const double da = -m.mu * iz * iz * dz;
    const double db = m.mu * (2.0 * z * iJ * iJ * iJ * dz - 3.0 * z2 * iJ * iJ * iJ * iJ * Ck[k]);
    Tensor2& Dk = D[k];
    Dk = {da * F.xx - db * C.xx - beta * dC[k].xx, da * F.xy - db * C.xy - beta * dC[k].xy,
          da * F.yx - db * C.yx - beta * dC[k].yx, da * F.yy - db * C.yy - beta * dC[k].yy};
    (k == 0 ? Dk.xx : k == 1 ? Dk.xy : k == 2 ? Dk.yx : Dk.yy) += alpha;  // alpha E_k
  }
}

// Largest Frobenius norm over the four columns of the tangent dP/dF (pk1_tangent) at F: the
// stiffness bound of the ADR fictitious density.
inline double pk1_tangent_bound(const NeoHookean& m, const Tensor2& F, double J, double z) {
  Tensor2 D[4];
  pk1_tangent(m, F, J, z, D);
  double best = 0.0;
  for (int k = 0; k < 4; ++k) best = std::max(best, D[k].squared_norm());
  return std::sqrt(best);
}

// Reduced strain energy density W(F) = W3(F, C33(F)) (Eq. 11) at a solved state z [J/m^3],
// given J = det F and trC = tr(F^T F). With J3 = z^1.5, (J3 - 1/J3)^2 = (z^3 - 1)^2 / z^3: no
// square root, branch free (the force kernel's material batch vectorises it).
inline double strain_energy(const NeoHookean& m, double J, double trC, double z) {
  const double z3 = z * z * z, c33 = z3 / (J * J), d = z3 - 1.0;
  return 0.5 * m.mu * ((trC + c33) / z - 3.0) + 0.125 * m.K * d * d / z3;
}
inline double strain_energy(const NeoHookean& m, const Mat2& F, double z) {
  return strain_energy(m, F.determinant(), F.squaredNorm(), z);
}

// Convenience: P(F) with a fresh solve. Returns false (P untouched) when F has no state.
// `z_out` receives the solved z.
inline bool pk1_stress(const NeoHookean& m, const Mat2& F, Mat2& P, double* z_out = nullptr) {
  const double J = F.determinant();
  const PlaneStressState st = solve_plane_stress(m, J, F.squaredNorm(), -1.0);
  if (st.status != MaterialStatus::ok) return false;
  P = pk1_stress(m, F, J, st.z);
  if (z_out) *z_out = st.z;
  return true;
}

// Energy of the bond-level 1D model used by the fatigue law (paper Sec. 5.2): a bond at
// stretch lambda is taken as uniaxial incompressible, principal stretches (lambda,
// lambda^-1/2, lambda^-1/2):  eps = mu/2 (lambda^2 + 2/lambda - 3).
inline double bond_energy_density(double mu, double lambda) {
  return 0.5 * mu * (lambda * lambda + 2.0 / lambda - 3.0);
}

}  // namespace pdf
