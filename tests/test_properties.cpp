// Properties every state of the model has: momentum balance, mirror symmetry of the notched sheet
// about its crack line, a force kernel that does not allocate, and a stored reference of a small
// fatigue run (a regression of the whole chain against committed numbers).
#include <doctest/doctest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <new>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "pdfatigue/cli/scene_command.hpp"
#include "pdfatigue/fatigue/fatigue.hpp"
#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/model/kernel.hpp"
#include "pdfatigue/solve/solver.hpp"
#include "small_sheet.hpp"

// Allocation counting for the whole test binary: every operator new passes through here, and
// counts while `counting` is set.
namespace {
std::atomic<bool> counting{false};
std::atomic<long> allocations{0};
}  // namespace
void* operator new(std::size_t n) {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace {
// A smooth displacement of every point (grips included) with a swirl, so that no symmetry helps.
void deform(pdf::Model& m, double amplitude) {
  for (std::size_t i = 0; i < m.points(); ++i) {
    const double x = m.cloud.X[i].x() / m.cfg.geometry.length, y = m.cloud.X[i].y() / m.cfg.geometry.height;
    m.u[i] = amplitude * m.cfg.geometry.height *
             pdf::Vec2(0.3 * std::sin(3.1 * x + 1.3 * y) + 0.2 * y, 0.4 * std::cos(2.3 * y - 0.7 * x) + 0.1 * x * y);
  }
}
}  // namespace

TEST_CASE("momentum balance: the forces of all points sum to zero, sum_i f_i V_i = 0 (Eq. 6 is antisymmetric)") {
  for (const double notch : {0.0, 0.008}) {
    CAPTURE(notch);
    pdf::Config c = small_notched_sheet();
    c.geometry.notch_length = notch;
    pdf::Model m = pdf::build_model(c);
    // Some broken bonds away from the notch too: the balance must hold on any bond state.
    cut_random_bonds(m, 0.05, 3);
    deform(m, 0.2);
    REQUIRE(pdf::compute_forces(m).ok);
    pdf::Vec2 total = pdf::Vec2::Zero();
    double scale = 0.0;
    for (std::size_t i = 0; i < m.points(); ++i) {
      total += m.f[i] * m.cloud.volume[i];
      scale += (m.f[i] * m.cloud.volume[i]).norm();
    }
    REQUIRE(scale > 0.0);
    CHECK(total.norm() <= 1e-12 * scale);
  }
}

TEST_CASE("mirror symmetry: the notched sheet's equilibrium is symmetric about its crack line") {
  // ny even: the crack line is y = H/2 and the grid is symmetric about it; the grips move
  // antisymmetrically, so u_x(x, H - y) = u_x(x, y) and u_y(x, H - y) = -u_y(x, y).
  pdf::Config c = small_notched_sheet();
  c.solver.tolerance = 1e-8;
  REQUIRE(c.geometry.ny % 2 == 0);
  pdf::Model m = pdf::build_model(c);
  REQUIRE(pdf::solve_initial(m).residual <= 1e-8);
  const double H = c.geometry.height, dx = m.cloud.dx;
  double worst = 0.0, umax = 0.0;
  int pairs = 0;
  for (std::size_t i = 0; i < m.points(); ++i) {
    umax = std::max(umax, m.u[i].norm());
    for (std::size_t j = 0; j < m.points(); ++j) {  // the mirror point (60 x 12 + grips: cheap)
      if (std::abs(m.cloud.X[j].x() - m.cloud.X[i].x()) > 1e-3 * dx) continue;
      if (std::abs(m.cloud.X[j].y() - (H - m.cloud.X[i].y())) > 1e-3 * dx) continue;
      worst = std::max(worst, std::abs(m.u[j].x() - m.u[i].x()));
      worst = std::max(worst, std::abs(m.u[j].y() + m.u[i].y()));
      ++pairs;
      break;
    }
  }
  CHECK(pairs == static_cast<int>(m.points()));
  REQUIRE(umax > 0.0);
  CHECK(worst <= 1e-5 * umax);  // the solve's tolerance, not round-off, bounds the asymmetry
}

TEST_CASE("the force kernel does not allocate") {
  pdf::Config c = small_notched_sheet();
  pdf::Model m = pdf::build_model(c);
  deform(m, 0.1);
  REQUIRE(pdf::compute_forces(m).ok);  // first call: OpenMP's thread pool and the like
  allocations = 0;
  counting = true;
  const bool ok = pdf::compute_forces(m).ok && pdf::compute_forces(m).ok;
  counting = false;
  CHECK(ok);
  CHECK(allocations.load() == 0);
}

namespace {
std::vector<std::vector<std::string>> read_csv(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) row.push_back(cell);
    rows.push_back(row);
  }
  return rows;
}
}  // namespace

