#include "pdfatigue/fatigue/ramp.hpp"

#include <chrono>

#include <fmt/format.h>

#include "pdfatigue/fatigue/crack_paths.hpp"
#include "pdfatigue/fatigue/fatigue.hpp"
#include "pdfatigue/fatigue/separation.hpp"
#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/solve/solver.hpp"

namespace pdf {

namespace {
constexpr int kMaxTornPerLoad = 64;

class Ramp {
 public:
  Ramp(Model& m, const RampOptions& o) : m_(m), o_(o), st_(m), cracks_(m), solver_(m.cfg.solver) {}

  RampResult run(const std::function<void(const RampLevel&)>& progress) {
    const auto t0 = std::chrono::steady_clock::now();
    if (!links(nullptr)) throw InputError(fmt::format("{}: the pre-notches cut the sheet in two", m_.cfg.source));
    const double H = m_.cfg.geometry.height, mu = m_.mat.mu;
    apply_grips(m_, o_.from, true);
    double lam = o_.from;
    u_eq_ = m_.u;
    const int n = static_cast<int>(std::floor((o_.to - o_.from) / o_.step + 1e-9));
    for (int k = 0; k <= n && !res_.ran_away; ++k) {
      RampLevel l;
      const double next = o_.from + k * o_.step;
      if (k > 0) load(lam, next);
      lam = next;
      l.lambda_bulk = lam;
      l.G_rivlin_thomas = 0.5 * mu * (lam * lam + 1.0 / (lam * lam) - 2.0) * H;
      if (resolve(lam, l)) avalanche(lam, l);
      l.crack_extension = cracks_.extension();
      res_.levels.push_back(l);
      if (progress) progress(l);
    }
    res_.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return std::move(res_);
  }

 private:
  // The last equilibrium scaled as the grips are, the start of the solve at the next load.
  void load(double lam, double next) {
    const double scale = lam > 1.0 ? (next - 1.0) / (lam - 1.0) : 0.0;
    for (auto& u : u_eq_) u *= scale;
    apply_grips(m_, next, lam <= 1.0);
    if (lam > 1.0)
      for (std::size_t i = 0; i < m_.points(); ++i)
        if (m_.is_free(i)) m_.u[i] = u_eq_[i];
    u_eq_ = m_.u;
  }

  // Fragments out; false when the grips are no longer joined.
  bool links(RampLevel* l) {
    for (;;) {
      refresh_shapes(m_);
      const GripLinks g = grip_check_(m_);
      if (!g.joined) return false;
      if (!g.severing.empty()) {
        st_.cut(m_, g.severing);
        if (l) l->pairs_fragment += static_cast<int>(g.severing.size());
        refresh_shapes(m_);
        return false;
      }
      if (g.cut_free.empty()) return true;
      const auto cut = make_fragments(m_, g.cut_free);
      st_.cut(m_, cut);
      if (l) l->pairs_fragment += static_cast<int>(cut.size());
      solver_.chord.reset();
      u_eq_ = m_.u;
    }
  }

  // Solves at lam; without an equilibrium, tears the bond to blame and solves again. False
  // when the sheet separated (the ramp ran away).
  bool resolve(double lam, RampLevel& l) {
    for (;;) {
      try {
        int restarts = 0;
        const bool tearing = l.pairs_torn > 0;  // as the fatigue loop: adr, no restarts, once tearing
        const SolveResult s = solve_with_recovery(m_, solver_, u_eq_, lam, 0, restarts, tearing ? 0 : 3, tearing);
        u_eq_ = m_.u;
        l.solver_iterations += s.iterations;
        l.reaction = s.reaction_force;
        return true;
      } catch (const SolverError& e) {
        m_.u = u_eq_;
        for (auto& v : m_.v) v.setZero();
        if (l.pairs_torn >= kMaxTornPerLoad || (!st_.break_inverted(m_, e.bond) && !st_.tear_most_stretched(m_)))
          throw SolverError(fmt::format("toughness ramp at lambda_bulk {:.4f}: no equilibrium after {} torn bond "
                                        "pairs\n  solver: {}", lam, l.pairs_torn, e.what()), e.bond);
        ++l.pairs_torn;
        cracks_.add(m_, st_.last_broken());
        if (!links(&l)) {
          res_.ran_away = res_.separated = true;
          return false;
        }
      }
    }
  }

  void avalanche(double lam, RampLevel& l) {
    const double len0 = cracks_.total_length();
    bool any = false;
    for (;;) {
      const int n = st_.break_at_or_above(m_, o_.eps_c, m_.cfg.calibration.bonds_per_iteration);
      if (n == 0) break;
      any = true;
      l.pairs_broken += n;
      cracks_.add(m_, st_.last_broken());
      if (!links(&l) || !resolve(lam, l)) {
        res_.ran_away = res_.separated = true;
        return;
      }
      if (cracks_.total_length() - len0 > o_.run_horizons * m_.cfg.delta()) {
        res_.ran_away = true;
        return;
      }
    }
    if (any) ++res_.pop_ins;
  }

  Model& m_;
  RampOptions o_;
  FatigueState st_;
  CrackPaths cracks_;
  GripLinkCheck grip_check_;  // links() after each break
  SolverState solver_;
  std::vector<Vec2> u_eq_;
  RampResult res_;
};
}  // namespace

RampResult toughness_ramp(Model& m, const RampOptions& opt, const std::function<void(const RampLevel&)>& progress) {
  if (!(opt.eps_c > 0.0) || !(opt.step > 0.0) || !(opt.to >= opt.from) || !(opt.from >= 1.0))
    throw InputError(fmt::format("toughness ramp: needs eps_c > 0, step > 0 and 1 <= from <= to (got eps_c {:g}, "
                                 "from {:g}, to {:g}, step {:g})", opt.eps_c, opt.from, opt.to, opt.step));
  return Ramp(m, opt).run(progress);
}

}  // namespace pdf
