// Scene configuration: the plain, validated struct every other module reads, and the one
// schema (section, key, type, default, range, unit, meaning) that drives parsing, `--set`
// overrides, range checks, the resolved scene in summary.json and input/README.md.
//
// SI units throughout (m, Pa, J/m^3). Loading is single threaded; the result is immutable.
#pragma once

#include <array>
#include <functional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "pdfatigue/model/weight.hpp"

namespace pdf {

// automatic ("auto") is not a method of its own: each solve resolves it to chord or adr by a
// cost model and the machine's memory (auto_cost, solver.hpp).
enum class SolverMethod { adr, damped_explicit, newton, chord, automatic };
// adr and damped_explicit relax with a fictitious density (and may ramp the grips); newton and
// chord solve with the assembled tangent: no density to raise on a divergence, no ramp.
inline bool uses_tangent(SolverMethod k) { return k == SolverMethod::newton || k == SolverMethod::chord; }
const char* method_name(SolverMethod k);  // as in the scene: "adr", ..., "auto"

// A pre-notch as a straight segment (edge or interior, any angle): every bond whose segment
// crosses it starts broken. An end within dx/2 of the sheet's boundary or a hole's rim is an
// edge end.
struct NotchSegment {
  std::array<double, 2> start{}, end{};  // [m]
};
// A circular hole: no point inside, no bond across it. At least the horizon away from the left
// and right edges, other holes and notches (a notch may reach into it).
struct HoleSpec {
  std::array<double, 2> center{};  // [m]
  double radius = 0.0;             // [m]
};

struct GeometryConfig {
  double length = 0.050;        // sheet length along x [m]
  double height = 0.010;        // sheet height along y (between the grips) [m]
  int nx = 150;                 // points along x
  int ny = 30;                  // points along y
  double notch_length = 0.020;  // pre-notch from the left edge at mid-height [m]; 0 = none
  std::vector<NotchSegment> notches;  // [[geometry.notch]]: more pre-notches as segments
  std::vector<HoleSpec> holes;        // [[geometry.hole]]
};

struct MaterialConfig {
  double shear_modulus = 3060.0;   // mu [Pa]
  double bulk_modulus = 153000.0;  // K [Pa] (50 mu)
  double density = 1000.0;         // physical mass density [kg/m^3]
  double fracture_energy = 0.0;    // Gamma [J/m^2]: fast fracture where G >= Gamma; 0 = off
};

struct PeridynamicsConfig {
  double horizon_factor = 3.015;  // delta / dx
  WeightKind weight = WeightKind::inverse_distance;  // influence function w
  double min_family_fraction = 0.5;  // bond carries no force below this intact BAF fraction
  double min_shape_rcond = 1e-3;     // ... or when lambda_min/lambda_max of K_xi is below this
};

struct LoadingConfig {
  double lambda_bulk = 1.65;  // grip stretch (the first block's load when blocks are given)
  // Block loading: (lambda_bulk, cycles) pairs, run in order `repeat` times; empty: constant
  // loading at lambda_bulk (fatigue.hpp).
  std::vector<std::array<double, 2>> blocks;
  int repeat = 1;
  int ramp_iterations = 0;    // first solve: 0 = start from the affine field at lambda_bulk;
                              // n > 0 = start from the reference state, ramp grips over n steps
};

struct SolverConfig {
  SolverMethod method = SolverMethod::automatic;
  double tolerance = 1e-4;       // |net force on free points| <= tol * |grip reaction|
  int max_iterations = 200000;   // per solve
  double damping_factor = 0.18;  // damped_explicit: c = damping_factor * mu / dx^2 (dt = 1 s)
  double density_safety = 0.5;   // multiplies the Gershgorin fictitious density (solver.hpp)
  double divergence_factor = 1e4;  // residual above this x its best value -> diverged
  int stall_iterations = 5000;   // no 1 % gain on the best residual in this many -> stalled
  int continuation_steps = 8;    // fatigue re-solve fallback: fade the step's bonds out in k cuts (0: off)
  int chord_after = 100;         // a failing step's adr re-solve hands over to chord after this many iterations (0: never)
  double chord_max_mb = 0;       // auto: chord's band factor may take at most this (0: no cap but memory_fraction)
  double memory_fraction = 0.5;  // auto: chord only if model + factor fit in this share of physical memory
  int chord_patch_hops = 1;      // chord: the tip patch solved exactly, this many family hops wide (0: off)
  int chord_local_steps = 1;     // chord: the tip patch relaxed on its own this many times before a re-solve
  // chord: the patch is used where a chord iteration is modelled to cost at least this [s]
  // (solver_tangent.cpp). Not a scene key: the tests set 0 to use it on small sheets.
  double chord_patch_from_s = 0.0025;
  // auto: a chord solve that fails hands over to adr at once where a factorisation is modelled to
  // cost at least this [s]; negative: the cost of kHardAdrResolves adr re-solves
  // (solver_tangent.cpp). Not a scene key: the tests set 0 to reach it on small sheets.
  double hand_over_from_s = -1.0;
  double continuation_min_cut = 1.0 / 64.0;  // the smallest cut, as a fraction of the first
};

struct OutputConfig {
  bool vtu = true;     // write VTU/PVD
  int every = 1;       // a VTU every k fatigue steps (k = 1: every step)
  bool stress = true;  // first_pk_stress and strain_energy_density arrays
  int checkpoint_every = 25;  // fatigue: a checkpoint every k steps (0: only at the end)
};

struct CalibrationConfig {
  int bonds_per_iteration = 2;       // n intact bonds of largest stretch broken per iteration
  double target_advance = 0.005;     // stop once the tip has advanced this far [m]
  int max_iterations = 600;          // breaking iterations per load (reaching it is an error)
  double threshold_load = 0.0;       // 0: the stretch where G = fatigue_threshold (Eq. 2-3)
  std::vector<double> loads = {1.55, 1.60, 1.65};  // loads above the threshold
  double fatigue_threshold = 7.03;   // G_th [J/m^2] (Eq. 4)
  double rate_slope = 1.99e-4;       // da/dN = rate_slope (G - G_th) [mm/cycle per J/m^2]
                                     // (Eq. 4 corrected, docs/paper-errata.md)
  // The fatigue-law fit (calibrate-fatigue, fatigue_fit.hpp).
  std::vector<std::array<double, 2>> experiment;  // (lambda_bulk, da/dN [mm/cycle]) pairs;
                                                  // empty: Eq. 4 at `loads`
  std::vector<double> fit_loads = {1.55, 1.65};   // loads A and B are fitted at; others predicted
  double fit_extension = 0.006;      // each fit run grows the crack this far [m]
  bool fit_eps_inf = false;          // eps_inf fitted with A and B (at least three fit loads)
  double fit_tolerance = 5e-3;       // the fit stops once B is bracketed within, or the rates
                                     // matched within, this share
  double max_B_spread = 0.10;        // above this share of B, the fit averages over the notch shifts
};

// What ends a fatigue run besides failure, arrest, max_cycles and the end of a block history:
// target = fatigue.target_crack_extension reached; separation = only the end of the life
// (separation or fast fracture; target_crack_extension is then not a stop).
enum class FatigueStop { target, separation };

struct FatigueConfig {
  bool enabled = false;               // `run` does the fatigue loop (else one equilibrium)
  double A = 1.74e-6;                 // Eq. 14 [(J/m^3)^-B per cycle]; the paper's 1.74e-3
                                      // per kJ/m^3 with B = 1
  double B = 1.0;                     // Eq. 14 exponent
  double eps_inf = 7540.0;            // fatigue limit [J/m^3] (Table 1's threshold row)
  double D0 = 0.39;                   // phase II where an end point or a family member has D >= D0
  int bonds_per_step = 2;             // k: the cycle jump is the k-th smallest remaining life
  double target_crack_extension = 0.015;  // stop at this da [m]
  double max_cycles = 1e9;            // stop (run-out) beyond this many cycles
  int max_steps = 100000;             // fatigue steps before the run stops ("max_steps")
  double fit_from = 0.002;            // da/dN is fitted over da >= fit_from [m]
  bool break_inverted = true;         // a bond no equilibrium keeps in a plane-stress state breaks
  int hinge_links = 2;                // a region joined to the rest by at most this many links is cut free (separation.hpp)
  FatigueStop stop = FatigueStop::target;
  double eps_c = 0.0;                 // fast fracture: bonds at eps >= eps_c break at once [J/m^3]; 0 = off
  // The law's uncertainty, as calibrate-fatigue writes it: (lambda_bulk, one standard deviation
  // of log da/dN) at the loads it fitted and predicted; [] = unknown (fatigue.hpp, life_log_spread).
  std::vector<std::array<double, 2>> rate_spread;
};

struct Config {
  GeometryConfig geometry;
  MaterialConfig material;
  PeridynamicsConfig peridynamics;
  LoadingConfig loading;
  SolverConfig solver;
  OutputConfig output;
  CalibrationConfig calibration;
  FatigueConfig fatigue;
  std::string source = "<defaults>";  // file the scene came from

