#include "pdfatigue/model/model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "pdfatigue/model/kernel.hpp"
#include "pdfatigue/model/weight.hpp"
#include "model/bytes.hpp"
#include "model/huge_pages.hpp"

namespace pdf {

Model build_model(const Config& cfg) {
  Model m(cfg);
  m.cloud = build_sheet(cfg);
  BondFilter across_hole;
  if (!cfg.geometry.holes.empty())
    across_hole = [&cfg](const Vec2& a, const Vec2& b) {
      for (const HoleSpec& h : cfg.geometry.holes)
        if (segment_distance(a, b, Vec2(h.center[0], h.center[1])) < h.radius) return true;
      return false;
    };
  m.bonds = build_bonds(m.cloud.X, m.cloud.volume, cfg.delta(), across_hole);
  m.mat = NeoHookean{cfg.material.shear_modulus, cfg.material.bulk_modulus};
  const std::size_t n = m.points(), nb = m.bonds.size();
  const auto& B = m.bonds;
  resize_huge(m.weight, nb);
  assign_huge(m.bs.intact, nb, std::uint8_t{1});
  assign_huge(m.bs.active, nb, std::uint8_t{0});
  resize_huge(m.bs.g, nb);
  assign_huge(m.bs.kinv, nb, Sym2{});
  assign_huge(m.bs.a, nb, Vec2(Vec2::Zero()));
  assign_huge(m.bs.stiff, nb, 0.0);
  assign_huge(m.bs.z, nb, 1.0);
  assign_huge(m.bs.t, nb, Vec2(Vec2::Zero()));
  for (std::size_t i = 0; i < n; ++i)
    for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e) {
      m.weight[e] = influence(cfg.peridynamics.weight, B.xi[e].norm(), B.delta);
      m.bs.g[e] = m.weight[e] * m.cloud.volume[B.nbr[e]] * B.xi[e];
    }
  m.u.assign(n, Vec2::Zero());
  m.v.assign(n, Vec2::Zero());
  m.f.assign(n, Vec2::Zero());
  m.w.assign(n, 0.0);
  m.dirty.assign(n, 1);

  // Pre-notches (Config::notch_segments: notch_length's along the crack line from outside the
  // left edge, then geometry.notch): every bond crossing one is broken.
  for (const NotchSegment& s : cfg.notch_segments()) {
    const Vec2 q0(s.start[0], s.start[1]), q1(s.end[0], s.end[1]);
    for (std::size_t i = 0; i < n; ++i)
      for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e)
        if (B.nbr[e] > i && segments_cross(m.cloud.X[i], m.cloud.X[B.nbr[e]], q0, q1)) break_bond(m, e);
  }
  apply_grips(m, cfg.loading.lambda_bulk, true);
  refresh_shapes(m);
  return m;
}

std::size_t refresh_shapes(Model& m) {
  const auto& B = m.bonds;
  const auto& P = m.cfg.peridynamics;
  const std::size_t n = m.points();
  std::size_t count = 0;
  if (!m.u_at_forces.empty()) {  // the forces of these points' bonds are stale now
    for (std::size_t i = 0; i < n; ++i)
      if (m.dirty[i]) m.changed_since_forces.push_back(static_cast<std::uint32_t>(i));
    if (m.changed_since_forces.size() > n / 8) {
      m.u_at_forces.clear();
      m.changed_since_forces.clear();
    }
  }
#pragma omp parallel for schedule(dynamic, 64) reduction(+ : count)
  for (std::size_t i = 0; i < n; ++i) {
    if (!m.dirty[i]) continue;
    const std::uint32_t base = B.offset[i];
    for (std::uint32_t e = base; e < B.offset[i + 1]; ++e) {
      ++count;
      Mat2 K = Mat2::Zero();
      double vol_all = 0.0, vol_intact = 0.0;
      B.for_each_member(e, [&](std::uint32_t k) {
        const std::uint32_t mb = base + k;
        const double V = m.cloud.volume[B.nbr[mb]];
        vol_all += V;
        if (m.bs.intact[mb]) vol_intact += V;
        K += m.bs.g[mb] * B.xi[mb].transpose();  // Eq. 8: sum w V xi (x) xi over intact members
      });
      const double tr = K.trace(), det = K.determinant();
      const double disc = std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
      const double lmax = 0.5 * tr + disc, lmin = 0.5 * tr - disc;
      const bool ok = m.bs.intact[e] && vol_intact >= P.min_family_fraction * vol_all &&
                      lmax > 0.0 && lmin > P.min_shape_rcond * lmax;
      m.bs.active[e] = ok;
      if (!ok) {
        m.bs.kinv[e] = Sym2{};
        m.bs.a[e].setZero();
        m.bs.stiff[e] = 0.0;
        m.bs.t[e].setZero();
        continue;
      }
      // K is symmetric up to round-off ((w V xi_x) xi_y and (w V xi_y) xi_x round differently):
      // symmetrise it, so that its inverse is symmetric to the bit and stored as such.
      K(0, 1) = K(1, 0) = 0.5 * (K(0, 1) + K(1, 0));
      const Mat2 Ki = K.inverse();
      m.bs.kinv[e] = Sym2{Ki(0, 0), Ki(0, 1), Ki(1, 1)};
      m.bs.a[e] = 0.5 * B.phi_ratio[e] * m.weight[e] * (Ki * B.xi[e]);  // Eq. 9 factors
      for (const auto& [fb, share] : m.fading)
        if (fb == e) m.bs.a[e] *= share;
      double sum = 0.0;
      B.for_each_member(e, [&](std::uint32_t k) { sum += (Ki * m.bs.g[base + k]).norm(); });
      m.bs.stiff[e] = m.bs.a[e].norm() * sum;
    }
    m.dirty[i] = 0;
  }
  return count;
}

