// The fatigue-law fit (fatigue_fit.hpp): recovery of a known law, the refusals of bad calibration
// input, array keys on the command line, the written scene reading back, and thread
// independence of the simulated rates.
#include <doctest/doctest.h>

#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <omp.h>

#include "pdfatigue/model/config.hpp"
#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/fatigue/fatigue_fit.hpp"

namespace {
bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// The SolverError message of a fit that must fail ("" if it returned).
std::string fit_error(const std::function<std::vector<double>(double)>& sim, const std::vector<double>& measured,
                      const pdf::FitControl& ctl) {
  try {
    pdf::fit_power_law(sim, measured, ctl);
  } catch (const pdf::SolverError& e) {
    return e.what();
  }
  return "";
}

std::string fit_input_error(const std::vector<std::string>& ov) {
  try {
    pdf::check_fit_input(pdf::load_scene_from_string("", "scene.toml", ov));
  } catch (const pdf::InputError& e) {
    return e.what();
  }
  return "";
}

// A synthetic simulator: log g_i(B) = log(a_trial c_i) + (B + q B^2) log d_i, i.e. a power law in
// each load's energy excess d_i with an exponent that bends with B (q = 0: straight in B).
struct Synthetic {
  std::vector<double> c, d;
  double a_trial = 1e-6, q = 0.0;
  int calls = 0;
  std::vector<double> rates(double B, double A) const {
    std::vector<double> r;
    for (std::size_t i = 0; i < c.size(); ++i) r.push_back(A * c[i] * std::pow(d[i], B + q * B * B));
    return r;
  }
};
}  // namespace

TEST_CASE("fit: A and B that generated the rates are recovered (two and three loads, straight and bent in B)") {
  for (double q : {0.0, 0.3})
    for (std::size_t n : {2u, 3u}) {
      CAPTURE(q);
      CAPTURE(n);
      Synthetic s;
      s.c = {1.3, 0.9, 1.1};
      s.d = {6660.0, 8870.0, 11690.0};
      s.c.resize(n);
      s.d.resize(n);
      s.q = q;
      const double A_true = 3.2e-5, B_true = 0.55;
      const std::vector<double> measured = s.rates(B_true, A_true);
      pdf::FitControl ctl;
      ctl.a_trial = s.a_trial;
      ctl.B0 = 0.93;
      ctl.tolerance = 1e-6;
      ctl.max_evaluations = 30;
      auto sim = [&](double B) {
        ++s.calls;
        return s.rates(B, s.a_trial);
      };
      const pdf::PowerLawFit f = pdf::fit_power_law(sim, measured, ctl);
      CHECK(f.B == doctest::Approx(B_true).epsilon(1e-5));
      CHECK(f.A == doctest::Approx(A_true).epsilon(1e-3));
      CHECK(s.calls == static_cast<int>(f.history.size()));
      CHECK(std::abs(f.history[f.best].B - f.B) <= 1e-5 * f.B);  // an evaluation at the model's B
    }
}

TEST_CASE("fit: three loads that no power law fits exactly give the least-squares B") {
  // Rates r_i = d_i^0.6 with a 2 % error on the middle load: the least-squares B of log rates
  // with a free log A is the slope of the regression of log r on log d.
  Synthetic s;
  s.c = {1.0, 1.0, 1.0};
  s.d = {6660.0, 8870.0, 11690.0};
  std::vector<double> measured = s.rates(0.6, 1.0);
  measured[1] *= 1.02;
  double mx = 0, my = 0;
  for (int i = 0; i < 3; ++i) mx += std::log(s.d[i]) / 3, my += std::log(measured[i]) / 3;
  double sxy = 0, sxx = 0;
  for (int i = 0; i < 3; ++i) {
    sxy += (std::log(s.d[i]) - mx) * (std::log(measured[i]) - my);
    sxx += (std::log(s.d[i]) - mx) * (std::log(s.d[i]) - mx);
  }
  pdf::FitControl ctl;
  ctl.a_trial = 1.0;
  ctl.tolerance = 1e-7;
  ctl.max_evaluations = 30;
  const auto f = pdf::fit_power_law([&](double B) { return s.rates(B, 1.0); }, measured, ctl);
  CHECK(f.B == doctest::Approx(sxy / sxx).epsilon(1e-5));
}

