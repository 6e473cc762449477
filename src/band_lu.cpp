// Band LU without pivoting (band_lu.hpp).
#include "pdfatigue/band_lu.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>

#include <fmt/format.h>

#include "simd.hpp"

namespace pdf {

namespace {
// The inner loops are compiled for AVX2 and SSE2 (simd.hpp): the AVX2 factorisation is
// ~1.7x faster (0.075 s against 0.12 s on the paper's tangent), with the same bits.

// y[d] -= l x[d] for d = 1 .. len.
PDF_SIMD_CLONES void axpy_from_1(double* __restrict y, const double* __restrict x, double l, int len) {
#pragma omp simd
  for (int d = 1; d <= len; ++d) y[d] -= l * x[d];
}

// y[d] -= l x[d] for d = 0 .. len - 1, in single precision: the triangular solves' column
// updates. Each y[d] is rounded on its own, so the bits do not depend on the vector width or on
// the alignment of x and y.
PDF_SIMD_CLONES void axpy_float(float* __restrict y, const float* __restrict x, float l, int len) {
#pragma omp simd
  for (int d = 0; d < len; ++d) y[d] -= l * x[d];
}
}  // namespace

void BandLU::analyse(const Matrix& K, std::vector<int> order) {
  n_ = static_cast<int>(K.rows());
  order_ = std::move(order);
  inverse_.assign(n_, 0);
  for (int i = 0; i < n_; ++i) inverse_[order_[i]] = i;
  p_ = q_ = 0;
  for (int r = 0; r < n_; ++r)
    for (Matrix::InnerIterator it(K, r); it; ++it) {
      const int d = order_[r] - order_[it.col()];
      p_ = std::max(p_, d);
      q_ = std::max(q_, -d);
    }
  p_ = std::max(p_, 1);  // the elimination fills row k + p at step k (an empty subdiagonal costs nothing)
  w_ = p_ + q_ + 1;
  window_.assign(static_cast<std::size_t>(p_ + 1) * w_, 0.0);
  l_.assign(static_cast<std::size_t>(n_) * p_, 0.0f);
  u_.assign(static_cast<std::size_t>(n_) * (q_ + 1), 0.0f);
  y_.assign(n_, 0.0f);
}

bool BandLU::factorize(const Matrix& K) {
  // Check the pattern and find the largest diagonal entry first: the elimination below fills
  // the rows as it reaches them, inside its parallel region, where nothing may throw.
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
  const int slots = p_ + 1;
  // Row i (new numbering) lives in window slot i % (p + 1) from its fill until its pivot step
  // is over: cleared, then the matrix row that lands there scattered into it.
  auto row_at = [&](int i) { return &window_[static_cast<std::size_t>(i % slots) * w_]; };  // [j - i + p] = a(i, j)
  auto fill = [&](int i) {
    double* row = row_at(i);
    std::fill(row, row + w_, 0.0);
    for (Matrix::InnerIterator it(K, inverse_[i]); it; ++it) row[order_[it.col()] - i + p_] = it.value();
  };
  auto keep = [&](int i) {  // row i of U is final: into the columns i .. i + q of u_
    const double* row = row_at(i) + p_;  // row[d] = u(i, i + d)
    const int len = std::min(n_ - 1, i + q_) - i;
    float* col = &u_[static_cast<std::size_t>(i) * (q_ + 1) + q_];  // col[d * q] = u(i, i + d)
    for (int d = 0; d <= len; ++d) col[static_cast<std::size_t>(d) * q_] = static_cast<float>(row[d]);
  };
  // Eliminates pivot k from row i (k < i <= k + p): the multiplier into column k of L, and row
  // i's columns k + 1 .. k + q less the multiplier times row k.
  auto eliminate = [&](int k, int i) {
    double* ri = row_at(i) + (k - i + p_);  // ri[d] = a(i, k + d)
    const double* rk = row_at(k) + p_;      // rk[d] = a(k, k + d)
    float& lik = l_[static_cast<std::size_t>(k) * p_ + (i - k - 1)];
    lik = 0.0f;
    if (ri[0] == 0.0) return;
    const double l = ri[0] / rk[0];
    lik = static_cast<float>(l);
    axpy_from_1(ri, rk, l, std::min(n_ - 1, k + q_) - k);
  };
  for (int i = 0; i < std::min(n_, p_); ++i) fill(i);
  int bad = -1;
  // Right-looking elimination: step k scales column k below the pivot into L and updates the
  // rows k+1 .. k+p over columns k+1 .. k+q, each row a unit-stride axpy with row k. Row k + p
  // is first updated at step k; the thread that does so first moves row k - 1 (done at step
  // k - 1) out of the slot they share and fills row k + p into it. Only p + 1 rows are live at
  // a time, so the working set (2 MB on the paper's grid) stays in cache.
#pragma omp parallel
  for (int k = 0; k < n_; ++k) {
    const double pivot = row_at(k)[p_];
    if (!(std::isfinite(pivot) && std::abs(pivot) > tiny)) {  // every thread sees it and leaves the loop
#pragma omp single
      bad = k;
      break;
    }
    const int last = std::min(n_ - 1, k + p_);
#pragma omp for schedule(static)
    for (int i = k + 1; i <= last; ++i) {
      if (i == k + p_) {
        if (k > 0) keep(k - 1);
        fill(i);
      }
      eliminate(k, i);
    }
  }
  if (bad < 0)
    for (int i = std::max(0, n_ - 1 - p_); i < n_; ++i) keep(i);
  bad_row_ = bad < 0 ? -1 : inverse_[bad];
  return bad < 0;
}

Eigen::VectorXd BandLU::solve(const Eigen::VectorXd& b) const {
  // Both triangles column by column: once y[k] is final, it is subtracted from the rows that
  // column k of L (or of U) reaches. No reduction sits on the dependency chain from one unknown
  // to the next, and each y[i] takes its updates in the order of k.
  float* y = y_.data();
  for (int i = 0; i < n_; ++i) y[order_[i]] = static_cast<float>(b[i]);
  for (int k = 0; k < n_; ++k)  // L y = b
    if (y[k] != 0.0f) axpy_float(y + k + 1, &l_[static_cast<std::size_t>(k) * p_], y[k], std::min(p_, n_ - 1 - k));
  for (int j = n_ - 1; j >= 0; --j) {  // U x = y
    const float* col = &u_[static_cast<std::size_t>(j) * (q_ + 1)];  // col[t] = u(j - q + t, j)
    y[j] /= col[q_];
    const int len = std::min(q_, j);
    if (y[j] != 0.0f) axpy_float(y + j - len, col + q_ - len, y[j], len);
  }
  Eigen::VectorXd x(n_);
  for (int i = 0; i < n_; ++i) x[i] = y[order_[i]];
  return x;
}

}  // namespace pdf
