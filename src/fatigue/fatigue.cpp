// The fatigue loop (fatigue.hpp): one life step by step, in FatigueLoop; what its records give
// (rates, summary.json's results, A by Eq. 15) is fatigue_results.cpp.
#include "pdfatigue/fatigue/fatigue.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <fmt/format.h>

#include "pdfatigue/fatigue/crack_paths.hpp"
#include "pdfatigue/fatigue/separation.hpp"
#include "pdfatigue/model/kernel.hpp"
#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/model/material.hpp"
#include "pdfatigue/io/output.hpp"
#include "pdfatigue/solve/solver.hpp"
#include "fatigue/run_files.hpp"

namespace pdf {

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace

namespace {
// At most this many bonds per step torn for want of an equilibrium (fatigue.break_inverted).
constexpr int kMaxTornPerStep = 512;
// An avalanche at or above eps_c longer than this many horizons is fast fracture, not a pop-in.
constexpr double kFastFractureHorizons = 2.0;
// G is the secant of the energy over at least this many horizons of growth (a crack advances by
// lattice periods of uneven release; over 4 delta, 12 periods, G varies by +-2 % on the main job).
constexpr double kGWindowHorizons = 4.0;

// One fatigue run (run_fatigue): the order of work of the life; the files behind RunFiles, the
// end-of-life events in separation.hpp and FatigueState. Not reusable.
class FatigueLoop {
 public:
  FatigueLoop(Model& m, const FatigueOutput& out)
      : m_(m), out_(out), fc_(m.cfg.fatigue), lambda_(m.cfg.loading.lambda_bulk), st_(m), cracks_(m),
        solver_(m.cfg.solver), files_(m, out.dir) {}

  FatigueRun run() {
    run_.solver_method = method_name(resolve_method(m_, solver_, solver_.options()));
    try {
      if (out_.resume) files_.resume(parts());
      else start();
      lambda_ = st_.load();
      u_eq_ = m_.u;
      if (out_.resume) {
        resumed();
        refuse_finished();
        files_.restore_files();
      }
      int last_snapshot = run_.records.back().step;
      if (run_.stop == StopReason::none) run_.stop = finished(run_.records.back());
      for (int step = run_.records.back().step + 1; run_.stop == StopReason::none; ++step) {
        advance(step);
        const FatigueRecord& r = run_.records.back();
        if (r.step != step) break;  // arrested: nothing recorded
        if (run_.stop == StopReason::none) run_.stop = finished(r);
        if (step % m_.cfg.output.every == 0 || run_.stop != StopReason::none) {
          files_.snapshot(r, m_, st_, lambda_);
          last_snapshot = step;
        }
        const int ce = m_.cfg.output.checkpoint_every;
        if (ce > 0 && step % ce == 0 && run_.stop == StopReason::none) files_.checkpoint(parts());
        if (out_.after_step) out_.after_step(r);
        if (out_.interrupt && *out_.interrupt && run_.stop == StopReason::none) run_.stop = StopReason::interrupted;
      }
      if (last_snapshot != run_.records.back().step) files_.snapshot(run_.records.back(), m_, st_, lambda_);
      files_.checkpoint(parts());
    } catch (const SolverError& e) {
      // The records so far stand (the last checkpoint too); the caller writes the summary.
      if (run_.records.empty()) throw;
      run_.stop = StopReason::solver_failed;
      run_.failure = e.what();
    }
    run_.wall_s = files_.wall_offset() + since(t0_);
    if (is_failure(run_.stop)) run_.cycles_to_failure = run_.records.back().cycles;
    return std::move(run_);
  }

 private:
  RunParts parts() { return {m_, st_, run_, cracks_, solver_}; }

  // After a resume: a life that ended stays ended (the checkpoint carries its stop reason); any
  // other stop is decided again by the stopping keys, which may have changed. The records at
  // the present load start where the last block change was.
  void resumed() {
    if (!is_failure(run_.stop)) run_.stop = StopReason::none;
    const auto& rec = run_.records;
    std::size_t k = rec.size();
    while (k > 0 && !(rec[k - 1].block_end && rec[k - 1].lambda_bulk != lambda_)) --k;
    load_from_ = k == 0 ? 0 : k - 1;
  }

