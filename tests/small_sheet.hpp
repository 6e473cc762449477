// The small notched sheet the tests share: 20 x 4 mm, 60 x 12 points (dx = 1/3 mm as in the
// paper), 8 mm pre-notch at mid-height. Solves in well under a second. The solver is pinned to
// adr (the default, auto, would pick chord here): tests of the other methods and of auto say so.
#pragma once

#include <random>

#include "pdfatigue/model/config.hpp"
#include "pdfatigue/model/model.hpp"

inline pdf::Config small_notched_sheet() {
  pdf::Config c;
  c.geometry.nx = 60;
  c.geometry.ny = 12;
  c.geometry.length = 0.02;
  c.geometry.height = 0.004;
  c.geometry.notch_length = 0.008;
  c.solver.method = pdf::SolverMethod::adr;
  return c;
}

// The small sheet as a fatigue scene that grows its crack 1.5 mm in a second: lambda_bulk 1.8,
// eps_inf 6000 J/m^3, da/dN fitted over da >= 0.3 mm, no VTU.
inline pdf::Config small_fatigue() {
  pdf::Config c = small_notched_sheet();
  c.loading.lambda_bulk = 1.8;
  c.fatigue.enabled = true;
  c.fatigue.eps_inf = 6000.0;
  c.fatigue.target_crack_extension = 0.0015;
  c.fatigue.fit_from = 0.0003;
  c.output.vtu = false;
  return c;
}

// Breaks each bond pair with probability `share` (fixed seed), then refreshes the shapes.
inline void cut_random_bonds(pdf::Model& m, double share, unsigned seed) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution cut(share);
  for (std::uint32_t e = 0; e < m.bonds.size(); ++e)
    if (m.bonds.rev[e] > e && cut(rng)) pdf::break_bond(m, e);
  pdf::refresh_shapes(m);
}