TEST_CASE("fit: rates that do not depend on B, or ratios no B in range gives, are reported") {
  pdf::FitControl ctl;
  auto flat = [](double) { return std::vector<double>{1e-3, 2e-3}; };
  CHECK_THROWS_AS(pdf::fit_power_law(flat, {1e-3, 3e-3}, ctl), pdf::SolverError);
  // Rates ~ d^B with d_1 < d_2: the ratio r_1/r_2 = (d_1/d_2)^B < 1 for every B > 0, never 2.
  auto power = [](double B) { return std::vector<double>{std::pow(2.0, B), std::pow(4.0, B)}; };
  ctl.max_evaluations = 40;
  CHECK(fit_error(power, {2.0, 1.0}, ctl).find("no B in [0.02, 10]") != std::string::npos);
}

TEST_CASE("fit: rate ratios that jump with B and never reach the measured one are reported, not returned") {
  // The ratio r_1/r_2 wanders below the measured 0.5 for every B: 0.5 (0.97 - 0.01 sin(40 B)).
  auto wandering = [](double B) {
    return std::vector<double>{0.5 * (0.97 - 0.01 * std::sin(40.0 * B)) * std::exp(-0.3 * B), std::exp(-0.3 * B)};
  };
  pdf::FitControl ctl;
  ctl.max_evaluations = 40;
  CHECK(fit_error(wandering, {0.5, 1.0}, ctl).find("fatigue-law fit") == 0);
}

namespace {
// Deterministic roughness: a pseudo-random normal value for (B, shift, load), the same on every call.
double normal_noise(double B, int shift, std::size_t load, unsigned seed) {
  std::seed_seq seq{static_cast<unsigned>(std::llround(B * 1e9) & 0xffffffff), static_cast<unsigned>(shift),
                    static_cast<unsigned>(load), seed};
  std::mt19937 rng(seq);
  return std::normal_distribution<double>(0.0, 1.0)(rng);
}
}  // namespace

TEST_CASE("fit: rough rates (a known roughness) give A and B within their reported spread, and the roughness") {
  // Two loads, log rate = log(A c_i) + B log d_i + rho z (z normal, drawn anew for every B and
  // notch shift). The fit's B and A fall within 3 of their spreads of the truth in every trial,
  // within one in most, and the spread of B is near the one the roughness implies.
  const double A_true = 3.2e-5, B_true = 0.55, rho = 0.02;
  const std::vector<double> c = {1.3, 0.9}, d = {6660.0, 11690.0};
  const double expected = rho * std::sqrt(2.0) / std::log(d[1] / d[0]);  // sd of B from two rough loads
  int within1 = 0, trials = 0;
  for (unsigned seed = 1; seed <= 12; ++seed) {
    CAPTURE(seed);
    auto sim = [&](double B, int shift) {
      std::vector<double> r;
      for (std::size_t i = 0; i < 2; ++i)
        r.push_back(1e-6 * c[i] * std::pow(d[i], B) * std::exp(rho * normal_noise(B, shift, i, seed)));
      return r;
    };
    std::vector<double> measured;
    for (std::size_t i = 0; i < 2; ++i) measured.push_back(A_true * c[i] * std::pow(d[i], B_true));
    pdf::FitControl ctl;
    ctl.a_trial = 1e-6;
    ctl.B0 = 0.93;
    ctl.average = 1;  // one run per evaluation: the roughness's own propagation
    const pdf::PowerLawFit f = pdf::fit_power_law(sim, measured, ctl);
    ++trials;
    REQUIRE(f.roughness.size() == 2);
    CHECK(f.B_spread > 0.2 * expected);
    CHECK(f.B_spread < 3.0 * expected);
    CHECK(std::abs(f.B - B_true) <= 3.0 * std::max(f.B_spread, 0.3 * expected));
    CHECK(std::abs(std::log(f.A / A_true)) <= 3.0 * std::max(f.log_A_spread, 0.3 * expected * std::log(d[0])));
    within1 += std::abs(f.B - B_true) <= std::max(f.B_spread, expected);
    CHECK(static_cast<int>(f.history.size()) <= 12);
  }
  CHECK(within1 >= trials / 2);
}

