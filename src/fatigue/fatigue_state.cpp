// The fatigue state of fatigue.hpp: bond lives, phase II, the cycle count and the position in a
// block history; one step's breaking (advance). The loop around it is in fatigue.cpp.
#include "pdfatigue/fatigue/fatigue.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "pdfatigue/model/material.hpp"
#include "pdfatigue/model/reduce.hpp"
#include "model/bytes.hpp"

namespace pdf {

namespace {
std::uint32_t pair_of(const Bonds& B, std::uint32_t e) { return std::min(e, B.rev[e]); }
}  // namespace

FatigueState::FatigueState(const Model& m)
    : life_(m.bonds.size(), 1.0),
      phase2_flag_(m.bonds.size(), 0),
      broken_volume_(m.points(), 0.0),
      family_volume_(m.points(), 0.0),
      near_(m.points(), 0),
      over_(m.points(), 0) {
  A_ = m.cfg.fatigue.A;
  lambda0_ = m.cfg.loading.lambda_bulk;
  blocks_ = m.cfg.loading.blocks;
  history_blocks_ = blocks_.size() * static_cast<std::uint64_t>(m.cfg.loading.repeat);
  const Bonds& B = m.bonds;
  rim_of_.assign(m.points(), -1);
  const double dx = m.cfg.dx();
  for (const HoleSpec& h : m.cfg.geometry.holes) {
    rims_.emplace_back();
    for (std::uint32_t i = 0; i < m.points(); ++i) {
      const double d = std::hypot(m.cloud.X[i].x() - h.center[0], m.cloud.X[i].y() - h.center[1]) - h.radius;
      if (m.is_free(i) && d <= 1.5 * dx && rim_of_[i] < 0) {
        rims_.back().push_back(i);
        rim_of_[i] = static_cast<std::int32_t>(rims_.size() - 1);
      }
    }
  }
  entered_.assign(rims_.size(), 0);
  for (std::size_t i = 0; i < m.points(); ++i)
    for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e) {
      const double V = m.cloud.volume[B.nbr[e]];
      family_volume_[i] += V;
      if (!m.bs.intact[e]) {
        broken_volume_[i] += V;
        life_[e] = 0.0;
      }
    }
  for (std::uint32_t i = 0; i < m.points(); ++i) update_damage(m, i);
}

void FatigueState::mark_near(const Model& m, std::uint32_t p) {
  if (near_[p]) return;
  near_[p] = 1;
  const Bonds& B = m.bonds;
  for (std::uint32_t e = B.offset[p]; e < B.offset[p + 1]; ++e) {
    const std::uint32_t q = pair_of(B, e);
    if (phase2_flag_[q] || !m.bs.intact[q]) continue;
    phase2_flag_[q] = 1;
    phase2_.push_back(q);
  }
}

void FatigueState::mark_over(const Model& m, std::uint32_t i) {
  if (over_[i]) return;
  over_[i] = 1;
  mark_near(m, i);
  for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e) mark_near(m, m.bonds.nbr[e]);
}

// A crack stalled at a hole's rim: a rim point with a broken bond inside the phase-II region
// while no phase-II pair is above the fatigue limit. The rim point's family is cut by the hole,
// so its damage can stay just below D0 (7/18 = 0.389 against 0.39 on the paper's grid) while the
// material between tip and hole, shielded, loads nothing to eps_inf: the crack has reached the
// hole, which update_damage would enter at D >= D0. Enters every such hole; true if one was.
bool FatigueState::enter_stalled_holes(const Model& m) {
  bool any = false;
  for (std::size_t h = 0; h < rims_.size(); ++h) {
    if (entered_[h]) continue;
    bool touched = false;
    for (const std::uint32_t p : rims_[h]) touched = touched || (near_[p] && broken_volume_[p] > 0.0);
    if (!touched) continue;
    entered_[h] = 1;
    for (const std::uint32_t p : rims_[h]) mark_over(m, p);
    any = true;
  }
  return any;
}

void FatigueState::update_damage(const Model& m, std::uint32_t i) {
  if (over_[i] || family_volume_[i] <= 0.0) return;
  if (broken_volume_[i] / family_volume_[i] < m.cfg.fatigue.D0) return;
  mark_over(m, i);
  // A crack that reaches a hole's rim has entered the hole: the rest of the rim is crack face.
  const std::int32_t h = rim_of_[i];
  if (h >= 0 && !entered_[static_cast<std::size_t>(h)]) {
    entered_[static_cast<std::size_t>(h)] = 1;
    for (const std::uint32_t p : rims_[static_cast<std::size_t>(h)]) mark_over(m, p);
  }
}

