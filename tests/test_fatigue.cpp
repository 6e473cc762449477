// Fatigue loop: A scaling, the fatigue limit, life bookkeeping, phase II, monotonicity, thread
// independence, Eq. 15.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <omp.h>
#include <unistd.h>

#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/fatigue/fatigue.hpp"
#include "pdfatigue/model/material.hpp"
#include "pdfatigue/solve/solver.hpp"
#include "small_sheet.hpp"
#include "temp_dir.hpp"

namespace {
pdf::FatigueRun run(const pdf::Config& c, std::vector<std::uint8_t>* intact = nullptr, int fail_resolve_at = -1) {
  pdf::Model m = pdf::build_model(c);
  pdf::FatigueOutput out;
  out.fail_resolve_at_step = fail_resolve_at;
  auto r = pdf::run_fatigue(m, out);
  if (intact) *intact = m.bs.intact;
  return r;
}

// The same run on 1 thread and on 2 (with the final intact flags of each).
struct TwoRuns {
  pdf::FatigueRun r1, r2;
  std::vector<std::uint8_t> i1, i2;
};
TwoRuns run_on_1_and_2_threads(const pdf::Config& c, int fail_resolve_at = -1) {
  TwoRuns t;
  omp_set_num_threads(1);
  t.r1 = run(c, &t.i1, fail_resolve_at);
  omp_set_num_threads(2);
  REQUIRE(omp_get_max_threads() == 2);
  t.r2 = run(c, &t.i2, fail_resolve_at);
  return t;
}

// Phase II by brute force from the damage field.
std::vector<std::uint8_t> near_brute(const pdf::Model& m) {
  const auto D = pdf::damage(m);
  std::vector<std::uint8_t> near(m.points(), 0);
  for (std::size_t i = 0; i < m.points(); ++i) {
    bool n = D[i] >= m.cfg.fatigue.D0;
    for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e)
      n = n || D[m.bonds.nbr[e]] >= m.cfg.fatigue.D0;
    near[i] = n;
  }
  return near;
}

void check_phase2(const pdf::Model& m, const pdf::FatigueState& st) {
  const auto expect = near_brute(m);
  int mismatch = 0, pairs = 0;
  for (std::size_t i = 0; i < m.points(); ++i) {
    mismatch += expect[i] != st.near()[i];
    for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e) {
      const std::uint32_t r = m.bonds.rev[e];
      if (r < e || !m.bs.intact[e]) continue;
      const bool want = expect[i] || expect[m.bonds.nbr[e]];
      pairs += want;
      mismatch += want != st.in_phase2(e);
    }
  }
  CHECK(pairs > 0);
  CHECK(mismatch == 0);
}
}  // namespace

TEST_CASE("fatigue: A is a unit of time: k A breaks the same bonds in the same order in N / k cycles (B = 1, 0.9)") {
  // The loop runs per unit A (fatigue.hpp), so nothing but N depends on A; a factor of 2 is
  // exact in binary, 3.7 leaves the one rounding of N = (N A) / A.
  for (double Bexp : {1.0, 0.9})
    for (double k : {2.0, 3.7}) {
      CAPTURE(Bexp);
      CAPTURE(k);
      pdf::Config c = small_fatigue();
      c.fatigue.B = Bexp;
      std::vector<std::uint8_t> i1, i2;
      const auto r1 = run(c, &i1);
      c.fatigue.A *= k;
      const auto r2 = run(c, &i2);
      REQUIRE(r1.records.size() == r2.records.size());
      REQUIRE(r1.records.size() > 5);
      CHECK(i1 == i2);
      for (std::size_t s = 0; s < r1.records.size(); ++s) {
        CHECK(r2.records[s].bonds_broken == r1.records[s].bonds_broken);
        CHECK(r2.records[s].mean_stretch == r1.records[s].mean_stretch);
        CHECK(r2.records[s].da == r1.records[s].da);
        CHECK(r2.records[s].residual == r1.records[s].residual);  // same equilibria: same bonds broken
        if (k == 2.0) CHECK(r2.records[s].cycles == 0.5 * r1.records[s].cycles);
        else CHECK(r2.records[s].cycles == doctest::Approx(r1.records[s].cycles / k).epsilon(1e-15));
      }
      const double g1 = pdf::fit_rate_mm_per_cycle(r1.records, c.fatigue.fit_from);
      const double g2 = pdf::fit_rate_mm_per_cycle(r2.records, c.fatigue.fit_from);
      REQUIRE(g1 > 0.0);
      CHECK(g2 == doctest::Approx(k * g1).epsilon(1e-13));
    }
}

