// Quasi-static equilibrium under held grips, by pseudo-dynamic relaxation with a unit time
// step and a fictitious density.
//
// Both methods integrate  rho_i v' = f_i - c_i v,  u' = v  by the central difference
//   v^{n+1/2} = ((2 - c) v^{n-1/2} + 2 f^n / rho) / (2 + c),   u^{n+1} = u^n + v^{n+1/2}
// on free points only (grip points stay at their held displacement).
//   - adr: adaptive dynamic relaxation (Kilic and Madenci 2010): c^n = 2 sqrt(u K u / u u)
//     from the diagonal local stiffness -(f^n - f^{n-1}) / (rho v^{n-1/2}).
//   - damped_explicit: the paper's Eq. 6 with a fixed damping c = damping_factor * mu / dx^2,
//     i.e. c_i = that / rho_i in the update above.
// A third method, newton, is not a relaxation: Newton's method with the assembled tangent
// (tangent.hpp) and a sparse LU, each step halved until the residual drops; same convergence
// test, no fictitious density, no ramp (src/solve/solver_tangent.cpp).
// A fourth, chord, keeps one band LU factorisation (band_lu.hpp) of that tangent over many solves (in
// the SolverState) and iterates u <- u + K0^-1 f(u) with Anderson mixing over the last 5
// iterates (on a kept K0, from the solves before too), halving steps that more than double
// the residual; where a chord iteration costs 2.5 ms or more (150 x 30 and up) the points near
// the bonds broken since K0 are solved with their current tangent in every iteration (the tip
// patch, src/solve/chord_patch.hpp, relaxed on its own before the first iteration:
// solver.chord_local_steps); K0 is refactorised for the next solve when a solve needs more than 8
// iterations on it and more than a quarter of a factorisation's cost in iterations, or when its
// solves' iterations beyond the fewest any of them took (with the tip patch: beyond the mean of
// the first 8) add up to what a factorisation costs (chord_refactor_iterations), and within a
// solve that stops converging (at most 3 times; under auto, where a factorisation costs more
// than 10 adr re-solves, not at all: adr takes the solve over and K0 stays) (solver_tangent.cpp, which
// also gives its fixed failure rules: divergence_factor and stall_iterations do not apply). Same
// convergence test, no ramp. A chord solve depends on the model's earlier solves through the
// kept factor, deterministically (the same history gives the same numbers on any number of
// threads); a checkpoint carries the state the factor was computed from (SolverState::save), and
// a resumed run rebuilds the same factor from it, so it repeats the uninterrupted run bit for bit.
// Fictitious density (stability of the unit step, Gershgorin bound on the tangent of the
// kernel): rho_i = safety * 1/4 * sum_j |K_ij| <= safety * 1/2 * sum_b V_j (C_b S_b + C_rev S_rev)
// with S_b = |a_b| sum_m |K_b^-1 g_m| (model.hpp) and C_b the largest column norm of the
// material tangent dP/dF (closed form, material.hpp) at the bond's F at the start of the solve.
// The bound is conservative: the default safety 0.5 (config.hpp) halves it, measured stable on
// the paper's scenes (perf/stress.sh); a divergence restarts with twice the density.
//
// Convergence: |net force on free points| <= tolerance * max(|grip reaction|, 1e-6 mu L), both
// as 2-norms of point forces f_i V_i (the floor lets an unloaded sheet converge). A solve whose state turns NaN/Inf, whose residual exceeds
// divergence_factor times its best value, whose best residual has not dropped 1 % in
// stall_iterations, whose material has no state, or which reaches max_iterations throws SolverError; the model is then left as it was at the failure (callers
// restore their last equilibrium). Call from outside any parallel region.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pdfatigue/model/model.hpp"