  // A resumed run that its stopping keys (or its ended life) stop before any step: refused, the
  // folder as it is; unless it was stopped before its summary.json, when it ends here as it would have.
  void refuse_finished() {
    const FatigueRecord& r = run_.records.back();
    const StopReason again = is_failure(run_.stop) ? run_.stop : finished(r);
    if (again == StopReason::none) return;
    if (std::filesystem::exists(out_.dir / "summary.json")) throw InputError(RunFiles::finished_message(out_.dir, r, again, fc_));
    run_.stop = again;
  }

  // The first solve, recorded as step 0; fast fracture on the first loading ends the life at N = 0.
  void start() {
    FatigueRecord r0;
    // Material the pre-notches cut free from both grips leaves the solve before the first one.
    if (!links(r0))
      throw InputError(fmt::format("{}: the pre-notches cut the sheet in two (no force-carrying bond joins the grips); "
                                   "change geometry.notch_length or [[geometry.notch]]", m_.cfg.source));
    const SolveResult s = solve_initial(m_, solver_, &r0.restarts);
    r0.solver_iterations = run_.initial_solver_iterations = s.iterations;
    r0.residual = s.residual;
    r0.reaction = s.reaction_force;
    energy_ = s.energy;
    add_cost(s);
    r0.lambda_bulk = lambda_;
    u_eq_ = m_.u;
    if (avalanche(0, r0)) run_.stop = StopReason::fast_fracture;
    r0.da = cracks_.extension();
    measure(r0);
    record(r0);
    files_.snapshot(r0, m_, st_, lambda_);
  }

  // One step of the life (fatigue.hpp): break by Eq. 18, take out what is cut free, re-solve,
  // break what is at or above eps_c, record. Sets run_.stop when the life or the run ends here.
  void advance(int step) {
    FatigueRecord r;
    energy_ = NAN;
    if (!st_.advance(m_, r)) {
      run_.stop = StopReason::arrested;
      return;
    }
    // The next block's load; the last block's own when the history has ended.
    const double next_load = st_.history_done() ? lambda_ : st_.load();
    if (r.block_end && next_load != lambda_) {
      change_load(next_load);
    } else if (r.block_end && r.bonds_broken == 0) {
      // Nothing changed (same load, no bond broken): the last equilibrium stands.
      const FatigueRecord& last = run_.records.back();
      r.residual = last.residual;
      r.energy = last.energy;
      r.reaction = last.reaction;
      cracks_.add(m_, {});
      r.da = cracks_.extension();
      record(r);
      return;
    }
    if (!links(r) || !resolve(step, r)) {
      separate(r);
      return;
    }
    cracks_.add(m_, st_.last_broken());
    if (avalanche(step, r)) run_.stop = StopReason::fast_fracture;
    r.da = cracks_.extension();
    measure(r);
    record(r);
  }

  // A block change: the last equilibrium scaled as the grips are, (lambda' - 1) / (lambda - 1)
  // (exact for a linear sheet; the grips land on their new place), the start of the re-solve.
  void change_load(double next) {
    const double scale = (next - 1.0) / (lambda_ - 1.0);
    for (std::size_t i = 0; i < m_.points(); ++i) u_eq_[i] = lambda_ > 1.0 ? Vec2(scale * u_eq_[i]) : Vec2(Vec2::Zero());
    apply_grips(m_, next, false);
    for (std::size_t i = 0; i < m_.points(); ++i)
      if (m_.is_free(i)) m_.u[i] = u_eq_[i];
    u_eq_ = m_.u;
    lambda_ = next;
    load_from_ = run_.records.size();  // this step's record is the first at the new load
  }

  // After bonds broke: the material cut free from both grips, or hanging on a hinge, becomes
  // fragments (separation.hpp), repeated while cutting them frees more. False when the grips are
  // no longer joined, or joined by a hinge only (whose links then break).
  bool links(FatigueRecord& r) {
    for (;;) {
      refresh_shapes(m_);
      const GripLinks g = grip_check_(m_);
      if (!g.joined) return false;
      if (!g.severing.empty()) {
        cut(r, g.severing);
        refresh_shapes(m_);
        return false;
      }
      if (g.cut_free.empty()) return true;
      cut(r, make_fragments(m_, g.cut_free));
      solver_.chord.reset();  // the unknowns changed: chord factorises afresh
      u_eq_ = m_.u;
    }
  }

  // Pairs broken to take material out of the solve (fragments, hinges): counted as fragment.
  void cut(FatigueRecord& r, const std::vector<std::uint32_t>& pairs) {
    energy_ = NAN;
    st_.cut(m_, pairs);
    r.bonds_broken_fragment += static_cast<int>(pairs.size());
    r.bonds_broken += static_cast<int>(pairs.size());
  }

