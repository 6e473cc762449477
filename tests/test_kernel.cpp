// Kernel: patch test (affine field reproduced exactly, no interior force) and the pre-notch.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>

#include "pdfatigue/model/kernel.hpp"
#include "pdfatigue/model/model.hpp"

namespace {
pdf::Config small_sheet(int nx, int ny, double notch) {
  pdf::Config c;
  c.geometry.nx = nx;
  c.geometry.ny = ny;
  c.geometry.length = nx * 1e-3 / 3;
  c.geometry.height = ny * 1e-3 / 3;
  c.geometry.notch_length = notch;
  return c;
}

// The notched 30 x 12 sheet under a non-affine field.
pdf::Model nonaffine_sheet() {
  pdf::Model m = pdf::build_model(small_sheet(30, 12, 0.004));
  for (std::size_t i = 0; i < m.points(); ++i) {
    const pdf::Vec2& X = m.cloud.X[i];
    m.u[i] = pdf::Vec2(0.2 * X.x() + 30.0 * X.y() * X.y(), 0.6 * X.y() + 0.05 * std::sin(900.0 * X.x()) * X.y());
  }
  return m;
}
}  // namespace

TEST_CASE("patch test: affine displacement gives the applied F in every bond, no interior force") {
  for (const auto w : {pdf::WeightKind::inverse_distance, pdf::WeightKind::constant, pdf::WeightKind::gaussian}) {
    pdf::Config c = small_sheet(40, 20, 0.0);
    c.peridynamics.weight = w;
    pdf::Model m = pdf::build_model(c);
    pdf::Mat2 F;
    F << 1.3, 0.25, -0.1, 1.6;  // stretch plus shear
    for (std::size_t i = 0; i < m.points(); ++i) m.u[i] = (F - pdf::Mat2::Identity()) * m.cloud.X[i];
    REQUIRE(pdf::compute_forces(m).ok);
    double worst = 0;
    for (std::uint32_t e = 0; e < m.bonds.size(); ++e)
      if (m.bs.active[e]) worst = std::max(worst, (pdf::bond_deformation_gradient(m, e) - F).norm());
    CAPTURE(w);
    CHECK(worst <= 1e-12);
    // Points whose whole 2 delta neighbourhood lies inside the cloud: forces cancel.
    double xmin = 1e9, xmax = -1e9, ymin = 1e9, ymax = -1e9;
    for (const auto& X : m.cloud.X) {
      xmin = std::min(xmin, X.x()); xmax = std::max(xmax, X.x());
      ymin = std::min(ymin, X.y()); ymax = std::max(ymax, X.y());
    }
    const double r = 2 * m.bonds.delta + 1e-12;
    std::size_t interior = 0;
    for (std::size_t i = 0; i < m.points(); ++i) {
      const auto& X = m.cloud.X[i];
      if (X.x() - xmin < r || xmax - X.x() < r || X.y() - ymin < r || ymax - X.y() < r) continue;
      double scale = 0;
      for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e)
        scale += m.bs.t[e].norm() * m.cloud.volume[m.bonds.nbr[e]];
      REQUIRE(scale > 0);
      CHECK(m.f[i].norm() <= 1e-10 * scale);
      ++interior;
    }
    CHECK(interior > 100);
  }
}

TEST_CASE("pre-notch breaks exactly the bonds crossing the notch line") {
  pdf::Config c = small_sheet(30, 12, 0.004);  // notch 12 dx long at y = 2 mm
  pdf::Model m = pdf::build_model(c);
  const double yc = 0.5 * c.geometry.height;
  std::size_t broken = 0;
  for (std::size_t i = 0; i < m.points(); ++i)
    for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e) {
      const auto& a = m.cloud.X[i];
      const auto& b = m.cloud.X[m.bonds.nbr[e]];
      bool crosses = false;
      if ((a.y() - yc) * (b.y() - yc) < 0) {
        const double t = (yc - a.y()) / (b.y() - a.y());
        crosses = a.x() + t * (b.x() - a.x()) < c.geometry.notch_length * (1 - 1e-6);
      }
      CHECK(static_cast<bool>(m.bs.intact[e]) == !crosses);
      broken += !m.bs.intact[e];
    }
  CHECK(broken > 0);
  // Damage (Eq. 17) is positive only next to the notch.
  const auto D = pdf::damage(m);
  for (std::size_t i = 0; i < m.points(); ++i)
    if (std::abs(m.cloud.X[i].y() - yc) > m.bonds.delta || m.cloud.X[i].x() > c.geometry.notch_length + m.bonds.delta)
      CHECK(D[i] == 0.0);
}