TEST_CASE("fatigue: the limit, the life bookkeeping and the phase-II set, step by step") {
  pdf::Config c = small_fatigue();
  c.fatigue.B = 0.9;
  pdf::Model m = pdf::build_model(c);
  pdf::solve_initial(m);
  pdf::FatigueState st(m);
  check_phase2(m, st);
  const auto& B = m.bonds;
  for (int step = 0; step < 12; ++step) {
    std::vector<double> life0(B.size()), eps(B.size());
    std::vector<std::uint8_t> intact0 = m.bs.intact, phase0(B.size()), active0 = m.bs.active;
    for (std::uint32_t e = 0; e < B.size(); ++e) {
      life0[e] = st.life(e);
      // The pair's energy, from its representative direction as in FatigueState::advance.
      eps[e] = pdf::bond_energy_density(m.mat.mu, pdf::bond_stretch(m, std::min(e, B.rev[e])));
      phase0[e] = st.in_phase2(std::min(e, B.rev[e]));
    }
    pdf::FatigueRecord rec;
    REQUIRE(st.advance(m, rec));
    CHECK(rec.bonds_broken >= c.fatigue.bonds_per_step);
    int broke = 0, lost = 0;
    for (std::uint32_t e = 0; e < B.size(); ++e) {
      CHECK(st.life(e) == st.life(B.rev[e]));
      CHECK(st.life(e) <= life0[e]);  // life never increases
      if (!intact0[e]) continue;
      const std::uint32_t i = B.nbr[B.rev[e]], j = B.nbr[e];
      // The pairs that must lose life: in phase II before the step, between sheet points,
      // carrying force, above the limit. Every other pair keeps its life exactly.
      const bool loses = phase0[e] && m.is_free(i) && m.is_free(j) && (active0[e] || active0[B.rev[e]]) &&
                         eps[e] > c.fatigue.eps_inf;
      if (!loses) {
        CHECK(st.life(e) == life0[e]);
        CHECK(m.bs.intact[e]);
        continue;
      }
      ++lost;
      const double rate = c.fatigue.A * std::pow(eps[e] - c.fatigue.eps_inf, c.fatigue.B);
      if (!m.bs.intact[e]) {
        ++broke;
        CHECK(st.life(e) == 0.0);
        CHECK(life0[e] / rate <= rec.dN * (1 + 1e-12));  // breaks exactly when its life runs out
      } else {
        CHECK(life0[e] / rate > rec.dN);
        CHECK(st.life(e) == doctest::Approx(life0[e] - rate * rec.dN).epsilon(1e-12));
        CHECK(st.life(e) > 0.0);
      }
    }
    CHECK(broke == 2 * rec.bonds_broken);
    CHECK(lost > broke);  // some pairs lose life without breaking
    check_phase2(m, st);  // the incremental set equals the brute-force one
    pdf::solve_equilibrium(m, m.cfg.solver, c.loading.lambda_bulk);
  }
}

TEST_CASE("fatigue: phase II of a hand-built damage pattern") {
  pdf::Config c = small_fatigue();
  c.geometry.notch_length = 0.0;
  pdf::Model m = pdf::build_model(c);
  // A point in the middle with every bond broken: it alone has D >= D0, so phase II is it and its
  // family; everything else (its neighbours lost one bond each) stays in phase I.
  std::uint32_t p = 0;
  for (std::uint32_t i = 0; i < m.points(); ++i)
    if (std::abs(m.cloud.X[i].x() - 0.01) < 0.2e-3 && std::abs(m.cloud.X[i].y() - 0.002) < 0.2e-3) p = i;
  REQUIRE(p != 0);
  for (std::uint32_t e = m.bonds.offset[p]; e < m.bonds.offset[p + 1]; ++e) pdf::break_bond(m, e);
  pdf::FatigueState st(m);
  std::size_t near = 0;
  for (auto x : st.near()) near += x;
  CHECK(near == 1 + (m.bonds.offset[p + 1] - m.bonds.offset[p]));
  CHECK(st.near()[p]);
  for (std::uint32_t e = m.bonds.offset[p]; e < m.bonds.offset[p + 1]; ++e) CHECK(st.near()[m.bonds.nbr[e]]);
  check_phase2(m, st);
}

