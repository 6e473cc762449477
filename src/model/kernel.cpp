#include "pdfatigue/model/kernel.hpp"
#include "pdfatigue/model/reduce.hpp"

#include <algorithm>
#include <array>
#include <cfloat>

#include <omp.h>

#include "model/simd.hpp"

namespace pdf {

namespace {
// Prefix sums over the owner's family of (u_k - u_i) (x) g_k: S[k] holds the sum over the
// family positions < k, S[0] = 0. With the bond-associated family stored as runs, the sum over
// one bond's members is a difference of prefix sums per run, so the per-bond cost is a few
// subtractions per run instead of a product per member.
struct RowPair {
  Vec2 r0 = Vec2::Zero(), r1 = Vec2::Zero();  // rows of the 2x2 sum: du.x g^T and du.y g^T
};
using Prefix = std::array<RowPair, kMaxFamily + 1>;

inline void family_prefix(const Model& m, std::size_t i, Prefix& S) {
  const Bonds& B = m.bonds;
  const std::uint32_t base = B.offset[i], end = B.offset[i + 1];
  const Vec2 ui = m.u[i];
  S[0] = RowPair{};
  for (std::uint32_t e = base; e < end; ++e) {
    const Vec2 du = m.u[B.nbr[e]] - ui;
    const Vec2& g = m.bs.g[e];
    RowPair& s = S[e - base + 1];
    s.r0 = S[e - base].r0 + du.x() * g;
    s.r1 = S[e - base].r1 + du.y() * g;
  }
}

// F_xi of bond e (Eq. 7): sum_m (y_m - y_i) (x) g_m = K + sum_m (u_m - u_i) (x) g_m over the
// intact members (g_m = 0 for broken ones), so F = I + [sum_m (u_m - u_i) (x) g_m] K^-1, which
// keeps F - I accurate to round-off at small strain.
inline Tensor2 deformation(const Bonds& B, const BondState& bs, std::uint32_t e, const Prefix& S) {
  Vec2 d0 = Vec2::Zero(), d1 = Vec2::Zero();
  for (const Bonds::Run* r = B.runs_begin(e), *end = B.runs_end(e); r != end; ++r) {
    const RowPair& hi = S[r->end];
    const RowPair& lo = S[r->begin];
    d0 += hi.r0 - lo.r0;
    d1 += hi.r1 - lo.r1;
  }
  const Sym2& Ki = bs.kinv[e];
  return {1.0 + d0.x() * Ki.xx + d0.y() * Ki.xy, d0.x() * Ki.xy + d0.y() * Ki.yy,
          d1.x() * Ki.xx + d1.y() * Ki.xy, 1.0 + d1.x() * Ki.xy + d1.y() * Ki.yy};
}

// The material law (plane stress, P, t = P a) of one point's active bonds, as a struct of
// arrays so the loop over them vectorises: in the usual case (z of the last evaluation as the
// start, one Newton evaluation close to the root) solve_plane_stress is one plane_stress_step,
// which is branch free. material_batch does that step for every bond and marks with z = -1 the
// bonds it does not finish (J <= 0, not finite, or not close); the caller solves those with
// solve_plane_stress. Same operations in the same order as the scalar path: the same bits.
struct MaterialBatch {
  double fxx[kMaxFamily], fxy[kMaxFamily], fyx[kMaxFamily], fyy[kMaxFamily];  // F per bond
  double ax[kMaxFamily], ay[kMaxFamily];  // a per bond
  double z[kMaxFamily];                   // in: the bond's last z; out: its new z, or -1
  double tx[kMaxFamily], ty[kMaxFamily];  // out: t = P a where z > 0
  double w[kMaxFamily];                   // out: W(F) where z > 0
  std::uint32_t bond[kMaxFamily];
  int n = 0;
  Tensor2 F(int k) const { return {fxx[k], fxy[k], fyx[k], fyy[k]}; }
};

PDF_SIMD_CLONES void material_batch(const NeoHookean& mat, MaterialBatch& b) {
  const int n = b.n;
#pragma omp simd
  for (int k = 0; k < n; ++k) {
    const Tensor2 F{b.fxx[k], b.fxy[k], b.fyx[k], b.fyy[k]};
    const double J = F.det(), trC = F.squared_norm();
    const double z = plane_stress_start(b.z[k]);
    const PlaneStressStep st = plane_stress_step(mat, J, trC, z);
    const bool done = (J > 0.0) & (J <= DBL_MAX) & (trC <= DBL_MAX) & ((st.g == 0.0) | st.close);
    const double zn = st.g == 0.0 ? z : st.halley;
    const Tensor2 P = pk1_stress(mat, F, J, zn);
    b.tx[k] = P.xx * b.ax[k] + P.xy * b.ay[k];  // Tensor2::operator*
    b.ty[k] = P.yx * b.ax[k] + P.yy * b.ay[k];
    b.w[k] = strain_energy(mat, J, trC, zn);
    b.z[k] = done ? zn : -1.0;
  }
}

inline Mat2 to_mat(const Tensor2& T) {
  Mat2 M;
  M << T.xx, T.xy, T.yx, T.yy;
  return M;
}

// Pass 1 for owner i: F, P and t of its active bonds (z warm-started from the last evaluation),
// and m.w[i], the mean W(F) over those with a plane-stress state. Returns the smallest bond
// without a plane-stress state (its t zero), or UINT32_MAX.
inline std::uint32_t bond_pass(Model& m, const NeoHookean& mat, std::size_t i, Prefix& S, MaterialBatch& mb) {
  const Bonds& B = m.bonds;
  BondState& bs = m.bs;
  std::uint32_t bad = std::numeric_limits<std::uint32_t>::max();
  const std::uint32_t base = B.offset[i], end = B.offset[i + 1];
  family_prefix(m, i, S);
  int k = 0;
  for (std::uint32_t e = base; e < end; ++e) {
    if (!bs.active[e]) continue;
    const Tensor2 F = deformation(B, bs, e, S);
    mb.fxx[k] = F.xx;
    mb.fxy[k] = F.xy;
    mb.fyx[k] = F.yx;
    mb.fyy[k] = F.yy;
    mb.ax[k] = bs.a[e].x();
    mb.ay[k] = bs.a[e].y();
    mb.z[k] = bs.z[e];
    mb.bond[k++] = e;
  }
  mb.n = k;
  material_batch(mat, mb);
  double w = 0.0;
  int cnt = 0;
  for (k = 0; k < mb.n; ++k) {
    const std::uint32_t e = mb.bond[k];
    if (mb.z[k] > 0.0) {
      bs.z[e] = mb.z[k];
      bs.t[e] = Vec2(mb.tx[k], mb.ty[k]);
      w += mb.w[k];
      ++cnt;
      continue;
    }
    const Tensor2 F = mb.F(k);
    const double J = F.det(), trC = F.squared_norm();
    const PlaneStressState st = solve_plane_stress(mat, J, trC, bs.z[e]);
    if (st.status != MaterialStatus::ok) {
      bs.t[e].setZero();
      bad = std::min(bad, e);
      continue;
    }
    bs.z[e] = st.z;
    bs.t[e] = pk1_stress(mat, F, J, st.z) * bs.a[e];
    w += strain_energy(mat, J, trC, st.z);
    ++cnt;
  }
  m.w[i] = cnt > 0 ? w / cnt : 0.0;
  return bad;
}

// Pass 2 for point i: f_i = sum_j (t_ij - t_ji) V_j.
inline void point_pass(Model& m, std::size_t i) {
  const Bonds& B = m.bonds;
  const BondState& bs = m.bs;
  Vec2 f = Vec2::Zero();
  for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e)
    f += (bs.t[e] - bs.t[B.rev[e]]) * m.cloud.volume[B.nbr[e]];
  m.f[i] = f;
}
}  // namespace

