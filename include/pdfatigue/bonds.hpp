// Bond topology, built once per run: families (CSR over points) and bond-associated families
// (CSR over bonds), from a nanoflann k-d tree radius search.
//
// Family of point i: every j != i with |X_j - X_i| <= delta (1 + 1e-10), the factor guarding
// the lattice distances that equal delta up to round-off. Members are sorted by index, so the
// layout (and every sum over it) is independent of the search and of the thread count.
// Bond b = (i -> j) lives in [offset[i], offset[i+1]); rev[b] is the bond (j -> i).
//
// Bond-associated family of b = (i -> j), the discrete H_x ∩ H_x' of Eq. 7-8: the members k of
// i's family with |X_k - X_j| <= delta, j included (|X_j - X_j| = 0), i excluded. Stored as
// runs of consecutive positions within i's family (baf_run, half-open [begin, end)), so a kernel
// can index a per-point scratch array, or difference a prefix sum over the family: the members
// of a family row that lie in a disc are consecutive, so a bond has about one run per row of
// its family (on the paper's grid 5-7 runs for ~17 members).
// Reference quantities of Eq. 10 are precomputed: phi_xi (volume of the bond-associated family
// over the volume of i's family) and phi(x, x') = V_Hx' / (V_Hx' + V_Hx).
//
// Thread safety: build_bonds is single threaded apart from its internal OpenMP loops; the
// result is read-only afterwards.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace pdf {

struct Bonds {
  std::vector<std::uint32_t> offset;   // n + 1
  std::vector<std::uint32_t> nbr;      // nb: j of bond b
  std::vector<std::uint32_t> rev;      // nb: index of (j -> i)
  std::vector<Eigen::Vector2d> xi;     // nb: X_j - X_i
  struct Run {
    std::uint16_t begin, end;  // positions within the owner's family, half-open
  };
  std::vector<std::uint32_t> baf_offset;  // nb + 1: bond b's runs are [baf_offset[b], baf_offset[b+1])
  std::vector<Run> baf_run;
  std::vector<double> phi_ratio;       // nb: phi_xi / phi (Eq. 9-10), reference volumes
  int max_family = 0;
  double delta = 0.0;

  std::size_t points() const { return offset.size() - 1; }
  std::size_t size() const { return nbr.size(); }
  std::uint32_t owner_begin(std::size_t i) const { return offset[i]; }
  std::uint32_t owner_end(std::size_t i) const { return offset[i + 1]; }

  // Calls fn(k) for every member of b's bond-associated family, k its position in the owner's
  // family (bond offset[owner] + k), in increasing order.
  template <class Fn>
  void for_each_member(std::uint32_t b, Fn&& fn) const {
    for (std::uint32_t r = baf_offset[b]; r < baf_offset[b + 1]; ++r)
      for (std::uint32_t k = baf_run[r].begin; k < baf_run[r].end; ++k) fn(k);
  }
  // Members over all bonds.
  std::size_t baf_members() const;
};

// Largest family a kernel's scratch array must hold.
inline constexpr int kMaxFamily = 512;

Bonds build_bonds(const std::vector<Eigen::Vector2d>& X, const std::vector<double>& volume,
                  double delta);

// Owner of every bond (inverse of offset), for loops over bonds.
std::vector<std::uint32_t> bond_owners(const Bonds& b);

// Segment-segment crossing test used for the pre-notch: true when the open segment p0-p1
// properly crosses q0-q1.
bool segments_cross(const Eigen::Vector2d& p0, const Eigen::Vector2d& p1,
                    const Eigen::Vector2d& q0, const Eigen::Vector2d& q1);

}  // namespace pdf
