#include "pdfatigue/model/bonds.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include <fmt/format.h>
#include <nanoflann.hpp>

#include "model/huge_pages.hpp"

namespace pdf {

namespace {
// nanoflann adaptor over the caller's positions (the tree never owns the data).
struct CloudAdaptor {
  const std::vector<Eigen::Vector2d>& X;
  std::size_t kdtree_get_point_count() const { return X.size(); }
  double kdtree_get_pt(std::size_t i, std::size_t d) const { return X[i][static_cast<Eigen::Index>(d)]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const { return false; }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, CloudAdaptor>,
                                                 CloudAdaptor, 2, std::size_t>;
}  // namespace

namespace {
// Step 1: every point's family (radius search, sorted), in CSR with the bond vectors.
void find_families(Bonds& b, const std::vector<Eigen::Vector2d>& X, double r, const BondFilter& blocked) {
  const std::size_t n = X.size();
  CloudAdaptor cloud{X};
  Tree tree(2, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  tree.buildIndex();
  std::vector<std::vector<std::uint32_t>> fam(n);
#pragma omp parallel
  {
    std::vector<std::pair<std::size_t, double>> hits;
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      hits.clear();
      tree.radiusSearch(X[i].data(), r * r, hits, nanoflann::SearchParams(32, 0.0f, false));
      auto& f = fam[i];
      for (const auto& h : hits)
        if (h.first != i && !(blocked && blocked(X[i], X[h.first]))) f.push_back(static_cast<std::uint32_t>(h.first));
      std::sort(f.begin(), f.end());
    }
  }
  b.offset.assign(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (fam[i].size() > static_cast<std::size_t>(kMaxFamily))
      throw std::invalid_argument(fmt::format(
          "a family holds {} points, more than the kernel's limit {}; reduce "
          "peridynamics.horizon_factor", fam[i].size(), kMaxFamily));
    b.offset[i + 1] = b.offset[i] + static_cast<std::uint32_t>(fam[i].size());
    b.max_family = std::max(b.max_family, static_cast<int>(fam[i].size()));
  }
  const std::size_t nb = b.offset[n];
  resize_huge(b.nbr, nb);
  resize_huge(b.xi, nb);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t k = 0; k < fam[i].size(); ++k) {
      b.nbr[b.offset[i] + k] = fam[i][k];
      b.xi[b.offset[i] + k] = X[fam[i][k]] - X[i];
    }
}

// Step 2: reverse bonds. Families are sorted, so (j -> i) is found by binary search in j's range.
void find_reverse_bonds(Bonds& b, std::size_t n) {
  resize_huge(b.rev, b.offset[n]);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i)
    for (std::uint32_t e = b.offset[i]; e < b.offset[i + 1]; ++e) {
      const std::uint32_t j = b.nbr[e];
      const auto first = b.nbr.begin() + b.offset[j], last = b.nbr.begin() + b.offset[j + 1];
      const auto it = std::lower_bound(first, last, static_cast<std::uint32_t>(i));
      b.rev[e] = static_cast<std::uint32_t>(it - b.nbr.begin());
    }
}

// The runs of bond e = (i -> j)'s bond-associated family: the members m of i's family with
// |x_m - x_j| <= r, as [begin, end) offsets into i's range, passed to on_run in order.
template <class OnRun>
void for_each_run(const Bonds& b, const std::vector<Eigen::Vector2d>& X, double r2, std::size_t i, std::uint32_t e,
                  OnRun&& on_run) {
  const Eigen::Vector2d& Xj = X[b.nbr[e]];
  std::uint32_t begin = 0;
  bool open = false;
  for (std::uint32_t m = b.offset[i]; m <= b.offset[i + 1]; ++m) {
    const bool in = m < b.offset[i + 1] && (X[b.nbr[m]] - Xj).squaredNorm() <= r2;
    if (in && !open) begin = m - b.offset[i];
    if (!in && open) on_run(begin, m - b.offset[i]);
    open = in;
  }
}

// Step 3: every bond's bond-associated family as runs (run_offset, runs: first counted, then
// filled, both deterministic per bond) and phi_xi / phi (Eq. 10).
void find_bond_families(Bonds& b, const std::vector<Eigen::Vector2d>& X, const std::vector<double>& volume, double r,
                        std::vector<std::uint32_t>& run_offset, std::vector<Bonds::Run>& runs) {
  const std::size_t n = X.size(), nb = b.offset[n];
  const double r2 = r * r;
  std::vector<std::uint32_t> count(nb, 0);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i)
    for (std::uint32_t e = b.offset[i]; e < b.offset[i + 1]; ++e) {
      std::uint32_t c = 0;
      for_each_run(b, X, r2, i, e, [&](std::uint32_t, std::uint32_t) { ++c; });
      count[e] = c;
    }
  run_offset.assign(nb + 1, 0);
  for (std::size_t e = 0; e < nb; ++e) run_offset[e + 1] = run_offset[e] + count[e];
  resize_huge(runs, run_offset[nb]);
  std::vector<double> hvol(n, 0.0);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    double v = 0.0;
    for (std::uint32_t m = b.offset[i]; m < b.offset[i + 1]; ++m) v += volume[b.nbr[m]];
    hvol[i] = v;
  }
  b.phi_ratio.resize(nb);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i)
    for (std::uint32_t e = b.offset[i]; e < b.offset[i + 1]; ++e) {
      const std::uint32_t j = b.nbr[e];
      std::uint32_t w = run_offset[e];
      double vol = 0.0;
      for_each_run(b, X, r2, i, e, [&](std::uint32_t begin, std::uint32_t end) {
        runs[w++] = {static_cast<std::uint16_t>(begin), static_cast<std::uint16_t>(end)};
        for (std::uint32_t k = begin; k < end; ++k) vol += volume[b.nbr[b.offset[i] + k]];
      });
      const double phi_xi = vol / hvol[i];              // Eq. 10, first line
      const double phi = hvol[j] / (hvol[j] + hvol[i]);  // Eq. 10, second line
      b.phi_ratio[e] = phi_xi / phi;
    }
}

