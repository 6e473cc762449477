// The stiffness matrix of the discrete equilibrium, K = -df/du, over the degrees of freedom
// of the free points (x and y of each; held grip points are not unknowns). f is the kernel's
// force density (kernel.hpp):
//   f_i = sum_{b = (i -> j)} (t_b - t_rev(b)) V_j,   t_b = P(F_b) a_b,
//   dF_b = sum_m (du_m - du_i) (x) h_m,   h_m = K_b^-1 g_m over b's bond-associated members m,
// so dt_b = sum_m G_bm (du_m - du_i) with G_bm[:, p] = sum_q (dP/dF_pq a_b) h_m,q, and the
// material tangent dP/dF in closed form (material.hpp). Row i couples to i's family only
// (about 28 points on the paper's grid): the members of b's bond-associated family lie in both
// ends' families, so the reverse bonds j -> i read u within delta of i as well.
//
// The pattern (every pair that can couple) is built once from the bond topology; broken bonds
// leave explicit zeros. Used by the Newton solver (solver.hpp). Not thread safe; assemble()
// runs its own OpenMP loops.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/SparseCore>

#include "pdfatigue/model/model.hpp"

namespace pdf {

class Stiffness {
 public:
  explicit Stiffness(const Model& m);

  // K at m's current u and bond state (call after compute_forces, whose plane-stress z it
  // reuses as the warm start). Returns false if a bond has no plane-stress state (its index in
  // `bad_bond`). A free point that couples to nothing (all its bonds inactive) gets a unit
  // diagonal scaled to the sheet's stiffness, so K stays regular; its force is zero.
  // column_major = false skips the column-major copy matrix() returns (then stale); rows() is
  // always current.
  bool assemble(const Model& m, std::uint32_t* bad_bond = nullptr, bool column_major = true);

  // Only the rows of the free points in `points`, from the tangents of the bonds of `points`
  // alone (the other rows keep what they held): the tangent near the crack tip for chord's
  // patch (chord_patch.hpp). An entry (i, c) is K's at m's state where c's family lies within
  // `points` (a bond j -> i enters row i in column j and its members, all within delta of j);
  // with points = a patch P and one family hop, the rows of P and the columns of P are exact (the
  // rest of the rows outside P is not K's until the next assemble()).
  bool assemble_rows_of(const Model& m, const std::vector<std::uint32_t>& points, std::uint32_t* bad_bond = nullptr);

  const Eigen::SparseMatrix<double>& matrix() const { return K_; }  // column major
  Eigen::Map<const Eigen::SparseMatrix<double, Eigen::RowMajor, int>> rows() const {  // row major, no copy
    return {size(), size(), static_cast<Eigen::Index>(inner_.size()), outer_.data(), inner_.data(), val_.data()};
  }
  int dof(std::size_t point) const { return dof_[point]; }         // x dof, y = x + 1; -1: held
  int size() const { return static_cast<int>(outer_.size()) - 1; }
  std::size_t nonzeros() const { return inner_.size(); }

 private:
  // assemble's two passes: w_ per bond at its F (returns the smallest bond without a
  // plane-stress state, or UINT32_MAX), then the rows of K from w_; both over all points or a
  // list (`fresh`: the owners whose w_ is current; the reverse bonds of the others are left out).
  std::uint32_t bond_tangents(const Model& m, const std::vector<std::uint32_t>* owners = nullptr);
  void assemble_rows(const Model& m, const std::vector<std::uint32_t>* rows = nullptr,
                     const std::vector<std::uint8_t>* fresh = nullptr);
  std::vector<int> dof_;
  std::vector<std::uint32_t> bptr_, bcol_;  // per point: the column points of its rows (sorted)
  std::vector<int> outer_, inner_;  // row-major scalar pattern (rows x, y of a point are adjacent)
  std::vector<double> val_;
  std::vector<std::array<double, 8>> w_;  // per bond: (dP/dF_k) a_b, k = xx, xy, yx, yy
  // assemble_rows' per-thread map of a column point to its block in the current row (-1
  // between rows), kept so that a patch of a few dozen rows does not fill one per point
  std::vector<std::vector<int>> pos_;
  Eigen::SparseMatrix<double> K_;
};

}  // namespace pdf