TEST_CASE("fatigue: cycles and crack length are monotone; results identical for 1 and 2 threads") {
  pdf::Config c = small_fatigue();
  const auto [r1, r2, i1, i2] = run_on_1_and_2_threads(c);
  CHECK(r1.stop == pdf::StopReason::target);
  CHECK(r1.records.back().da >= c.fatigue.target_crack_extension);
  REQUIRE(r1.records.size() == r2.records.size());
  CHECK(i1 == i2);
  for (std::size_t k = 0; k < r1.records.size(); ++k) {
    CHECK(r1.records[k].cycles == r2.records[k].cycles);
    CHECK(r1.records[k].da == r2.records[k].da);
    CHECK(r1.records[k].solver_iterations == r2.records[k].solver_iterations);
    CHECK(r1.records[k].residual == r2.records[k].residual);
    if (k > 0) {
      CHECK(r1.records[k].cycles > r1.records[k - 1].cycles);
      CHECK(r1.records[k].da >= r1.records[k - 1].da);
    }
  }
}

TEST_CASE("fatigue: Eq. 15 is exact after one trial run (the calibrated A reproduces the target rate)") {
  pdf::Config c = small_fatigue();
  const auto trial = run(c);
  const double rate = pdf::fit_rate_mm_per_cycle(trial.records, c.fatigue.fit_from);
  REQUIRE(rate > 0.0);
  const double target = pdf::experimental_rate(c, c.loading.lambda_bulk);
  REQUIRE(target > 0.0);
  c.fatigue.A *= target / rate;
  const auto cal = run(c);
  CHECK(pdf::fit_rate_mm_per_cycle(cal.records, c.fatigue.fit_from) == doctest::Approx(target).epsilon(1e-9));
}

TEST_CASE("fatigue: rate fit and milestone helpers") {
  std::vector<pdf::FatigueRecord> r;
  for (int k = 0; k <= 20; ++k) {
    pdf::FatigueRecord x;
    x.cycles = 100.0 * k;
    x.da = k < 5 ? 0.0 : 1e-4 * (k - 5);  // 0.1 mm per 100 cycles after a stall
    r.push_back(x);
  }
  CHECK(pdf::fit_rate_mm_per_cycle(r, 1e-4) == doctest::Approx(1e-3).epsilon(1e-12));
  CHECK(pdf::cycles_at(r, 5e-4) == doctest::Approx(1000.0));
  CHECK(std::isnan(pdf::cycles_at(r, 1.0)));
  CHECK(std::isnan(pdf::fit_rate_mm_per_cycle(r, 1.0)));
}

TEST_CASE("fatigue: a step solved by continuation breaks the same bonds, converges, and is thread independent") {
  const pdf::Config c = small_fatigue();
  const auto base = run(c);
  REQUIRE(base.records.size() > 4);
  const auto [r1, r2, i1, i2] = run_on_1_and_2_threads(c, 3);
  REQUIRE(r1.records.size() > 4);
  for (int k = 0; k < 3; ++k) CHECK(r1.records[k].cycles == base.records[k].cycles);
  const pdf::FatigueRecord& s3 = r1.records[3];
  CHECK(s3.continuation_cuts == c.solver.continuation_steps);
  CHECK(s3.cycles == base.records[3].cycles);  // bonds chosen before the solve
  CHECK(s3.bonds_broken == base.records[3].bonds_broken);
  CHECK(s3.residual <= c.solver.tolerance);
  CHECK(s3.solver_iterations > base.records[3].solver_iterations);
  int continued = 0;
  for (const auto& r : r1.records) continued += r.continuation_cuts > 0;
  CHECK(continued == 1);
  CHECK(r1.stop == pdf::StopReason::target);
  // Another path to the same broken state: the equilibrium agrees to the tolerance, so the
  // crack history stays close to the single re-solve's.
  CHECK(std::abs(r1.records.back().cycles / base.records.back().cycles - 1.0) < 0.01);
  REQUIRE(r1.records.size() == r2.records.size());
  CHECK(i1 == i2);
  for (std::size_t k = 0; k < r1.records.size(); ++k) {
    CHECK(r1.records[k].cycles == r2.records[k].cycles);
    CHECK(r1.records[k].residual == r2.records[k].residual);
  }
}