TEST_CASE("the kernel's vectorised material law gives the scalar law's bits, fallbacks included") {
  // A non-affine field; half the bonds start from the previous evaluation's z (the batch path,
  // one Newton evaluation), the other half from z = 1 or a non-finite z (solve_plane_stress
  // iterates: the fallback). Every bond's t and z must equal the scalar law applied to its F.
  pdf::Model m = nonaffine_sheet();
  REQUIRE(pdf::compute_forces(m).ok);  // z near the root everywhere
  m.u[7] *= 1.0001;                     // move the state a little, so the warm starts differ
  std::vector<double> z0 = m.bs.z;
  std::size_t fallback = 0;
  for (std::uint32_t e = 0; e < m.bonds.size(); e += 2) {
    z0[e] = e % 4 == 0 ? 1.0 : NAN;
    ++fallback;
  }
  m.bs.z = z0;
  REQUIRE(pdf::compute_forces(m).ok);
  std::size_t checked = 0, mismatched = 0;
  for (std::uint32_t e = 0; e < m.bonds.size(); ++e) {
    if (!m.bs.active[e]) continue;
    const pdf::Mat2 Fm = pdf::bond_deformation_gradient(m, e);
    const pdf::Tensor2 F{Fm(0, 0), Fm(0, 1), Fm(1, 0), Fm(1, 1)};
    const double J = F.det();
    const pdf::PlaneStressState st = pdf::solve_plane_stress(m.mat, J, F.squared_norm(), z0[e]);
    REQUIRE(st.status == pdf::MaterialStatus::ok);
    const pdf::Vec2 t = pdf::pk1_stress(m.mat, F, J, st.z) * m.bs.a[e];
    mismatched += st.z != m.bs.z[e] || t != m.bs.t[e];
    ++checked;
  }
  CHECK(fallback > 1000);
  CHECK(checked > 4000);
  CHECK(mismatched == 0);

  // A bond without a plane-stress state (J <= 0) is reported, and its force is zero.
  for (std::size_t i = 0; i < m.points(); ++i) m.u[i] = pdf::Vec2(-2.0 * m.cloud.X[i].x(), 0.0);
  const pdf::ForceStatus fs = pdf::compute_forces(m);
  CHECK(!fs.ok);
  REQUIRE(fs.bad_bond < m.bonds.size());
  CHECK(m.bs.t[fs.bad_bond] == pdf::Vec2::Zero());
}

namespace {
// The points within `hops` family hops of `seed` (seed included), ascending.
std::vector<std::uint32_t> hops_around(const pdf::Model& m, std::vector<std::uint32_t> set, int hops) {
  std::vector<std::uint8_t> mark(m.points(), 0);
  for (auto i : set) mark[i] = 1;
  for (int h = 0; h < hops; ++h) {
    const std::size_t end = set.size();
    for (std::size_t k = 0; k < end; ++k)
      for (std::uint32_t e = m.bonds.offset[set[k]]; e < m.bonds.offset[set[k] + 1]; ++e)
        if (!mark[m.bonds.nbr[e]]) {
          mark[m.bonds.nbr[e]] = 1;
          set.push_back(m.bonds.nbr[e]);
        }
  }
  std::sort(set.begin(), set.end());
  return set;
}
}  // namespace

TEST_CASE("forces of part of the sheet: after u moved on a set P, P and one family hop give every f") {
  pdf::Model m = nonaffine_sheet();
  for (int k = 0; k < 4; ++k) REQUIRE(pdf::compute_forces(m).ok);  // z settled at the root
  // P: the points within 0.7 mm of the notch tip, moved.
  std::vector<std::uint32_t> P;
  const pdf::Vec2 tip(0.004, 0.002);
  for (std::uint32_t i = 0; i < m.points(); ++i)
    if ((m.cloud.X[i] - tip).norm() < 7e-4) P.push_back(i);
  REQUIRE(P.size() > 10);
  pdf::Model moved = m;
  for (auto i : P) moved.u[i] += pdf::Vec2(2e-5 * std::cos(1.0 * i), 3e-5 * std::sin(2.0 * i));
  pdf::Model full = moved;
  REQUIRE(pdf::compute_forces(full).ok);
  double scale = 0.0;
  for (std::size_t i = 0; i < m.points(); ++i) scale = std::max(scale, full.f[i].norm());
  auto worst = [&](const pdf::Model& a) {
    double d = 0.0;
    for (std::size_t i = 0; i < m.points(); ++i) d = std::max(d, (a.f[i] - full.f[i]).norm());
    return d / scale;
  };
  const auto hop = hops_around(m, P, 1);
  pdf::Model part = moved;
  REQUIRE(pdf::compute_forces_of(part, hop, hop).ok);
  CAPTURE(hop.size());
  CHECK(hop.size() < m.points() / 4);
  CHECK(worst(part) < 1e-12);
  // P alone as owners or as rows misses forces that changed.
  pdf::Model short_owners = moved, short_rows = moved;
  REQUIRE(pdf::compute_forces_of(short_owners, P, hop).ok);
  REQUIRE(pdf::compute_forces_of(short_rows, hop, P).ok);
  CHECK(worst(short_owners) > 1e-6);
  CHECK(worst(short_rows) > 1e-6);
  // The strain energy the evaluation leaves per point is the pass over the bonds' at the new u,
  // after the whole sheet and after the part; the part with too few owners leaves stale points.
  const double E = pdf::sheet_strain_energy(moved);
  CHECK(E != doctest::Approx(pdf::sheet_strain_energy(m)).epsilon(1e-9));
  CHECK(pdf::evaluated_strain_energy(full) == doctest::Approx(E).epsilon(1e-13));
  CHECK(pdf::evaluated_strain_energy(part) == doctest::Approx(E).epsilon(1e-13));
  CHECK(pdf::evaluated_strain_energy(short_owners) != doctest::Approx(E).epsilon(1e-9));
}