bool break_bond(Model& m, std::uint32_t b) {
  if (!m.bs.intact[b]) return false;
  const std::uint32_t r = m.bonds.rev[b];
  for (std::uint32_t e : {b, r}) {
    m.bs.intact[e] = 0;
    m.bs.active[e] = 0;
    m.bs.g[e].setZero();
    m.bs.a[e].setZero();
    m.bs.t[e].setZero();
  }
  m.dirty[m.bonds.nbr[b]] = 1;
  m.dirty[m.bonds.nbr[r]] = 1;
  return true;
}

void fade_bond(Model& m, std::uint32_t b, double s) {
  const std::uint32_t r = m.bonds.rev[b];
  std::erase_if(m.fading, [&](const auto& f) { return f.first == b || f.first == r; });
  if (s <= 0.0) {
    m.bs.intact[b] = m.bs.intact[r] = 1;  // so that break_bond() does break it
    break_bond(m, b);
    return;
  }
  for (std::uint32_t e : {b, r}) {
    m.bs.intact[e] = 1;
    m.bs.g[e] = s * m.weight[e] * m.cloud.volume[m.bonds.nbr[e]] * m.bonds.xi[e];
    if (s < 1.0) m.fading.emplace_back(e, s);
  }
  m.dirty[m.bonds.nbr[b]] = 1;
  m.dirty[m.bonds.nbr[r]] = 1;
}

void fade_force(Model& m, std::uint32_t b, double s) {
  std::erase_if(m.fading, [&](const auto& f) { return f.first == b; });
  if (s > 0.0 && s < 1.0) m.fading.emplace_back(b, s);
  m.dirty[m.bonds.nbr[m.bonds.rev[b]]] = 1;
}

void apply_grips(Model& m, double lambda, bool affine_all) {
  const double H = m.cfg.geometry.height;
  for (std::size_t i = 0; i < m.points(); ++i)
    if (affine_all || !m.is_free(i)) {
      m.u[i] = grip_displacement(m.cloud.X[i], lambda, H);
      m.v[i].setZero();
    }
}

std::vector<double> damage(const Model& m) {
  const auto& B = m.bonds;
  std::vector<double> d(m.points(), 0.0);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < m.points(); ++i) {
    double all = 0.0, intact = 0.0;
    for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e) {
      const double V = m.cloud.volume[B.nbr[e]];
      all += V;
      if (m.bs.intact[e]) intact += V;
    }
    d[i] = all > 0.0 ? 1.0 - intact / all : 0.0;  // Eq. 17
  }
  return d;
}

double bond_stretch(const Model& m, std::uint32_t b) {
  const std::uint32_t j = m.bonds.nbr[b], i = m.bonds.nbr[m.bonds.rev[b]];
  return (m.bonds.xi[b] + m.u[j] - m.u[i]).norm() / m.bonds.xi[b].norm();
}

double crack_tip_x(const Model& m) {
  const double yc = m.cfg.crack_line_y();
  double tip = 0.0;
  for (std::size_t i = 0; i < m.points(); ++i) {
    if (!m.is_free(i)) continue;
    const Vec2& a = m.cloud.X[i];
    for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e) {
      const std::uint32_t j = m.bonds.nbr[e];
      if (m.bs.intact[e] || j < i || !m.is_free(j)) continue;
      const Vec2& b = m.cloud.X[j];
      if ((a.y() - yc) * (b.y() - yc) >= 0.0) continue;
      const double t = (yc - a.y()) / (b.y() - a.y());
      tip = std::max(tip, a.x() + t * (b.x() - a.x()));
    }
  }
  return tip;
}