  // The re-solve from the last equilibrium, by continuation if it fails (solver.hpp). When no
  // equilibrium is found, the bond to blame breaks (torn, fatigue.break_inverted) and the step
  // is solved again. False when the torn bonds separated the sheet.
  bool resolve(int step, FatigueRecord& r) {
    for (;;) {
      try {
        const SolveResult s = resolve_once(step, r);
        u_eq_ = m_.u;
        energy_ = s.energy;
        r.solver_iterations += s.iterations;
        r.residual = s.residual;
        r.reaction = s.reaction_force;
        add_cost(s);
        return true;
      } catch (const SolverError& e) {
        // A bond no equilibrium keeps in a plane-stress state (a ligament torn open) breaks, or,
        // with none to blame, the most stretched phase-II bond (the ligament cannot carry the
        // load); then the step is solved again from the last equilibrium.
        m_.u = u_eq_;
        for (auto& v : m_.v) v.setZero();
        energy_ = NAN;
        if (!fc_.break_inverted || r.bonds_broken_inverted >= kMaxTornPerStep) throw failed(step, r, e);
        if (!st_.break_inverted(m_, e.blamed()) && !st_.tear_most_stretched(m_)) throw failed(step, r, e);
        ++r.bonds_broken_inverted;
        ++r.bonds_broken;
        if (!links(r)) return false;
      }
    }
  }

  SolveResult resolve_once(int step, FatigueRecord& r) {
    // Once a bond has torn in this step, the ligament is known to be failing: the solves that
    // follow go straight to adr from the last equilibrium, without density restarts, and one that
    // fails tears the next bond (resolve) without a continuation.
    const bool tearing = fc_.break_inverted && r.bonds_broken_inverted > 0;
    try {
      if (step == out_.fail_resolve_at_step)
        throw SolverError("re-solve skipped (test hook fail_resolve_at_step)", SolverError::kNoBond,
                          out_.fail_resolve_names_bond && !tearing ? 0 : SolverError::kNoBond);
      return solve_with_recovery(m_, solver_, u_eq_, lambda_, 0, r.restarts, tearing ? 0 : 3, tearing,
                                 fc_.break_inverted);
    } catch (const SolverError& e) {
      // A bond an attempt found without a plane-stress state tears at once (resolve): a
      // continuation would only find the same ligament inside out, at many solves' cost.
      const bool blamed = fc_.break_inverted && e.blamed() != SolverError::kNoBond;
      if (solver_.options().continuation_steps <= 0 || tearing || blamed) throw;
      int more = 0;
      SolveResult s;
      try {
        s = solve_by_continuation(m_, solver_, u_eq_, lambda_, st_.last_broken(), more);
      } catch (const SolverError& c) {
        throw SolverError(fmt::format("{}; then: {}", e.what(), c.what()), c.bond != SolverError::kNoBond ? c.bond : e.bond,
                          c.blamed() != SolverError::kNoBond ? c.blamed() : e.blamed());
      }
      r.restarts += more;
      r.continuation_cuts += s.cuts;
      return s;
    }
  }

  // The solver's failure in plain words first: what, where, at which step.
  SolverError failed(int step, const FatigueRecord& r, const SolverError& e) const {
    Vec2 at = Vec2::Zero();
    const auto& b = st_.last_broken();
    for (const std::uint32_t k : b) at += 0.5 * (m_.cloud.X[m_.bonds.nbr[k]] + m_.cloud.X[m_.bonds.nbr[m_.bonds.rev[k]]]);
    if (!b.empty()) at /= static_cast<double>(b.size());
    return SolverError(fmt::format("fatigue step {} (N = {:.1f}): no equilibrium after breaking {} bond pairs near "
                                   "x = {:.2f} mm, y = {:.2f} mm ({} torn); the run's records up to step {} are in "
                                   "summary.json\n  solver: {}",
                                   step, r.cycles, r.bonds_broken, 1e3 * at.x(), 1e3 * at.y(), r.bonds_broken_inverted,
                                   step - 1, e.what()),
                       e.bond);
  }

