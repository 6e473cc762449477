// The toughness test of a scene: a monotonic load ramp with fast fracture (fatigue.eps_c).
//
// lambda_bulk rises from `from` to `to` by `step`. At each load the sheet is solved from the last
// equilibrium (scaled as the grips are), then, as in the fatigue loop's avalanche
// (fatigue.hpp), the pairs at or above eps_c break and the load is solved again until none is
// left; material cut free becomes fragments (separation.hpp). The ramp runs away at the first
// load whose avalanche separates the sheet or grows the crack by more than run_horizons delta;
// an avalanche that arrests is a pop-in and the ramp goes on. A re-solve with no equilibrium
// tears the bond to blame, as fatigue.break_inverted does (at most 64 per load, counted). No
// fatigue: N stays 0. Deterministic for any thread count. Not thread safe on one Model.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "pdfatigue/model/model.hpp"

namespace pdf {

struct RampOptions {
  double from = 1.0, to = 3.0, step = 0.01;  // lambda_bulk
  double eps_c = 0.0;                         // [J/m^3], > 0
  double run_horizons = 2.0;                  // an avalanche longer than this many delta runs away
};

struct RampLevel {
  double lambda_bulk = 0.0;
  double G_rivlin_thomas = 0.0;  // H W(lambda_bulk) (Eq. 2-3) [J/m^2]
  double crack_extension = 0.0;  // da since the start [m]
  double reaction = 0.0;         // grip reaction [N/m]
  int pairs_broken = 0;          // at or above eps_c at this load
  int pairs_torn = 0;            // for want of an equilibrium
  int pairs_fragment = 0;        // cut with a fragment
  int solver_iterations = 0;
};

struct RampResult {
  std::vector<RampLevel> levels;
  bool ran_away = false;     // at levels.back()
  bool separated = false;    // the runaway cut the sheet in two
  int pop_ins = 0;           // loads whose avalanche arrested
  double wall_s = 0.0;
};

RampResult toughness_ramp(Model& m, const RampOptions& opt,
                          const std::function<void(const RampLevel&)>& progress = {});

}  // namespace pdf