namespace {
// chord on the small fatigue sheet (with `c`'s solver settings): identical on 1 and 2 threads,
// every re-solve to the tolerance, the crack history of adr within 2 %; returns the 1-thread run.
pdf::FatigueRun check_chord_run(pdf::Config c) {
  const auto base = run(small_fatigue());
  c.solver.method = pdf::SolverMethod::chord;
  const auto [r1, r2, i1, i2] = run_on_1_and_2_threads(c);
  CHECK(r1.stop == pdf::StopReason::target);
  REQUIRE(r1.records.size() == r2.records.size());
  CHECK(i1 == i2);
  for (std::size_t k = 0; k < r1.records.size(); ++k) {
    CAPTURE(k);
    CHECK(r1.records[k].cycles == r2.records[k].cycles);
    CHECK(r1.records[k].solver_iterations == r2.records[k].solver_iterations);
    CHECK(r1.records[k].residual == r2.records[k].residual);
    CHECK(r1.records[k].residual <= c.solver.tolerance);
  }
  // Both solve to the same tolerance: the same crack history up to the solvers' error.
  const double rel = r1.records.back().cycles / base.records.back().cycles - 1.0;
  CAPTURE(rel);
  CHECK(std::abs(rel) < 0.02);
  return r1;
}

// Iterations per re-solve (the first solve left out).
double iterations_per_resolve(const pdf::FatigueRun& r) {
  long it = 0;
  for (std::size_t k = 1; k < r.records.size(); ++k) it += r.records[k].solver_iterations;
  return static_cast<double>(it) / static_cast<double>(r.records.size() - 1);
}
}  // namespace

TEST_CASE("fatigue with the chord solver: identical for 1 and 2 threads, and the crack history of adr") {
  check_chord_run(small_fatigue());
}

TEST_CASE("chord with the tip patch: identical for 1 and 2 threads, fewer iterations, the crack history of adr") {
  // The patch is used where a chord iteration costs 2.5 ms or more (150 x 30 and up); forced on
  // the small sheet here.
  pdf::Config c = small_fatigue();
  c.solver.chord_patch_from_s = 0.0;
  const double patched = iterations_per_resolve(check_chord_run(c));
  // The same run without the patch takes more iterations a re-solve (2.5 against 3.1 here; at
  // 600 x 120, 3.5 against 7.2).
  c.solver.method = pdf::SolverMethod::chord;
  c.solver.chord_patch_hops = 0;
  const double unpatched = iterations_per_resolve(run(c));
  CAPTURE(patched);
  CAPTURE(unpatched);
  CHECK(patched < 0.9 * unpatched);
  // The patch relaxed on its own before each re-solve (solver.chord_local_steps = 1) saves
  // global iterations: without it more a re-solve (at 600 x 120 to 0.5 mm, 3.61 against 2.34).
  c.solver.chord_patch_hops = 2;
  c.solver.chord_local_steps = 0;
  const double global_only = iterations_per_resolve(run(c));
  CAPTURE(global_only);
  CHECK(patched < 0.9 * global_only);
}

