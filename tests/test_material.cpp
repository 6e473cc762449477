// Material law: P = dW/dF (finite differences of the reduced energy), plane stress, identity,
// objectivity; and the safeguarded C33 solve.
#include <doctest/doctest.h>

#include <cmath>
#include <random>

#include "pdfatigue/model/material.hpp"

using pdf::Mat2;
using pdf::NeoHookean;

namespace {
double reduced_energy(const NeoHookean& m, const Mat2& F) {
  const auto st = pdf::solve_plane_stress(m, F.determinant(), F.squaredNorm(), -1.0);
  REQUIRE(st.status == pdf::MaterialStatus::ok);
  return pdf::strain_energy(m, F, st.z);
}
// dW3/dC33 at the solved state: the plane-stress condition S33 = 2 dW3/dC33 = 0 (Eq. 11).
double s33(const NeoHookean& m, const Mat2& F, double z) {
  auto W3 = [&](double c33) {
    const double J3 = F.determinant() * std::sqrt(c33);
    const double d = J3 - 1.0 / J3;
    return 0.5 * m.mu * (std::pow(J3, -2.0 / 3.0) * (F.squaredNorm() + c33) - 3.0) + 0.125 * m.K * d * d;
  };
  const double J = F.determinant(), c = z * z * z / (J * J), h = 1e-6 * c;
  return 2.0 * (W3(c + h) - W3(c - h)) / (2 * h);
}
Mat2 random_F(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-0.6, 0.9);
  for (;;) {
    Mat2 F = Mat2::Identity();
    F(0, 0) += u(rng);
    F(1, 1) += u(rng);
    F(0, 1) = 0.5 * u(rng);
    F(1, 0) = 0.5 * u(rng);
    const double J = F.determinant();
    if (J >= 0.5 && J <= 2.0) return F;
  }
}
}  // namespace

TEST_CASE("P is the derivative of the reduced plane-stress energy at random F") {
  std::mt19937 rng(12345);
  for (double kr : {10.0, 50.0, 1000.0}) {
    const NeoHookean m{3060.0, kr * 3060.0};
    for (int n = 0; n < 25; ++n) {
      const Mat2 F = random_F(rng);
      Mat2 P = Mat2::Zero();
      double z = 0;
      REQUIRE(pdf::pk1_stress(m, F, P, &z));
      Mat2 Pfd;
      for (int k = 0; k < 4; ++k) {
        const double h = 1e-6;
        Mat2 Fp = F, Fm = F;
        Fp(k / 2, k % 2) += h;
        Fm(k / 2, k % 2) -= h;
        Pfd(k / 2, k % 2) = (reduced_energy(m, Fp) - reduced_energy(m, Fm)) / (2 * h);
      }
      CAPTURE(F);
      CAPTURE(kr);
      CHECK((P - Pfd).norm() <= 1e-6 * P.norm());
      CHECK(std::abs(s33(m, F, z)) <= 1e-6 * m.mu);  // plane stress: S33 = 0
    }
  }
}

TEST_CASE("printed Eq. 12 exponent differs from the derivative (docs/paper-errata.md)") {
  const NeoHookean m{3060.0, 20 * 3060.0};
  Mat2 F;
  F << 1.6, 0.1, 0.05, 0.9;
  Mat2 P = Mat2::Zero();
  double z = 0;
  REQUIRE(pdf::pk1_stress(m, F, P, &z));
  Mat2 FinvT = F.inverse().transpose();
  const double J = F.determinant(), c33 = z * z * z / (J * J);
  const Mat2 printed = m.mu * (F - c33 * FinvT) * std::cbrt(c33) * std::pow(J, -2.0 / 3.0);
  CHECK((printed - P).norm() > 0.2 * P.norm());
}

TEST_CASE("P(I) = 0 and objectivity P(RF) = R P(F)") {
  const NeoHookean m{3060.0, 50 * 3060.0};
  Mat2 P = Mat2::Zero();
  REQUIRE(pdf::pk1_stress(m, Mat2::Identity(), P));
  CHECK(P.norm() <= 1e-12 * m.mu);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ang(-3.1, 3.1);
  for (int n = 0; n < 20; ++n) {
    const Mat2 F = random_F(rng);
    const double a = ang(rng);
    Mat2 R;
    R << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
    Mat2 P1, P2;
    REQUIRE(pdf::pk1_stress(m, F, P1));
    REQUIRE(pdf::pk1_stress(m, R * F, P2));
    CHECK((P2 - R * P1).norm() <= 1e-10 * P1.norm());
  }
}