TEST_CASE("forces since the last evaluation: after bonds broke at the same u, the changed points and a hop") {
  pdf::Model m = nonaffine_sheet();
  for (int k = 0; k < 4; ++k) REQUIRE(pdf::compute_forces(m).ok);
  // Break the three bonds of the point nearest the notch tip with the largest x.
  std::uint32_t p = 0;
  const pdf::Vec2 tip(0.004, 0.002);
  for (std::uint32_t i = 0; i < m.points(); ++i)
    if ((m.cloud.X[i] - tip).norm() < (m.cloud.X[p] - tip).norm()) p = i;
  int broken = 0;
  for (std::uint32_t e = m.bonds.offset[p]; e < m.bonds.offset[p + 1] && broken < 3; ++e)
    broken += pdf::break_bond(m, e);
  REQUIRE(broken == 3);
  pdf::refresh_shapes(m);
  REQUIRE(!m.changed_since_forces.empty());
  CHECK(m.changed_since_forces.size() < 10);
  auto worst = [&](const pdf::Model& a, const pdf::Model& b) {
    double d = 0.0, scale = 0.0;
    for (std::size_t i = 0; i < a.points(); ++i) {
      d = std::max(d, (a.f[i] - b.f[i]).norm());
      scale = std::max(scale, b.f[i].norm());
    }
    return d / scale;
  };
  pdf::Model full = m, since = m, probe = m;
  REQUIRE(pdf::compute_forces(full).ok);
  std::size_t steps = 0;
  REQUIRE(pdf::compute_forces_since(since, &steps).ok);
  CHECK(worst(since, full) < 1e-12);
  CHECK(steps > 0);
  CHECK(steps < m.bonds.size() / 10);
  // A point far from the breaks keeps its f: it was not evaluated again.
  const std::uint32_t far = (m.cloud.X[0] - tip).norm() > (m.cloud.X[m.points() - 1] - tip).norm() ? 0 : m.points() - 1;
  probe.f[far] = pdf::Vec2(12345.0, -6789.0);
  REQUIRE(pdf::compute_forces_since(probe).ok);
  CHECK(probe.f[far] == pdf::Vec2(12345.0, -6789.0));
  CHECK(worst(m, full) > 1e-6);  // the forces did change
  CHECK(pdf::evaluated_strain_energy(since) == doctest::Approx(pdf::evaluated_strain_energy(full)).epsilon(1e-13));
  CHECK(since.u_at_forces.size() == m.points());
  CHECK(since.changed_since_forces.empty());
  // u moved since the evaluation (one point): the whole sheet is evaluated again.
  pdf::Model moved = m, moved_full = m;
  const std::uint32_t q = m.bonds.nbr[m.bonds.offset[p]];
  moved.u[q] += pdf::Vec2(1e-5, -2e-5);
  moved_full.u[q] = moved.u[q];
  REQUIRE(pdf::compute_forces(moved_full).ok);
  REQUIRE(pdf::compute_forces_since(moved).ok);
  CHECK(worst(moved, moved_full) < 1e-12);
  // A partial evaluation in between (compute_forces_of) leaves nothing to start from.
  pdf::Model part = m;
  part.u[q] = moved.u[q];
  REQUIRE(pdf::compute_forces_of(part, {q}, {q}).ok);
  CHECK(part.u_at_forces.empty());
}
