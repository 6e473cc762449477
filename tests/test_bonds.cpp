// Families and bond-associated families against a brute-force construction.
#include <doctest/doctest.h>

#include <algorithm>
#include <random>
#include <set>

#include "pdfatigue/model/bonds.hpp"

TEST_CASE("families and bond-associated families equal brute force on a random cloud") {
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const std::size_t n = 400;
  std::vector<Eigen::Vector2d> X(n);
  std::vector<double> V(n);
  for (std::size_t i = 0; i < n; ++i) {
    X[i] = {u(rng), u(rng)};
    V[i] = 0.5 + u(rng);
  }
  const double delta = 0.11;
  const pdf::Bonds b = pdf::build_bonds(X, V, delta);
  REQUIRE(b.points() == n);
  auto within = [&](std::size_t i, std::size_t j) { return (X[i] - X[j]).norm() <= delta; };
  std::size_t total_members = 0;
  for (std::size_t i = 0; i < n; ++i) {
    std::vector<std::uint32_t> brute;
    for (std::size_t j = 0; j < n; ++j)
      if (j != i && within(i, j)) brute.push_back(static_cast<std::uint32_t>(j));
    const std::vector<std::uint32_t> got(b.nbr.begin() + b.offset[i], b.nbr.begin() + b.offset[i + 1]);
    REQUIRE(got == brute);
    double hvol_i = 0;
    for (auto j : brute) hvol_i += V[j];
    for (std::uint32_t e = b.offset[i]; e < b.offset[i + 1]; ++e) {
      const std::uint32_t j = b.nbr[e];
      CHECK(b.nbr[b.rev[e]] == i);
      CHECK(b.rev[b.rev[e]] == e);
      CHECK((b.xi[e] - (X[j] - X[i])).norm() == 0.0);
      // Bond-associated family: members k of i's family with |X_k - X_j| <= delta (j in, i out).
      std::set<std::uint32_t> want, have;
      double vol = 0;
      for (auto k : brute)
        if (within(k, j)) {
          want.insert(k);
          vol += V[k];
        }
      b.for_each_member(e, [&](std::uint32_t k) { have.insert(b.nbr[b.offset[i] + k]); });
      for (const auto* r = b.runs_begin(e); r != b.runs_end(e); ++r) {
        CHECK(r->begin < r->end);  // runs are non-empty, ordered, apart
        if (r != b.runs_begin(e)) CHECK((r - 1)->end < r->begin);
      }
      CHECK(have == want);
      CHECK(have.count(j) == 1);
      CHECK(have.count(static_cast<std::uint32_t>(i)) == 0);
      total_members += have.size();
      double hvol_j = 0;
      for (std::size_t k = 0; k < n; ++k)
        if (k != j && within(k, j)) hvol_j += V[k];
      const double phi_ratio = (vol / hvol_i) / (hvol_j / (hvol_i + hvol_j));
      CHECK(b.phi_ratio[e] == doctest::Approx(phi_ratio).epsilon(1e-12));
    }
  }
  CHECK(total_members == b.baf_members());
  CHECK(b.size() > 10 * n);  // the cloud is dense enough to exercise the tree
}

TEST_CASE("segment crossing for the pre-notch") {
  using V2 = Eigen::Vector2d;
  CHECK(pdf::segments_cross(V2(0, -1), V2(0, 1), V2(-1, 0), V2(1, 0)));
  CHECK_FALSE(pdf::segments_cross(V2(2, -1), V2(2, 1), V2(-1, 0), V2(1, 0)));
  CHECK_FALSE(pdf::segments_cross(V2(1, -1), V2(1, 1), V2(-1, 0), V2(1, 0)));  // touches the tip
  CHECK_FALSE(pdf::segments_cross(V2(0, 0.5), V2(0, 1), V2(-1, 0), V2(1, 0)));
  // An end on the notch's line counts as on its left side: the bond to the right side is cut,
  // the bond to the left side is not, the same in either direction of the bond.
  CHECK(pdf::segments_cross(V2(0, 0), V2(0, -1), V2(-1, 0), V2(1, 0)));
  CHECK(pdf::segments_cross(V2(0, -1), V2(0, 0), V2(-1, 0), V2(1, 0)));
  CHECK_FALSE(pdf::segments_cross(V2(0, 0), V2(0, 1), V2(-1, 0), V2(1, 0)));
  CHECK_FALSE(pdf::segments_cross(V2(0, 1), V2(0, 0), V2(-1, 0), V2(1, 0)));
}
