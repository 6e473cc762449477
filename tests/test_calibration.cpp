// Crack-tip stretch study: largest-stretch selection, tip path, thread independence, and the
// period/transient detection.
#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <omp.h>

#include "pdfatigue/fatigue/calibration.hpp"
#include "pdfatigue/model/material.hpp"
#include "small_sheet.hpp"
#include "temp_dir.hpp"

namespace {
pdf::Config small_notched() {
  pdf::Config c = small_notched_sheet();
  c.calibration.target_advance = 0.0015;
  c.calibration.max_iterations = 200;
  return c;
}
double max_candidate_stretch(const pdf::Model& m) {
  double best = 0;
  for (std::size_t i = 0; i < m.points(); ++i) {
    if (!m.is_free(i)) continue;
    for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e) {
      const std::uint32_t j = m.bonds.nbr[e];
      if (j < i || !m.is_free(j) || !(m.bs.active[e] || m.bs.active[m.bonds.rev[e]])) continue;
      best = std::max(best, pdf::bond_stretch(m, e));
    }
  }
  return best;
}
}  // namespace

TEST_CASE("study breaks the largest-stretch bonds and the tip runs along the notch line") {
  pdf::Config c = small_notched();
  pdf::Model m = pdf::build_model(c);
  const auto before = m.bs.intact;
  double expected_max = -1;
  int calls = 0;
  const pdf::Model* mp = &m;
  pdf::StudyResult s = pdf::tip_stretch_study(m, c.calibration, [&](const pdf::TipRecord& r) {
    if (expected_max > 0) CHECK(r.max_stretch == doctest::Approx(expected_max).epsilon(1e-12));
    CHECK(r.tip_stretch <= r.max_stretch);
    CHECK(r.bonds_broken == c.calibration.bonds_per_iteration);
    expected_max = max_candidate_stretch(*mp);  // what the next iteration must break
    ++calls;
  });
  REQUIRE(calls == static_cast<int>(s.records.size()));
  CHECK(s.records.back().tip_x - c.geometry.notch_length >= c.calibration.target_advance - 1e-3 / 3);
  for (std::size_t k = 1; k < s.records.size(); ++k) CHECK(s.records[k].tip_x >= s.records[k - 1].tip_x);
  // Every bond the study broke has both end points within a horizon of the crack line.
  const double yc = 0.5 * c.geometry.height;
  int newly = 0;
  for (std::size_t i = 0; i < m.points(); ++i)
    for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e)
      if (before[e] && !m.bs.intact[e]) {
        ++newly;
        CHECK(std::abs(m.cloud.X[i].y() - yc) < m.bonds.delta);
        CHECK(m.cloud.X[i].x() > c.geometry.notch_length - m.bonds.delta);
      }
  CHECK(newly == 2 * 2 * static_cast<int>(s.records.size()));
}

TEST_CASE("tip_stretch.csv is identical for 1 and 2 threads") {
  std::string text[2];
  const TempDir tmp("tip_csv");
  for (int t = 1; t <= 2; ++t) {
    omp_set_num_threads(t);
    pdf::Config c = small_notched();
    pdf::Model m = pdf::build_model(c);
    const auto s = pdf::tip_stretch_study(m, c.calibration);
    const auto f = tmp.path / ("tip_" + std::to_string(t) + ".csv");
    pdf::write_tip_csv(f.string(), s);
    std::ifstream in(f);
    std::stringstream ss;
    ss << in.rdbuf();
    text[t - 1] = ss.str();
  }
  omp_set_num_threads(2);
  CHECK(text[0].size() > 100);
  CHECK(text[0] == text[1]);
}

TEST_CASE("periodic mean recovers a known period and transient from synthetic data") {
  std::mt19937 rng(99);
  std::normal_distribution<double> noise(0.0, 0.01);
  for (int period : {7, 9, 12}) {
    std::vector<pdf::TipRecord> rec;
    std::vector<double> x;
    const double dx = 1.0 / 3.0;
    for (int k = 0; k < 150; ++k) {
      const double v = 3.5 + 2.0 * std::exp(-k / 3.0) + 0.25 * std::sin(2 * M_PI * k / period) + noise(rng);
      x.push_back(v);
      pdf::TipRecord r;
      r.tip_x = 20.0 + dx * k / period;  // one dx per period
      rec.push_back(r);
    }
    const int p = pdf::lattice_period(rec, dx);
    CHECK(p == period);
    const auto pm = pdf::periodic_mean(x, p);
    CHECK(pm.mean == doctest::Approx(3.5).epsilon(0.01));
    CHECK(pm.transient_end >= 3);
    CHECK(pm.transient_end <= 20);
    CHECK(pm.periods >= 5);
  }
}

TEST_CASE("threshold load: G = H W(lambda) = 7.03 J/m^2 at lambda 1.395 (docs/paper-errata.md)") {
  const double l = pdf::threshold_stretch(3060.0, 0.010, 7.03);
  CHECK(l == doctest::Approx(1.395).epsilon(1e-3));
  CHECK(0.5 * 3060 * (l * l + 1 / (l * l) - 2) * 0.010 == doctest::Approx(7.03).epsilon(1e-12));
}
