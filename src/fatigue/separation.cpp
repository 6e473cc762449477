// Grip connectivity and fragments (separation.hpp).
#include "pdfatigue/fatigue/separation.hpp"

#include <algorithm>
#include <cmath>
#include <array>
#include <numeric>
#include <unordered_map>
#include <utility>

#include "pdfatigue/model/reduce.hpp"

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

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// A link of the graph: between two nodes, the lower bond index of its pair.
struct Link {
  std::uint32_t a, b, bond;
};

// A spanning tree of the links reachable from `root`, by depth-first search over an adjacency
// in the links' order (so the tree is deterministic): preorder `order`, each node's preorder
// interval [tin, tout) (its subtree), the tree link above it (`up`) and which links are tree links.
struct Tree {
  static constexpr std::uint32_t none = ~0u;
  std::vector<std::uint32_t> order, tin, tout, up;
  std::vector<char> is_tree;
};
Tree spanning_tree(std::size_t nodes, const std::vector<Link>& links, std::uint32_t root) {
  std::vector<std::uint32_t> start(nodes + 1, 0), adj(2 * links.size());
  for (const Link& l : links) ++start[l.a + 1], ++start[l.b + 1];
  std::partial_sum(start.begin(), start.end(), start.begin());
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::uint32_t k = 0; k < links.size(); ++k) adj[fill[links[k].a]++] = k, adj[fill[links[k].b]++] = k;
  }
  Tree t;
  t.tin.assign(nodes, Tree::none);
  t.tout.assign(nodes, Tree::none);
  t.up.assign(nodes, Tree::none);
  t.is_tree.assign(links.size(), 0);
  std::vector<std::uint32_t> next(nodes);  // DFS cursor into adj
  std::vector<std::uint32_t> stack{root};
  t.tin[root] = 0;
  t.order.push_back(root);
  next[root] = start[root];
  while (!stack.empty()) {
    const std::uint32_t v = stack.back();
    if (next[v] == start[v + 1]) {
      t.tout[v] = static_cast<std::uint32_t>(t.order.size());
      stack.pop_back();
      continue;
    }
    const std::uint32_t k = adj[next[v]++];
    const std::uint32_t w = links[k].a == v ? links[k].b : links[k].a;
    if (t.tin[w] != Tree::none) continue;
    t.is_tree[k] = 1;
    t.up[w] = k;
    t.tin[w] = static_cast<std::uint32_t>(t.order.size());
    t.order.push_back(w);
    next[w] = start[w];
    stack.push_back(w);
  }
  return t;
}

// XOR labels: each non-tree link of the tree's piece a random 64-bit label (a hash of its bond),
// added to both ends; a node's label is then summed over its subtree, so it is the label of the
// tree link above it: the XOR of the non-tree links leaving the subtree. `keyed` returns the
// non-tree links' (label, link).
std::vector<std::uint64_t> xor_labels(const Tree& t, const std::vector<Link>& links,
                                      std::vector<std::pair<std::uint64_t, std::uint32_t>>& keyed) {
  std::vector<std::uint64_t> lab(t.tin.size(), 0);
  for (std::uint32_t k = 0; k < links.size(); ++k) {
    if (t.is_tree[k] || t.tin[links[k].a] == Tree::none) continue;
    const std::uint64_t r = splitmix64(links[k].bond) | 1u;
    lab[links[k].a] ^= r;
    lab[links[k].b] ^= r;
    keyed.push_back({r, k});
  }
  for (std::size_t p = t.order.size(); p-- > 1;) {
    const std::uint32_t v = t.order[p];
    const Link& l = links[t.up[v]];
    lab[l.a == v ? l.b : l.a] ^= lab[v];
  }
  return lab;
}