bool FatigueState::advance(Model& m, FatigueRecord& rec) {
  const FatigueConfig& fc = m.cfg.fatigue;
  const Bonds& B = m.bonds;
  const double mu = m.mat.mu;
  // Candidates: phase-II pairs above the fatigue limit. Broken pairs leave the list here.
  // In parallel over contiguous shares of phase2_, joined in thread order: the same lists, in
  // the same order, on any number of threads.
  auto collect = [&] {
    cand_.clear();
    kept_.clear();
    const auto np = static_cast<std::int64_t>(phase2_.size());
#pragma omp parallel if (np > 4096)
    {
      std::vector<std::uint32_t> kept;
      std::vector<Candidate> cand;
      const std::int64_t chunk = contiguous_chunk(np);
#pragma omp for schedule(static, chunk) nowait
      for (std::int64_t k = 0; k < np; ++k) {
        const std::uint32_t e = phase2_[k];
        if (!m.bs.intact[e]) continue;
        kept.push_back(e);
        const std::uint32_t j = B.nbr[e], i = B.nbr[B.rev[e]];
        if (!m.is_free(i) || !m.is_free(j) || !(m.bs.active[e] || m.bs.active[B.rev[e]])) continue;
        const double l = bond_stretch(m, e);
        const double eps = bond_energy_density(mu, l);
        if (!(l > 1.0 && eps > fc.eps_inf)) continue;  // stretched bonds only: compression never fatigues
        // Eq. 14 and 18 per unit A: A only sets the unit of N (see fatigue.hpp).
        const double rate = std::pow(eps - fc.eps_inf, fc.B);
        cand.push_back({life_[e] / rate, rate, e});
      }
      append_in_thread_order(kept_, kept);
      append_in_thread_order(cand_, cand);
    }
    phase2_.swap(kept_);
  };
  collect();
  if (cand_.empty() && enter_stalled_holes(m)) collect();
  // The rest of the block (times A); infinite at constant loading.
  const double left = blocks_.empty() ? std::numeric_limits<double>::infinity()
                                      : blocks_[block_ % blocks_.size()][1] * fc.A - in_block_;
  if (cand_.empty()) {
    if (blocks_.empty() || ++idle_blocks_ > blocks_.size()) return false;
  } else {
    idle_blocks_ = 0;
  }

  double dN = left;  // in units of 1/A cycles
  if (!cand_.empty()) {
    const std::size_t k = std::min<std::size_t>(fc.bonds_per_step, cand_.size());
    auto less = [](const Candidate& a, const Candidate& b) {
      return a.remaining < b.remaining || (a.remaining == b.remaining && a.bond < b.bond);
    };
    std::nth_element(cand_.begin(), cand_.begin() + (k - 1), cand_.end(), less);
    dN = std::min(cand_[k - 1].remaining, left);
  }

  rec = FatigueRecord{};
  rec.step = ++step_;
  rec.lambda_bulk = load();
  rec.dN = dN / fc.A;
  cycles_ += dN;
  rec.cycles = cycles_ / fc.A;
  if (!blocks_.empty()) {
    in_block_ += dN;
    if (dN >= left) {  // the block is over
      rec.block_end = true;
      ++block_;
      in_block_ = 0.0;
    }
  }
  // Break in bond order so the damage bookkeeping (and thus phase II) is order independent.
  std::vector<std::uint32_t>& broken = broken_;
  broken.clear();
  for (const Candidate& c : cand_) {
    const double left = c.remaining <= dN ? 0.0 : life_[c.bond] - c.rate * dN;
    if (left > 0.0) {
      life_[c.bond] = life_[B.rev[c.bond]] = left;
    } else {
      broken.push_back(c.bond);
    }
  }
  std::sort(broken.begin(), broken.end());
  for (const std::uint32_t e : broken) rec.mean_stretch += bond_stretch(m, e);
  break_pairs(m, broken);
  rec.bonds_broken = static_cast<int>(broken.size());
  if (!broken.empty()) rec.mean_stretch /= static_cast<double>(broken.size());
  return true;
}

void FatigueState::break_pairs(Model& m, const std::vector<std::uint32_t>& pairs) {
  const Bonds& B = m.bonds;
  for (const std::uint32_t e : pairs) {
    life_[e] = life_[B.rev[e]] = 0.0;
    break_bond(m, e);
    const std::uint32_t j = B.nbr[e], i = B.nbr[B.rev[e]];
    broken_volume_[i] += m.cloud.volume[j];
    broken_volume_[j] += m.cloud.volume[i];
  }
  for (const std::uint32_t e : pairs) {
    update_damage(m, B.nbr[e]);
    update_damage(m, B.nbr[B.rev[e]]);
  }
}

bool FatigueState::tear_most_stretched(Model& m) {
  const Bonds& B = m.bonds;
  double best = -1.0;
  std::uint32_t pick = 0;
  for (const std::uint32_t e : phase2_) {
    const std::uint32_t j = B.nbr[e], i = B.nbr[B.rev[e]];
    if (!m.bs.intact[e] || !m.is_free(i) || !m.is_free(j) || !(m.bs.active[e] || m.bs.active[B.rev[e]])) continue;
    const double l = bond_stretch(m, e);
    if (l > 1.0 && l > best) {
      best = l;
      pick = e;
    }
  }
  if (best < 0.0) return false;
  break_pairs(m, {pick});
  broken_.push_back(pick);
  return true;
}

