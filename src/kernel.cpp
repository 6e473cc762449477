#include "pdfatigue/kernel.hpp"

#include <algorithm>
#include <array>

#include <omp.h>

namespace pdf {

namespace {
// Deformation gradient of bond e from the owner's scratch of current bond vectors.
inline Mat2 deformation(const Bonds& B, const BondState& bs, std::uint32_t base, std::uint32_t e,
                        const Vec2* eta) {
  double n00 = 0, n01 = 0, n10 = 0, n11 = 0;
  for (std::uint32_t q = B.baf_offset[e]; q < B.baf_offset[e + 1]; ++q) {
    const std::uint16_t k = B.baf_local[q];
    const Vec2& y = eta[k];
    const Vec2& g = bs.g[base + k];
    n00 += y.x() * g.x();
    n01 += y.x() * g.y();
    n10 += y.y() * g.x();
    n11 += y.y() * g.y();
  }
  Mat2 N;
  N << n00, n01, n10, n11;
  return N * bs.kinv[e];
}
}  // namespace

ForceStatus compute_forces(Model& m, ForceTiming* timing) {
  const Bonds& B = m.bonds;
  BondState& bs = m.bs;
  const std::size_t n = m.points();
  const NeoHookean mat = m.mat;
  std::uint32_t bad = std::numeric_limits<std::uint32_t>::max();
  double t0 = 0.0, t1 = 0.0;
  if (timing) t0 = omp_get_wtime();

#pragma omp parallel
  {
    std::array<Vec2, kMaxFamily> eta;
#pragma omp for schedule(static) reduction(min : bad)
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t base = B.offset[i], end = B.offset[i + 1];
      const Vec2 ui = m.u[i];
      for (std::uint32_t e = base; e < end; ++e) eta[e - base] = B.xi[e] + m.u[B.nbr[e]] - ui;
      for (std::uint32_t e = base; e < end; ++e) {
        if (!bs.active[e]) continue;
        const Mat2 F = deformation(B, bs, base, e, eta.data());
        const double J = F.determinant();
        const PlaneStressState st = solve_plane_stress(mat, J, F.squaredNorm(), bs.z[e]);
        if (st.status != MaterialStatus::ok) {
          bs.t[e].setZero();
          bad = std::min(bad, e);
          continue;
        }
        bs.z[e] = st.z;
        bs.t[e] = pk1_stress(mat, F, J, st.z) * bs.a[e];
      }
    }
    if (timing) {
#pragma omp master
      t1 = omp_get_wtime();
    }
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      Vec2 f = Vec2::Zero();
      for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e)
        f += (bs.t[e] - bs.t[B.rev[e]]) * m.cloud.volume[B.nbr[e]];
      m.f[i] = f;
    }
  }
  if (timing) {
    timing->bond_pass_s += t1 - t0;
    timing->point_pass_s += omp_get_wtime() - t1;
  }
  ForceStatus s;
  s.ok = bad == std::numeric_limits<std::uint32_t>::max();
  s.bad_bond = bad;
  return s;
}

Mat2 bond_deformation_gradient(const Model& m, std::uint32_t b) {
  if (!m.bs.active[b]) return Mat2::Zero();
  const Bonds& B = m.bonds;
  const std::uint32_t i = B.nbr[B.rev[b]];
  const std::uint32_t base = B.offset[i];
  std::array<Vec2, kMaxFamily> eta;
  for (std::uint32_t e = base; e < B.offset[i + 1]; ++e) eta[e - base] = B.xi[e] + m.u[B.nbr[e]] - m.u[i];
  return deformation(B, m.bs, base, b, eta.data());
}

void point_deformation_gradients(const Model& m, std::size_t i, Mat2* F) {
  const Bonds& B = m.bonds;
  const std::uint32_t base = B.offset[i], end = B.offset[i + 1];
  std::array<Vec2, kMaxFamily> eta;
  for (std::uint32_t e = base; e < end; ++e) eta[e - base] = B.xi[e] + m.u[B.nbr[e]] - m.u[i];
  for (std::uint32_t e = base; e < end; ++e)
    F[e - base] = m.bs.active[e] ? deformation(B, m.bs, base, e, eta.data()) : Mat2(Mat2::Zero());
}

void point_stress_fields(const Model& m, std::vector<Mat2>& P, std::vector<double>& W) {
  const Bonds& B = m.bonds;
  const std::size_t n = m.points();
  P.assign(n, Mat2::Zero());
  W.assign(n, 0.0);
#pragma omp parallel
  {
    std::array<Vec2, kMaxFamily> eta;
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t base = B.offset[i], end = B.offset[i + 1];
      for (std::uint32_t e = base; e < end; ++e) eta[e - base] = B.xi[e] + m.u[B.nbr[e]] - m.u[i];
      int cnt = 0;
      for (std::uint32_t e = base; e < end; ++e) {
        if (!m.bs.active[e]) continue;
        const Mat2 F = deformation(B, m.bs, base, e, eta.data());
        double z = 1.0;
        Mat2 Pb;
        if (!pk1_stress(m.mat, F, Pb, &z)) continue;
        P[i] += Pb;
        W[i] += strain_energy(m.mat, F, z);
        ++cnt;
      }
      if (cnt > 0) {
        P[i] /= cnt;
        W[i] /= cnt;
      }
    }
  }
}

Mat2 mean_deformation(const Model& m, double fx0, double fx1, double fy0, double fy1) {
  const double L = m.cfg.geometry.length, H = m.cfg.geometry.height;
  Mat2 sum = Mat2::Zero();
  std::size_t cnt = 0;
  for (std::size_t i = 0; i < m.points(); ++i) {
    const Vec2& X = m.cloud.X[i];
    if (!m.is_free(i) || X.x() < fx0 * L || X.x() > fx1 * L || X.y() < fy0 * H || X.y() > fy1 * H) continue;
    for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e)
      if (m.bs.active[e]) {
        sum += bond_deformation_gradient(m, e);
        ++cnt;
      }
  }
  return cnt ? Mat2(sum / static_cast<double>(cnt)) : Mat2(Mat2::Zero());
}

}  // namespace pdf
