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
// its family (on the paper's grid 5-7 runs for ~17 members). Run lists are stored once per
// distinct pattern (baf_pattern per bond): on a grid, interior bonds with the same offset j - i
// share one, so the table is small and stays in cache (on the paper's sheet a few hundred
// patterns for 145k bonds); an irregular cloud just gets more patterns.
// Reference quantities of Eq. 10 are precomputed: phi_xi (volume of the bond-associated family
// over the volume of i's family) and phi(x, x') = V_Hx' / (V_Hx' + V_Hx).
//
// Thread safety: build_bonds is single threaded apart from its internal OpenMP loops; the
// result is read-only afterwards.
#pragma once

#include <algorithm>
#include <cstdint>
#include <functional>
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
  std::vector<std::uint32_t> baf_pattern;     // nb: run pattern of bond b
  std::vector<std::uint32_t> pattern_offset;  // patterns + 1: pattern p is [pattern_offset[p], pattern_offset[p+1])
  std::vector<Run> pattern_run;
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
    for (const Run* r = runs_begin(b); r != runs_end(b); ++r)
      for (std::uint32_t k = r->begin; k < r->end; ++k) fn(k);
  }
  const Run* runs_begin(std::uint32_t b) const { return pattern_run.data() + pattern_offset[baf_pattern[b]]; }
  const Run* runs_end(std::uint32_t b) const { return pattern_run.data() + pattern_offset[baf_pattern[b] + 1]; }
  std::size_t patterns() const { return pattern_offset.size() - 1; }
  // Members over all bonds.
  std::size_t baf_members() const;
};

// Largest family a kernel's scratch array must hold.
inline constexpr int kMaxFamily = 512;

// `blocked(a, b)`: no bond between points at a and b (a hole lies across it); empty: none blocked.
using BondFilter = std::function<bool(const Eigen::Vector2d&, const Eigen::Vector2d&)>;
Bonds build_bonds(const std::vector<Eigen::Vector2d>& X, const std::vector<double>& volume,
                  double delta, const BondFilter& blocked = {});

// Owner of every bond (inverse of offset), for loops over bonds.
std::vector<std::uint32_t> bond_owners(const Bonds& b);

// Segment-segment crossing test used for the pre-notch: true when p0 and p1 lie on opposite
// sides of q0-q1's line, an end on the line counting as on its left side (a notch through a row
// of points cuts the bonds from the row to its right side only), and the crossing is inside
// q0-q1 (a bond through the notch tip is not cut).
bool segments_cross(const Eigen::Vector2d& p0, const Eigen::Vector2d& p1,
                    const Eigen::Vector2d& q0, const Eigen::Vector2d& q1);

// Distance from point c to the closed segment p0-p1 (holes: a bond passes through a disc when
// this is below its radius).
inline double segment_distance(const Eigen::Vector2d& p0, const Eigen::Vector2d& p1, const Eigen::Vector2d& c) {
  const Eigen::Vector2d d = p1 - p0;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((c - p0).dot(d) / len2, 0.0, 1.0) : 0.0;
  return (p0 + t * d - c).norm();
}

}  // namespace pdf
