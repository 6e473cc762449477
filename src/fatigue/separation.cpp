// Grip connectivity and fragments (separation.hpp).
#include "pdfatigue/fatigue/separation.hpp"

#include <algorithm>
#include <numeric>

namespace pdf {

namespace {
struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  void join(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};
}  // namespace

GripLinks grip_links(const Model& m) {
  const std::size_t n = m.points();
  const Bonds& B = m.bonds;
  // Nodes: the points, then one node per grip (n: bottom, n + 1: top).
  UnionFind uf(n + 2);
  auto node = [&](std::uint32_t i) -> std::uint32_t {
    switch (m.cloud.kind[i]) {
      case PointKind::grip_bottom: return static_cast<std::uint32_t>(n);
      case PointKind::grip_top: return static_cast<std::uint32_t>(n + 1);
      default: return i;
    }
  };
  for (std::uint32_t i = 0; i < n; ++i) {
    if (m.cloud.kind[i] == PointKind::fragment) continue;
    for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e) {
      const std::uint32_t j = B.nbr[e];
      if (j < i || m.cloud.kind[j] == PointKind::fragment || !m.bs.intact[e]) continue;
      if (m.bs.active[e] || m.bs.active[B.rev[e]]) uf.join(node(i), node(j));
    }
  }
  GripLinks g;
  const std::uint32_t bot = uf.find(static_cast<std::uint32_t>(n)), top = uf.find(static_cast<std::uint32_t>(n + 1));
  g.joined = bot == top;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (!m.is_free(i)) continue;
    const std::uint32_t r = uf.find(i);
    g.bottom += r == bot;
    g.top += r == top;
    if (r != bot && r != top) g.cut_free.push_back(i);
  }
  return g;
}

std::vector<std::uint32_t> make_fragments(Model& m, const std::vector<std::uint32_t>& points) {
  for (const std::uint32_t i : points) m.cloud.kind[i] = PointKind::fragment;
  const Bonds& B = m.bonds;
  std::vector<std::uint32_t> cut;
  for (const std::uint32_t i : points)
    for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e)
      if (m.bs.intact[e] && m.cloud.kind[B.nbr[e]] != PointKind::fragment) cut.push_back(std::min(e, B.rev[e]));
  std::sort(cut.begin(), cut.end());
  cut.erase(std::unique(cut.begin(), cut.end()), cut.end());
  for (const std::uint32_t e : cut) break_bond(m, e);
  for (const std::uint32_t i : points) {
    m.v[i].setZero();
  }
  return cut;
}

std::size_t count_fragments(const Model& m) {
  return static_cast<std::size_t>(std::count(m.cloud.kind.begin(), m.cloud.kind.end(), PointKind::fragment));
}

}  // namespace pdf
