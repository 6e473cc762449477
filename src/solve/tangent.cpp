#include "pdfatigue/solve/tangent.hpp"

#include <algorithm>
#include <limits>

#include <omp.h>

#include "pdfatigue/model/kernel.hpp"
#include "model/huge_pages.hpp"

namespace pdf {

namespace {
// A subset of rows (the tip patch's, ~45-70 points on the paper's sheet at one hop) is split
// between the threads from this many points on, in chunks of kSubsetChunk (what it saves:
// docs/performance.md, "The VTU snapshots", the serial work on two threads).
constexpr std::size_t kSubsetParallelFrom = 32;
constexpr int kSubsetChunk = 8;
}  // namespace

Stiffness::Stiffness(const Model& m) {
  const Bonds& B = m.bonds;
  const std::size_t n = m.points();
  dof_.assign(n, -1);
  int nd = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (m.is_free(i)) {
      dof_[i] = nd;
      nd += 2;
    }
  // Block pattern per free point: itself and its free neighbours (sorted). A bond's F reads the
  // members of its bond-associated family, which lie in both ends' families, so f_i reads u
  // only within i's family (the reverse bond j -> i too: its members are within delta of i).
  std::vector<std::vector<std::uint32_t>> cols(n);
#pragma omp parallel for schedule(dynamic, 64)
  for (std::size_t i = 0; i < n; ++i) {
    if (dof_[i] < 0) continue;
    std::vector<std::uint32_t>& c = cols[i];
    c.push_back(static_cast<std::uint32_t>(i));
    for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e)
      if (dof_[B.nbr[e]] >= 0) c.push_back(B.nbr[e]);
    std::sort(c.begin(), c.end());
  }
  bptr_.assign(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) bptr_[i + 1] = bptr_[i] + static_cast<std::uint32_t>(cols[i].size());
  resize_huge(bcol_, bptr_[n]);
  for (std::size_t i = 0; i < n; ++i) std::copy(cols[i].begin(), cols[i].end(), bcol_.begin() + bptr_[i]);
  outer_.assign(nd + 1, 0);
  for (std::size_t i = 0; i < n; ++i)
    if (dof_[i] >= 0) outer_[dof_[i] + 1] = outer_[dof_[i] + 2] = static_cast<int>(2 * cols[i].size());
  for (int r = 0; r < nd; ++r) outer_[r + 1] += outer_[r];
  resize_huge(inner_, outer_[nd]);
  for (std::size_t i = 0; i < n; ++i) {
    if (dof_[i] < 0) continue;
    for (int d = 0; d < 2; ++d) {
      int* out = inner_.data() + outer_[dof_[i] + d];
      for (auto p : cols[i]) {
        *out++ = dof_[p];
        *out++ = dof_[p] + 1;
      }
    }
  }
  assign_huge(val_, inner_.size(), 0.0);
  resize_huge(w_, B.size());
}

bool Stiffness::assemble(const Model& m, std::uint32_t* bad_bond, bool column_major) {
  const std::uint32_t bad = bond_tangents(m);
  if (bad != std::numeric_limits<std::uint32_t>::max()) {
    if (bad_bond) *bad_bond = bad;
    return false;
  }
  assemble_rows(m);
  if (column_major) K_ = rows();
  return true;
}

bool Stiffness::assemble_rows_of(const Model& m, const std::vector<std::uint32_t>& points, std::uint32_t* bad_bond) {
  // Row i reads the tangents of i's bonds and of its neighbours' (their reverse bonds): those
  // of `points` only are computed, and the reverse bonds of the others left out.
  std::vector<std::uint8_t> fresh(m.points(), 0);
  for (auto i : points) fresh[i] = 1;
  const std::uint32_t bad = bond_tangents(m, &points);
  if (bad != std::numeric_limits<std::uint32_t>::max()) {
    if (bad_bond) *bad_bond = bad;
    return false;
  }
  assemble_rows(m, &points, &fresh);
  return true;
}

// Per bond: w_k = (dP/dF_k) a_b at the bond's F (of the bonds of `owners`, or of all).
std::uint32_t Stiffness::bond_tangents(const Model& m, const std::vector<std::uint32_t>* owners) {
  const Bonds& B = m.bonds;
  const BondState& bs = m.bs;
  const std::size_t n = owners ? owners->size() : m.points();
  std::uint32_t bad = std::numeric_limits<std::uint32_t>::max();
  const int chunk = owners ? kSubsetChunk : 64;
#pragma omp parallel if (n > kSubsetParallelFrom)
  {
    std::array<Mat2, kMaxFamily> F;
#pragma omp for schedule(dynamic, chunk) reduction(min : bad)
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = owners ? (*owners)[k] : k;
      point_deformation_gradients(m, i, F.data());
      for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e) {
        if (!bs.active[e]) continue;
        const Mat2& Fm = F[e - B.offset[i]];
        const Tensor2 Ft{Fm(0, 0), Fm(0, 1), Fm(1, 0), Fm(1, 1)};
        const double J = Ft.det();
        const PlaneStressState st = solve_plane_stress(m.mat, J, Ft.squared_norm(), bs.z[e]);
        if (st.status != MaterialStatus::ok) {
          bad = std::min(bad, e);
          continue;
        }
        Tensor2 D[4];
        pk1_tangent(m.mat, Ft, J, st.z, D);
        const Vec2& a = bs.a[e];
        for (int k = 0; k < 4; ++k) {
          const Vec2 wk = D[k] * a;
          w_[e][2 * k] = wk.x();
          w_[e][2 * k + 1] = wk.y();
        }
      }
    }
  }
  return bad;
}

