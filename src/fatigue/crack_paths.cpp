#include "pdfatigue/fatigue/crack_paths.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <stdexcept>

#include "model/bytes.hpp"

namespace pdf {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

CrackPaths::CrackPaths(const Model& m) {
  const Config& c = m.cfg;
  link_ = 1.5 * c.dx();
  lo_ = Vec2(-link_, -link_);
  gx_ = static_cast<int>(std::ceil((c.geometry.length + 2 * link_) / link_)) + 1;
  gy_ = static_cast<int>(std::ceil((c.geometry.height + 2 * link_) / link_)) + 1;
  cells_.assign(static_cast<std::size_t>(gx_) * gy_, {});
  rim_band_ = 2.0 * link_;
  for (const HoleSpec& h : c.geometry.holes) holes_.push_back({Vec2(h.center[0], h.center[1]), h.radius, {}});
  int crack = 0;
  for (const NotchSegment& s : c.notch_segments()) {
    ++crack;
    ++cracks_;
    const bool e0 = c.on_boundary(s.start), e1 = c.on_boundary(s.end);
    // notch_length's segment starts outside the sheet (x = -delta): its origin is the edge.
    auto clamp = [&](const std::array<double, 2>& p) {
      return Vec2(std::clamp(p[0], 0.0, c.geometry.length), std::clamp(p[1], 0.0, c.geometry.height));
    };
    const Vec2 a = clamp(s.start), b = clamp(s.end);
    auto add_tip = [&](const Vec2& seed, const Vec2& origin, int tip) {
      const int t = static_cast<int>(tips_.size());
      tips_.push_back({crack, tip, seed, 0.0});
      seeds_.sources.push_back({seed, t});
      origins_.sources.push_back({origin, t});
    };
    if (e0 && !e1) add_tip(b, a, 1);
    else if (e1 && !e0) add_tip(a, b, 1);
    else if (!e0 && !e1) {
      add_tip(a, 0.5 * (a + b), 1);
      add_tip(b, 0.5 * (a + b), 2);
    }
  }
  // The pre-notches' samples, each owned by the first notch its bond crosses.
  std::vector<Vec2> fresh;
  std::vector<int> owner;
  const Bonds& B = m.bonds;
  const std::vector<NotchSegment> notches = c.notch_segments();
  for (std::size_t i = 0; i < m.points(); ++i)
    for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e) {
      if (B.nbr[e] < i || m.bs.intact[e] || !m.is_free(i) || !m.is_free(B.nbr[e])) continue;
      const Vec2 &a = m.cloud.X[i], &b = m.cloud.X[B.nbr[e]];
      int k = 0;
      while (k < static_cast<int>(notches.size()) &&
             !segments_cross(a, b, {notches[k].start[0], notches[k].start[1]}, {notches[k].end[0], notches[k].end[1]}))
        ++k;
      if (k < static_cast<int>(notches.size())) {
        // A notch's bond is sampled where it crosses the notch: the cut's front is the notch's
        // end, and a long bond's midpoint lies up to a quarter of its length beyond its crossing.
        const Vec2 q0(notches[k].start[0], notches[k].start[1]), q1(notches[k].end[0], notches[k].end[1]);
        const Vec2 d = b - a, n = q1 - q0;
        const double den = d.x() * n.y() - d.y() * n.x();
        const double t = den != 0.0 ? std::clamp(((q0.x() - a.x()) * n.y() - (q0.y() - a.y()) * n.x()) / den, 0.0, 1.0) : 0.5;
        fresh.push_back(a + t * d);
        owner.push_back(k + 1);
      } else {
        fresh.push_back(0.5 * (a + b));
        owner.push_back(0);
      }
    }
  insert(fresh, owner);
  length0_ = total_length();
}

void CrackPaths::add(const Model& m, const std::vector<std::uint32_t>& broken) {
  std::vector<Vec2> fresh;
  for (const std::uint32_t e : broken) {
    const std::uint32_t j = m.bonds.nbr[e], i = m.bonds.nbr[m.bonds.rev[e]];
    if (m.is_free(i) && m.is_free(j)) fresh.push_back(0.5 * (m.cloud.X[i] + m.cloud.X[j]));
  }
  if (!fresh.empty()) insert(fresh, std::vector<int>(fresh.size(), 0));
}

double CrackPaths::total_length() const {
  double s = 0.0;
  for (const CrackTip& t : tips_) s += t.length;
  return s;
}

bool CrackPaths::accepts(std::size_t p, int tip) const {
  return owner_[p] == 0 || tips_[static_cast<std::size_t>(tip)].crack == owner_[p];
}

std::size_t CrackPaths::cell_of(const Vec2& x) const {
  const int cx = std::clamp(static_cast<int>((x.x() - lo_.x()) / link_), 0, gx_ - 1);
  const int cy = std::clamp(static_cast<int>((x.y() - lo_.y()) / link_), 0, gy_ - 1);
  return static_cast<std::size_t>(cy) * gx_ + cx;
}

template <class F>
void CrackPaths::for_neighbours(const Vec2& x, F&& f) const {
  const int cx = static_cast<int>((x.x() - lo_.x()) / link_), cy = static_cast<int>((x.y() - lo_.y()) / link_);
  for (int j = std::max(0, cy - 1); j <= std::min(gy_ - 1, cy + 1); ++j)
    for (int i = std::max(0, cx - 1); i <= std::min(gx_ - 1, cx + 1); ++i)
      for (const std::uint32_t q : cells_[static_cast<std::size_t>(j) * gx_ + i]) {
        const double r = (pos_[q] - x).norm();
        if (r <= link_) f(q, r);
      }
  for (const Hole& h : holes_) {
    if (std::abs((x - h.c).norm() - h.r) > rim_band_) continue;
    for (const std::uint32_t q : h.rim) {
      const double r = (pos_[q] - x).norm();
      if (r > link_) f(q, r);  // the nearer ones came from the grid
    }
  }
}

