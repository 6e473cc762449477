// Private to chord (src/solve/solver_tangent.cpp): the patch around the crack tip that chord's
// kept factor K0 does not know. K0 is the tangent at an earlier state; since then bonds have
// broken at the tip and the material there has moved along its most nonlinear stretch, so the
// fixed-point map u <- u + K0^-1 f(u) contracts slowly there and only there. The patch P is the
// free points within `hops` family hops of the bonds broken since K0 was made that lie within
// hops + 2 hops of those broken since the last solve on K0 (the crack tips; seeded by every
// bond broken since K0 the patch grows with the crack, seeded by the last solve's alone it
// converges slower: docs/performance.md, "Measurements behind constants in the code"); its rows of the
// tangent K at the solve's start are assembled (Stiffness::assemble_rows_of) and K_PP is
// factorised by the band LU in the patch's own band order. The preconditioner is multiplicative (two-level Schwarz, the
// patch before and after the global factor):
//   d = K_PP^-1 f_P,  z = d + K0^-1 (f - K_:P d),  z_P += K_PP^-1 (f - K z)_P,
// which is exact on the patch and K0's elsewhere. Before the first global iteration the patch
// is also relaxed on its own (local_step: u_P += K_PP^-1 f_P with the far field held, then f
// re-evaluated on the patch and one hop around it, compute_forces_of), which takes up most of
// the residual the broken bonds leave at the tip for the cost of a few hundred points. Everything
// is sequential or row by row, so the result does not depend on the thread count.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/SparseCore>

#include "pdfatigue/model/model.hpp"
#include "pdfatigue/solve/band_lu.hpp"
#include "pdfatigue/solve/tangent.hpp"

namespace pdf::solver_detail {

class ChordPatch {
 public:
  // On m's state (forces evaluated): the patch of the bonds intact in `intact_factor` (at the
  // factorisation) and broken now near those intact in `intact_last` (after the last solve) and
  // broken now, `hops` hops wide; empty when none broke or hops = 0. Returns
  // false (the patch empty) when a bond there has no plane-stress state or K_PP is singular;
  // chord then goes on with K0 alone.
  bool build(const Model& m, Stiffness& S, const std::vector<std::uint8_t>& intact_last,
             const std::vector<std::uint8_t>& intact_factor, int hops);
  void clear() {
    pdofs_.clear();
    rdofs_.clear();
    rows_.clear();
    S_ = nullptr;
  }
  bool empty() const { return pdofs_.empty(); }
  int points() const { return static_cast<int>(pdofs_.size() / 2); }
  // z = M^-1 f over the free dofs (S's numbering). Reads the rows of the patch and one hop in
  // build()'s S, so S must not be assembled again while the patch is in use (chord clears the
  // patch when it factorises).
  Eigen::VectorXd apply(const BandLU& K0, const Eigen::VectorXd& f) const;
  // u_P += K_PP^-1 f_P over the free dofs (S's numbering): the patch relaxed with the rest held.
  void local_step(const Eigen::VectorXd& f, Eigen::VectorXd& u) const;
  // What compute_forces_of needs after u changed on the patch: the patch and one family hop,
  // whose bonds' F and whose f can change (tangent.hpp), ascending.
  const std::vector<std::uint32_t>& rows() const { return rows_; }

 private:
  std::vector<int> pdofs_;     // the patch's dofs in S's numbering, ascending
  std::vector<int> rdofs_;     // the dofs whose rows couple to the patch (P and 1 hop around)
  std::vector<std::uint32_t> rows_;  // their points
  std::vector<int> ppos_;            // per dof of S: its place in pdofs_, or -1
  const Stiffness* S_ = nullptr;     // K's rows rdofs_ (exact in pdofs_'s columns) and pdofs_
  BandLU lu_;  // K_PP (single-precision factors: a preconditioner's accuracy)
};

}  // namespace pdf::solver_detail
