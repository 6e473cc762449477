// LU factorisation without pivoting of a sparse matrix that is banded after a reordering of its
// unknowns: the chord solver's preconditioner (solver.hpp, src/solver_tangent.cpp).
//
// A peridynamic stiffness couples points within 2 delta, so with the points ordered along the
// sheet's long side (band_order, src/solver_tangent.cpp) its lower and upper bandwidths are about
// 2 * (2 delta / dx) * (points across the sheet): 361 on the paper's 150 x 30 grid. The band
// then holds all of LU's fill, and a dense band factorisation (n p q multiply-adds, unit-stride
// row updates) is about ten times faster than a general sparse LU of the same matrix.
//
// No pivoting: fine for a stiffness whose symmetric part is positive definite (a stable
// equilibrium), where every pivot is nonzero; factorize() reports a pivot that is zero,
// non-finite or below 1e-12 of the largest diagonal entry. The elimination runs in double
// precision on a window of the p + 1 rows it is working on; the factors are kept in single
// precision, L and U each by columns, which solve() uses: half the memory of double factors
// (28 MB in all on the paper's grid) and half the traffic of the triangular solves, at a
// relative accuracy of ~1e-6, which is what a preconditioner needs.
//
// Results do not depend on the thread count: factorize() splits the rows of each elimination
// step over threads, and every entry sees the same sequence of updates; solve() is serial and
// goes column by column (an axpy per unknown, no reduction on the chain from one unknown to the
// next), each entry rounded on its own, so the bits do not depend on the vector width or the
// alignment of the data either.
#pragma once

#include <cstddef>
#include <vector>

#include <Eigen/SparseCore>

namespace pdf {

class BandLU {
 public:
  // Row-major input (the stiffness's own layout, tangent.hpp's rows()); a column-major matrix
  // binds too, through a temporary copy.
  using Matrix = Eigen::Ref<const Eigen::SparseMatrix<double, Eigen::RowMajor, int>>;

  // order[i]: the new index of unknown i (a permutation of 0..n-1). Sets the bandwidths from
  // K's pattern; call once per pattern.
  void analyse(const Matrix& K, std::vector<int> order);

  // Factorises K (the pattern given to analyse; an entry outside its band throws
  // std::invalid_argument). Returns false on a bad pivot; pivot_row() then names its row (in
  // K's numbering), and the factors are partly overwritten: factorise again before solve().
  bool factorize(const Matrix& K);

  // x = K^-1 b with the single-precision factors (relative accuracy ~1e-6).
  Eigen::VectorXd solve(const Eigen::VectorXd& b) const;

  int size() const { return n_; }
  int lower() const { return p_; }  // at least 1
  int upper() const { return q_; }
  int pivot_row() const { return bad_row_; }
  std::size_t bytes() const { return window_.size() * sizeof(double) + (l_.size() + u_.size()) * sizeof(float); }
  // What analyse() allocates for n unknowns and bandwidths p, q: the single-precision factors
  // and the double-precision rows being eliminated.
  static std::size_t bytes(std::size_t n, std::size_t p, std::size_t q) {
    return n * (p + q + 1) * sizeof(float) + (p + 1) * (p + q + 1) * sizeof(double);
  }

 private:
  int n_ = 0, p_ = 0, q_ = 0, w_ = 0;  // rows; bandwidths; row stride p + q + 1
  int bad_row_ = -1;
  std::vector<int> order_, inverse_;  // new index of each unknown; unknown at each new index
  std::vector<double> window_;        // p + 1 rows being eliminated: row i in slot i % (p + 1),
                                      // columns i - p .. i + q
  std::vector<float> l_;              // L by columns (unit diagonal, not stored): column k's
                                      // rows k + 1 .. k + p at k p
  std::vector<float> u_;              // U by columns: column j's rows j - q .. j at j (q + 1)
  mutable std::vector<float> y_;      // solve()'s work vector
};

}  // namespace pdf