// Step 4: distinct run lists, numbered in bond order (deterministic).
void number_patterns(Bonds& b, const std::vector<std::uint32_t>& run_offset, const std::vector<Bonds::Run>& runs) {
  const std::size_t nb = b.nbr.size();
  std::unordered_map<std::string, std::uint32_t> ids;
  b.baf_pattern.resize(nb);
  b.pattern_offset.assign(1, 0);
  for (std::size_t e = 0; e < nb; ++e) {
    const char* p = reinterpret_cast<const char*>(runs.data() + run_offset[e]);
    std::string key(p, p + sizeof(Bonds::Run) * (run_offset[e + 1] - run_offset[e]));
    const auto [it, fresh] = ids.try_emplace(std::move(key), static_cast<std::uint32_t>(ids.size()));
    if (fresh) {
      b.pattern_run.insert(b.pattern_run.end(), runs.begin() + run_offset[e], runs.begin() + run_offset[e + 1]);
      b.pattern_offset.push_back(static_cast<std::uint32_t>(b.pattern_run.size()));
    }
    b.baf_pattern[e] = it->second;
  }
}
}  // namespace

Bonds build_bonds(const std::vector<Eigen::Vector2d>& X, const std::vector<double>& volume,
                  double delta, const BondFilter& blocked) {
  Bonds b;
  b.delta = delta;
  const double r = delta * (1.0 + 1e-10);
  find_families(b, X, r, blocked);
  find_reverse_bonds(b, X.size());
  std::vector<std::uint32_t> run_offset;
  std::vector<Bonds::Run> runs;
  find_bond_families(b, X, volume, r, run_offset, runs);
  number_patterns(b, run_offset, runs);
  return b;
}

std::size_t Bonds::baf_members() const {
  std::size_t s = 0;
  for (std::uint32_t e = 0; e < size(); ++e)
    for (const Run* r = runs_begin(e); r != runs_end(e); ++r) s += r->end - r->begin;
  return s;
}

std::vector<std::uint32_t> bond_owners(const Bonds& b) {
  std::vector<std::uint32_t> own(b.size());
  for (std::size_t i = 0; i < b.points(); ++i)
    for (std::uint32_t e = b.offset[i]; e < b.offset[i + 1]; ++e) own[e] = static_cast<std::uint32_t>(i);
  return own;
}

bool segments_cross(const Eigen::Vector2d& p0, const Eigen::Vector2d& p1,
                    const Eigen::Vector2d& q0, const Eigen::Vector2d& q1) {
  // The bond crosses the notch when its ends lie on opposite sides of the notch's line and the
  // crossing lies inside the notch. An end on the line (within 1e-9 of the lengths) counts as on
  // its left side (looking from q0 to q1), so a notch through a row of points cuts every bond from
  // that row to the right side and none to the left: as if the notch lay infinitesimally to the
  // right of the row. A crossing within 1e-9 of a notch end (a bond through the notch tip) does
  // not count.
  auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); };
  const Eigen::Vector2d r = p1 - p0, s = q1 - q0, d = q0 - p0;
  const double den = cross(r, s);
  if (den == 0.0) return false;  // parallel
  constexpr double eps = 1e-9;
  const double on_line = eps * s.norm() * r.norm();
  auto left = [&](const Eigen::Vector2d& p) { return cross(s, p - q0) > -on_line; };
  if (left(p0) == left(p1)) return false;
  const double u = cross(d, r) / den;
  return u > eps && u < 1 - eps;
}


}  // namespace pdf
