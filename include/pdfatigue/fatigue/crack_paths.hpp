// Cracks as paths: every crack tip's position and path length after each fatigue step, found
// from the broken bonds (fatigue.hpp's da, crack_path.csv).
//
// Samples: every broken bond between two sheet points is a crack sample: a fatigue step's at the
// midpoint of its reference end points, a pre-notch's (from the start) where it crosses its
// notch (a long bond's midpoint lies up to a quarter of its length beyond the crossing, which
// read the notch 0.25 dx long). Two samples at most 1.5 dx apart are linked, at their distance (neighbouring broken
// bonds: a crack's samples lie on a half-spacing lattice, and intact material between two
// samples keeps them further apart); a crack is then measured by shortest paths through the
// samples:
//   - each pre-notch (Config::notch_segments) is a crack. An end on the sheet's boundary is an
//     edge end. A notch with one edge end has its origin there and one tip, seeded at the other
//     end; an interior notch has its origin at its midpoint and two tips, one seeded at each
//     end (a notch with two edge ends has no tip);
//   - every sample belongs to the tip whose seed is nearest along the samples (ties: the lower
//     tip), and lies at its shortest distance from the nearest origin along the samples; a
//     pre-notch's samples belong only to their own crack's tips and relay no other path (a
//     notch without a tip, e.g. a cut from edge to edge, belongs to no tip);
//   - a tip is the sample of its own that lies furthest from the origin along the samples (ties:
//     the lower x, then y); its length is that distance. The total crack length is the sum over the tips, and the crack
//     extension da (crack_growth.csv) is its growth since the start.
// Two samples within 3 dx of the same hole's circle are linked too, at their straight distance
// across the hole, so growth from the far rim of a hole the crack has entered counts.
// Samples no seed reaches (a crack born apart from every notch) belong to no tip. Distances
// only shrink as samples are added, so each update propagates from the new samples alone
// (incremental Dijkstra; its cost: docs/performance.md, "Measurements behind constants in the
// code").
// On the paper's straight crack da equals the advance of the crack-line crossing (crack_tip_x)
// within 0.1 dx at every step; a bond broken beside the tip counts as a branch until the crack
// passes it (docs/validation.md).
// Deterministic (no threads, ties by index); not thread safe.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "pdfatigue/model/model.hpp"

namespace pdf {

struct CrackTip {
  int crack = 0;       // 1-based, in Config::notch_segments order
  int tip = 0;         // 1 or 2 within its crack (interior notches: 1 at the start, 2 at the end)
  Vec2 x{0.0, 0.0};    // position [m] (reference configuration)
  double length = 0.0; // path length from the crack's origin [m]
};

class CrackPaths {
 public:
  // The pre-notches' samples and tips (step 0).
  explicit CrackPaths(const Model& m);

  // Adds the bonds broken since (one direction per pair; bonds touching a grip are ignored) and
  // moves the tips.
  void add(const Model& m, const std::vector<std::uint32_t>& broken);

  const std::vector<CrackTip>& tips() const { return tips_; }
  double total_length() const;     // sum of the tips' lengths [m]
  double extension() const { return total_length() - length0_; }  // da [m]
  std::size_t samples() const { return pos_.size(); }

  // The checkpoint's "cracks" section; load throws std::runtime_error on bytes that do not fit.
  void save(std::string& out) const;
  void load(const char*& p, const char* end);

 private:
  struct Source {
    Vec2 x;
    int tip;
  };
  // One shortest-path field over the samples from a set of sources.
  struct Field {
    std::vector<Source> sources;
    std::vector<double> d;   // per sample, infinity if unreached
    std::vector<int> label;  // per sample: the source's tip, -1 if unreached
  };
  void insert(const std::vector<Vec2>& fresh, const std::vector<int>& owner);
  // Sample p may belong to `tip`: a pre-notch's sample only to its own crack's tips.
  bool accepts(std::size_t p, int tip) const;
  void propagate(Field& f, std::size_t first_new);
  template <class F>
  void for_neighbours(const Vec2& x, F&& f) const;
  void locate_tips();
  void rebuild_grid();
  std::size_t cell_of(const Vec2& x) const;

  double link_ = 0.0;  // link radius [m]
  Vec2 lo_{0.0, 0.0};
  int gx_ = 1, gy_ = 1;
  std::vector<std::vector<std::uint32_t>> cells_;  // grid of cell size link_, sample indices
  std::vector<Vec2> pos_;
  std::vector<int> owner_;  // per sample: the pre-notch (crack number) its bond crosses, 0 for a fatigue break
  std::size_t cracks_ = 0;
  Field seeds_, origins_;
  std::vector<CrackTip> tips_;
  double length0_ = 0.0;  // total length at the start
  // Holes (geometry.hole): centre and radius, and the samples within rim_band_ of each one's
  // circle. Two samples on the same hole's rim are linked at their straight distance, across the
  // hole: a crack that enters a hole goes on from its far rim as the same crack.
  struct Hole {
    Vec2 c;
    double r;
    std::vector<std::uint32_t> rim;
  };
  std::vector<Hole> holes_;
  double rim_band_ = 0.0;
  void add_to_rims(std::uint32_t q);
};

}  // namespace pdf
