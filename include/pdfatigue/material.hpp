// Slightly compressible neo-Hookean material in 2D plane stress (paper Eq. 11-13, corrected).
//
// 3D energy (Eq. 11):  W = mu/2 (J3^(-2/3) tr C3 - 3) + K/8 (J3 - 1/J3)^2,
// with the in-plane 2x2 F, J = det F, C = F^T F, and C3 = diag(C, C33), J3 = J sqrt(C33).
// Plane stress eliminates C33 through dW/dC33 = 0 (Eq. 13 as corrected in NOTES.md item 1):
//   mu J^(-2/3) (2/3 C33^(2/3) - 1/3 C33^(-1/3) tr C) + K/4 (C33 J^2 - C33^(-1) J^(-2)) = 0
// and the first Piola-Kirchhoff stress of the reduced energy is (Eq. 12, corrected)
//   P = mu J^(-2/3) C33^(-1/3) (F - C33 F^(-T)).
//
// Units: moduli in Pa, P and W in Pa = J/m^3. All functions are pure, allocation free and safe
// to call from any number of threads. Preconditions: mu > 0, K > 0. A deformation with J <= 0
// or non-finite entries has no plane-stress state; the functions report that through the
// returned status instead of producing NaN.
#pragma once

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
  double s = 1.0;  // s = C33^(1/3); the unknown of the Newton iteration
  double jm23 = 1.0;  // J^(-2/3), for pk1_stress
  MaterialStatus status = MaterialStatus::ok;
  int iterations = 0;
};

// Solves Eq. 13 (corrected) for s = C33^(1/3), given J = det F and trC = tr(F^T F).
// Written in s, g(s) = mu J^(-2/3) (2/3 s^2 - trC/(3 s)) + K/4 (s^3 J^2 - 1/(s^3 J^2)) is
// strictly increasing on s > 0 and runs from -inf to +inf, so the root is unique. Newton steps
// are kept inside a bracket that every evaluation shrinks; a step that leaves the bracket is
// replaced by bisection (or by halving/doubling while one side is still open).
// `s0` is the starting guess (the previous value of this bond, or J^(-2/3) for an
// incompressible start).
inline PlaneStressState solve_plane_stress(const NeoHookean& m, double J, double trC, double s0) {
  PlaneStressState st;
  if (!(J > 0.0) || !std::isfinite(J) || !std::isfinite(trC)) {
    st.status = MaterialStatus::non_positive_jacobian;
    return st;
  }
  const double cj = std::cbrt(J);
  const double jm23 = 1.0 / (cj * cj);
  st.jm23 = jm23;
  const double J2 = J * J, iJ2 = 1.0 / J2;
  const double a = m.mu * jm23, b = 0.25 * m.K, tc3 = trC / 3.0;
  double lo = 0.0, hi = HUGE_VAL;
  double s = (s0 > 0.0 && std::isfinite(s0)) ? s0 : jm23;
  for (int it = 1; it <= 100; ++it) {
    const double is = 1.0 / s, s2 = s * s, s3 = s2 * s, is3J = is * is * is * iJ2;
    const double g = a * (2.0 / 3.0 * s2 - tc3 * is) + b * (s3 * J2 - is3J);
    const double dg = a * (4.0 / 3.0 * s + tc3 * is * is) + b * (3.0 * s2 * J2 + 3.0 * is3J * is);
    if (g == 0.0) {
      st.s = s;
      st.iterations = it;
      return st;
    }
    const double d = g / dg;
    // Newton converges quadratically: once its step is below 1e-9 s, the iterate after it is
    // accurate to round-off (the root may sit on a bracket end, so test before bracketing).
    if (std::abs(d) <= 1e-9 * s) {
      st.s = s - d;
      st.iterations = it;
      return st;
    }
    if (g > 0.0) hi = s; else lo = s;
    double next = s - d;
    if (!(next > lo && next < hi)) {
      if (hi == HUGE_VAL) next = 2.0 * s;
      else if (lo == 0.0) next = 0.5 * s;
      else next = 0.5 * (lo + hi);
    }
    s = next;
  }
  st.s = s;
  st.status = MaterialStatus::no_convergence;
  st.iterations = 100;
  return st;
}

// First Piola-Kirchhoff stress (Eq. 12 corrected) at a solved plane-stress state, given
// J = det F and jm23 = J^(-2/3) (the kernel's fast path: no further cube roots).
inline Mat2 pk1_stress(const NeoHookean& m, const Mat2& F, double J, double jm23, double s) {
  const double c33J = s * s * s / J;
  Mat2 P;  // mu J^(-2/3) s^-1 (F - C33 F^-T), with F^-T = [[F11, -F10], [-F01, F00]] / J
  const double a = m.mu * jm23 / s;
  P << a * (F(0, 0) - c33J * F(1, 1)), a * (F(0, 1) + c33J * F(1, 0)),
      a * (F(1, 0) + c33J * F(0, 1)), a * (F(1, 1) - c33J * F(0, 0));
  return P;
}
inline Mat2 pk1_stress(const NeoHookean& m, const Mat2& F, double s) {
  const double J = F.determinant();
  const double cj = std::cbrt(J);
  return pk1_stress(m, F, J, 1.0 / (cj * cj), s);
}

// Reduced strain energy density W(F) = W3(F, C33(F)) (Eq. 11) at a solved state [J/m^3].
inline double strain_energy(const NeoHookean& m, const Mat2& F, double s) {
  const double J = F.determinant();
  const double c33 = s * s * s;
  const double trC = F.squaredNorm();
  const double J3 = J * std::sqrt(c33);
  const double d = J3 - 1.0 / J3;
  return 0.5 * m.mu * (std::pow(J3, -2.0 / 3.0) * (trC + c33) - 3.0) + 0.125 * m.K * d * d;
}

// Convenience: P(F) with a fresh solve. Returns false (P untouched) when F has no state.
inline bool pk1_stress(const NeoHookean& m, const Mat2& F, Mat2& P, double* s_out = nullptr) {
  const PlaneStressState st = solve_plane_stress(m, F.determinant(), F.squaredNorm(), -1.0);
  if (st.status != MaterialStatus::ok) return false;
  P = pk1_stress(m, F, st.s);
  if (s_out) *s_out = st.s;
  return true;
}

// Energy of the bond-level 1D model used by the fatigue law (paper Sec. 5.2): a bond at
// stretch lambda is taken as uniaxial incompressible, principal stretches (lambda,
// lambda^-1/2, lambda^-1/2):  eps = mu/2 (lambda^2 + 2/lambda - 3).
inline double bond_energy_density(double mu, double lambda) {
  return 0.5 * mu * (lambda * lambda + 2.0 / lambda - 3.0);
}

}  // namespace pdf
