// Band LU without pivoting (band_lu.hpp).
#include "pdfatigue/solve/band_lu.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

#include <fmt/format.h>
#include <omp.h>

#include "model/huge_pages.hpp"
#include "model/simd.hpp"

namespace pdf {

namespace {
// Pivots eliminated together (Part::eliminate); the measurements behind 32 are in
// docs/performance.md, "Measurements behind constants in the code".
constexpr int kBlock = 32;

// The inner loops are compiled for AVX-512, AVX2 and SSE2 (simd.hpp), with the same bits
// (their speeds: docs/performance.md, same section).

// y[d] -= l x[d] for d = 1 .. len.
PDF_SIMD_CLONES_WIDE void axpy_from_1(double* __restrict y, const double* __restrict x, double l, int len) {
#pragma omp simd
  for (int d = 1; d <= len; ++d) y[d] -= l * x[d];
}

// y[d] -= l x[d] for d = 0 .. len - 1, in single precision: the triangular solves' column
// updates. Each y[d] is rounded on its own, so the bits do not depend on the vector width or on
// the alignment of x and y.
PDF_SIMD_CLONES_WIDE void axpy_float(float* __restrict y, const float* __restrict x, float l, int len) {
#pragma omp simd
  for (int d = 0; d < len; ++d) y[d] -= l * x[d];
}
}  // namespace

// ---- one band --------------------------------------------------------------------------

std::size_t BandLU::Part::bytes(std::size_t n, std::size_t p, std::size_t q, std::size_t pivots) {
  p = std::max<std::size_t>(p, 1);  // as allocate()
  const std::size_t s = n - pivots, slots = std::max(p + kBlock - 1, s) + 1;
  return (slots * (p + q + 1) + s * s) * sizeof(double) + (pivots * p + n * (q + 1)) * sizeof(float);
}

void BandLU::Part::allocate() {
  p = std::max(p, 1);  // pivot k updates rows k + 1 .. k + p (an empty subdiagonal costs nothing)
  w = p + q + 1;
  slots = std::max(p + kBlock - 1, n - pivots) + 1;
  assign_huge(window, static_cast<std::size_t>(slots) * w, 0.0);
  assign_huge(l, static_cast<std::size_t>(pivots) * p, 0.0f);
  assign_huge(u, static_cast<std::size_t>(n) * (q + 1), 0.0f);
  assign_huge(schur, static_cast<std::size_t>(n - pivots) * (n - pivots), 0.0);
}

// Right-looking elimination of the first `pivots` unknowns, kBlock pivots at a time. Pivot k
// scales column k below the pivot into L and updates the rows k+1 .. k+p over columns
// k+1 .. k+q, each row a unit-stride axpy with row k. A block's own pivot rows are updated in
// pivot order first; then every other row the block reaches takes the block's pivots one after
// the other while it is in cache (the pivot rows stay in cache too), so a row streams from
// memory once a block instead of once a pivot. Each entry sees the same operations in the same
// order as with one pivot at a time, so the factors do not depend on kBlock. Row i is filled
// (fill(i, row): row i's entries, row[j - i + p] = a(i, j), into a cleared row) before the first
// block that reaches it, into slot i % slots, whose last row (i - slots, before the block's
// first pivot) has had its U row kept. Only p + kBlock rows are live at a time, so the working
// set stays in cache on the paper's grid; the slots beyond hold the rows left to the Schur
// complement at the end.
template <class Fill>
int BandLU::Part::eliminate(Fill fill, double tiny) {
  auto row_at = [&](int i) { return &window[static_cast<std::size_t>(i % slots) * w]; };  // [j - i + p] = a(i, j)
  auto load = [&](int i) {
    double* row = row_at(i);
    std::fill(row, row + w, 0.0);
    fill(i, row);
  };
  auto keep = [&](int i) {  // row i of U is final: into the columns i .. i + q of u
    const double* row = row_at(i) + p;  // row[d] = u(i, i + d)
    const int len = std::min(n - 1, i + q) - i;
    float* col = &u[static_cast<std::size_t>(i) * (q + 1) + q];  // col[d * q] = u(i, i + d)
    for (int d = 0; d <= len; ++d) col[static_cast<std::size_t>(d) * q] = static_cast<float>(row[d]);
  };
  // Row i's update by pivot k (i in k+1 .. k+p): its multiplier into L, then the axpy.
  auto update = [&](int i, int k) {
    const double* rk = row_at(k) + p;      // rk[d] = a(k, k + d)
    double* ri = row_at(i) + (k - i + p);  // ri[d] = a(i, k + d)
    float& lik = l[static_cast<std::size_t>(k) * p + (i - k - 1)];
    lik = 0.0f;
    if (ri[0] == 0.0) return;
    const double m = ri[0] / rk[0];
    lik = static_cast<float>(m);
    axpy_from_1(ri, rk, m, std::min(n - 1, k + q) - k);
  };
  int filled = 0, kept = 0;
  for (int k0 = 0; k0 < pivots; k0 += kBlock) {
    const int k1 = std::min(pivots, k0 + kBlock);  // this block's pivots: k0 .. k1 - 1
    const int reach = std::min(n, k1 + p);          // and the rows they update: up to reach - 1
    for (; kept < k0; ++kept) keep(kept);
    for (; filled < reach; ++filled) load(filled);
    for (int k = k0; k < k1; ++k) {
      const double* rk = row_at(k) + p;
      if (!(std::isfinite(rk[0]) && std::abs(rk[0]) > tiny)) return k;
      for (int i = k + 1; i < std::min(k1, k + p + 1); ++i) update(i, k);
    }
    for (int i = k1; i < reach; ++i)
      for (int k = std::max(k0, i - p); k < k1; ++k) update(i, k);
  }
  // The U rows not kept yet, then the rest of the rows (no pivot reached them) and the Schur
  // complement: rows and columns pivots .. n - 1 (zero outside the band).
  for (; kept < pivots; ++kept) keep(kept);
  for (; filled < n; ++filled) load(filled);
  const int s = n - pivots;
  for (int a = 0; a < s; ++a) {
    const int i = pivots + a;
    const double* row = row_at(i);
    for (int b = 0; b < s; ++b) {
      const int d = pivots + b - i;
      schur[static_cast<std::size_t>(a) * s + b] = d >= -p && d <= q ? row[d + p] : 0.0;
    }
  }
  return -1;
}

void BandLU::Part::forward(float* y) const {
  for (int k = 0; k < pivots; ++k)
    if (y[k] != 0.0f) axpy_float(y + k + 1, &l[static_cast<std::size_t>(k) * p], y[k], std::min(p, n - 1 - k));
}

void BandLU::Part::backward(float* y) const {
  for (int j = n - 1; j >= 0; --j) {
    const float* col = &u[static_cast<std::size_t>(j) * (q + 1)];  // col[t] = u(j - q + t, j)
    if (j < pivots) y[j] /= col[q];
    const int first = std::max(0, j - q), last = std::min(j - 1, pivots - 1);  // the U rows column j reaches
    if (y[j] != 0.0f && last >= first) axpy_float(y + first, col + q - (j - first), y[j], last - first + 1);
  }
}

// ---- the whole matrix --------------------------------------------------------------------

namespace {
constexpr int kSplitFactor = 4;  // split when the band has at least this many separators' worth of unknowns
}

std::size_t BandLU::bytes(std::size_t n, std::size_t p, std::size_t q) {
  p = std::max<std::size_t>(p, 1);
  const std::size_t s = std::max(p, q);
  if (n < kSplitFactor * (s + 1)) return Part::bytes(n, p, q, n);
  const std::size_t m = (n - s) / 2;
  return Part::bytes(m + s, p, q, m) + Part::bytes(n - m, q, p, n - m - s) + Part::bytes(s, s - 1, s - 1, s);
}

std::size_t BandLU::bytes() const {
  std::size_t b = 0;
  for (const Part& part : parts_) b += part.bytes();
  return b;
}

void BandLU::analyse(const Matrix& K, std::vector<int> order) {
  n_ = static_cast<int>(K.rows());
  order_ = std::move(order);
  p_ = q_ = 0;
  for (int r = 0; r < n_; ++r)
    for (Matrix::InnerIterator it(K, r); it; ++it) {
      const int d = order_[r] - order_[it.col()];
      p_ = std::max(p_, d);
      q_ = std::max(q_, -d);
    }
  p_ = std::max(p_, 1);
  std::vector<int> inverse(n_);
  for (int i = 0; i < n_; ++i) inverse[order_[i]] = i;
  s_ = std::max(p_, q_);
  parts_.clear();
  if (n_ < kSplitFactor * (s_ + 1)) {  // one band
    m_ = n_;
    s_ = 0;
    Part& a = parts_.emplace_back();
    a.n = a.pivots = n_;
    a.p = p_;
    a.q = q_;
    a.unknown = inverse;
    a.allocate();
  } else {  // 0 .. m + s - 1 eliminated up to m; n - 1 down to m, eliminated down to m + s; S
    m_ = (n_ - s_) / 2;
    Part& a = parts_.emplace_back();
    a.n = m_ + s_;
    a.pivots = m_;
    a.p = p_;
    a.q = q_;
    a.unknown.assign(inverse.begin(), inverse.begin() + a.n);
    a.allocate();
    Part& b = parts_.emplace_back();
    b.n = n_ - m_;
    b.pivots = n_ - m_ - s_;
    b.p = q_;  // reversed: the bands swap
    b.q = p_;
    b.unknown.assign(inverse.rbegin(), inverse.rbegin() + b.n);
    b.allocate();
    Part& c = parts_.emplace_back();
    c.n = c.pivots = s_;
    c.p = c.q = s_ - 1;
    c.unknown.assign(inverse.begin() + m_, inverse.begin() + m_ + s_);
    c.allocate();
  }
  y0_.assign(parts_[0].n, 0.0f);
  if (split()) {
    y1_.assign(parts_[1].n, 0.0f);
    y2_.assign(s_, 0.0f);
  }
}

bool BandLU::factorize(const Matrix& K) {
  if (parts_.empty()) throw std::logic_error("BandLU::factorize before analyse");
  // Check the pattern and find the largest diagonal entry first.
  double diag = 0.0;
  for (int r = 0; r < n_; ++r)
    for (Matrix::InnerIterator it(K, r); it; ++it) {
      const int d = order_[r] - order_[it.col()];
      if (d > p_ || -d > q_)
        throw std::invalid_argument(fmt::format("BandLU::factorize: entry ({}, {}) lies outside the band of "
                                                "analyse() ({} below, {} above)", r, it.col(), p_, q_));
      if (d == 0) diag = std::max(diag, std::abs(it.value()));
    }
  const double tiny = 1e-12 * diag;
  bad_row_ = -1;
  // Eliminates part h (the one band, or a half) from K's rows: new index v is index v of the one
  // band and of the first half, and index n - 1 - v of the second half.
  auto eliminate_part = [&](int h) {
    Part& a = parts_[h];
    return a.eliminate([&](int i, double* row) {
      for (Matrix::InnerIterator it(K, a.unknown[i]); it; ++it) {
        const int v = order_[it.col()], j = h == 0 ? v : n_ - 1 - v;
        if (j < a.n) row[j - i + a.p] = it.value();
      }
    }, tiny);
  };
  if (!split()) {
    const int bad = eliminate_part(0);
    if (bad >= 0) bad_row_ = parts_[0].unknown[bad];
    return bad < 0;
  }
  // The halves, each on a thread of its own where there are two.
  int bad[2] = {-1, -1};
  const bool two = omp_get_max_threads() >= 2 && !omp_in_parallel();
#pragma omp parallel for num_threads(2) schedule(static, 1) if (two)
  for (int h = 0; h < 2; ++h) bad[h] = eliminate_part(h);
  for (int h = 0; h < 2; ++h)
    if (bad[h] >= 0) {
      bad_row_ = parts_[h].unknown[bad[h]];
      return false;
    }
  // S: what each half leaves on it, less the matrix's own S block, which both include.
  const Part &a = parts_[0], &b = parts_[1];
  Part& c = parts_[2];
  std::vector<double> S(static_cast<std::size_t>(s_) * s_);
  for (int x = 0; x < s_; ++x)
    for (int y = 0; y < s_; ++y)
      S[static_cast<std::size_t>(x) * s_ + y] = a.schur[static_cast<std::size_t>(x) * s_ + y] +
                                               b.schur[static_cast<std::size_t>(s_ - 1 - x) * s_ + (s_ - 1 - y)];
  for (int x = 0; x < s_; ++x)
    for (Matrix::InnerIterator it(K, c.unknown[x]); it; ++it) {
      const int y = order_[it.col()] - m_;
      if (y >= 0 && y < s_) S[static_cast<std::size_t>(x) * s_ + y] -= it.value();
    }
  const int bad_s = c.eliminate([&](int i, double* row) {
    for (int y = 0; y < s_; ++y) row[y - i + c.p] = S[static_cast<std::size_t>(i) * s_ + y];
  }, tiny);
  if (bad_s >= 0) bad_row_ = c.unknown[bad_s];
  return bad_s < 0;
}

Eigen::VectorXd BandLU::solve(const Eigen::VectorXd& b) const {
  if (parts_.empty()) throw std::logic_error("BandLU::solve before analyse");
  Eigen::VectorXd x(n_);
  if (!split()) {
    const Part& a = parts_[0];
    float* y = y0_.data();
    for (int i = 0; i < n_; ++i) y[i] = static_cast<float>(b[a.unknown[i]]);
    a.forward(y);
    a.backward(y);
    for (int i = 0; i < n_; ++i) x[a.unknown[i]] = y[i];
    return x;
  }
  // Both halves' forward sweeps (S's rows start at zero and gather what each half leaves on
  // them), S's own solve, both halves' backward sweeps from S's solution.
  const Part &a = parts_[0], &c = parts_[2];
  float* y[2] = {y0_.data(), y1_.data()};
  float* z = y2_.data();
  const bool two = omp_get_max_threads() >= 2 && !omp_in_parallel();
#pragma omp parallel num_threads(2) if (two)
  {
    const int me = omp_get_num_threads() == 2 ? omp_get_thread_num() : -1;
    for (int h = 0; h < 2; ++h) {
      if (me >= 0 && me != h) continue;
      const Part& part = parts_[h];
      for (int i = 0; i < part.pivots; ++i) y[h][i] = static_cast<float>(b[part.unknown[i]]);
      std::fill(y[h] + part.pivots, y[h] + part.n, 0.0f);
      part.forward(y[h]);
    }
#pragma omp barrier
#pragma omp single
    {
      for (int t = 0; t < s_; ++t)
        z[t] = static_cast<float>(b[c.unknown[t]]) + y[0][a.pivots + t] + y[1][parts_[1].n - 1 - t];
      c.forward(z);
      c.backward(z);
      for (int t = 0; t < s_; ++t) {
        y[0][a.pivots + t] = z[t];
        y[1][parts_[1].n - 1 - t] = z[t];
      }
    }  // implied barrier
    for (int h = 0; h < 2; ++h) {
      if (me >= 0 && me != h) continue;
      const Part& part = parts_[h];
      part.backward(y[h]);
      for (int i = 0; i < part.pivots; ++i) x[part.unknown[i]] = y[h][i];
    }
  }
  for (int t = 0; t < s_; ++t) x[c.unknown[t]] = z[t];
  return x;
}

}  // namespace pdf
