// The band LU that chord factorises with (band_lu.hpp), and solver.method = auto: which method
// it picks, the factor size it decides by, and its fallback to adr when chord fails.
#include <doctest/doctest.h>

#include <omp.h>

#include <cmath>
#include <random>
#include <utility>
#include <string>
#include <vector>

#include "pdfatigue/solve/band_lu.hpp"
#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/solve/solver.hpp"
#include "small_sheet.hpp"

namespace {
// A non-symmetric banded matrix with a positive definite symmetric part, as a stiffness has,
// its unknowns shuffled so that analyse() must undo the shuffle to find the band.
struct Shuffled {
  Eigen::SparseMatrix<double> K;
  std::vector<int> order;  // new index of each unknown: the band ordering
};
Shuffled banded(int n, int below, int above) {
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<int> perm(n);  // band index -> unknown
  for (int i = 0; i < n; ++i) perm[i] = i;
  std::shuffle(perm.begin(), perm.end(), gen);
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i)
    for (int j = std::max(0, i - below); j <= std::min(n - 1, i + above); ++j)
      t.emplace_back(perm[i], perm[j], i == j ? 2.0 * (below + above) : u(gen));
  Shuffled s;
  s.K.resize(n, n);
  s.K.setFromTriplets(t.begin(), t.end());
  s.order.resize(n);
  for (int i = 0; i < n; ++i) s.order[perm[i]] = i;
  return s;
}
}  // namespace

TEST_CASE("band LU: finds the band of a reordered matrix, solves to single precision, same bits on 1 and 2 threads") {
  // 400 unknowns are split in two at a separator (twisted factorisation), 50 mostly one band.
  for (const int n : {400, 50})
    for (const auto& [below, above] : {std::pair{13, 13}, std::pair{13, 5}, std::pair{4, 21}, std::pair{0, 7}}) {
      CAPTURE(n);
      CAPTURE(below);
      CAPTURE(above);
      Eigen::VectorXd x(n);
      for (int i = 0; i < n; ++i) x[i] = std::sin(0.1 * i) + 0.5;
      const Shuffled s = banded(n, below, above);
      const Eigen::VectorXd b = s.K * x;
      Eigen::VectorXd got[2];
      for (int t = 1; t <= 2; ++t) {
        omp_set_num_threads(t);
        pdf::BandLU lu;
        lu.analyse(s.K, s.order);
        CHECK(lu.lower() == std::max(below, 1));  // at least 1 (band_lu.cpp's window)
        CHECK(lu.upper() == above);
        CHECK(lu.split() == (n >= 4 * (std::max({below, 1, above}) + 1)));
        REQUIRE(lu.factorize(s.K));
        CHECK(lu.bytes() == pdf::BandLU::bytes(n, below, above));
        got[t - 1] = lu.solve(b);
      }
      omp_set_num_threads(2);
      CHECK((got[0] - x).norm() <= 1e-5 * x.norm());
      CHECK(got[0] == got[1]);
    }
  const Shuffled s = banded(400, 13, 13);
  // A zero pivot is reported with its row, in the matrix's own numbering: in the first half, in
  // the second (eliminated from the far end) and in the separator (band positions 193 .. 205).
  for (const int position : {40, 350, 199}) {
    CAPTURE(position);
    int row = 0;
    for (int i = 0; i < 400; ++i)
      if (s.order[i] == position) row = i;
    Eigen::SparseMatrix<double> Z = s.K;  // row and column `row` zeroed in place (same pattern)
    for (int c = 0; c < Z.outerSize(); ++c)
      for (Eigen::SparseMatrix<double>::InnerIterator it(Z, c); it; ++it)
        if (it.row() == row || c == row) it.valueRef() = 0.0;
    pdf::BandLU lu;
    lu.analyse(s.K, s.order);
    CHECK_FALSE(lu.factorize(Z));
    CHECK(lu.pivot_row() == row);
  }
  // A non-finite entry is reported as a bad pivot (where it reaches one), not factorised.
  {
    int nan_row = 0;  // the unknown at band position 0: the first pivot
    for (int i = 0; i < 400; ++i)
      if (s.order[i] == 0) nan_row = i;
    Eigen::SparseMatrix<double> N = s.K;
    N.coeffRef(nan_row, nan_row) = std::nan("");
    pdf::BandLU lu;
    lu.analyse(s.K, s.order);
    CHECK_FALSE(lu.factorize(N));
    CHECK(lu.pivot_row() == nan_row);
  }
  // A matrix with an entry outside the analysed band is refused, not written out of bounds.
  pdf::BandLU lu;
  lu.analyse(s.K, s.order);
  Eigen::SparseMatrix<double> W = s.K;
  int first = 0, last = 0;  // the unknowns at band positions 0 and 399
  for (int i = 0; i < 400; ++i) {
    if (s.order[i] == 0) first = i;
    if (s.order[i] == 399) last = i;
  }
  W.coeffRef(first, last) = 1.0;
  CHECK_THROWS_AS(lu.factorize(W), std::invalid_argument);
}