std::size_t count_intact(const Model& m) {
  std::size_t c = 0;
  for (auto x : m.bs.intact) c += x;
  return c / 2;
}

void save_model_state(const Model& m, std::string& out) {
  bytes::Writer w{out};
  w.vec(m.u);
  w.vec(m.bs.z);
  w.vec(m.bs.intact);
  // Whether the forces in memory are t = P(F, z) a of every active bond at this u and bond state,
  // as a whole evaluation (or compute_forces_since after one) leaves them (restore_forces).
  const bool at_u = m.u_at_forces.size() == m.points() && m.changed_since_forces.empty() &&
                    std::equal(m.u.begin(), m.u.end(), m.u_at_forces.begin());
  w.pod<std::uint8_t>(at_u);
}

void check_stored_state(const Model& m, const std::vector<Vec2>& u, const std::vector<double>& z,
                        const std::vector<std::uint8_t>& intact, const char* what) {
  if (u.size() != m.points() || z.size() != m.bonds.size() || intact.size() != m.bonds.size())
    throw std::runtime_error(std::string(what) + " does not match the model's size");
  for (const Vec2& x : u)
    if (!x.allFinite()) throw std::runtime_error(std::string(what) + " holds a non-finite displacement");
  for (const double x : z)
    if (!std::isfinite(x)) throw std::runtime_error(std::string(what) + " holds a non-finite z");
  for (const std::uint8_t f : intact)
    if (f > 1) throw std::runtime_error(std::string(what) + " holds a bond flag that is not 0/1");
}

void load_model_state(Model& m, const char*& p, const char* end) {
  bytes::Reader r{p, end};
  std::vector<Vec2> u;
  std::vector<double> z;
  std::vector<std::uint8_t> intact;
  r.vec(u);
  r.vec(z);
  r.vec(intact);
  check_stored_state(m, u, z, intact, "it");
  for (std::uint32_t e = 0; e < m.bonds.size(); ++e)
    if (!m.bs.intact[e] && intact[e]) throw std::runtime_error("it has a bond intact that the scene breaks");
  for (std::uint32_t e = 0; e < m.bonds.size(); ++e)
    if (m.bs.intact[e] && !intact[e]) break_bond(m, e);
  refresh_shapes(m);
  m.u = std::move(u);
  m.bs.z = std::move(z);
  for (auto& v : m.v) v.setZero();
  m.u_at_forces.clear();  // no evaluation of this state yet
  m.changed_since_forces.clear();
  if (p != end && r.pod<std::uint8_t>() == 1) restore_forces(m);  // absent in older checkpoints
}

double estimate_bonds(const Config& c) {
  const double hf = c.peridynamics.horizon_factor;
  const double grip_rows = 2.0 * std::floor(hf + 1e-9);
  return double(c.geometry.nx) * (c.geometry.ny + grip_rows) * std::numbers::pi * hf * hf;
}

double estimate_model_bytes(const Config& c) {
  const double hf = c.peridynamics.horizon_factor;
  const double grip_rows = 2.0 * std::floor(hf + 1e-9);
  const double points = double(c.geometry.nx) * (c.geometry.ny + grip_rows);
  const double bonds = estimate_bonds(c);
  const double members = bonds * 0.6 * std::numbers::pi * hf * hf;
  return points * 200.0 + bonds * 120.0 + members * 2.0;
}

}  // namespace pdf

namespace pdf {

AffineCheck affine_check(const Model& m) {
  const auto& B = m.bonds;
  const auto& g = m.cfg.geometry;
  const double d = m.cfg.delta();
  AffineCheck r;
  double sum = 0.0;
  for (std::size_t i = 0; i < m.points(); ++i) {
    if (!m.is_free(i)) continue;
    bool intact = true, active = false;
    Mat2 M = Mat2::Zero();
    for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e) {
      intact = intact && m.bs.intact[e];
      if (!m.bs.active[e]) continue;
      active = true;
      M += m.cloud.volume[B.nbr[e]] * m.bs.a[e] * B.xi[e].transpose();
    }
    if (!active && r.lonely++ == 0) r.first_lonely = i;
    const Vec2& x = m.cloud.X[i];
    bool interior = intact && x.x() >= d && x.y() >= d && x.x() <= g.length - d && x.y() <= g.height - d;
    for (const HoleSpec& h : g.holes)
      interior = interior && (x - Vec2(h.center[0], h.center[1])).norm() >= h.radius + d;
    if (!interior) continue;
    ++r.interior;
    sum += 0.5 * M.trace();
  }
  if (r.interior > 0) r.ratio = sum / static_cast<double>(r.interior);
  return r;
}

}  // namespace pdf
