// LU factorisation without pivoting of a sparse matrix that is banded after a reordering of its
// unknowns: the chord solver's preconditioner (solver.hpp, src/solve/solver_tangent.cpp).
//
// The bond-associated stiffness couples points within delta (tangent.hpp), so with the points
// ordered along the sheet's long side (band_order, src/solve/solver_tangent.cpp) its lower and
// upper bandwidths are about 2 * (delta / dx) * (points across the sheet): 181 on the paper's
// 150 x 30 grid. The band
// then holds all of LU's fill, and a dense band factorisation (n p q multiply-adds, unit-stride
// row updates) is about ten times faster than a general sparse LU of the same matrix.
//
// No pivoting: fine for a stiffness whose symmetric part is positive definite (a stable
// equilibrium), where every pivot is nonzero; factorize() reports a pivot that is zero,
// non-finite or below 1e-12 of the largest diagonal entry. The elimination runs in double
// precision on a window of the rows it is working on (p + 32 of them: 32 pivots at a time, more where the rows left
// to the Schur complement below need it); the factors are kept in single precision, L and U
// each by columns, which solve() uses: half the memory of double factors (bytes() gives the
// total with the windows and the separator's Schur blocks) and half the traffic of the
// triangular solves, at a relative accuracy of ~1e-6, which is what a preconditioner needs.
//
// A long band is split in two at a separator S of max(p, q) unknowns in the middle: the unknowns
// before S and those after it do not couple, so each half is eliminated on its own (the second
// from its far end) down to S, on a thread of its own, and S's Schur complement, the sum of what
// both halves leave on it, is factorised densely (twisted factorisation). The triangular solves
// then run both halves at once as well, each thread reading half the factors, with the small
// solve on S between them. Each half is solved column by column (an axpy per unknown, no
// reduction on the chain from one unknown to the next, each entry rounded on its own).
//
// Results do not depend on the thread count: the split is a function of the band alone, and
// each half does the same operations in the same order on one thread or two; nor on the vector
// width or the alignment of the data.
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
  // K's pattern and the split (above); call once per pattern.
  void analyse(const Matrix& K, std::vector<int> order);

  // Factorises K (after analyse(); the pattern given to it; an entry outside its band throws
  // std::invalid_argument). Returns false on a bad pivot; pivot_row() then names its row (in
  // K's numbering), and the factors are partly overwritten: factorise again before solve().
  bool factorize(const Matrix& K);

  // x = K^-1 b with the single-precision factors (relative accuracy ~1e-6).
  Eigen::VectorXd solve(const Eigen::VectorXd& b) const;

  int size() const { return n_; }
  int lower() const { return p_; }  // at least 1
  int upper() const { return q_; }
  bool split() const { return parts_.size() == 3; }
  int pivot_row() const { return bad_row_; }
  std::size_t bytes() const;
  // What analyse() allocates for n unknowns and bandwidths p, q.
  static std::size_t bytes(std::size_t n, std::size_t p, std::size_t q);

  // One band eliminated in a window (band_lu.cpp): its unknowns in their own numbering, the
  // first `pivots` of them eliminated, the rest left as a dense Schur complement.
  struct Part {
    int n = 0, p = 0, q = 0, w = 0, pivots = 0, slots = 0;
    std::vector<int> unknown;   // K's unknown at each index of the part
    std::vector<double> window; // rows being eliminated, row i in slot i % slots: columns i - p .. i + q
    std::vector<float> l;       // L by columns: column k's rows k + 1 .. k + p at k p (k < pivots)
    std::vector<float> u;       // U by columns: column j's rows j - q .. j at j (q + 1)
    std::vector<double> schur;  // the trailing n - pivots rows and columns after the elimination
    void allocate();
    static std::size_t bytes(std::size_t n, std::size_t p, std::size_t q, std::size_t pivots);
    std::size_t bytes() const { return bytes(n, p, q, pivots); }
    template <class Fill>
    int eliminate(Fill fill, double tiny);  // -1, or the index of a bad pivot
    void forward(float* y) const;           // L y = b over the pivots' columns
    void backward(float* y) const;          // U x = y, x given beyond the pivots
  };

 private:
  int n_ = 0, p_ = 0, q_ = 0;  // rows; bandwidths
  int m_ = 0, s_ = 0;          // split: the separator's first index and size (band order)
  int bad_row_ = -1;
  std::vector<int> order_;  // new index of each unknown
  std::vector<Part> parts_;  // one band, or: first half, second half (in reverse), separator
  mutable std::vector<float> y0_, y1_, y2_;  // solve()'s work vectors
};

}  // namespace pdf
