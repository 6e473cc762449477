// The end of a life: whether the material that carries force still joins the two grips, and the
// material cut free (fatigue.hpp, "The end of a life").
//
// Links: the bond pairs that carry force (intact and active in at least one direction,
// model.hpp) between two points that are in the solve (free or grip, not a fragment). All points
// of one grip move together, so each grip is one node. A union-find over the links costs
// O(bonds), about a force evaluation's reading of the bond flags.
//   - joined: the bottom and the top grip are in one piece;
//   - cut free: free points joined to neither grip. Once the grips are no longer joined, the
//     points joined to only one of them are not (they are what the sheet is in two pieces).
// Fragments: cut-free points leave the solve (PointKind::fragment: held where they are, like a
// grip, but carrying no load and reported as such in the VTU point_kind), and every intact bond
// between a fragment and a point still in the solve breaks, so a fragment neither moves, drifts
// nor makes the tangent singular, and no bond's F reads a point that no longer moves.
// Deterministic (no threads); call between solves.
#pragma once

#include <cstdint>
#include <vector>

#include "pdfatigue/model/model.hpp"

namespace pdf {

struct GripLinks {
  bool joined = true;                // a path of force-carrying bonds joins the two grips
  std::vector<std::uint32_t> cut_free;  // free points joined to neither grip, ascending
  std::size_t bottom = 0, top = 0;   // free points joined to the bottom and to the top grip
};

// The links of the model's current bond state (refresh_shapes() first, so activity is current).
GripLinks grip_links(const Model& m);

// Makes `points` fragments and breaks every intact bond between one of them and a point still in
// the solve. Returns those bonds (the lower index of each pair), ascending.
std::vector<std::uint32_t> make_fragments(Model& m, const std::vector<std::uint32_t>& points);

// The points that are fragments.
std::size_t count_fragments(const Model& m);

}  // namespace pdf