TEST_CASE("auto: chord when its band factor fits solver.chord_max_mb, adr when not or with a ramp") {
  pdf::Config c = small_notched_sheet();
  c.solver.method = pdf::SolverMethod::automatic;
  pdf::Model m = pdf::build_model(c);
  // The factor size from the topology: on a grid, coupled points (one hop, within delta =
  // 3.015 dx) lie at most 3 columns apart, so both bandwidths are 2 * 3 * (free rows) + 1.
  std::size_t free = 0;
  for (std::size_t i = 0; i < m.points(); ++i) free += m.is_free(i);
  const std::size_t rows = free / c.geometry.nx, n = 2 * free, band = 2 * 3 * rows + 1;
  CHECK(free % c.geometry.nx == 0);
  // The band predicted from the grid; the factors are single precision, n (2 band + 1) floats,
  // plus the double-precision windows and the separator's Schur complements (split in two here:
  // n >= 4 (band + 1)), a few band^2 doubles.
  CHECK(n >= 4 * (band + 1));
  CHECK(pdf::chord_factor_bytes(m) == pdf::BandLU::bytes(n, band, band));
  CHECK(pdf::chord_factor_bytes(m) >= n * (2 * band + 1) * 4);
  CHECK(pdf::chord_factor_bytes(m) <= n * (2 * band + 1) * 4 + 8 * band * (2 * band + 1) * 8);
  pdf::SolverState ms(c.solver);
  CHECK(pdf::resolve_method(m, ms, c.solver) == pdf::SolverMethod::chord);
  CHECK(pdf::resolve_method(m, ms, c.solver, 100) == pdf::SolverMethod::adr);
  const pdf::SolveResult s = pdf::solve_initial(m);
  CHECK(s.method == pdf::SolverMethod::chord);
  CHECK(s.factorizations >= 1);
  CHECK(s.factor_bytes == pdf::chord_factor_bytes(m));  // what auto decided by is what chord holds
  CHECK(s.residual <= c.solver.tolerance);

  c.solver.chord_max_mb = 1e-6 * static_cast<double>(pdf::chord_factor_bytes(m)) * 0.999;
  pdf::Model a = pdf::build_model(c);
  pdf::SolverState as(c.solver);
  CHECK(pdf::resolve_method(a, as, c.solver) == pdf::SolverMethod::adr);
  const pdf::SolveResult r = pdf::solve_initial(a);
  CHECK(r.method == pdf::SolverMethod::adr);
  CHECK(r.factorizations == 0);
  // Both reach the same equilibrium (to the tolerance's share of the displacement).
  double du = 0.0, umax = 0.0;
  for (std::size_t i = 0; i < m.points(); ++i) {
    du = std::max(du, (m.u[i] - a.u[i]).norm());
    umax = std::max(umax, m.u[i].norm());
  }
  CHECK(du <= 1e-2 * umax);
}