namespace pdf {

struct SolveResult {
  int iterations = 0;
  double residual = 0.0;         // relative: |f_free| / |reaction|
  double reaction_force = 0.0;   // y force the top grip exerts on the sheet [N per m thickness]
  double wall_s = 0.0;
  double kernel_s = 0.0;         // time spent in compute_forces
  std::size_t bond_steps = 0;    // bonds x force evaluations
  int cuts = 0;                  // solve_by_continuation: cuts solved (0 for a single solve)
  int factorizations = 0;        // newton, chord: LU factorisations of the stiffness
  std::size_t factor_bytes = 0;  // chord: the bytes its band LU holds (BandLU::bytes)
  int local_steps = 0;           // chord: the tip patch's steps on its own (solver.chord_local_steps)
  double energy = 0.0;           // the sheet's strain energy at the solution [J/m] (evaluated_strain_energy)
  SolverMethod method = SolverMethod::adr;  // the method used (solver.method = auto resolved)
};

// What the solves of one model keep between them: chord's factorised tangent K0, with the
// refactorisation rule's counts and the Anderson history (src/solve/solver_tangent.cpp), and the size
// chord's factor takes on this model (which auto decides by). Owned by the loop that solves a
// model (the fatigue loop, the crack-tip study, `run`); a fresh one solves from scratch, so a
// solve depends on the earlier ones only through the state it is given. Move-only; one solve
// at a time. save/load are its section of a checkpoint: what K0 was computed from (u, z and the
// intact flags at the factorisation; K0 is a function of these alone), so a resumed run rebuilds
// K0 to the bit instead of refactorising at the current state.
struct ChordFactor;
class SolverState {
 public:
  // `options`: the solver section the solves with this state take (recovery and continuation
  // read it here, not from the model).
  explicit SolverState(const SolverConfig& options);
  const SolverConfig& options() const { return opt_; }
  ~SolverState();
  SolverState(SolverState&&) noexcept;
  SolverState& operator=(SolverState&&) noexcept;
  SolverState(const SolverState&) = delete;
  SolverState& operator=(const SolverState&) = delete;

  // Appends the state (a flag, then the origin of a current factor). A factor made while bonds
  // fade (a continuation cut) is used only within its solve, so every current factor is saved.
  void save(std::string& out) const;
  // Reads what save() wrote and rebuilds the factor on `m` (restored to the saved model state
  // already; its intact bonds include the factor's). Throws std::runtime_error on bytes no run
  // writes (sizes, counts, non-finite values) and SolverError if the factor cannot be rebuilt.
  void load(const char*& p, const char* end, const Model& m);

  // What save() would store: whether a factor, and if so the solves made on it and the pairs of
  // its Anderson history.
  struct Carried {
    bool factor = false;
    std::int64_t solves = 0;
    std::size_t history = 0;
  };
  Carried carried() const;

  std::shared_ptr<ChordFactor> chord;             // chord's K0 (solver_tangent.cpp), or none
  // What auto resolves to on this model (auto_cost), once known; a checkpoint carries it.
  SolverMethod auto_choice = SolverMethod::automatic;