// The cuts of at most `max_links` (1 or 2) links in the piece of `links` that holds `root`
// (grip_links' comment). Calls region(lo, hi, lo2, hi2, cut) for each minimal piece such a cut
// isolates: the nodes at preorder positions [lo, hi) less [lo2, hi2), with `cut` its links;
// the returned tree's order[p] is the node at preorder position p.
template <class Region>
Tree small_cuts(std::size_t nodes, const std::vector<Link>& links, std::uint32_t root, int max_links, Region&& region) {
  Tree c = spanning_tree(nodes, links, root);
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed;
  const std::vector<std::uint64_t> lab = xor_labels(c, links, keyed);
  const std::vector<std::uint32_t>& up = c.up;
  // Bridges: tree links of label 0.
  for (std::size_t p = 1; p < c.order.size(); ++p) {
    const std::uint32_t v = c.order[p];
    if (lab[v] == 0) region(c.tin[v], c.tout[v], 0u, 0u, std::vector<std::uint32_t>{links[up[v]].bond});
  }
  if (max_links < 2) return c;
  // Cuts of two: a label shared by two tree links, or by a tree link and a non-tree link. The
  // tree labels go into an open-addressing table (labels are random, so their low bits index
  // it); the few labels found twice are then gathered, their tree links in preorder.
  std::size_t cap = 16;
  while (cap < 2 * c.order.size()) cap <<= 1;
  std::vector<std::uint64_t> key(cap, 0);
  auto slot = [&](std::uint64_t L) {
    std::size_t k = L & (cap - 1);
    while (key[k] != 0 && key[k] != L) k = (k + 1) & (cap - 1);
    return k;
  };
  std::vector<std::uint64_t> special;                          // labels of some cut of two
  std::vector<std::pair<std::uint64_t, std::uint32_t>> paired;  // (label, non-tree link) matching a tree label
  for (std::size_t p = 1; p < c.order.size(); ++p) {
    const std::uint64_t L = lab[c.order[p]];
    if (L == 0) continue;
    const std::size_t k = slot(L);
    if (key[k] == L) special.push_back(L);
    key[k] = L;
  }
  for (const auto& [r, k] : keyed)
    if (key[slot(r)] == r) special.push_back(r), paired.push_back({r, k});
  if (special.empty()) return c;
  std::sort(special.begin(), special.end());
  special.erase(std::unique(special.begin(), special.end()), special.end());
  std::sort(paired.begin(), paired.end());
  std::vector<std::pair<std::uint64_t, std::uint32_t>> tl;  // (label, child node) in preorder within a label
  for (std::size_t p = 1; p < c.order.size(); ++p) {
    const std::uint32_t v = c.order[p];
    if (lab[v] != 0 && std::binary_search(special.begin(), special.end(), lab[v])) tl.push_back({lab[v], v});
  }
  std::stable_sort(tl.begin(), tl.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  for (std::size_t g = 0; g < tl.size();) {
    std::size_t h = g;
    while (h < tl.size() && tl[h].first == tl[g].first) ++h;
    // Tree links with one label lie on one path from the root: consecutive ones cut out the piece between them.
    for (std::size_t q = g; q + 1 < h; ++q) {
      const std::uint32_t v = tl[q].second, w = tl[q + 1].second;
      region(c.tin[v], c.tout[v], c.tin[w], c.tout[w], std::vector<std::uint32_t>{links[up[v]].bond, links[up[w]].bond});
    }
    // The deepest with the one non-tree link of that label, if there is one.
    const auto f = std::lower_bound(paired.begin(), paired.end(), std::make_pair(tl[g].first, 0u));
    if (f != paired.end() && f->first == tl[g].first) {
      const std::uint32_t v = tl[h - 1].second;
      region(c.tin[v], c.tout[v], 0u, 0u, std::vector<std::uint32_t>{links[up[v]].bond, links[f->second].bond});
    }
    g = h;
  }
  return c;
}
}  // namespace

