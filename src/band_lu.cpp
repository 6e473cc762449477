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
// The two inner loops are compiled for AVX2 and SSE2 (simd.hpp): the AVX2 factorisation is
// ~1.7x faster (0.075 s against 0.12 s on the paper's tangent), with the same bits.

// y[d] -= l x[d] for d = 1 .. len.
PDF_SIMD_CLONES void axpy_from_1(double* __restrict y, const double* __restrict x, double l, int len) {
#pragma omp simd
  for (int d = 1; d <= len; ++d) y[d] -= l * x[d];
}

// sum_k a[k] b[k] in 16 fixed lanes (element k always in lane k % 16, then the lanes in order):
// the same rounding whatever the vector width or the alignment of a and b, and 16 independent
// chains instead of one.
PDF_SIMD_CLONES float dot(const float* a, const float* b, int n) {
  float lane[16] = {};
  int k = 0;
  for (; k + 16 <= n; k += 16)
#pragma omp simd
    for (int l = 0; l < 16; ++l) lane[l] += a[k + l] * b[k + l];
  for (int l = 0; k < n; ++k, ++l) lane[l] += a[k] * b[k];
  float s = 0.0f;
  for (float x : lane) s += x;
  return s;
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
  lu_.assign(static_cast<std::size_t>(n_) * w_, 0.0f);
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
  auto fill = [&](int i) {
    double* row = &window_[static_cast<std::size_t>(i % slots) * w_];
    std::fill(row, row + w_, 0.0);
    for (Matrix::InnerIterator it(K, inverse_[i]); it; ++it) row[order_[it.col()] - i + p_] = it.value();
  };
  auto keep = [&](int i) {  // row i is final: into the single-precision factors
    const double* row = &window_[static_cast<std::size_t>(i % slots) * w_];
    std::copy(row, row + w_, &lu_[static_cast<std::size_t>(i) * w_]);
  };
  for (int i = 0; i < std::min(n_, p_); ++i) fill(i);
  int bad = -1;
  // Right-looking elimination: step k scales column k below the pivot and updates the rows
  // k+1 .. k+p over columns k+1 .. k+q, each row a unit-stride axpy with row k. Row k + p is
  // first updated at step k; the thread that does so first moves row k - 1 (done at step k - 1)
  // out of the slot they share and fills row k + p into it. Only p + 1 rows are live at a time,
  // so the working set (2 MB on the paper's grid) stays in cache.
#pragma omp parallel
  for (int k = 0; k < n_; ++k) {
    const double* rk = &window_[static_cast<std::size_t>(k % slots) * w_ + p_];  // rk[d] = a(k, k + d)
    const double pivot = rk[0];
    if (!(std::isfinite(pivot) && std::abs(pivot) > tiny)) {  // every thread sees it and leaves the loop
#pragma omp single
      bad = k;
      break;
    }
    const int last = std::min(n_ - 1, k + p_), len = std::min(n_ - 1, k + q_) - k;
#pragma omp for schedule(static)
    for (int i = k + 1; i <= last; ++i) {
      if (i == k + p_) {
        if (k > 0) keep(k - 1);
        fill(i);
      }
      double* ri = &window_[static_cast<std::size_t>(i % slots) * w_ + p_ + (k - i)];  // ri[d] = a(i, k + d)
      if (ri[0] == 0.0) continue;
      const double l = ri[0] / pivot;
      ri[0] = l;
      axpy_from_1(ri, rk, l, len);
    }
  }
  bad_row_ = bad < 0 ? -1 : inverse_[bad];
  if (bad >= 0) return false;
  for (int i = std::max(0, n_ - 1 - p_); i < n_; ++i) keep(i);
  return true;
}

Eigen::VectorXd BandLU::solve(const Eigen::VectorXd& b) const {
  float* y = y_.data();
  for (int i = 0; i < n_; ++i) y[order_[i]] = static_cast<float>(b[i]);
  for (int i = 0; i < n_; ++i) {  // L y = b
    const int j0 = std::max(0, i - p_);
    y[i] -= dot(&lu_[static_cast<std::size_t>(i) * w_ + p_ + (j0 - i)], y + j0, i - j0);
  }
  for (int i = n_ - 1; i >= 0; --i) {  // U x = y
    const float* ri = &lu_[static_cast<std::size_t>(i) * w_ + p_];
    const int j1 = std::min(n_ - 1, i + q_);
    y[i] = (y[i] - dot(ri + 1, y + i + 1, j1 - i)) / ri[0];
  }
  Eigen::VectorXd x(n_);
  for (int i = 0; i < n_; ++i) x[i] = y[order_[i]];
  return x;
}

}  // namespace pdf