TEST_CASE("auto: a chord solve that fails is redone by adr from the same start") {
  // An injected failure: an iteration cap of 3 that chord (9 iterations here) and adr (about 90)
  // both hit. Under auto the chord failure hands the solve to adr from the same start; adr's
  // own failure, after its density restarts, is reported together with chord's.
  pdf::Config c = small_notched_sheet();
  c.solver.max_iterations = 3;
  c.solver.method = pdf::SolverMethod::chord;
  std::string chord_msg, auto_msg;
  pdf::Model m = pdf::build_model(c);
  try {
    pdf::solve_initial(m);
  } catch (const pdf::SolverError& e) {
    chord_msg = e.what();
  }
  CHECK(chord_msg.find("solver (chord)") != std::string::npos);
  c.solver.method = pdf::SolverMethod::automatic;
  pdf::Model a = pdf::build_model(c);
  const std::vector<pdf::Vec2> start = a.u;
  int restarts = 0;
  try {
    pdf::solve_with_recovery(a, a.u, c.loading.lambda_bulk, 0, restarts);
  } catch (const pdf::SolverError& e) {
    auto_msg = e.what();
  }
  CHECK_MESSAGE(auto_msg.find("solver did not converge in solver.max_iterations = 3") == 0, auto_msg);  // adr's
  // The fallback is a restart, not one of adr's three density restarts (which reach 8x).
  CHECK(restarts == 4);
  CHECK(auto_msg.find("up to 8x") != std::string::npos);
  CHECK(auto_msg.find("auto had tried chord first: solver (chord)") != std::string::npos);
  CHECK(a.u == start);  // the failed solve leaves the model at its start
  // Without the cap the same model converges under auto, by chord.
  c.solver.max_iterations = 200000;
  pdf::Model b = pdf::build_model(c);
  const pdf::SolveResult s = pdf::solve_with_recovery(b, b.u, c.loading.lambda_bulk, 0, restarts);
  CHECK(s.method == pdf::SolverMethod::chord);
  CHECK(restarts == 0);
}

TEST_CASE("auto follows its cost model: chord where it fits and is cheaper, adr on large grids or without memory") {
  pdf::Config c = small_notched_sheet();
  c.solver.method = pdf::SolverMethod::automatic;
  const pdf::Model m = pdf::build_model(c);
  const pdf::AutoCost a = pdf::auto_cost(m, c.solver);
  CHECK(a.factor_bytes == pdf::chord_factor_bytes(m));
  CHECK(a.fits);
  CHECK(a.chord_s < a.adr_s);  // a small band: a factorisation costs a few force evaluations
  pdf::SolverState st(c.solver);
  CHECK(pdf::resolve_method(m, st, c.solver) == a.choice);
  CHECK(a.choice == pdf::SolverMethod::chord);
  // The same grid planned from the scene has the same band.
  CHECK(pdf::auto_cost(c).factor_bytes == a.factor_bytes);
  // No memory for the factor: adr.
  pdf::SolverConfig tight = c.solver;
  tight.memory_fraction = 1e-12;
  CHECK(!pdf::auto_cost(m, tight).fits);
  pdf::SolverState ts(tight);
  CHECK(pdf::resolve_method(m, ts, tight) == pdf::SolverMethod::adr);
  // The cost grows as n band^2 for chord's factorisation and as n for adr: chord on the paper's
  // grid and up to 1200 x 240; adr at 2400 x 480 (planned from the scene, nothing built; the
  // margin tested directly, as the memory limit follows the machine).
  pdf::Config paper;
  CHECK(pdf::auto_cost(paper).choice == pdf::SolverMethod::chord);
  pdf::Config mid = paper;
  mid.geometry.nx = 450;
  mid.geometry.ny = 90;
  CHECK(pdf::auto_cost(mid).chord_s <= 0.75 * pdf::auto_cost(mid).adr_s);
  mid.geometry.nx = 600;
  mid.geometry.ny = 120;
  CHECK(pdf::auto_cost(mid).chord_s <= 0.75 * pdf::auto_cost(mid).adr_s);
  // Without the patch a re-solve takes more iterations there.
  pdf::Config unpatched = mid;
  unpatched.solver.chord_patch_hops = 0;
  CHECK(pdf::auto_cost(unpatched).chord_s > pdf::auto_cost(mid).chord_s);
  mid.geometry.nx = 1200;
  mid.geometry.ny = 240;
  CHECK(pdf::auto_cost(mid).chord_s <= 0.75 * pdf::auto_cost(mid).adr_s);
  pdf::Config big = paper;
  big.geometry.nx = 2400;
  big.geometry.ny = 480;
  const pdf::AutoCost b = pdf::auto_cost(big);
  CHECK(b.chord_s > b.adr_s);
  CHECK(b.choice == pdf::SolverMethod::adr);
  CHECK(pdf::estimate_chord_bytes(big) == 0.0);  // what check_memory plans with: no factor
}


