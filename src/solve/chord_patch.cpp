// chord's patch around the crack tip (chord_patch.hpp).
#include "solve/chord_patch.hpp"
#include "solve/solver_detail.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <utility>

namespace pdf::solver_detail {

namespace {
// Grows the marked set by `hops` family hops (every bond, broken or not: the geometric family).
void grow(const Bonds& B, std::vector<std::uint8_t>& mark, std::vector<std::uint32_t>& set, int hops) {
  for (int h = 0; h < hops; ++h) {
    const std::size_t end = set.size();
    for (std::size_t k = 0; k < end; ++k) {
      const std::uint32_t i = set[k];
      for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e)
        if (!mark[B.nbr[e]]) {
          mark[B.nbr[e]] = 1;
          set.push_back(B.nbr[e]);
        }
    }
  }
}

// Rows `rows` of the row-major K, its columns renumbered by `col` (col[c] < 0: left out; col
// increasing where it is not, so every row stays sorted), `cols` wide: the CSR arrays copied
// row by row, entries in K's order (explicit zeros kept).
Eigen::SparseMatrix<double, Eigen::RowMajor, int> select_rows(
    const Eigen::Map<const Eigen::SparseMatrix<double, Eigen::RowMajor, int>>& K, const std::vector<int>& rows,
    const std::vector<int>* col, Eigen::Index cols) {
  std::vector<int> outer(rows.size() + 1, 0), inner;
  std::vector<double> val;
  const int* ko = K.outerIndexPtr();
  const int* ki = K.innerIndexPtr();
  const double* kv = K.valuePtr();
  for (std::size_t r = 0; r < rows.size(); ++r) {
    for (int p = ko[rows[r]]; p < ko[rows[r] + 1]; ++p) {
      const int c = col ? (*col)[ki[p]] : ki[p];
      if (c < 0) continue;
      inner.push_back(c);
      val.push_back(kv[p]);
    }
    outer[r + 1] = static_cast<int>(inner.size());
  }
  return Eigen::Map<const Eigen::SparseMatrix<double, Eigen::RowMajor, int>>(
      static_cast<Eigen::Index>(rows.size()), cols, static_cast<Eigen::Index>(inner.size()), outer.data(),
      inner.data(), val.data());
}

// BandLU's order of the patch's dofs (pdofs_, two per point of `points`): its points in band
// order within the patch's own box (band_sort), x and y adjacent.
std::vector<int> patch_order(const Model& m, const std::vector<std::uint32_t>& points) {
  Eigen::Vector2d lo = m.cloud.X[points[0]], hi = lo;
  for (auto i : points) {
    lo = lo.cwiseMin(m.cloud.X[i]);
    hi = hi.cwiseMax(m.cloud.X[i]);
  }
  std::vector<std::uint32_t> sorted(points);
  band_sort(m, lo, hi, sorted);
  std::vector<std::pair<std::uint32_t, int>> place(points.size());  // (point, its index in `points`)
  for (std::size_t k = 0; k < points.size(); ++k) place[k] = {points[k], static_cast<int>(k)};
  std::sort(place.begin(), place.end());
  std::vector<int> order(2 * points.size());
  for (std::size_t r = 0; r < sorted.size(); ++r) {
    const int k = std::lower_bound(place.begin(), place.end(), std::make_pair(sorted[r], -1))->second;
    order[2 * k] = 2 * static_cast<int>(r);
    order[2 * k + 1] = 2 * static_cast<int>(r) + 1;
  }
  return order;
}
}  // namespace