 private:
  SolverConfig opt_;
};

// auto's cost model (docs/scaling.md, "What auto picks"; its constants in one place:
// src/solve/cost_model.hpp): the modelled seconds of one fatigue re-solve by chord and by adr
// on 2 vCPUs, from operation counts (deterministic: no timing, no thread count), and whether
// chord's factor fits: model + factor <= solver.memory_fraction of this machine's memory, and
// factor <= solver.chord_max_mb when that is set.
//   chord: t_it (I_chord + sqrt(g F)), t_it = one force evaluation and one triangular solve,
//          F = a factorisation's cost in iterations, sqrt(g F) the factorisations' share under
//          the refactorisation rule;
//   adr:   I_adr t_force;
// I_chord and I_adr grow with log2 of the points. chord is chosen when it fits and costs at
// most kChordMargin of adr.
struct AutoCost {
  std::size_t factor_bytes = 0;  // chord's band factor (BandLU::bytes)
  double model_bytes = 0.0, memory_limit = 0.0;  // the model's, and what chord may bring it to
  double chord_s = 0.0, adr_s = 0.0;  // modelled seconds a re-solve
  bool fits = false;                  // chord's factor is within the memory limits
  SolverMethod choice = SolverMethod::adr;  // chord when it fits and is cheaper, else adr
};
// On a built model (exact band and bond counts), and on a scene before it is built (the grid's
// band and the estimated bonds; what check_memory plans with).
AutoCost auto_cost(const Model& m, const SolverConfig& opt);
AutoCost auto_cost(const Config& c);

// The method a solve with `opt` uses: opt.method, or for auto the choice of auto_cost (kept in
// `st` on first use) when the solve has no ramp, else adr.
SolverMethod resolve_method(const Model& m, SolverState& st, const SolverConfig& opt, int ramp_iterations = 0);
// chord's band LU of m's stiffness: unknowns and both bandwidths, and the bytes it takes (both
// precisions), from the bond topology without assembling it (src/solve/solver_tangent.cpp).
struct BandShape {
  std::size_t n = 0, band = 0;
};
BandShape chord_band(const Model& m);
std::size_t chord_factor_bytes(const Model& m);
// The same estimated from the scene before anything is built: the grid's band (2 delta / dx
// columns of points across the short side), what auto would decide by. 0 when neither
// solver.method = chord nor auto picks chord.
double estimate_chord_bytes(const Config& c);
// Refuses (InputError naming the file and the keys to change) a scene whose model and solver
// would need more than 80 % of this machine's memory, before anything is allocated. Every
// command calls it right after loading the scene.
void check_memory(const Config& c);

// `ramp_iterations` > 0: the grips move linearly from their current stretch to `lambda` over
// that many iterations (convergence is tested only afterwards); 0: grips are set to `lambda`.
SolveResult solve_equilibrium(Model& m, SolverState& st, const SolverConfig& opt, double lambda,
                              int ramp_iterations = 0);
// The first solve of a scene at cfg.loading (affine start, or a ramp from rest), with the
// recovery of solve_with_recovery from that start; `restarts` (if given) returns its restarts.
SolveResult solve_initial(Model& m, SolverState& st, int* restarts = nullptr);

// solve_equilibrium from the state in m.u; on divergence, restores `u_eq` (the last
// equilibrium, or the initial guess; taken by value, so passing m.u is safe), and retries with twice the fictitious density, up to
// `max_restarts` times (8x by default); then throws SolverError saying so. newton and chord
// have no density to raise: their failure is rethrown at once (after restoring u_eq), except
// that under solver.method = auto a failed chord solve is redone by adr from u_eq (one restart,
// not counted against max_restarts; the next solve tries chord again). `auto_adr` makes auto
// mean adr for this solve (the continuation's cuts: at the loads where a step needs them, adr
// from the last equilibrium is the more robust of the two; perf/stress.sh at lambda 3.0), and
// caps solver.stall_iterations at 1,000 for it (a failing step's stall, solver_detail.hpp).
// `restarts` returns how many restarts the solve needed. With `tear_repeated`, two attempts in a
// row that stop at the same bond without a plane-stress state, the second with twice the first's
// fictitious density or by adr after auto's chord, end the restarts: the SolverError names it,
// for a caller that tears it (the fatigue loop with fatigue.break_inverted). Every
// SolverError it throws carries in `inverted` the last bond an attempt found so.
SolveResult solve_with_recovery(Model& m, SolverState& st, std::vector<Vec2> u_eq, double lambda, int ramp,
                                int& restarts, int max_restarts = 3, bool auto_adr = false,
                                bool tear_repeated = false);

// One-off solves with a fresh SolverState of m.cfg.solver (nothing kept from or for other solves).
SolveResult solve_equilibrium(Model& m, const SolverConfig& opt, double lambda, int ramp_iterations = 0);
SolveResult solve_initial(Model& m, int* restarts = nullptr);
SolveResult solve_with_recovery(Model& m, std::vector<Vec2> u_eq, double lambda, int ramp, int& restarts,
                                int max_restarts = 3, bool auto_adr = false);

// The fallback when the re-solve after breaking `bonds` fails even with more density: from
// `u_eq` (the equilibrium before they broke, taken by value) the bonds are revived and faded out
// over solver.continuation_steps equal cuts of their share s (1 -> 0), each cut solved by
// solve_with_recovery from the previous one (by adr when solver.method = auto); a cut that fails is halved, down to 1/64 of the
// first. The end state is the same sheet with the bonds broken; only the path to it differs
// (a quasi-static path instead of one relaxation across the whole change). Throws SolverError
// naming the share s at which no equilibrium was found, with the bonds left broken and the
// shapes refreshed. Each cut gets one density restart. `restarts` counts the density restarts
// of the converged cuts plus the failed cuts; the result's iterations are those of the
// converged cuts only.
SolveResult solve_by_continuation(Model& m, SolverState& st, std::vector<Vec2> u_eq, double lambda,
                                  const std::vector<std::uint32_t>& bonds, int& restarts);

// chord's refactorisation threshold (solver_tangent.cpp): what a factorisation of the kept
// factor costs, in iterations on m; NaN without a factor. For tests and traces.
double chord_refactor_iterations(const Model& m, const SolverState& st);

// Relative residual and reaction of the current state (evaluates forces once).
SolveResult evaluate_residual(Model& m);

// Tangent-based fictitious density per point (exposed for tests and the stability study).
std::vector<double> fictitious_density(Model& m, double safety);

}  // namespace pdf