TEST_CASE("fit: a rate ratio that wiggles with B (not monotone near the root) is fitted through the wiggle") {
  // log r_1 carries a wiggle w sin(60 B + 2 pi shift / 3) of 1.5 %: over B the ratio r_1/r_2 is
  // not monotone near the true B (so a root search on it can step the wrong way), and the notch
  // shifts see the wiggle at other phases, so the roughness measures it. The fit's B is within
  // 3 spreads of the truth and its spread covers the wiggle's effect.
  const double A_true = 2e-5, B_true = 0.6, w = 0.015;
  const std::vector<double> c = {1.0, 1.0}, d = {6660.0, 8870.0};
  auto sim = [&](double B, int shift) {
    const double wig = w * std::sin(60.0 * B + 2.0 * M_PI * shift / 3.0);
    return std::vector<double>{1e-6 * std::pow(d[0], B) * std::exp(wig), 1e-6 * std::pow(d[1], B)};
  };
  // Not monotone: the log ratio's derivative changes sign within 0.05 of the true B.
  auto log_ratio = [&](double B) { const auto r = sim(B, 0); return std::log(r[0] / r[1]); };
  int sign_changes = 0;
  double prev = log_ratio(B_true - 0.05 + 0.001) - log_ratio(B_true - 0.05);
  for (double B = B_true - 0.05; B < B_true + 0.05; B += 0.001) {
    const double dr = log_ratio(B + 0.001) - log_ratio(B);
    sign_changes += (dr > 0.0) != (prev > 0.0);
    prev = dr;
  }
  REQUIRE(sign_changes >= 2);
  const std::vector<double> measured = {A_true * std::pow(d[0], B_true), A_true * std::pow(d[1], B_true)};
  pdf::FitControl ctl;
  ctl.a_trial = 1e-6;
  ctl.B0 = 0.93;
  const pdf::PowerLawFit f = pdf::fit_power_law(sim, measured, ctl);
  const double wiggle_B = w / std::log(d[1] / d[0]);  // the B shift the wiggle's amplitude makes
  CHECK(f.B_spread > 0.2 * wiggle_B);
  CHECK(std::abs(f.B - B_true) <= 3.0 * f.B_spread);
}

TEST_CASE("fit: where the scene's own notch grows persistently faster, the fit averages over the shifts") {
  // The rate at the first load depends on the notch's phase on the lattice, not on B: +3 % for the
  // scene's notch, -1.5 % for the notches shifted by 1/3 and 2/3 dx (their mean: the law's rate),
  // plus a small roughness that is drawn anew for every B. One run per evaluation gives B a spread
  // above 10 % and a B biased by the scene's +3 % (0.03 / log(d_2 / d_1) ~ 0.1); averaged over the
  // shifts the bias goes and the spread falls by sqrt(3).
  const double A_true = 2e-5, B_true = 0.6;
  const std::vector<double> d = {6660.0, 8870.0};
  const double phase[3] = {0.03, -0.015, -0.015};
  auto sim = [&](double B, int shift) {
    const double z0 = 0.002 * normal_noise(B, shift, 0, 7), z1 = 0.002 * normal_noise(B, shift, 1, 7);
    return std::vector<double>{1e-6 * std::pow(d[0], B) * std::exp(phase[shift] + z0),
                               1e-6 * std::pow(d[1], B) * std::exp(z1)};
  };
  const std::vector<double> measured = {A_true * std::pow(d[0], B_true), A_true * std::pow(d[1], B_true)};
  pdf::FitControl ctl;
  ctl.a_trial = 1e-6;
  ctl.B0 = 0.93;
  const pdf::PowerLawFit f = pdf::fit_power_law(sim, measured, ctl);
  CAPTURE(f.B);
  CAPTURE(f.B_spread);
  CAPTURE(f.log_A_spread);
  CHECK(f.averaged == 3);
  CHECK(std::abs(f.B - B_true) < 0.02);
  CHECK(std::abs(f.B - B_true) <= 3.0 * f.B_spread);
  CHECK(f.B_spread < 0.10 * f.B);
  // The accepted point: its shift-0 record in the history, its misfit the mean rates'.
  REQUIRE(f.best >= 0);
  CHECK(f.history[static_cast<std::size_t>(f.best)].B == f.B);
  CHECK(f.history[static_cast<std::size_t>(f.best)].shift == 0);
  CHECK(f.misfit < f.history[static_cast<std::size_t>(f.best)].misfit);  // the phase bias averaged out
  CHECK(std::abs(std::log(f.A / A_true)) <= 3.0 * f.log_A_spread);
  // Every accepted point has its three shifts in the history.
  int at_B = 0;
  for (const auto& e : f.history) at_B += e.B == f.B;
  CHECK(at_B >= 3);
  // Never averaging: the scene's notch biases B by about 0.1 (the check that the averaging is what
  // removes it).
  ctl.average = 1;
  const pdf::PowerLawFit one = pdf::fit_power_law(sim, measured, ctl);
  CHECK(one.averaged == 1);
  CHECK(one.B_spread > 0.10 * one.B);
  CHECK(std::abs(one.B - B_true) > 0.05);
  // A spread target this loose never averages.
  ctl.average = 0;
  ctl.max_B_spread = 1.0;
  CHECK(pdf::fit_power_law(sim, measured, ctl).averaged == 1);
  // With a known roughness (no shifts run at B0 at first) the averaging completes B0 too.
  ctl.max_B_spread = 0.10;
  ctl.roughness = one.roughness;
  const pdf::PowerLawFit known = pdf::fit_power_law(sim, measured, ctl);
  CHECK(known.averaged == 3);
  CHECK(std::abs(known.B - B_true) < 0.02);
}