  // The sheet is in two pieces: the pieces each hang from their grip; one bounded relaxation
  // shows them apart (the last equilibrium stays if it does not converge). The life ends here.
  void separate(FatigueRecord& r) {
    if (const GripLinks g = grip_links(m_); !g.cut_free.empty()) cut(r, make_fragments(m_, g.cut_free));
    // From each piece moved with its grip (separation.hpp), not from the last equilibrium.
    const std::vector<Vec2> start = pieces_with_grips(m_);
    m_.u = start;
    SolverConfig o = solver_.options();
    o.max_iterations = 5000;
    o.continuation_steps = 0;
    SolverState fresh(o);
    int restarts = 0;
    try {
      const SolveResult s = solve_with_recovery(m_, fresh, start, lambda_, 0, restarts, 0);
      energy_ = s.energy;
      r.residual = s.residual;
      r.reaction = s.reaction_force;
      r.solver_iterations += s.iterations;
      add_cost(s);
    } catch (const SolverError&) {
      m_.u = u_eq_;
      energy_ = NAN;
      r.residual = NAN;  // the pieces shown at the last equilibrium
      r.reaction = 0.0;
    }
    cracks_.add(m_, st_.last_broken());
    r.da = cracks_.extension();
    measure(r);
    record(r);
    run_.stop = StopReason::separated;
  }

  // Fast fracture (fatigue.eps_c): at constant N, the pairs at or above eps_c break and the step
  // is solved again, until none is left. True when the avalanche does not arrest: it separates
  // the sheet or runs more than kFastFractureHorizons delta; an avalanche that arrests is a pop-in.
  bool avalanche(int step, FatigueRecord& r) {
    if (!(fc_.eps_c > 0.0)) return false;
    const double len0 = cracks_.total_length();
    bool any = false;
    for (;;) {
      const int n = st_.break_at_or_above(m_, fc_.eps_c, m_.cfg.calibration.bonds_per_iteration);
      if (n == 0) break;
      energy_ = NAN;
      any = true;
      r.bonds_broken_fast += n;
      r.bonds_broken += n;
      if (!links(r) || !resolve(step, r)) {
        cracks_.add(m_, st_.last_broken());
        return true;
      }
      cracks_.add(m_, st_.last_broken());
      if (cracks_.total_length() - len0 > kFastFractureHorizons * m_.cfg.delta()) return true;
    }
    if (any) ++run_.pop_ins;
    return false;
  }

  // The equilibrium's strain energy and G = -dPi/da at fixed grips: the energy released since the
  // last record at this load whose crack was at least kGWindowHorizons delta shorter, per unit of growth.
  // The energy is the last solve's while its state stands (energy_), else a pass over the bonds.
  void measure(FatigueRecord& r) {
    r.energy = std::isfinite(energy_) && !out_.energy_by_pass ? energy_ : sheet_strain_energy(m_);
    const auto& rec = run_.records;
    for (std::size_t k = rec.size(); k-- > load_from_;)
      if (r.da - rec[k].da >= kGWindowHorizons * m_.cfg.delta()) {
        r.G = (rec[k].energy - r.energy) / (r.da - rec[k].da);
        break;
      }
  }

  StopReason finished(const FatigueRecord& r) const {
    if (fc_.stop == FatigueStop::target && r.da >= fc_.target_crack_extension) return StopReason::target;
    if (r.cycles > fc_.max_cycles) return StopReason::max_cycles;
    if (r.step >= fc_.max_steps) return StopReason::max_steps;
    if (st_.history_done()) return StopReason::end_of_loading;
    return StopReason::none;
  }

  void add_cost(const SolveResult& s) {
    run_.kernel_s += s.kernel_s;
    run_.bond_steps += s.bond_steps;
    run_.factorizations += s.factorizations;
  }

  void record(FatigueRecord r) {
    r.wall_s = files_.wall_offset() + since(t0_);
    run_.records.push_back(r);
    files_.record(r, cracks_);
  }

  Model& m_;
  const FatigueOutput& out_;
  const FatigueConfig& fc_;
  double lambda_;  // the load now (block loading changes it)
  const Clock::time_point t0_ = Clock::now();
  FatigueState st_;
  CrackPaths cracks_;
  GripLinkCheck grip_check_;  // links() after each break
  SolverState solver_;  // the re-solves' solver, kept from step to step (chord's factor)
  FatigueRun run_;
  RunFiles files_;
  std::vector<Vec2> u_eq_;  // the last equilibrium
  double energy_ = NAN;  // the strain energy of the last solve while its u and bonds stand; NaN once they changed
  std::size_t load_from_ = 0;  // the first record whose equilibrium is at the present load
};
}  // namespace

FatigueRun run_fatigue(Model& m, const FatigueOutput& out) { return FatigueLoop(m, out).run(); }

}  // namespace pdf