TEST_CASE("stored reference: the main job's first millimetre repeats tests/reference/fatigue_paper_1mm.csv") {
  // The paper's fatigue scene (the main job) to da = 1 mm. Regenerate, when a change is meant to
  // alter results (and say so in its commit), with
  //   build/pdfatigue run input/fatigue_paper.toml --out /tmp/ref --quiet
  //     --set fatigue.target_crack_extension=0.001 --set fatigue.fit_from=0 --set output.vtu=false
  //   cp /tmp/ref/crack_growth.csv tests/reference/fatigue_paper_1mm.csv
  // Tolerances: the same steps and bonds broken exactly; N and da to 1e-9 relative (the CSV's 10
  // significant digits), the mean stretch (8 digits) to 1e-7; the solver columns (iterations,
  // residual, wall time) are not compared.
  const std::string src = PDF_SOURCE_DIR;
  const auto ref = read_csv(src + "/tests/reference/fatigue_paper_1mm.csv");
  REQUIRE(ref.size() > 20);
  const pdf::Config c = pdf::load_scene(src + "/input/fatigue_paper.toml",
                                        {"fatigue.target_crack_extension=0.001", "fatigue.fit_from=0", "output.vtu=false"});
  pdf::Model m = pdf::build_model(c);
  const auto run = pdf::run_fatigue(m, {});
  REQUIRE(run.records.size() == ref.size() - 1);
  REQUIRE(ref[0][0] == "step");
  for (std::size_t k = 0; k < run.records.size(); ++k) {
    CAPTURE(k);
    const auto& r = run.records[k];
    const auto& row = ref[k + 1];
    CHECK(r.step == std::stoi(row[0]));
    CHECK(r.cycles == doctest::Approx(std::stod(row[1])).epsilon(1e-9));
    CHECK(1e3 * r.da == doctest::Approx(std::stod(row[3])).epsilon(1e-9));
    CHECK(r.bonds_broken == std::stoi(row[4]));
    CHECK(r.mean_stretch == doctest::Approx(std::stod(row[5])).epsilon(1e-7));
  }
}

TEST_CASE("scene invariants: a model the scene check accepts has the material law's stiffness, one it refuses would not") {
  // check_carries_load refuses a model whose active bonds reproduce a homogeneous deformation's
  // stress by less than 90 % at interior points, or that leaves a sheet point without an active
  // bond. Over horizons and activity thresholds, on the small intact sheet at lambda 1.3: every
  // accepted model's nominal stress is within 10 % of the incompressible pure-shear law's, and the
  // refused ones include a horizon of 2 dx (89 %) and min_shape_rcond 0.8 (a third inactive).
  struct Variant { double horizon, rcond, family; bool accepted; };
  const Variant variants[] = {{1.5, 1e-3, 0.5, true},  {2.0, 1e-3, 0.5, false}, {2.3, 1e-3, 0.5, true},
                              {3.015, 1e-3, 0.5, true}, {4.0, 1e-3, 0.5, true},  {3.015, 0.3, 0.5, true},
                              {3.015, 0.8, 0.5, false}, {3.015, 1e-3, 1.0, true}};
  for (const Variant& v : variants) {
    CAPTURE(v.horizon);
    CAPTURE(v.rcond);
    CAPTURE(v.family);
    pdf::Config c = small_notched_sheet();
    c.geometry.notch_length = 0.0;
    c.loading.lambda_bulk = 1.3;
    c.peridynamics.horizon_factor = v.horizon;
    c.peridynamics.min_shape_rcond = v.rcond;
    c.peridynamics.min_family_fraction = v.family;
    pdf::Model m = pdf::build_model(c);
    bool accepted = true;
    try {
      pdf::check_carries_load(m);
    } catch (const pdf::InputError&) {
      accepted = false;
    }
    CHECK(accepted == v.accepted);
    if (!accepted) continue;
    const pdf::SolveResult s = pdf::solve_equilibrium(m, c.solver, c.loading.lambda_bulk);
    const double lam = c.loading.lambda_bulk, law = m.mat.mu * (lam - 1.0 / (lam * lam * lam));
    CHECK(std::abs(s.reaction_force / c.geometry.length / law - 1.0) < 0.1);
  }
}