  double dx() const { return geometry.length / geometry.nx; }
  double delta() const { return peridynamics.horizon_factor * dx(); }
  // The notch and crack line: the grid line between rows nearest mid-height, y = (ny/2) dx
  // (integer division), so no point lies on it; = height/2 for even ny.
  double crack_line_y() const { return dx() * (geometry.ny / 2); }
  // Every pre-notch as a segment: geometry.notch_length's (from outside the left edge, x = -delta,
  // to notch_length on the crack line) first, then geometry.notch in order.
  std::vector<NotchSegment> notch_segments() const;
  // The end of a notch segment lies on the sheet's boundary or a hole's rim (within dx/2): an
  // edge end.
  bool on_boundary(const std::array<double, 2>& p) const;
};

// An enum key of the schema: its value as an index into KeySpec::choices.
struct EnumRef {
  std::function<int()> get;
  std::function<void(int)> set;
};

// One schema entry. `target` points into a Config instance.
struct KeySpec {
  std::string section, name;
  std::variant<double*, int*, bool*, EnumRef, std::vector<double>*,
               std::vector<std::array<double, 2>>*, std::vector<NotchSegment>*, std::vector<HoleSpec>*> target;
  double lo = 0, hi = 0;           // accepted closed range for numbers (a pair's first entry)
  bool lo_open = false;            // lo excluded (e.g. > 0)
  std::vector<std::string> choices;  // accepted names of an enum key
  std::string unit, doc;
  double lo2 = 0, hi2 = 0;         // pairs: the second entry's range
  bool lo2_open = false;
  std::string full() const { return section + "." + name; }
};

std::vector<KeySpec> schema(Config& c);

// Reads a TOML scene, applies `overrides` ("section.key=value", value in TOML syntax; a bare
// word is taken as a string), validates every key, and derives enums. Throws InputError with
// one message naming the file (or --set), the key, the value and the accepted range.
// A file that sets no key (empty, only comments, or only empty sections) is refused: a truncated
// scene must not run the defaults. load_scene_from_string accepts "" (the defaults), for tests.
Config load_scene(const std::string& path, const std::vector<std::string>& overrides = {});
Config load_scene_from_string(const std::string& text, const std::string& source_name,
                              const std::vector<std::string>& overrides = {});

// Every key with its resolved value, grouped by section, same names as the file.
nlohmann::json scene_json(const Config& c);

// The resolved scene as a TOML file that load_scene reads back to the same Config (every key,
// doubles in their shortest exact form), preceded by `header` (comment lines).
std::string scene_toml(const Config& c, const std::string& header);

// Markdown table of all keys (for input/README.md).
std::string schema_markdown();


}  // namespace pdf