// The rows of K from w_: each free point's row (of `rows`, or all), by owner (no atomics).
void Stiffness::assemble_rows(const Model& m, const std::vector<std::uint32_t>* rows,
                              const std::vector<std::uint8_t>* fresh) {
  const Bonds& B = m.bonds;
  const BondState& bs = m.bs;
  const std::size_t n = m.points(), count = rows ? rows->size() : n;
  const double diag_scale = m.mat.mu / (m.cloud.dx * m.cloud.dx);
  const int chunk = rows ? kSubsetChunk : 64;
  if (pos_.size() < static_cast<std::size_t>(omp_get_max_threads())) pos_.resize(omp_get_max_threads());
#pragma omp parallel if (count > kSubsetParallelFrom)
  {
    std::vector<int>& pos = pos_[omp_get_thread_num()];  // block position of a column point in the current row
    if (pos.size() != n) pos.assign(n, -1);
#pragma omp for schedule(dynamic, chunk)
    for (std::size_t k = 0; k < count; ++k) {
      const std::size_t i = rows ? (*rows)[k] : k;
      const int r = dof_[i];
      if (r < 0) continue;
      const int len = outer_[r + 1] - outer_[r];
      double* vx = val_.data() + outer_[r];
      double* vy = vx + len;
      std::fill(vx, vx + 2 * len, 0.0);
      for (std::uint32_t k = bptr_[i]; k < bptr_[i + 1]; ++k) pos[bcol_[k]] = static_cast<int>(2 * (k - bptr_[i]));
      // Bond b of owner o enters f_i with the factor s V (s = +1 owner i, -1 reverse bonds):
      // K_i,m -= s V G_bm, K_i,o += s V sum_m G_bm.
      auto add_bond = [&](std::uint32_t b, std::uint32_t o, double sV) {
        const std::array<double, 8>& w = w_[b];
        const Sym2& Ki = bs.kinv[b];
        const std::uint32_t base = B.offset[o];
        double s00 = 0, s01 = 0, s10 = 0, s11 = 0;
        B.for_each_member(b, [&](std::uint32_t k) {
          const Vec2& g = bs.g[base + k];
          if (g.x() == 0.0 && g.y() == 0.0) return;  // broken member
          const double hx = Ki.xx * g.x() + Ki.xy * g.y(), hy = Ki.xy * g.x() + Ki.yy * g.y();
          // G[:, p] = w_(p,x) hx + w_(p,y) hy; w_(p,q) is the Vec2 at 2 (2p + q).
          const double g00 = w[0] * hx + w[2] * hy, g10 = w[1] * hx + w[3] * hy;  // p = x
          const double g01 = w[4] * hx + w[6] * hy, g11 = w[5] * hx + w[7] * hy;  // p = y
          s00 += g00; s01 += g01; s10 += g10; s11 += g11;
          const int c = pos[B.nbr[base + k]];
          if (c < 0) return;  // held point (every member is in i's family: the pattern holds the rest)
          vx[c] -= sV * g00; vx[c + 1] -= sV * g01;
          vy[c] -= sV * g10; vy[c + 1] -= sV * g11;
        });
        const int c = pos[o];
        if (c < 0) return;
        vx[c] += sV * s00; vx[c + 1] += sV * s01;
        vy[c] += sV * s10; vy[c + 1] += sV * s11;
      };
      for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e) {
        const std::uint32_t j = B.nbr[e];
        const double V = m.cloud.volume[j];
        if (bs.active[e]) add_bond(e, static_cast<std::uint32_t>(i), V);
        if (bs.active[B.rev[e]] && (!fresh || (*fresh)[j])) add_bond(B.rev[e], j, -V);
      }
      const int c = pos[i];
      if (vx[c] == 0.0 && vx[c + 1] == 0.0 && vy[c] == 0.0 && vy[c + 1] == 0.0) {
        bool empty = true;
        for (int k = 0; k < 2 * len && empty; ++k) empty = vx[k] == 0.0;
        if (empty) vx[c] = vy[c + 1] = diag_scale;
      }
      for (std::uint32_t k = bptr_[i]; k < bptr_[i + 1]; ++k) pos[bcol_[k]] = -1;
    }
  }
}

}  // namespace pdf