bool ChordPatch::build(const Model& m, Stiffness& S, const std::vector<std::uint8_t>& intact_last,
                       const std::vector<std::uint8_t>& intact_factor, int hops) {
  clear();
  const std::size_t nb = m.bs.intact.size();
  if (hops <= 0 || intact_last.size() != nb || intact_factor.size() != nb) return true;
  const Bonds& B = m.bonds;
  const std::size_t n = m.points();
  // The ends of the bonds broken since `then` (owned by a point of `within`, if given), once each,
  // in bond order (owner by owner). One flat pass over the flags: few bonds differ.
  auto ends_broken_since = [&](const std::vector<std::uint8_t>& then, const std::vector<std::uint8_t>* within) {
    std::vector<std::uint8_t> mark(n, 0);
    std::vector<std::uint32_t> set;
    const std::uint8_t* was = then.data();
    const std::uint8_t* is = m.bs.intact.data();
    auto visit = [&](std::size_t e) {
      if (!was[e] || is[e]) return;
      const std::uint32_t i = B.nbr[B.rev[e]];  // the owner
      if (within && !(*within)[i]) return;
      for (std::uint32_t p : {i, B.nbr[e]})
        if (!mark[p]) {
          mark[p] = 1;
          set.push_back(p);
        }
    };
    // Eight flags a word: a word with no flag set then and clear now is skipped whole.
    std::size_t e = 0;
    for (; e + 8 <= nb; e += 8) {
      std::uint64_t a, b;
      std::memcpy(&a, was + e, 8);
      std::memcpy(&b, is + e, 8);
      if (a & ~b)
        for (std::size_t k = e; k < e + 8; ++k) visit(k);
    }
    for (; e < nb; ++e) visit(e);
    return std::make_pair(std::move(mark), std::move(set));
  };
  // The tips: the bonds broken since the last solve; the region around them, 2 hops more than
  // the patch; the seeds: the bonds broken since the factor in that region.
  auto [near, tips] = ends_broken_since(intact_last, nullptr);
  if (tips.empty()) return true;
  grow(B, near, tips, hops + 2);
  auto [mark, set] = ends_broken_since(intact_factor, &near);
  grow(B, mark, set, hops);
  const std::size_t patch = set.size();
  grow(B, mark, set, 1);  // the rows that couple to the patch (tangent.hpp: one family hop)
  std::vector<std::uint32_t> patch_points(set.begin(), set.begin() + patch), rows(set);
  std::sort(patch_points.begin(), patch_points.end());
  std::sort(rows.begin(), rows.end());
  if (!S.assemble_rows_of(m, rows)) return false;
  rows_ = rows;

  const int nd = S.size();
  std::vector<int>& ppos = ppos_;
  ppos.assign(nd, -1);
  std::vector<std::uint32_t> free_points;  // the patch's free points, in pdofs_'s order
  for (auto i : patch_points)
    if (S.dof(i) >= 0) {
      free_points.push_back(i);
      for (int d = 0; d < 2; ++d) {
        ppos[S.dof(i) + d] = static_cast<int>(pdofs_.size());
        pdofs_.push_back(S.dof(i) + d);
      }
    }
  for (auto i : rows)
    if (S.dof(i) >= 0)
      for (int d = 0; d < 2; ++d) rdofs_.push_back(S.dof(i) + d);
  if (pdofs_.empty()) return true;
  const auto np = static_cast<Eigen::Index>(pdofs_.size());
  const Eigen::SparseMatrix<double, Eigen::RowMajor, int> A = select_rows(S.rows(), pdofs_, &ppos, np);
  S_ = &S;
  lu_.analyse(A, patch_order(m, free_points));
  if (!lu_.factorize(A)) {
    clear();
    return false;
  }
  return true;
}

void ChordPatch::local_step(const Eigen::VectorXd& f, Eigen::VectorXd& u) const {
  const auto np = static_cast<Eigen::Index>(pdofs_.size());
  Eigen::VectorXd fp(np);
  for (Eigen::Index k = 0; k < np; ++k) fp[k] = f[pdofs_[k]];
  const Eigen::VectorXd d = lu_.solve(fp);
  for (Eigen::Index k = 0; k < np; ++k) u[pdofs_[k]] += d[k];
}

Eigen::VectorXd ChordPatch::apply(const BandLU& K0, const Eigen::VectorXd& f) const {
  if (empty()) return K0.solve(f);
  const auto np = static_cast<Eigen::Index>(pdofs_.size());
  Eigen::VectorXd fp(np);
  for (Eigen::Index k = 0; k < np; ++k) fp[k] = f[pdofs_[k]];
  const Eigen::VectorXd d = lu_.solve(fp);
  // K's rows in place (S's CSR, columns ascending: a product by a column-major copy of the
  // block adds the same terms in the same order).
  const auto K = S_->rows();
  const int* ko = K.outerIndexPtr();
  const int* ki = K.innerIndexPtr();
  const double* kv = K.valuePtr();
  Eigen::VectorXd r = f;
  for (const int row : rdofs_) {  // r = f - K_:P d
    double t = 0.0;
    for (int p = ko[row]; p < ko[row + 1]; ++p)
      if (const int c = ppos_[ki[p]]; c >= 0) t += kv[p] * d[c];
    r[row] -= t;
  }
  Eigen::VectorXd z = K0.solve(r);
  for (Eigen::Index k = 0; k < np; ++k) z[pdofs_[k]] += d[k];
  Eigen::VectorXd r2(np);  // f_P - K_P: z
  for (Eigen::Index k = 0; k < np; ++k) {
    double t = 0.0;
    for (int p = ko[pdofs_[k]]; p < ko[pdofs_[k] + 1]; ++p) t += kv[p] * z[ki[p]];
    r2[k] = fp[k] - t;
  }
  const Eigen::VectorXd d2 = lu_.solve(r2);
  for (Eigen::Index k = 0; k < np; ++k) z[pdofs_[k]] += d2[k];
  return z;
}

}  // namespace pdf::solver_detail