GripLinks grip_links(const Model& m, int hinge_links) {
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
  std::vector<Link> links;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (m.cloud.kind[i] == PointKind::fragment) continue;
    for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e) {
      const std::uint32_t j = B.nbr[e];
      if (j < i || m.cloud.kind[j] == PointKind::fragment || !m.bs.intact[e]) continue;
      if (!m.bs.active[e] && !m.bs.active[B.rev[e]]) continue;
      const std::uint32_t a = node(i), b = node(j);
      if (a == b) continue;  // within one grip
      uf.join(a, b);
      links.push_back({a, b, e});
    }
  }
  GripLinks g;
  const std::uint32_t bot = uf.find(static_cast<std::uint32_t>(n)), top = uf.find(static_cast<std::uint32_t>(n + 1));
  g.joined = bot == top;
  std::vector<char> hinged(n + 2, 0);
  if (g.joined && hinge_links > 0) {
    // The spanning tree from the bottom grip reaches the grips' piece only.
    std::vector<std::array<std::uint32_t, 4>> regions;
    std::vector<std::vector<std::uint32_t>> region_cut;
    const Tree cuts = small_cuts(n + 2, links, static_cast<std::uint32_t>(n), hinge_links,
                                 [&](std::uint32_t lo, std::uint32_t hi, std::uint32_t lo2, std::uint32_t hi2,
                                     std::vector<std::uint32_t> cut) {
                                   regions.push_back({lo, hi, lo2, hi2});
                                   region_cut.push_back(std::move(cut));
                                 });
    const std::uint32_t top_id = static_cast<std::uint32_t>(n + 1);
    for (std::size_t r = 0; r < regions.size(); ++r) {
      const auto [lo, hi, lo2, hi2] = regions[r];
      const std::uint32_t t = cuts.tin[top_id];
      if (t >= lo && t < hi && !(t >= lo2 && t < hi2)) {
        // The cut parts the grips: the sheet hangs on these links.
        g.severing.insert(g.severing.end(), region_cut[r].begin(), region_cut[r].end());
        continue;
      }
      for (std::uint32_t p = lo; p < hi; ++p) {
        if (p == lo2) p = hi2;
        if (p >= hi) break;
        hinged[cuts.order[p]] = 1;
      }
    }
    std::sort(g.severing.begin(), g.severing.end());
    g.severing.erase(std::unique(g.severing.begin(), g.severing.end()), g.severing.end());
  }
  g.side.assign(n, 0);
  for (std::uint32_t i = 0; i < n; ++i) {
    if (!m.is_free(i)) continue;
    const std::uint32_t r = uf.find(i);
    g.bottom += r == bot;
    g.top += r == top;
    g.side[i] = static_cast<std::uint8_t>((r == bot ? 1 : 0) | (r == top ? 2 : 0));
    if ((r != bot && r != top) || hinged[i]) g.cut_free.push_back(i);
    g.hinged += hinged[i];
  }
  return g;
}

namespace {
// The node of point i in the links' graph (grip_links): the point, or its grip's node.
std::uint32_t link_node(const Model& m, std::uint32_t i) {
  switch (m.cloud.kind[i]) {
    case PointKind::grip_bottom: return static_cast<std::uint32_t>(m.points());
    case PointKind::grip_top: return static_cast<std::uint32_t>(m.points() + 1);
    default: return i;
  }
}

// Per bond e of a pair (e the lower index, B.rev[e] > e): whether the pair is a link (grip_links'
// rule: both ends in the solve, intact, active in one direction, not within one grip).
std::vector<char> current_links(const Model& m) {
  const Bonds& B = m.bonds;
  std::vector<char> on(B.nbr.size(), 0);
  const auto n = static_cast<std::int64_t>(m.points());
#pragma omp parallel for schedule(static) if (n > 2048)
  for (std::int64_t ii = 0; ii < n; ++ii) {
    const auto i = static_cast<std::uint32_t>(ii);
    if (m.cloud.kind[i] == PointKind::fragment) continue;
    for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e) {
      const std::uint32_t j = B.nbr[e];
      if (j < i || m.cloud.kind[j] == PointKind::fragment || !m.bs.intact[e]) continue;
      if (!m.bs.active[e] && !m.bs.active[B.rev[e]]) continue;
      on[e] = link_node(m, i) != link_node(m, j);
    }
  }
  return on;
}