int FatigueState::break_at_or_above(Model& m, double eps_c, int max_pairs) {
  const Bonds& B = m.bonds;
  std::vector<std::pair<double, std::uint32_t>> over;
  for (std::uint32_t i = 0; i < m.points(); ++i) {
    if (!m.is_free(i)) continue;
    for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e) {
      const std::uint32_t j = B.nbr[e];
      if (j < i || !m.bs.intact[e] || !m.is_free(j) || !(m.bs.active[e] || m.bs.active[B.rev[e]])) continue;
      const double l = bond_stretch(m, e);
      if (l > 1.0 && bond_energy_density(m.mat.mu, l) >= eps_c) over.emplace_back(l, pair_of(B, e));
    }
  }
  // Each pair once (from its lower point), most stretched first.
  std::sort(over.begin(), over.end(), [](const auto& a, const auto& b) {
    return a.first > b.first || (a.first == b.first && a.second < b.second);
  });
  if (max_pairs > 0 && over.size() > static_cast<std::size_t>(max_pairs)) over.resize(static_cast<std::size_t>(max_pairs));
  broken_.clear();
  for (const auto& p : over) broken_.push_back(p.second);
  std::sort(broken_.begin(), broken_.end());
  break_pairs(m, broken_);
  return static_cast<int>(broken_.size());
}

bool FatigueState::break_inverted(Model& m, std::uint32_t b) {
  const Bonds& B = m.bonds;
  if (b >= B.size() || !m.bs.intact[b] || !m.is_free(B.nbr[b]) || !m.is_free(B.nbr[B.rev[b]])) return false;
  const std::uint32_t e = pair_of(B, b);
  break_pairs(m, {e});
  broken_.push_back(e);
  return true;
}

double FatigueState::load() const {
  return blocks_.empty() ? lambda0_ : blocks_[block_ % blocks_.size()][0];
}

bool FatigueState::history_done() const { return !blocks_.empty() && block_ >= history_blocks_; }

void FatigueState::save(std::string& out) const {
  bytes::Writer w{out};
  w.vec(life_);
  w.vec(phase2_flag_);
  w.vec(phase2_);
  w.vec(broken_volume_);
  w.vec(near_);
  w.vec(over_);
  w.vec(entered_);
  w.pod(cycles_);
  w.pod(step_);
  w.pod(block_);
  w.pod(in_block_);
  w.pod(idle_blocks_);
}

void FatigueState::load(const char*& p, const char* end) {
  bytes::Reader r{p, end};
  const std::size_t nb = life_.size(), n = near_.size();
  r.vec(life_);
  r.vec(phase2_flag_);
  r.vec(phase2_);
  r.vec(broken_volume_);
  r.vec(near_);
  r.vec(over_);
  const std::size_t nh = entered_.size();
  r.vec(entered_);
  if (entered_.size() != nh) throw std::runtime_error("its holes do not match the scene's");
  cycles_ = r.pod<double>();
  step_ = r.pod<int>();
  block_ = r.pod<std::uint64_t>();
  in_block_ = r.pod<double>();
  idle_blocks_ = r.pod<std::uint64_t>();
  if (!blocks_.empty() && (block_ > history_blocks_ || !(in_block_ >= 0.0)))
    throw std::runtime_error("its position in the block history is out of range");
  if (life_.size() != nb || phase2_flag_.size() != nb || near_.size() != n || over_.size() != n ||
      broken_volume_.size() != n)
    throw std::runtime_error("its fatigue state does not match the model's size");
  for (const std::uint32_t e : phase2_)
    if (e >= nb) throw std::runtime_error("its fatigue state holds a bond index out of range");
}

std::vector<double> FatigueState::point_remaining_life(const Model& m) const {
  const std::size_t n = m.points();
  std::vector<double> out(n, 0.0);
#pragma omp parallel for schedule(static, 64)
  for (std::size_t i = 0; i < n; ++i) {
    double lo = std::numeric_limits<double>::infinity();
    for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e)
      if (m.bs.intact[e]) lo = std::min(lo, life_[e]);
    out[i] = std::isfinite(lo) ? lo : 0.0;
  }
  return out;
}

std::vector<double> FatigueState::point_bond_energy_max(const Model& m) {
  std::vector<double> out(m.points(), 0.0);
  const std::size_t n = m.points();
#pragma omp parallel for schedule(static, 64)
  for (std::size_t i = 0; i < n; ++i) {
    if (!m.is_free(i)) continue;
    // The energy falls with the stretch below 1 and rises above: its largest is at the largest
    // or the smallest stretch, so the bonds give their squared stretches and two roots are taken.
    double lo = HUGE_VAL, hi = 0.0;
    const Vec2 ui = m.u[i];
    for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e) {
      const std::uint32_t j = m.bonds.nbr[e];
      if (!m.bs.intact[e] || !m.is_free(j)) continue;
      const Vec2& xi = m.bonds.xi[e];
      const double s2 = (xi + m.u[j] - ui).squaredNorm() / xi.squaredNorm();
      lo = std::min(lo, s2);
      hi = std::max(hi, s2);
    }
    out[i] = hi > 0.0 ? std::max(bond_energy_density(m.mat.mu, std::sqrt(hi)), bond_energy_density(m.mat.mu, std::sqrt(lo))) : 0.0;
  }
  return out;
}

}  // namespace pdf
