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
// Hinges (fatigue.hinge_links = k, 1 or 2; 0 = none): a piece of the grips' piece that at most k
// links join to the rest hangs on a hinge that cannot carry it (it would fold about the last
// bond). If the piece holds a grip, the grips are joined through those k links only: they are
// `severing`, and the caller breaks them (the sheet has separated: their force is a few bonds'
// of the thousands that carried the load). Otherwise its free points are cut free like a
// fragment. The cuts come from one spanning tree: every non-tree link gets a random 64-bit
// label (a hash of its bond index, so the result is deterministic), a tree link the XOR of the
// labels of the non-tree links that leave the subtree below it; a tree link of label 0 is a
// bridge, two tree links of one label, or a tree link and the non-tree link of its label, are a
// cut of two (cycle-space sampling, Pritchard and Thurimella 2011; a false cut needs a 64-bit
// collision). O(links): the tree labels in a hash table, the few shared ones sorted (cost:
// docs/hard_steps.md, "Hinges").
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
  std::vector<std::uint32_t> cut_free;  // free points joined to neither grip, or by a hinge only, ascending
  std::size_t hinged = 0;               // of cut_free, the points of hinged pieces
  std::vector<std::uint32_t> severing;  // the links (lower bond of each pair) of a hinge between the grips, ascending
  std::size_t bottom = 0, top = 0;   // free points joined to the bottom and to the top grip
  // Per point: 1 a free point joined to the bottom grip only, 2 to the top only, 3 to both (the
  // grips joined), 0 neither (and every point that is not free).
  std::vector<std::uint8_t> side;
};

// The links of the model's current bond state (refresh_shapes() first, so activity is current),
// with hinges of at most `hinge_links` links; the first form takes the scene's fatigue.hinge_links.
GripLinks grip_links(const Model& m, int hinge_links);
inline GripLinks grip_links(const Model& m) { return grip_links(m, m.cfg.fatigue.hinge_links); }

// grip_links after each break, without the full search where it cannot find anything. After a
// search that found the grips joined with nothing cut free and no hinge, the links have no cut of
// at most k = fatigue.hinge_links links. Of the links lost since (bonds broken or deactivated),
// any new cut of at most k links must part the two ends of one of them (the cut and the lost
// links crossing it parted the same sets before, with more than k links). So when every lost
// link's ends are still joined by k + 1 link-disjoint paths through the links kept (a unit
// max-flow, a few breadth-first searches near the break), the answer is the last one and the
// search is skipped; otherwise, or when a search touches more than kMaxVisits nodes or more than
// kMaxLost links were lost (an avalanche: the searches would cost more than grip_links), grip_links
// runs. The same answers as grip_links on every call (a test compares them over a crack's growth).
class GripLinkCheck {
 public:
  GripLinks operator()(const Model& m);
  std::size_t searches() const { return searches_; }  // full searches so far
  std::size_t skipped() const { return skipped_; }
  static constexpr std::size_t kMaxVisits = 4096, kMaxLost = 32;

 private:
  std::vector<char> link_;  // per bond (the lower of each pair): a link at the last clean search
  bool clean_ = false;      // the last answer was joined, nothing cut free, no hinge
  std::size_t searches_ = 0, skipped_ = 0;
};

// Makes `points` fragments and breaks every intact bond between one of them and a point still in
// the solve. Returns those bonds (the lower index of each pair), ascending.
std::vector<std::uint32_t> make_fragments(Model& m, const std::vector<std::uint32_t>& points);

// The start of the relaxation that shows a separated sheet's pieces apart: m.u with every free
// point of a piece that hangs from one grip moved rigidly with that grip's innermost row, the
// state the piece relaxes towards (nothing but its grip loads it). From the last equilibrium
// instead, the retraction is one large nonlinear step (docs/hard_steps.md, "The separated pieces
// start from their grips").
std::vector<Vec2> pieces_with_grips(const Model& m);

// The points that are fragments.
std::size_t count_fragments(const Model& m);

}  // namespace pdf