// Whether k link-disjoint paths join nodes a and b through the links `on` (augmenting paths by
// breadth-first search, a unit capacity each way of each link). A grip node's neighbours are
// those of all its points. False also when a search visits more than max_visits nodes.
bool joined_k_ways(const Model& m, const std::vector<char>& on, std::uint32_t a, std::uint32_t b, int k,
                   std::size_t max_visits) {
  const Bonds& B = m.bonds;
  const std::uint32_t n = static_cast<std::uint32_t>(m.points());
  std::vector<std::uint32_t> grip_points[2];
  auto points_of = [&](std::uint32_t v) -> std::pair<const std::uint32_t*, const std::uint32_t*> {
    if (v < n) return {nullptr, nullptr};
    auto& g = grip_points[v - n];
    if (g.empty()) {
      const PointKind kind = v == n ? PointKind::grip_bottom : PointKind::grip_top;
      for (std::uint32_t i = 0; i < n; ++i)
        if (m.cloud.kind[i] == kind) g.push_back(i);
    }
    return {g.data(), g.data() + g.size()};
  };
  // flow[e] for the pair's lower bond e: +1 from its lower-index point's node to the other's, -1 back.
  std::unordered_map<std::uint32_t, int> flow;
  for (int path = 0; path < k; ++path) {
    std::unordered_map<std::uint32_t, std::pair<std::uint32_t, std::uint32_t>> from;  // node -> (node, pair)
    std::vector<std::uint32_t> queue{a};
    from[a] = {a, 0};
    bool found = false;
    for (std::size_t q = 0; q < queue.size() && !found; ++q) {
      if (queue.size() > max_visits) return false;
      const std::uint32_t v = queue[q];
      auto visit_point = [&](std::uint32_t i) {
        for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1] && !found; ++e) {
          const std::uint32_t lo = std::min(e, B.rev[e]);
          if (!on[lo]) continue;
          const std::uint32_t w = link_node(m, B.nbr[e]);
          if (w == v || from.count(w)) continue;
          // Flow along this link from v to w: +1 if v holds the pair's lower bond's point.
          const int dir = e == lo ? 1 : -1;
          const auto f = flow.find(lo);
          if (f != flow.end() && f->second == dir) continue;  // saturated this way
          from[w] = {v, e};
          if (w == b) found = true;
          else queue.push_back(w);
        }
      };
      if (v < n) {
        visit_point(v);
      } else {
        const auto [p0, p1] = points_of(v);
        for (const std::uint32_t* p = p0; p != p1 && !found; ++p) visit_point(*p);
      }
    }
    if (!found) return false;
    for (std::uint32_t w = b; w != a;) {
      const auto [v, e] = from[w];
      const std::uint32_t lo = std::min(e, B.rev[e]);
      int& f = flow[lo];
      f += e == lo ? 1 : -1;
      w = v;
    }
  }
  return true;
}
}  // namespace

GripLinks GripLinkCheck::operator()(const Model& m) {
  const int k = m.cfg.fatigue.hinge_links;
  std::vector<char> now = current_links(m);
  if (clean_) {
    std::vector<char> kept(now.size());
    std::vector<std::uint32_t> lost;  // ascending
    const auto nb = static_cast<std::int64_t>(now.size());
#pragma omp parallel if (nb > 65536)
    {
      std::vector<std::uint32_t> mine;
      const std::int64_t chunk = contiguous_chunk(nb);
#pragma omp for schedule(static, chunk) nowait
      for (std::int64_t e = 0; e < nb; ++e) {
        kept[e] = now[e] & link_[e];
        if (link_[e] && !now[e]) mine.push_back(static_cast<std::uint32_t>(e));
      }
      append_in_thread_order(lost, mine);
    }
    bool same = lost.size() <= kMaxLost;
    for (std::size_t q = 0; q < lost.size() && same; ++q) {
      const std::uint32_t e = lost[q];
      // The pair's two points: e's owner and its neighbour.
      const std::uint32_t owner = m.bonds.nbr[m.bonds.rev[e]];
      same = joined_k_ways(m, kept, link_node(m, owner), link_node(m, m.bonds.nbr[e]), k + 1, kMaxVisits);
    }
    if (same) {
      ++skipped_;
      link_ = std::move(now);
      GripLinks g;
      g.side.assign(m.points(), 0);
      for (std::uint32_t i = 0; i < m.points(); ++i)
        if (m.is_free(i)) {
          g.side[i] = 3;
          ++g.bottom;
          ++g.top;
        }
      return g;
    }
  }
  ++searches_;
  GripLinks g = grip_links(m, k);
  clean_ = g.joined && g.cut_free.empty() && g.severing.empty();
  if (clean_) link_ = std::move(now);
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

std::vector<Vec2> pieces_with_grips(const Model& m) {
  Vec2 ub = Vec2::Zero(), ut = Vec2::Zero();
  double yb = -INFINITY, yt = INFINITY;
  for (std::size_t i = 0; i < m.points(); ++i) {
    const double y = m.cloud.X[i].y();
    if (m.cloud.kind[i] == PointKind::grip_bottom && y > yb) yb = y, ub = m.u[i];
    if (m.cloud.kind[i] == PointKind::grip_top && y < yt) yt = y, ut = m.u[i];
  }
  const GripLinks pieces = grip_links(m, 0);
  std::vector<Vec2> start = m.u;
  for (std::size_t i = 0; i < m.points(); ++i) {
    if (pieces.side[i] == 1) start[i] = ub;
    if (pieces.side[i] == 2) start[i] = ut;
  }
  return start;
}

std::size_t count_fragments(const Model& m) {
  return static_cast<std::size_t>(std::count(m.cloud.kind.begin(), m.cloud.kind.end(), PointKind::fragment));
}

}  // namespace pdf