TEST_CASE("eps_inf fit: a threshold that generated the rates is recovered from a start 30 % off, smooth and rough") {
  // Rates per unit A (t_i - eps_inf)^B at tip energies t_i, a load at or below eps_inf arresting
  // (the simulator throws, as simulated_rates does); data from eps_inf = 7000 J/m^3, B = 0.6. The
  // start, 4900 J/m^3, is what a static study that misjudges the threshold would give.
  const double A_true = 2e-5, B_true = 0.6, e_true = 7000.0;
  const std::vector<double> t = {9000.0, 12000.0, 16000.0, 21000.0};
  std::vector<double> measured;
  for (const double ti : t) measured.push_back(A_true * std::pow(ti - e_true, B_true));
  for (const double rho : {0.0, 0.01}) {
    CAPTURE(rho);
    int calls = 0;
    auto sim = [&](double B, double e, int shift) {
      ++calls;
      std::vector<double> r;
      for (std::size_t i = 0; i < t.size(); ++i) {
        if (t[i] <= e) throw pdf::SolverError("arrested");
        r.push_back(1e-6 * std::pow(t[i] - e, B) * std::exp(rho * normal_noise(B + 1e-3 * e, shift, i, 7)));
      }
      return r;
    };
    pdf::FitControl ctl;
    ctl.a_trial = 1e-6;
    ctl.B0 = 1.0;
    const pdf::ThresholdFit f = pdf::fit_power_law_threshold(sim, measured, ctl, 4900.0, 9800.0);  // [0, 2 x start]
    REQUIRE(f.start_fitted);
    CHECK(f.scan.front().eps_inf == 4900.0);
    // The static start leaves a misfit the fitted threshold removes.
    CHECK(f.scan.front().misfit > 10.0 * f.fit.misfit + 1e-6);
    CHECK(f.at_start.B > B_true * 1.05);  // a threshold too low is taken up by a larger B
    if (rho == 0.0) {
      CHECK(std::abs(f.eps_inf - e_true) <= 0.02 * e_true);
      CHECK(std::abs(f.fit.B - B_true) <= 0.02 * B_true);
      CHECK(std::abs(std::log(f.fit.A / A_true)) <= 0.1);
    } else {
      CHECK(f.eps_inf_spread > 0.0);
      CHECK(std::abs(f.eps_inf - e_true) <= 3.0 * f.eps_inf_spread);
      CHECK(f.eps_inf_spread < 0.2 * e_true);
      CHECK(std::abs(f.fit.B - B_true) <= 3.0 * f.fit.B_spread + 0.05 * B_true);
    }
    MESSAGE("rho " << rho << ": eps_inf " << f.eps_inf << " +- " << f.eps_inf_spread << ", B " << f.fit.B << " +- "
                   << f.fit.B_spread << " (start: B " << f.at_start.B << "), " << calls << " evaluations");
  }
}