TEST_CASE("chord's tip patch: where it covers the sheet, a stale factor solves as a fresh one; without it, slower") {
  // A 30 x 12 sheet (notch tip at 12 dx) that 8 family hops (24 dx) from a cut bond cover: the
  // patch's exact tangent at the solve's start then stands for the whole stiffness, and chord
  // on a factor of the uncut sheet takes the iterations of a factor made at that start.
  pdf::Config c = small_notched_sheet();
  c.geometry.nx = 30;
  c.geometry.length = 0.01;
  c.geometry.notch_length = 0.004;
  c.solver.method = pdf::SolverMethod::chord;
  c.solver.chord_patch_from_s = 0.0;
  c.solver.chord_patch_hops = 8;
  pdf::Model m = pdf::build_model(c);
  pdf::SolverState st(c.solver);
  const double lambda = c.loading.lambda_bulk;
  pdf::solve_equilibrium(m, st, c.solver, lambda - 1e-3);
  pdf::solve_equilibrium(m, st, c.solver, lambda);  // refactorised if the first solve aged it: a fresh factor
  REQUIRE(st.carried().factor);
  cut_random_bonds(m, 0.02, 3);
  pdf::Model fresh = m, plain = m;
  const pdf::SolveResult patched = pdf::solve_equilibrium(m, st, c.solver, lambda);
  CHECK(patched.factorizations == 0);  // the stale factor, patched
  const pdf::SolveResult anew = pdf::solve_equilibrium(fresh, c.solver, lambda);
  CHECK(anew.factorizations == 1);
  CAPTURE(patched.iterations);
  CAPTURE(anew.iterations);
  CHECK(std::abs(patched.iterations - anew.iterations) <= 1);
  CHECK(patched.residual <= c.solver.tolerance);
  // The converged states agree to the tolerance's order.
  double du = 0.0, u = 0.0;
  for (std::size_t i = 0; i < m.points(); ++i) {
    du = std::max(du, (m.u[i] - fresh.u[i]).norm());
    u = std::max(u, fresh.u[i].norm());
  }
  CHECK(du < 1e-3 * u);
  // The same stale factor without the patch needs more.
  pdf::SolverConfig off = c.solver;
  off.chord_patch_hops = 0;
  pdf::SolverState st0(off);
  pdf::Model m0 = pdf::build_model(c);
  pdf::solve_equilibrium(m0, st0, off, lambda - 1e-3);
  pdf::solve_equilibrium(m0, st0, off, lambda);
  cut_random_bonds(m0, 0.02, 3);
  const pdf::SolveResult stale = pdf::solve_equilibrium(m0, st0, off, lambda);
  CAPTURE(stale.iterations);
  CHECK(stale.factorizations == 0);
  CHECK(stale.iterations > patched.iterations);
}

TEST_CASE("auto's early hand-over: a chord solve that fails goes to adr without a fresh factorisation, K0 kept") {
  // solver.hand_over_from_s = 0 gives the small sheet the rule of large grids (where a
  // factorisation costs more than a hard adr re-solve). A factor made at lambda 1.3 on the notched
  // sheet, then 22 % of the bonds cut and the load raised to 2.5: chord on the old K0 stalls.
  // Without the rule it refactorises inside the solve and converges by chord; with it adr takes
  // the solve over from the same start (one restart) and K0 stays for the next solve.
  for (const bool early : {false, true}) {
    CAPTURE(early);
    pdf::Config c = small_notched_sheet();
    c.solver.method = pdf::SolverMethod::automatic;
    if (early) c.solver.hand_over_from_s = 0.0;
    c.loading.lambda_bulk = 1.3;
    pdf::Model m = pdf::build_model(c);
    pdf::SolverState st(c.solver);
    int restarts = 0;
    REQUIRE(pdf::solve_with_recovery(m, st, m.u, 1.3, 0, restarts).method == pdf::SolverMethod::chord);
    const auto K0 = st.chord;
    REQUIRE(K0 != nullptr);
    cut_random_bonds(m, 0.22, 11);
    const pdf::SolveResult s = pdf::solve_with_recovery(m, st, m.u, 2.5, 0, restarts);
    CHECK(s.residual <= c.solver.tolerance);
    if (!early) {
      CHECK(s.method == pdf::SolverMethod::chord);
      CHECK(s.factorizations == 1);
      CHECK(restarts == 0);
    } else {
      CHECK(s.method == pdf::SolverMethod::adr);
      CHECK(s.factorizations == 0);
      CHECK(restarts == 1);
      CHECK(st.chord == K0);
    }
  }
}