void CrackPaths::add_to_rims(std::uint32_t q) {
  for (Hole& h : holes_)
    if (std::abs((pos_[q] - h.c).norm() - h.r) <= rim_band_) h.rim.push_back(q);
}

void CrackPaths::insert(const std::vector<Vec2>& fresh, const std::vector<int>& owner) {
  const std::size_t first = pos_.size();
  for (std::size_t k = 0; k < fresh.size(); ++k) {
    const Vec2& x = fresh[k];
    cells_[cell_of(x)].push_back(static_cast<std::uint32_t>(pos_.size()));
    pos_.push_back(x);
    add_to_rims(static_cast<std::uint32_t>(pos_.size() - 1));
    owner_.push_back(owner[k]);
    for (Field* f : {&seeds_, &origins_}) {
      f->d.push_back(kInf);
      f->label.push_back(-1);
    }
  }
  propagate(seeds_, first);
  propagate(origins_, first);
  locate_tips();
}

void CrackPaths::propagate(Field& f, std::size_t first) {
  using Item = std::pair<double, std::uint32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> heap;
  // A candidate (distance, label) is better when shorter, or as short with the lower label.
  auto better = [](double d, int l, double d0, int l0) { return d < d0 || (d == d0 && l < l0); };
  for (std::size_t p = first; p < pos_.size(); ++p) {
    double best = kInf;
    int label = -1;
    for (const Source& s : f.sources) {
      const double r = (pos_[p] - s.x).norm();
      if (r <= link_ && accepts(p, s.tip) && better(r, s.tip, best, label)) best = r, label = s.tip;
    }
    for_neighbours(pos_[p], [&](std::uint32_t q, double r) {
      if (f.label[q] >= 0 && accepts(p, f.label[q]) && better(f.d[q] + r, f.label[q], best, label))
        best = f.d[q] + r, label = f.label[q];
    });
    if (best < f.d[p]) {
      f.d[p] = best;
      f.label[p] = label;
      heap.push({best, static_cast<std::uint32_t>(p)});
    }
  }
  while (!heap.empty()) {
    const auto [d, p] = heap.top();
    heap.pop();
    if (d > f.d[p]) continue;
    for_neighbours(pos_[p], [&](std::uint32_t q, double r) {
      const double nd = d + r;
      if (accepts(q, f.label[p]) && better(nd, f.label[p], f.d[q], f.label[q])) {
        f.d[q] = nd;
        f.label[q] = f.label[p];
        heap.push({nd, q});
      }
    });
  }
}

void CrackPaths::locate_tips() {
  std::vector<std::int64_t> best(tips_.size(), -1);
  for (std::size_t p = 0; p < pos_.size(); ++p) {
    const int t = seeds_.label[p];
    if (t < 0 || !std::isfinite(origins_.d[p])) continue;
    // The furthest; on a tie the lower x, then y (the same whatever order the samples came in).
    const auto q = static_cast<std::size_t>(best[t]);
    if (best[t] < 0 || origins_.d[p] > origins_.d[q] ||
        (origins_.d[p] == origins_.d[q] && std::make_pair(pos_[p].x(), pos_[p].y()) < std::make_pair(pos_[q].x(), pos_[q].y())))
      best[t] = static_cast<std::int64_t>(p);
  }
  for (std::size_t t = 0; t < tips_.size(); ++t) {
    if (best[t] < 0) continue;  // no sample yet: the tip stays at its seed, length 0
    tips_[t].x = pos_[static_cast<std::size_t>(best[t])];
    tips_[t].length = origins_.d[static_cast<std::size_t>(best[t])];
  }
}

void CrackPaths::save(std::string& out) const {
  bytes::Writer w{out};
  w.vec(pos_);
  w.vec(owner_);
  for (const Field* f : {&seeds_, &origins_}) {
    w.vec(f->d);
    w.vec(f->label);
  }
  w.pod(length0_);
}

void CrackPaths::load(const char*& p, const char* end) {
  bytes::Reader r{p, end};
  r.vec(pos_);
  r.vec(owner_);
  for (Field* f : {&seeds_, &origins_}) {
    r.vec(f->d);
    r.vec(f->label);
  }
  length0_ = r.pod<double>();
  const std::size_t n = pos_.size();
  const int tips = static_cast<int>(tips_.size());
  if (owner_.size() != n || seeds_.d.size() != n || seeds_.label.size() != n || origins_.d.size() != n ||
      origins_.label.size() != n)
    throw std::runtime_error("its crack paths do not match in size");
  for (const Field* f : {&seeds_, &origins_})
    for (const int l : f->label)
      if (l < -1 || l >= tips) throw std::runtime_error("its crack paths name a tip the scene does not have");
  for (const int o : owner_)
    if (o < 0 || o > static_cast<int>(cracks_)) throw std::runtime_error("its crack paths name a notch the scene does not have");
  rebuild_grid();
  locate_tips();
}

void CrackPaths::rebuild_grid() {
  for (auto& c : cells_) c.clear();
  for (Hole& h : holes_) h.rim.clear();
  for (std::size_t q = 0; q < pos_.size(); ++q) {
    cells_[cell_of(pos_[q])].push_back(static_cast<std::uint32_t>(q));
    add_to_rims(static_cast<std::uint32_t>(q));
  }
}

}  // namespace pdf