TEST_CASE("eps_inf fit: trials above the lowest load's tip energy count as no fit; none that fits is reported") {
  // The true threshold near the top of the range: the golden sections pass it, meet loads that
  // arrest, and come back.
  const std::vector<double> t = {9000.0, 12000.0, 16000.0};
  std::vector<double> measured;
  for (const double ti : t) measured.push_back(2e-5 * std::pow(ti - 8000.0, 0.6));
  int arrested = 0;
  auto sim = [&](double B, double e, int) {
    std::vector<double> r;
    for (const double ti : t) {
      if (ti <= e) ++arrested, throw pdf::SolverError("arrested");
      r.push_back(1e-6 * std::pow(ti - e, B));
    }
    return r;
  };
  pdf::FitControl ctl;
  ctl.a_trial = 1e-6;
  const pdf::ThresholdFit f = pdf::fit_power_law_threshold(sim, measured, ctl, 6000.0, 12000.0, 12);
  CHECK(arrested > 0);
  CHECK(std::abs(f.eps_inf - 8000.0) <= 0.02 * 8000.0);
}

TEST_CASE("eps_inf fit: no threshold in range gives a fit, and the failures are reported") {
  auto sim = [](double, double, int) -> std::vector<double> { throw pdf::SolverError("arrested at 1.5"); };
  pdf::FitControl ctl;
  try {
    pdf::fit_power_law_threshold(sim, {1e-3, 2e-3, 3e-3}, ctl, 5000.0, 10000.0, 4);
    FAIL("returned");
  } catch (const pdf::SolverError& e) {
    CHECK(has(e.what(), "no eps_inf in [0, 10000]"));
    CHECK(has(e.what(), "arrested at 1.5"));
  }
}

TEST_CASE("fit input: the default data are Eq. 4 at calibration.loads; bad input is refused naming the key") {
  const auto c = pdf::load_scene_from_string("", "scene.toml");
  const auto data = pdf::experiment_data(c);
  REQUIRE(data.size() == 3);
  CHECK(data[0].lambda_bulk == 1.55);
  CHECK(data[2].dadN == doctest::Approx(19.18e-4).epsilon(0.005));  // Table 1's 1.65 row
  CHECK(fit_input_error({}).empty());
  CHECK(fit_input_error({"calibration.fit_loads=[1.60,1.65]"}).empty());

  auto e = fit_input_error({"calibration.fit_loads=[1.65]"});
  CHECK(has(e, "calibration.fit_loads"));
  CHECK(has(e, "at least two"));
  e = fit_input_error({"calibration.fit_loads=[1.55,1.70]"});
  CHECK(has(e, "calibration.fit_loads"));
  CHECK(has(e, "no data"));
  e = fit_input_error({"calibration.fit_loads=[1.55,1.55]"});
  CHECK(has(e, "twice"));
  e = fit_input_error({"calibration.loads=[1.30,1.55,1.65]"});
  CHECK(has(e, "calibration.loads"));
  CHECK(has(e, "threshold"));
  e = fit_input_error({"calibration.experiment=[[1.55,1.1e-3],[1.38,2e-4],[1.65,1.9e-3]]"});
  CHECK(has(e, "calibration.experiment"));
  CHECK(has(e, "1.38"));
  e = fit_input_error({"calibration.experiment=[[1.55,1.1e-3],[1.55,1.2e-3]]"});
  CHECK(has(e, "twice"));
  e = fit_input_error({"calibration.experiment=[[1.55,1.1e-3],[1.60001,1.5e-3],[1.60004,1.5e-3]]",
                        "calibration.fit_loads=[1.55,1.60001]"});
  CHECK(has(e, "distinct to 4 decimals"));
  e = fit_input_error({"fatigue.target_crack_extension=0.001"});  // calibrated.toml could not run
  CHECK(has(e, "fatigue.target_crack_extension"));
  e = fit_input_error({"calibration.fit_extension=0.001"});
  CHECK(has(e, "calibration.fit_extension"));
  e = fit_input_error({"geometry.notch_length=0"});
  CHECK(has(e, "geometry.notch_length"));
  e = fit_input_error({"calibration.fit_eps_inf=true"});  // eps_inf, A and B from two loads
  CHECK(has(e, "calibration.fit_eps_inf"));
  CHECK(has(e, "at least three"));
  CHECK(fit_input_error({"calibration.fit_eps_inf=true", "calibration.fit_loads=[1.55,1.60,1.65]"}).empty());
  // Rates that are not positive are refused by the schema already.
  try {
    pdf::load_scene_from_string("[calibration]\nexperiment = [[1.55, 0.0], [1.65, 1e-3]]\n", "scene.toml");
    FAIL("a zero rate was accepted");
  } catch (const pdf::InputError& x) {
    CHECK(has(x.what(), "calibration.experiment"));
    CHECK(has(x.what(), "[1.55, 0]"));
  }
  try {
    pdf::load_scene_from_string("[calibration]\nexperiment = [[1.55, 1e-3, 2.0]]\n", "scene.toml");
    FAIL("a triple was accepted as a pair");
  } catch (const pdf::InputError& x) {
    CHECK(has(x.what(), "pair"));
  }
}