ForceStatus compute_forces(Model& m, ForceTiming* timing) {
  const std::size_t n = m.points();
  const NeoHookean mat = m.mat;
  std::uint32_t bad = std::numeric_limits<std::uint32_t>::max();
  double t0 = 0.0, t1 = 0.0;
  if (timing) t0 = omp_get_wtime();

#pragma omp parallel
  {
    Prefix S;
    MaterialBatch mb;
#pragma omp for schedule(static) reduction(min : bad)
    for (std::size_t i = 0; i < n; ++i) bad = std::min(bad, bond_pass(m, mat, i, S, mb));
    if (timing) {
#pragma omp master
      t1 = omp_get_wtime();
    }
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) point_pass(m, i);
  }
  if (timing) {
    timing->bond_pass_s += t1 - t0;
    timing->point_pass_s += omp_get_wtime() - t1;
  }
  ForceStatus s;
  s.ok = bad == std::numeric_limits<std::uint32_t>::max();
  s.bad_bond = bad;
  m.changed_since_forces.clear();
  if (s.ok) m.u_at_forces = m.u;
  else m.u_at_forces.clear();
  return s;
}

// compute_forces_of splits its owners between the threads from this many on (the tip patch and
// its hop: ~150-250 owners on the paper's sheet).
constexpr std::ptrdiff_t kPartsParallelFrom = 64;