TEST_CASE("incompressible limit: uniaxial-in-plane pure shear stress") {
  // F = diag(1, lam), K -> large: P_yy -> mu (lam - lam^-3) (Eq. 2 differentiated).
  const NeoHookean m{3060.0, 1e5 * 3060.0};
  for (double lam : {1.2, 1.65, 3.0}) {
    Mat2 F = Mat2::Identity();
    F(1, 1) = lam;
    Mat2 P = Mat2::Zero();
    REQUIRE(pdf::pk1_stress(m, F, P));
    CHECK(P(1, 1) == doctest::Approx(m.mu * (lam - std::pow(lam, -3))).epsilon(1e-4));
  }
}

TEST_CASE("the plane-stress solve reports instead of returning garbage") {
  const NeoHookean m{3060.0, 50 * 3060.0};
  CHECK(pdf::solve_plane_stress(m, 0.0, 2.0, -1).status == pdf::MaterialStatus::non_positive_jacobian);
  CHECK(pdf::solve_plane_stress(m, -0.3, 2.0, -1).status == pdf::MaterialStatus::non_positive_jacobian);
  CHECK(pdf::solve_plane_stress(m, NAN, 2.0, -1).status == pdf::MaterialStatus::non_positive_jacobian);
  // Extreme but valid states converge from poor starting guesses.
  for (double J : {1e-3, 0.05, 1.0, 20.0})
    for (double s0 : {-1.0, 1e-6, 1.0, 1e6}) {
      const auto st = pdf::solve_plane_stress(m, J, 2.0 * J + 0.5, s0);
      CHECK(st.status == pdf::MaterialStatus::ok);
      CHECK(std::isfinite(st.z));
    }
  Mat2 F;
  F << 1.0, 0.0, 0.0, -0.5;
  Mat2 P = Mat2::Constant(7.0);
  CHECK_FALSE(pdf::pk1_stress(m, F, P));
  CHECK(P(0, 0) == 7.0);
}

TEST_CASE("a warm start near the root ends on the cold solve's root (Halley finish)") {
  // The kernel starts every solve from the bond's previous z; the Halley finish must land on the
  // same root as a cold solve to round-off, from either side and at every distance.
  std::mt19937 rng(7);
  for (double kappa : {10.0, 50.0, 200.0}) {
    const NeoHookean m{3060.0, kappa * 3060.0};
    for (int s = 0; s < 200; ++s) {
      const Mat2 F = random_F(rng);
      const double J = F.determinant(), t = F.squaredNorm();
      const auto cold = pdf::solve_plane_stress(m, J, t, -1.0);
      REQUIRE(cold.status == pdf::MaterialStatus::ok);
      for (double rel : {1e-9, 1e-7, 3e-6, 1e-5, 2e-5, 1e-3, 0.1}) {
        for (double sign : {-1.0, 1.0}) {
          const auto warm = pdf::solve_plane_stress(m, J, t, cold.z * (1.0 + sign * rel));
          REQUIRE(warm.status == pdf::MaterialStatus::ok);
          CHECK(std::abs(warm.z - cold.z) <= 1e-14 * cold.z);
        }
      }
    }
  }
}

TEST_CASE("the closed-form tangent bound matches central differences of P") {
  std::mt19937 rng(11);
  for (double kappa : {10.0, 50.0, 200.0}) {
    const NeoHookean m{3060.0, kappa * 3060.0};
    for (int s = 0; s < 300; ++s) {
      Mat2 F = random_F(rng);
      if (s % 3 == 0) F *= 2.5;  // crack-tip stretches
      double z = 1.0;
      Mat2 P = Mat2::Zero();
      REQUIRE(pdf::pk1_stress(m, F, P, &z));
      const double h = 1e-7 * F.norm();
      double fd = 0.0;
      for (int k = 0; k < 4; ++k) {
        Mat2 Fp = F, Fm = F, Pp = Mat2::Zero(), Pm = Mat2::Zero();
        Fp(k / 2, k % 2) += h;
        Fm(k / 2, k % 2) -= h;
        REQUIRE(pdf::pk1_stress(m, Fp, Pp));
        REQUIRE(pdf::pk1_stress(m, Fm, Pm));
        fd = std::max(fd, (Pp - Pm).norm() / (2 * h));
      }
      const pdf::Tensor2 T{F(0, 0), F(0, 1), F(1, 0), F(1, 1)};
      CHECK(pdf::pk1_tangent_bound(m, T, F.determinant(), z) == doctest::Approx(fd).epsilon(1e-6));
    }
  }
}