TEST_CASE("array keys on the command line, and the written scene reads back to the same scene") {
  const auto c = pdf::load_scene_from_string(
      "", "scene.toml",
      {"calibration.fit_loads=[1.60,1.65]", "calibration.experiment=[[1.55, 1.1e-3], [1.6, 1.5e-3], [1.65, 1.9e-3]]",
       "calibration.loads=[1.5]", "fatigue.A=1.234567890123e-5", "material.shear_modulus=3061.5"});
  CHECK(c.calibration.fit_loads == std::vector<double>{1.60, 1.65});
  REQUIRE(c.calibration.experiment.size() == 3);
  CHECK(c.calibration.experiment[1][1] == 1.5e-3);
  const std::string toml = pdf::scene_toml(c, "# header\n");
  const auto back = pdf::load_scene_from_string(toml, "back.toml");
  CHECK(pdf::scene_json(back) == pdf::scene_json(c));
  CHECK(back.fatigue.A == c.fatigue.A);
}

TEST_CASE("simulated rates: the same bits on 1 and 2 threads and side by side, and a load that arrests is named") {
  pdf::Config c = pdf::load_scene_from_string("", "scene.toml",
                                              {"geometry.nx=60", "geometry.ny=12", "fatigue.eps_inf=2500",
                                               "calibration.fit_extension=0.004"});
  // One load: its run gets every thread (two loads side by side would run one thread each).
  omp_set_num_threads(1);
  const auto r1 = pdf::simulated_rates(c, {1.65}, 1e-4, 0.5);
  omp_set_num_threads(2);
  const auto r2 = pdf::simulated_rates(c, {1.65}, 1e-4, 0.5);
  const auto both = pdf::simulated_rates(c, {1.55, 1.65}, 1e-4, 0.5);  // side by side
  REQUIRE(r1.size() == 1);
  CHECK(r1[0] > 0.0);
  CHECK(r1 == r2);
  REQUIRE(both.size() == 2);
  CHECK(both[1] == r1[0]);
  CHECK(both[0] < both[1]);
  c.fatigue.eps_inf = 1e6;  // no bond is ever above it
  CHECK(pdf::simulated_rates(c, {1.65}, 1e-4, 0.5, {}, true) == std::vector<double>{0.0});  // a prediction: rate 0
  try {
    pdf::simulated_rates(c, {1.55, 1.65}, 1e-4, 0.5);
    FAIL("an arrested run gave a rate");
  } catch (const pdf::SolverError& e) {
    CHECK(has(e.what(), "lambda_bulk 1.55"));
    CHECK(has(e.what(), "arrested"));
  }
}
