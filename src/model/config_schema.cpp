// The scene schema (config.hpp): every key with its section, target, range, unit and meaning.
// Parsing, checks, --set, summary.json and `pdfatigue keys` all read this table (config.cpp).
#include "pdfatigue/model/config.hpp"

#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace pdf {

namespace {
KeySpec num(std::string s, std::string n, double* t, double lo, double hi, bool lo_open,
            std::string unit, std::string doc) {
  KeySpec k{std::move(s), std::move(n), t, lo, hi, lo_open, {}, std::move(unit), std::move(doc)};
  return k;
}
KeySpec inum(std::string s, std::string n, int* t, double lo, double hi, std::string doc) {
  return KeySpec{std::move(s), std::move(n), t, lo, hi, false, {}, "-", std::move(doc)};
}
// An enum key: `names` pairs each accepted value with its name in the scene.
template <class E>
KeySpec choice(std::string s, std::string n, E* t, std::vector<std::pair<E, std::string>> names, std::string doc) {
  std::vector<std::string> c;
  for (const auto& p : names) c.push_back(p.second);
  EnumRef ref{[t, names] {
                for (std::size_t i = 0; i < names.size(); ++i)
                  if (names[i].first == *t) return static_cast<int>(i);
                return 0;
              },
              [t, names](int i) { *t = names[static_cast<std::size_t>(i)].first; }};
  return KeySpec{std::move(s), std::move(n), std::move(ref), 0, 0, false, std::move(c), "-", std::move(doc)};
}
KeySpec flag(std::string s, std::string n, bool* t, std::string doc) {
  return KeySpec{std::move(s), std::move(n), t, 0, 1, false, {}, "-", std::move(doc)};
}
}  // namespace