namespace {
void check_chord_resume(bool patch, pdf::SolverMethod method = pdf::SolverMethod::chord, int fail_at = -1) {
  // The checkpoint carries chord's factor (what it was computed from, and the counts of the
  // refactorisation rule). fatigue.max_cycles stops a run with a checkpoint at an arbitrary
  // step, mid-way through a factor's life; resuming with the full budget must give the same
  // records. With and without the tip patch (whose rule counts the first solves on a factor,
  // and whose seeds are the bonds broken since the last chord solve, which the checkpoint
  // carries: with `fail_at` that step is solved by continuation, by adr under auto, and the
  // factor outlives a step chord did not solve; on this sheet the patch around the next tip
  // covers that step's bonds either way, so this checks the path, not the flags' effect).
  pdf::Config c = small_fatigue();
  c.solver.method = method;
  if (patch) c.solver.chord_patch_from_s = 0.0;
  c.output.checkpoint_every = 0;  // only the stop's own checkpoint
  const auto full = run(c, nullptr, fail_at);
  if (fail_at >= 0) REQUIRE(full.records[fail_at].continuation_cuts > 0);
  REQUIRE(full.stop == pdf::StopReason::target);
  const int steps = full.records.back().step;
  REQUIRE(steps >= 8);
  const TempDir tmp("resume_chord");
  const std::filesystem::path dir = tmp.path / "run";
  int factor_carried = 0, history_carried = 0;
  for (int stop = 2; stop < steps; stop += 3) {
    CAPTURE(stop);
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    pdf::Config cs = c;
    cs.fatigue.max_cycles = 0.5 * (full.records[stop - 1].cycles + full.records[stop].cycles);
    pdf::Model a = pdf::build_model(cs);
    pdf::FatigueOutput to_stop{dir};
    to_stop.fail_resolve_at_step = fail_at;
    const auto part = pdf::run_fatigue(a, to_stop);
    REQUIRE(part.stop == pdf::StopReason::max_cycles);
    REQUIRE(part.records.back().step == stop);
    const auto carried = part.checkpoint_solver;
    factor_carried += carried.factor && carried.solves >= 1;  // mid-way through a factor's life
    // With an Anderson history (not every time: a solve of at most one iteration adds no pair,
    // and with the patch's local step a re-solve can need none).
    history_carried += carried.factor && carried.solves >= 1 && carried.history > 0;
    pdf::Model b = pdf::build_model(c);
    pdf::FatigueOutput from_stop{dir, true};
    from_stop.fail_resolve_at_step = fail_at;
    const auto resumed = pdf::run_fatigue(b, from_stop);
    REQUIRE(resumed.records.size() == full.records.size());
    for (std::size_t k = 0; k < full.records.size(); ++k) {
      CAPTURE(k);
      CHECK(resumed.records[k].cycles == full.records[k].cycles);
      CHECK(resumed.records[k].solver_iterations == full.records[k].solver_iterations);
      CHECK(resumed.records[k].residual == full.records[k].residual);
      CHECK(resumed.records[k].energy == full.records[k].energy);  // the restored forces' w
      const double Gr = resumed.records[k].G, Gf = full.records[k].G;
      CHECK((std::isnan(Gf) ? std::isnan(Gr) : Gr == Gf));
    }
  }
  CHECK(factor_carried >= 2);  // most stops fall inside a factor's life, not on a stale factor
  CHECK(history_carried >= 1);
}
}  // namespace

TEST_CASE("fatigue with chord: a run stopped at any step and resumed repeats the uninterrupted run bit for bit") {
  check_chord_resume(false);
}

TEST_CASE("fatigue with chord and the tip patch: resumed at any step, the uninterrupted run bit for bit") {
  check_chord_resume(true);
}

TEST_CASE("auto with the tip patch, a step solved by continuation: resumed at any step, bit for bit") {
  check_chord_resume(true, pdf::SolverMethod::automatic, 5);  // the stops are at steps 2, 5, 8, ...
}

TEST_CASE("fatigue: a life's spread from the law's (fatigue.rate_spread)") {
  pdf::Config c;
  CHECK(std::isnan(pdf::life_log_spread(c)));  // no spread given: none
  c.fatigue.rate_spread = {{1.65, 0.02}, {1.55, 0.04}, {1.60, 0.01}};  // any order
  c.loading.lambda_bulk = 1.60;
  CHECK(pdf::life_log_spread(c) == doctest::Approx(0.01));
  c.loading.lambda_bulk = 1.625;  // between two loads: linear
  CHECK(pdf::life_log_spread(c) == doctest::Approx(0.015));
  c.loading.lambda_bulk = 1.70;  // beyond the last: growing at the end segment's rate
  CHECK(pdf::life_log_spread(c) == doctest::Approx(0.03));
  c.loading.lambda_bulk = 1.50;
  CHECK(pdf::life_log_spread(c) == doctest::Approx(0.07));
  // A table peaked in the middle (a predicted load between two fitted ones): beyond the ends
  // the spread still grows.
  c.fatigue.rate_spread = {{1.55, 0.0023}, {1.60, 0.0089}, {1.65, 0.0092}};
  c.loading.lambda_bulk = 1.50;
  CHECK(pdf::life_log_spread(c) == doctest::Approx(0.0023 + 0.0066));
  c.loading.lambda_bulk = 1.75;
  CHECK(pdf::life_log_spread(c) == doctest::Approx(0.0092 + 0.0006));
  // A load listed twice counts with its larger spread.
  c.fatigue.rate_spread = {{1.55, 0.01}, {1.60, 0.02}, {1.60, 0.04}, {1.65, 0.01}};
  c.loading.lambda_bulk = 1.60;
  CHECK(pdf::life_log_spread(c) == doctest::Approx(0.04));
  // Blocks: the largest over the loads.
  c.fatigue.rate_spread = {{1.55, 0.01}, {1.65, 0.03}};
  c.loading.lambda_bulk = 1.55;
  c.loading.blocks = {{1.55, 500}, {1.65, 500}};
  CHECK(pdf::life_log_spread(c) == doctest::Approx(0.03));
}