ForceStatus compute_forces_of(Model& m, const std::vector<std::uint32_t>& owners,
                              const std::vector<std::uint32_t>& rows) {
  m.u_at_forces.clear();  // the caller knows what the parts cover; compute_forces_since does not
  m.changed_since_forces.clear();
  const NeoHookean mat = m.mat;
  const auto no = static_cast<std::ptrdiff_t>(owners.size()), nr = static_cast<std::ptrdiff_t>(rows.size());
  std::uint32_t bad = std::numeric_limits<std::uint32_t>::max();
#pragma omp parallel if (no > kPartsParallelFrom)
  {
    Prefix S;
    MaterialBatch mb;
#pragma omp for schedule(static) reduction(min : bad)
    for (std::ptrdiff_t k = 0; k < no; ++k) bad = std::min(bad, bond_pass(m, mat, owners[k], S, mb));
#pragma omp for schedule(static)
    for (std::ptrdiff_t k = 0; k < nr; ++k) point_pass(m, rows[k]);
  }
  ForceStatus s;
  s.ok = bad == std::numeric_limits<std::uint32_t>::max();
  s.bad_bond = bad;
  return s;
}

ForceStatus compute_forces_since(Model& m, std::size_t* bond_steps) {
  const std::size_t n = m.points();
  if (m.u_at_forces.size() != n || !std::equal(m.u.begin(), m.u.end(), m.u_at_forces.begin())) {
    if (bond_steps)
      *bond_steps = static_cast<std::size_t>(std::count(m.bs.active.begin(), m.bs.active.end(), std::uint8_t{1}));
    return compute_forces(m);
  }
  if (bond_steps) *bond_steps = 0;
  if (m.changed_since_forces.empty()) return {};
  const Bonds& B = m.bonds;
  std::vector<std::uint8_t> mark(n, 0);
  std::vector<std::uint32_t> owners;
  for (const std::uint32_t i : m.changed_since_forces)
    if (!mark[i]) {
      mark[i] = 1;
      owners.push_back(i);
    }
  std::vector<std::uint32_t> rows(owners);
  for (const std::uint32_t i : owners)
    for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e)
      if (!mark[B.nbr[e]]) {
        mark[B.nbr[e]] = 1;
        rows.push_back(B.nbr[e]);
      }
  std::sort(owners.begin(), owners.end());
  std::sort(rows.begin(), rows.end());
  if (bond_steps)
    for (const std::uint32_t i : owners)
      for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e) *bond_steps += m.bs.active[e];
  std::vector<Vec2> u = std::move(m.u_at_forces);
  const ForceStatus s = compute_forces_of(m, owners, rows);
  if (s.ok) m.u_at_forces = std::move(u);
  return s;
}

