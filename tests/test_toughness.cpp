// Fast fracture from the toughness (calibration.hpp critical_energy, fatigue/ramp.hpp): eps_c
// from material.fracture_energy, the ramp that runs away at H W = Gamma, pop-ins that arrest.
#include <doctest/doctest.h>

#include <cmath>

#include "pdfatigue/fatigue/calibration.hpp"
#include "pdfatigue/fatigue/fatigue.hpp"
#include "pdfatigue/fatigue/ramp.hpp"
#include "pdfatigue/model/config.hpp"
#include "pdfatigue/solve/solver.hpp"

namespace {
// A pure-shear sheet of ny rows at the paper's dx = 1/3 mm, five times as long as high, notch
// 2/5 of its length (ny = 30: the paper's sheet).
pdf::Config sheet(int ny) {
  pdf::Config c;
  const double dx = 1.0 / 3.0e3;
  c.geometry.ny = ny;
  c.geometry.nx = 5 * ny;
  c.geometry.height = ny * dx;
  c.geometry.length = 5 * ny * dx;
  c.geometry.notch_length = 2 * ny * dx;
  c.output.vtu = false;
  return c;
}
double rivlin_thomas(const pdf::Config& c, double lam) {
  return 0.5 * c.material.shear_modulus * (lam * lam + 1.0 / (lam * lam) - 2.0) * c.geometry.height;
}
// Gamma = H W(2) on the paper's sheet (34.4 J/m^2) and its eps_c, measured once.
const pdf::CriticalEnergy& paper_sheet_eps_c() {
  static const pdf::CriticalEnergy ce = [] {
    const pdf::Config a = sheet(30);
    return pdf::critical_energy(a, rivlin_thomas(a, 2.0));
  }();
  return ce;
}
}  // namespace

TEST_CASE("eps_c from the fracture energy: a ramp runs away at H W = Gamma on sheets of two heights") {
  const pdf::Config a = sheet(30);
  const double gamma = rivlin_thomas(a, 2.0);  // 34.4 J/m^2: lambda_c = 2 on the 10 mm sheet
  const pdf::CriticalEnergy& ce = paper_sheet_eps_c();
  CHECK(ce.fracture_energy == gamma);
  CHECK(ce.lambda_c == doctest::Approx(2.0).epsilon(1e-6));
  CHECK_FALSE(ce.extrapolated);
  REQUIRE(ce.studies.front().periods >= 3);
  CHECK(ce.eps_c > 0.0);
  // Round trip: the study at lambda_c measures eps_c again.
  CHECK(pdf::trough_energy(a, pdf::tip_stretch_at(a, ce.lambda_c)) == doctest::Approx(ce.eps_c).epsilon(1e-12));
  for (const int ny : {30, 36}) {
    CAPTURE(ny);
    pdf::Config c = sheet(ny);
    pdf::Model m = pdf::build_model(c);
    pdf::RampOptions o;
    o.from = 1.5;
    o.to = 3.0;
    o.step = 0.005;
    o.eps_c = ce.eps_c;
    const pdf::RampResult r = pdf::toughness_ramp(m, o);
    REQUIRE(r.ran_away);
    const double ratio = r.levels.back().G_rivlin_thomas / gamma;
    MESSAGE("ny ", ny, ": ran away at lambda ", r.levels.back().lambda_bulk, ", H W / Gamma = ", ratio, ", ",
            r.pop_ins, " pop-ins");
    CHECK(ratio == doctest::Approx(1.0).epsilon(0.05));
    CHECK(r.pop_ins >= 1);  // the fresh notch's hot tip pops in well below Gamma and arrests
  }
}

TEST_CASE("a pop-in that arrests is not fast fracture: the fatigue life goes on") {
  pdf::Config c = sheet(30);
  const pdf::CriticalEnergy& ce = paper_sheet_eps_c();
  c.loading.lambda_bulk = 1.8;  // H W = 0.69 Gamma: the fresh notch pops in, then arrests
  c.fatigue.enabled = true;
  c.fatigue.eps_inf = 6000.0;
  c.fatigue.eps_c = ce.eps_c;
  c.fatigue.target_crack_extension = 0.002;
  c.fatigue.fit_from = 0.0;
  pdf::Model m = pdf::build_model(c);
  const pdf::FatigueRun r = pdf::run_fatigue(m, {});
  CHECK(r.stop == pdf::StopReason::target);
  CHECK(r.pop_ins >= 1);
  CHECK(r.records.front().bonds_broken_fast > 0);
  CHECK(r.records.back().cycles > 0.0);
  // Above Gamma the first loading runs away: the life ends at N = 0.
  c.loading.lambda_bulk = 2.2;
  pdf::Model m2 = pdf::build_model(c);
  const pdf::FatigueRun r2 = pdf::run_fatigue(m2, {});
  CHECK(r2.stop == pdf::StopReason::fast_fracture);
  CHECK(r2.cycles_to_failure == 0.0);
}

TEST_CASE("eps_c extrapolated in G agrees with the direct study where both can be run") {
  // The line through the troughs at 0.75 and 0.5 Gamma, carried to Gamma, against the study at
  // lambda_c itself (on the paper's grid: 47.8 against 49.2 kJ/m^3 at 53 J/m^2).
  const pdf::Config a = sheet(30);
  const double gamma = rivlin_thomas(a, 2.0);
  const pdf::CriticalEnergy& direct = paper_sheet_eps_c();
  const pdf::CriticalEnergy ex = pdf::critical_energy_extrapolated(a, gamma);
  CHECK(ex.extrapolated);
  MESSAGE("eps_c direct ", direct.eps_c, ", extrapolated ", ex.eps_c, " J/m^3 (", ex.how, ")");
  CHECK(ex.eps_c == doctest::Approx(direct.eps_c).epsilon(0.10));
}