std::vector<KeySpec> schema(Config& c) {
  auto& g = c.geometry;
  auto& m = c.material;
  auto& p = c.peridynamics;
  auto& s = c.solver;
  auto& o = c.output;
  auto& cal = c.calibration;
  auto& fa = c.fatigue;
  return {
      num("geometry", "length", &g.length, 0, 10, true, "m", "sheet length (x)"),
      num("geometry", "height", &g.height, 0, 10, true, "m",
          "sheet height H between the grips (y)"),
      inum("geometry", "nx", &g.nx, 4, 100000, "points along x; length/nx = height/ny = dx"),
      inum("geometry", "ny", &g.ny, 4, 100000, "points along y"),
      num("geometry", "notch_length", &g.notch_length, 0, 10, false, "m",
          "pre-notch at mid-height from the left edge; 0 = intact sheet"),
      KeySpec{"geometry", "notch", &g.notches, 0, 0, false, {}, "m",
              "more pre-notches as straight segments, edge or interior, any angle ([[geometry.notch]] "
              "tables with start = [x, y] and end = [x, y]): every bond crossing one starts broken; an end "
              "within dx/2 of the sheet's boundary is an edge end, any other end a crack tip"},
      KeySpec{"geometry", "hole", &g.holes, 0, 0, false, {}, "m",
              "circular holes ([[geometry.hole]] tables with center = [x, y] and radius = r): no point "
              "inside and no bond across one"},
      num("material", "shear_modulus", &m.shear_modulus, 0, 1e12, true, "Pa", "mu"),
      num("material", "bulk_modulus", &m.bulk_modulus, 0, 1e15, true, "Pa",
          "K (slight compressibility, Eq. 11); default 50 mu"),
      num("material", "density", &m.density, 0, 1e5, true, "kg/m^3",
          "physical mass density; recorded only: the quasi-static solvers use a fictitious "
          "density, and equilibrium does not depend on either"),
      num("material", "fracture_energy", &m.fracture_energy, 0, 1e6, false, "J/m^2",
          "toughness Gamma: fast fracture where G >= Gamma; 0 = off. `run`, `ramp` and `calibrate` turn it "
          "into fatigue.eps_c (unless that is set) by the crack-tip study on the 150 x 30 pure-shear sheet "
          "of the scene's dx at the load where H W(lambda) = Gamma (calibration.hpp, critical_energy)"),
      num("peridynamics", "horizon_factor", &p.horizon_factor, 1.0, 8.0, true, "-",
          "delta/dx"),
      choice("peridynamics", "weight", &p.weight,
             {{WeightKind::inverse_distance, "inverse_distance"}, {WeightKind::constant, "constant"},
              {WeightKind::gaussian, "gaussian"}},
             "influence function w: delta/|xi|, 1, or exp(-|xi|^2/delta^2)"),
      num("peridynamics", "min_family_fraction", &p.min_family_fraction, 0, 1, false, "-",
          "a bond carries no force once the intact share of its bond-associated family (by "
          "volume) falls below this"),
      num("peridynamics", "min_shape_rcond", &p.min_shape_rcond, 0, 1, false, "-",
          "a bond carries no force when lambda_min/lambda_max of its shape tensor K_xi falls "
          "below this"),
      num("loading", "lambda_bulk", &c.loading.lambda_bulk, 1.0, 10.0, false, "-",
          "grip stretch; the far field reaches F = diag(~1, lambda_bulk)"),
      KeySpec{"loading", "blocks", &c.loading.blocks, 1.0, 10.0, false, {}, "-, cycles",
              "fatigue: block loading as [lambda_bulk, cycles] pairs, run in order; [] = constant "
              "loading at lambda_bulk (which, with blocks, is the first block's load)",
              0.0, 1e300, true},
      inum("loading", "repeat", &c.loading.repeat, 1, 100000000,
           "fatigue: the blocks are run this many times in a row"),
      inum("loading", "ramp_iterations", &c.loading.ramp_iterations, 0, 10000000,
           "first solve: 0 starts from the affine pure-shear field at lambda_bulk; n > 0 starts "
           "from the reference state and raises the grips linearly over n iterations (a "
           "relaxation only: under auto that solve is made by adr)"),
      choice("solver", "method", &s.method,
             {{SolverMethod::automatic, "auto"}, {SolverMethod::adr, "adr"},
              {SolverMethod::damped_explicit, "damped_explicit"}, {SolverMethod::newton, "newton"},
              {SolverMethod::chord, "chord"}},
             "quasi-static solver: auto is chord or adr, whichever a cost model of a fatigue "
             "re-solve finds cheaper, chord only when its band factor fits solver.memory_fraction of "
             "the machine's memory (docs/scaling.md: chord up to 600 x 120, adr on larger grids); "
             "adr: adaptive dynamic relaxation; damped_explicit: the paper's damped "
             "explicit dynamics (Eq. 6); newton: Newton's method with the assembled tangent and a "
             "sparse LU (a reference for tight tolerances); chord: one band LU factorisation of "
             "that tangent kept over many solves, its steps accelerated by Anderson mixing "
             "(docs/performance.md: when each pays)"),
      num("solver", "chord_max_mb", &s.chord_max_mb, 0, 1e7, false, "MB",
          "auto: a cap on chord's band factor (single-precision factors, the double-precision rows "
          "being eliminated and the separator's Schur blocks: 16 MB on the paper's grid, 114 MB at "
          "300 x 60, growing as nx * ny^2); 0: no cap beyond solver.memory_fraction"),
      num("solver", "memory_fraction", &s.memory_fraction, 0, 0.8, true, "-",
          "auto: chord only when the model and its band factor together fit in this share of the "
          "machine's physical memory"),
      inum("solver", "chord_patch_hops", &s.chord_patch_hops, 0, 8,
           "chord: the points within this many family hops of the bonds broken since the kept "
           "factor was made are solved with their current tangent in every iteration (a two-level "
           "preconditioner, docs/scaling.md); used where a chord iteration costs more than 2.5 ms "
           "(the paper's 150 x 30 and finer); 0: off"),
      inum("solver", "chord_local_steps", &s.chord_local_steps, 0, 8,
           "chord with the tip patch: before a re-solve's first iteration the patch is relaxed "
           "this many times on its own with the rest of the sheet held (the patch's tangent, then "
           "the forces of the patch and one hop around it), each step kept only if it lowers "
           "the residual (docs/scaling.md); 0: off"),
      num("solver", "tolerance", &s.tolerance, 0, 1, true, "-",
          "stop when |net force on free points| <= tolerance * |grip reaction|"),
      inum("solver", "max_iterations", &s.max_iterations, 1, 100000000,
           "iteration cap per solve (reaching it is an error); newton: at most min(this, 100) Newton steps; chord: min(this, 500)"),
      num("solver", "damping_factor", &s.damping_factor, 0, 100, true, "-",
          "damped_explicit: c = damping_factor * mu / dx^2 with the unit time step"),
      num("solver", "density_safety", &s.density_safety, 0.01, 1000, false, "-",
          "multiplies the Gershgorin fictitious density bound (larger = more stable, slower: "
          "iterations scale as its square root; 0.5 is stable on the paper's scenes, 0.2 is "
          "not; a divergence is detected, and every solve restarts from its last equilibrium "
          "with twice the density, up to 3 times)"),
      num("solver", "divergence_factor", &s.divergence_factor, 10, 1e12, false, "-",
          "a residual this many times above its best value is a divergence"),
      inum("solver", "stall_iterations", &s.stall_iterations, 10, 100000000,
           "a solve whose best residual has not dropped by 1 % in this many iterations (1000 at "
           "most in a failing step's solves: continuation cuts, re-solves after a tear) has "
           "stalled (a neutral oscillation of a step at the stability limit) and is treated as "
           "a divergence; so has one whose residual, above twice its best, repeats every two "
           "iterations within 0.01 % for 200 iterations in a row (or this many, if fewer)"),
      inum("solver", "continuation_steps", &s.continuation_steps, 0, 1000,
           "fatigue: when a re-solve fails even after the density restarts, with no bond to blame "
           "and none torn yet in the step, fade the step's broken bonds out in this many cuts from "
           "the last equilibrium (each cut solved, a failing cut halved); the end state is the same, "
           "only the path differs; 0: off"),
      inum("solver", "chord_after", &s.chord_after, 0, 100000000,
           "fatigue and ramp: in a failing step's re-solves (continuation cuts, re-solves after a tear), "
           "which run adr from the last equilibrium where auto plans chord, chord takes over with a "
           "fresh factorisation once adr has taken this many iterations (if chord fails, adr starts "
           "again from there), where a factorisation costs less than a hard step by adr (below 450 x 90 on the "
           "paper's sheet); 0: adr to the end"),
      num("solver", "continuation_min_cut", &s.continuation_min_cut, 1e-6, 1, false, "-",
          "fatigue: a failing cut is halved while it stays at or above this fraction of the first "
          "cut (1/64: six halvings); then the continuation has found no equilibrium, and the bond "
          "to blame tears (fatigue.break_inverted)"),
      flag("output", "vtu", &o.vtu, "write VTU snapshots and a .pvd collection"),
      inum("output", "every", &o.every, 1, 1000000, "a VTU every k fatigue steps"),
      flag("output", "stress", &o.stress,
           "include first_pk_stress and strain_energy_density point arrays"),
      inum("output", "checkpoint_every", &o.checkpoint_every, 0, 1000000,
           "fatigue runs: write DIR/checkpoint.bin every k steps (0: only at the end); "
           "`run --resume` continues from it"),
      inum("calibration", "bonds_per_iteration", &cal.bonds_per_iteration, 1, 50,
           "crack-tip study: intact bonds of largest stretch broken per iteration"),
      num("calibration", "target_advance", &cal.target_advance, 0, 10, true, "m",
          "crack-tip study: stop once the tip has advanced this far"),
      inum("calibration", "max_iterations", &cal.max_iterations, 1, 1000000,
           "crack-tip study: breaking iterations per load before giving up (an error)"),
      num("calibration", "threshold_load", &cal.threshold_load, 0, 10, false, "-",
          "threshold row of Table 1; 0 = the stretch where H W(lambda) = fatigue_threshold "
          "(1.395 for the paper's sheet); the printed 1.495 is an option"),
      KeySpec{"calibration", "loads", &cal.loads, 1.0, 10.0, false, {}, "-",
              "lambda_bulk of the other rows of Table 1"},
      num("calibration", "fatigue_threshold", &cal.fatigue_threshold, 0, 1e6, true, "J/m^2",
          "G_th of Eq. 4"),
      num("calibration", "rate_slope", &cal.rate_slope, 0, 1, true, "mm/cycle per J/m^2",
          "experimental da/dN = rate_slope (G - G_th) (Eq. 4 corrected: 1.99e-4, docs/paper-errata.md)"),
      KeySpec{"calibration", "experiment", &cal.experiment, 1.0, 10.0, true, {}, "-, mm/cycle",
              "calibrate-fatigue: measured crack growth rates as [lambda_bulk, da/dN] pairs; [] = "
              "Eq. 4 (rate_slope, fatigue_threshold) at calibration.loads",
              0.0, 1e6, true},
      KeySpec{"calibration", "fit_loads", &cal.fit_loads, 1.0, 10.0, true, {}, "-",
              "calibrate-fatigue: the loads (at least two, each with data) whose simulated da/dN is "
              "fitted to the experiment by A and B; every other load with data is predicted"},
      num("calibration", "fit_extension", &cal.fit_extension, 0, 10, true, "m",
          "calibrate-fatigue: each fatigue run of the fit grows the crack this far; its da/dN is "
          "the slope over da >= fatigue.fit_from"),
      flag("calibration", "fit_eps_inf", &cal.fit_eps_inf,
           "calibrate-fatigue and calibrate-all fit eps_inf with A and B (a search over eps_inf in [0, 2 x the "
           "scene's or the crack-tip study's], each with its own fit of A and B) and report it beside the law at "
           "the static eps_inf; needs at least three calibration.fit_loads"),
      num("calibration", "fit_tolerance", &cal.fit_tolerance, 1e-6, 0.1, false, "-",
          "calibrate-fatigue: the fit stops once B moves by less than this share of B (or half its "
          "spread); the floor of the match at the fit loads (beside 3 x the rates' roughness)"),
      num("calibration", "max_B_spread", &cal.max_B_spread, 0, 1, true, "-",
          "calibrate-fatigue: where B's spread from one run per evaluation exceeds this share of B, every "
          "evaluation runs the three notch shifts and the fit uses their mean log rate (three times the runs)"),
      flag("fatigue", "enabled", &fa.enabled,
           "`run` performs the fatigue loop of Sec. 5.3 (otherwise one equilibrium solve)"),
      num("fatigue", "A", &fa.A, 0, 1e6, true, "(J/m^3)^-B per cycle",
          "Eq. 14 rate coefficient (the paper's 1.74e-3 per kJ/m^3 is 1.74e-6 here for B = 1); "
          "`pdfatigue calibrate-A` computes it by Eq. 15"),
      num("fatigue", "B", &fa.B, 0, 10, true, "-", "Eq. 14 exponent"),
      KeySpec{"fatigue", "rate_spread", &fa.rate_spread, 1.0, 10.0, false, {}, "-, -",
              "the law's uncertainty as [lambda_bulk, spread] pairs, the spread one standard deviation "
              "of log da/dN (calibrate-fatigue writes them); a life then has a spread, interpolated "
              "in lambda_bulk, growing beyond the listed loads, the largest over the blocks; [] = none",
              0.0, 10.0, false},
      num("fatigue", "eps_inf", &fa.eps_inf, 0, 1e9, false, "J/m^3",
          "fatigue limit: bonds at eps <= eps_inf never lose life (`pdfatigue calibrate` "
          "writes ours)"),
      num("fatigue", "D0", &fa.D0, 0, 1, true, "-",
          "phase II: a bond pair loses life when an end point or a member of an end point's "
          "family has damage >= D0"),
      inum("fatigue", "bonds_per_step", &fa.bonds_per_step, 1, 50,
           "each step jumps by the k-th smallest remaining life (Eq. 18), breaking at least k pairs"),
      num("fatigue", "target_crack_extension", &fa.target_crack_extension, 0, 10, true, "m",
          "stop once the crack has grown this far beyond the notch tip"),
      num("fatigue", "max_cycles", &fa.max_cycles, 0, 1e300, true, "cycles",
          "stop (run-out) once N exceeds this"),
      inum("fatigue", "max_steps", &fa.max_steps, 1, 100000000,
           "fatigue steps after which the run stops (stop_reason max_steps, exit 0; --resume with a larger value goes on)"),
      num("fatigue", "fit_from", &fa.fit_from, 0, 10, false, "m",
          "da/dN is the least-squares slope of da against N over da >= fit_from"),
      flag("fatigue", "break_inverted", &fa.break_inverted,
           "when a re-solve finds no equilibrium, even by continuation, the bond to blame tears: the "
           "one whose F has det F <= 0 (a thin ligament turned inside out), else the most stretched "
           "phase-II bond (the ligament cannot carry the load); the step is solved again (at most 512 "
           "per step, counted as torn); false: the run stops with the solver's error"),
      inum("fatigue", "hinge_links", &fa.hinge_links, 0, 2,
           "a region that hangs on at most this many force-carrying bond pairs (a hinge) is cut free "
           "like a fragment, and grips joined through no more than this many pairs are separated "
           "(those pairs break, counted as fragment); 0 = only material joined to neither grip"),
      choice("fatigue", "stop", &fa.stop, {{FatigueStop::target, "target"}, {FatigueStop::separation, "separation"}},
             "target: stop at target_crack_extension; separation: run the whole life, until the sheet "
             "separates or breaks by fast fracture (target_crack_extension is then no stop)"),
      num("fatigue", "eps_c", &fa.eps_c, 0, 1e12, false, "J/m^3",
          "fast fracture: after every equilibrium, the bond pairs at a bond energy >= eps_c break at the "
          "same N, the most stretched calibration.bonds_per_iteration at a time with a re-solve between "
          "(an avalanche); 0 = off, or from material.fracture_energy. Must exceed eps_inf"),
  };
}

}  // namespace pdf