void restore_forces(Model& m) {
  const std::size_t n = m.points();
  const Bonds& B = m.bonds;
  BondState& bs = m.bs;
  const NeoHookean mat = m.mat;
#pragma omp parallel
  {
    Prefix S;
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      family_prefix(m, i, S);
      double w = 0.0;
      int cnt = 0;
      for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e) {
        if (!bs.active[e]) continue;
        const Tensor2 F = deformation(B, bs, e, S);
        const double J = F.det(), trC = F.squared_norm();
        bs.t[e] = pk1_stress(mat, F, J, bs.z[e]) * bs.a[e];  // material_batch's operations
        w += strain_energy(mat, J, trC, bs.z[e]);
        ++cnt;
      }
      m.w[i] = cnt > 0 ? w / cnt : 0.0;
    }
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) point_pass(m, i);
  }
  m.u_at_forces = m.u;
  m.changed_since_forces.clear();
}

Mat2 bond_deformation_gradient(const Model& m, std::uint32_t b) {
  if (!m.bs.active[b]) return Mat2::Zero();
  const Bonds& B = m.bonds;
  Prefix S;
  family_prefix(m, B.nbr[B.rev[b]], S);
  return to_mat(deformation(B, m.bs, b, S));
}

void point_deformation_gradients(const Model& m, std::size_t i, Mat2* F) {
  const Bonds& B = m.bonds;
  const std::uint32_t base = B.offset[i], end = B.offset[i + 1];
  Prefix S;
  family_prefix(m, i, S);
  for (std::uint32_t e = base; e < end; ++e)
    F[e - base] = m.bs.active[e] ? to_mat(deformation(B, m.bs, e, S)) : Mat2(Mat2::Zero());
}

void point_stress_fields(const Model& m, std::vector<Mat2>& P, std::vector<double>& W) {
  const Bonds& B = m.bonds;
  const std::size_t n = m.points();
  P.assign(n, Mat2::Zero());
  W.assign(n, 0.0);
#pragma omp parallel
  {
    Prefix S;
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t base = B.offset[i], end = B.offset[i + 1];
      family_prefix(m, i, S);
      int cnt = 0;
      for (std::uint32_t e = base; e < end; ++e) {
        if (!m.bs.active[e]) continue;
        const Mat2 F = to_mat(deformation(B, m.bs, e, S));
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

// Per point in parallel (a fine static split: the points' costs differ; BlockSum's 2048-point
// blocks gave one of two threads two of the paper grid's three), then summed by block_sum: the
// same bits on any thread count.
double sheet_strain_energy(const Model& m) {
  const Bonds& B = m.bonds;
  const std::size_t n = m.points();
  std::vector<double> v(n, 0.0);
#pragma omp parallel
  {
    Prefix S;
#pragma omp for schedule(static, 64)
    for (std::size_t i = 0; i < n; ++i) {
      if (!m.is_free(i)) continue;
      family_prefix(m, i, S);
      double w = 0.0;
      int cnt = 0;
      for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e) {
        if (!m.bs.active[e]) continue;
        const Mat2 F = to_mat(deformation(B, m.bs, e, S));
        // From the last force evaluation's z (a warm start: one or two Newton steps).
        const PlaneStressState st = solve_plane_stress(m.mat, F.determinant(), F.squaredNorm(), m.bs.z[e]);
        if (st.status != MaterialStatus::ok) continue;
        w += strain_energy(m.mat, F, st.z);
        ++cnt;
      }
      if (cnt > 0) v[i] = m.cloud.volume[i] * w / cnt;
    }
  }
  return block_sum(v);
}

double evaluated_strain_energy(const Model& m) {
  const std::size_t n = m.points();
  std::vector<double> v(n, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    if (m.is_free(i)) v[i] = m.cloud.volume[i] * m.w[i];
  return block_sum(v);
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
