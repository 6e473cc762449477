// Scenes beyond the paper's sheet: notches as segments, holes, crack paths, block loading, and
// the refusal of bad geometry.
#include <doctest/doctest.h>

#include <cmath>
#include <string>

#include "pdfatigue/fatigue/crack_paths.hpp"
#include "pdfatigue/fatigue/fatigue.hpp"
#include "pdfatigue/model/errors.hpp"
#include "small_sheet.hpp"

namespace {
pdf::FatigueRun run(const pdf::Config& c) {
  pdf::Model m = pdf::build_model(c);
  return pdf::run_fatigue(m, {});
}

// The crack paths of a finished run rebuilt in one batch from its model: every sheet bond broken
// since the start is a sample.
pdf::CrackPaths final_paths(const pdf::Model& m) {
  const pdf::Model m0 = pdf::build_model(m.cfg);
  pdf::CrackPaths p(m0);
  std::vector<std::uint32_t> broken;
  for (std::uint32_t e = 0; e < m.bonds.size(); ++e)
    if (m.bonds.rev[e] > e && !m.bs.intact[e] && m0.bs.intact[e]) broken.push_back(e);
  p.add(m, broken);
  return p;
}

void check_same_records(const pdf::FatigueRun& a, const pdf::FatigueRun& b) {
  REQUIRE(a.records.size() == b.records.size());
  for (std::size_t k = 0; k < a.records.size(); ++k) {
    CHECK(a.records[k].cycles == b.records[k].cycles);
    CHECK(a.records[k].da == b.records[k].da);
    CHECK(a.records[k].bonds_broken == b.records[k].bonds_broken);
    CHECK(a.records[k].solver_iterations == b.records[k].solver_iterations);
  }
}

std::string refusal(const std::string& toml) {
  try {
    pdf::load_scene_from_string(toml, "bad.toml");
  } catch (const pdf::InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("a horizontal notch given as a segment equals geometry.notch_length bit for bit") {
  pdf::Config a = small_fatigue();
  pdf::Config b = a;
  b.geometry.notch_length = 0.0;
  b.geometry.notches = {{{0.0, a.crack_line_y()}, {a.geometry.notch_length, a.crack_line_y()}}};
  pdf::Model ma = pdf::build_model(a), mb = pdf::build_model(b);
  CHECK(ma.bs.intact == mb.bs.intact);
  pdf::Model ra = pdf::build_model(a), rb = pdf::build_model(b);
  const auto x = pdf::run_fatigue(ra, {}), y = pdf::run_fatigue(rb, {});
  check_same_records(x, y);
  CHECK(ra.bs.intact == rb.bs.intact);
}

TEST_CASE("crack paths: a straight crack's da is its tip's advance along the crack line within 0.1 dx") {
  // The main job's scene (the paper's sheet, 150 x 30) over its first 60 steps (1.5 mm): after
  // every step da equals the advance of the furthest crossing of the crack line by a broken bond
  // (crack_tip_x) within 0.1 dx. A notch's bonds are sampled where they cross it (their midpoints
  // read the notch 0.25 dx long, and da 0.35 dx short).
  pdf::Config c = pdf::load_scene(std::string(PDF_SOURCE_DIR) + "/input/fatigue_paper.toml", {"output.vtu=false"});
  c.fatigue.max_steps = 60;
  pdf::Model m = pdf::build_model(c);
  const double tip0 = pdf::crack_tip_x(m);
  double worst = 0.0;
  int steps = 0;
  pdf::FatigueOutput out;
  out.after_step = [&](const pdf::FatigueRecord& r) {
    worst = std::max(worst, std::abs(r.da - (pdf::crack_tip_x(m) - tip0)));
    ++steps;
  };
  const auto r = pdf::run_fatigue(m, out);
  REQUIRE(steps == 60);
  CHECK(r.records.back().da > 1.2e-3);  // the crack did grow
  CHECK(worst <= 0.1 * c.dx());
  // One tip, at the crack line, its length the notch's (the pre-notch crossing: within 0.1 dx).
  const pdf::CrackPaths p(pdf::build_model(c));
  REQUIRE(p.tips().size() == 1);
  CHECK(std::abs(p.tips()[0].length - tip0) <= 0.1 * c.dx());
}

TEST_CASE("crack paths: a bond broken beside the tip counts as a branch, the crack line's tip catches up") {
  // The small sheet at lambda 1.8 breaks, at step 18, a bond beside the crack that no bond
  // crossing the crack line has reached: da, a path length, reads 1.1 dx ahead of crack_tip_x
  // until the straight crack passes it (step 26); at the target both agree within a dx.
  pdf::Config c = small_fatigue();
  pdf::Model m = pdf::build_model(c);
  const double tip0 = pdf::crack_tip_x(m);
  double lead = 0.0;
  pdf::FatigueOutput out;
  out.after_step = [&](const pdf::FatigueRecord& r) { lead = std::max(lead, r.da - (pdf::crack_tip_x(m) - tip0)); };
  const auto r = pdf::run_fatigue(m, out);
  REQUIRE(r.stop == pdf::StopReason::target);
  CHECK(lead > 0.5 * c.dx());
  CHECK(std::abs(r.records.back().da - (pdf::crack_tip_x(m) - tip0)) <= c.dx());
}

TEST_CASE("an interior crack grows its two tips symmetrically") {
  pdf::Config c = small_fatigue();
  c.geometry.length = 0.030;
  c.geometry.nx = 90;
  c.geometry.notch_length = 0.0;
  const double y = c.crack_line_y();
  c.geometry.notches = {{{0.010, y}, {0.020, y}}};
  c.fatigue.target_crack_extension = 0.005;
  pdf::Model m = pdf::build_model(c);
  const auto r = pdf::run_fatigue(m, {});
  REQUIRE(r.stop == pdf::StopReason::target);
  const pdf::CrackPaths p = final_paths(m);
  const auto& t = p.tips();
  REQUIRE(t.size() == 2);
  CHECK(std::abs(p.extension() - r.records.back().da) < 1e-12);
  CHECK(std::abs(t[0].length - t[1].length) <= c.dx());
  CHECK(std::abs(t[0].x.x() - (c.geometry.length - t[1].x.x())) <= c.dx());  // mirror images in x = 15 mm
  CHECK(t[0].x.x() < 0.010 - 0.002);  // both grew (2.5 mm each, within a dx)
  CHECK(t[1].x.x() > 0.020 + 0.002);
}

TEST_CASE("block loading: one block equals constant loading bit for bit") {
  pdf::Config c = small_fatigue();
  pdf::Config b = c;
  b.loading.blocks = {{c.loading.lambda_bulk, 1e9}};
  check_same_records(run(c), run(b));
}

TEST_CASE("block loading: two equal blocks in a row equal one block of their total") {
  pdf::Config c = small_fatigue();
  const auto whole = run(c);
  const double half = 0.5 * whole.records.back().cycles;
  pdf::Config one = c, two = c;
  one.loading.blocks = {{c.loading.lambda_bulk, 4 * half}};
  two.loading.blocks = {{c.loading.lambda_bulk, half}, {c.loading.lambda_bulk, 3 * half}};
  const auto a = run(one), b = run(two);
  REQUIRE(b.records.size() == a.records.size() + 1);  // the step that ends the first block
  std::size_t k = 0;
  for (const auto& x : b.records) {
    if (x.block_end) {
      CHECK(x.cycles == doctest::Approx(half).epsilon(1e-12));
      continue;
    }
    CHECK(x.cycles == doctest::Approx(a.records[k].cycles).epsilon(1e-9));
    CHECK(x.da == a.records[k].da);
    ++k;
  }
}

TEST_CASE("block loading: a block below the threshold elapses without growth; the history ends the run") {
  pdf::Config c = small_fatigue();
  c.fatigue.target_crack_extension = 0.005;
  c.loading.blocks = {{1.8, 200.0}, {1.05, 1000.0}};
  c.loading.repeat = 2;
  pdf::Model m = pdf::build_model(c);
  const auto r = pdf::run_fatigue(m, {});
  CHECK(r.stop == pdf::StopReason::end_of_loading);
  for (std::size_t i = 0; i < m.points(); ++i)  // the run ends at the last block's load
    if (m.cloud.kind[i] == pdf::PointKind::grip_top)
      CHECK(m.u[i].y() == doctest::Approx(0.05 * (m.cloud.X[i].y() - 0.5 * c.geometry.height)));
  CHECK(r.records.back().cycles == doctest::Approx(2400.0).epsilon(1e-12));
  for (std::size_t k = 1; k < r.records.size(); ++k)
    if (r.records[k].lambda_bulk == 1.05) {
      CHECK(r.records[k].bonds_broken == 0);  // no pair above eps_inf at 1.05
      CHECK(r.records[k].block_end);
      CHECK(r.records[k].dN == doctest::Approx(1000.0));
    }
}

TEST_CASE("block loading: a history whose every block is below the threshold arrests after one pass") {
  // 1.3 and 1.35 leave no pair above eps_inf: the run says arrested once each block has had its
  // turn without growth, instead of stepping through 100,000 repeats.
  pdf::Config c = small_fatigue();
  c.loading.lambda_bulk = 1.3;
  c.loading.blocks = {{1.3, 100.0}, {1.35, 100.0}};
  c.loading.repeat = 100000;
  pdf::Model m = pdf::build_model(c);
  const auto r = pdf::run_fatigue(m, {});
  CHECK(r.stop == pdf::StopReason::arrested);
  CHECK(r.records.size() <= 4);
  for (const auto& x : r.records) CHECK(x.bonds_broken == 0);
  CHECK(std::isnan(r.cycles_to_failure));
}

TEST_CASE("a crack that enters a hole goes on from its far rim") {
  pdf::Config c = small_fatigue();
  c.geometry.holes = {{{0.012, c.crack_line_y()}, 0.001}};  // hole from x = 11 to 13 mm, notch tip at 8
  c.fatigue.stop = pdf::FatigueStop::separation;
  pdf::Model m = pdf::build_model(c);
  const auto r = pdf::run_fatigue(m, {});
  CHECK(r.stop == pdf::StopReason::separated);  // not arrested at the hole
  CHECK(r.cycles_to_failure == r.records.back().cycles);
  const auto& X = m.cloud.X;
  double far = 0.0;  // the furthest broken sheet bond beyond the hole, x
  for (std::uint32_t e = 0; e < m.bonds.size(); ++e) {
    const std::uint32_t i = m.bonds.nbr[e], j = m.bonds.nbr[m.bonds.rev[e]];
    if (!m.bs.intact[e] && m.cloud.kind[i] != pdf::PointKind::fragment && m.cloud.kind[j] != pdf::PointKind::fragment)
      far = std::max(far, std::min(X[i].x(), X[j].x()));
  }
  CHECK(far > 0.013 + 3 * c.dx());  // grew on from the far rim, by the same law
  // ... and da counts it: the path runs across the hole, so da reaches the furthest broken bond.
  MESSAGE("da at the end ", r.records.back().da, " m, furthest broken bond beyond the notch tip ", far - 0.008, " m");
  CHECK(r.records.back().da >= far - 0.008 - 2 * c.dx());
  int fatigue = 0, other = 0;
  for (const auto& x : r.records) {
    other += x.bonds_broken_inverted + x.bonds_broken_fast;
    fatigue += x.bonds_broken - x.bonds_broken_inverted - x.bonds_broken_fragment - x.bonds_broken_fast;
  }
  CHECK(other < 0.05 * fatigue);
}

TEST_CASE("a crack that stalls at a hole's rim with its damage just below D0 enters the hole") {
  // input/hole_on_crack_path.toml on the paper's grid: the rim points next to the tip end at
  // D = 7/18 = 0.389 (their families cut by the hole) with the shielded ligament below eps_inf;
  // before the stalled-hole rule the run ended "arrested" there (at chord_patch_hops 1).
  const std::string src = PDF_SOURCE_DIR;
  const pdf::Config c = pdf::load_scene(src + "/input/hole_on_crack_path.toml",
                                        {"output.vtu=false", "fatigue.stop=\"separation\""});
  pdf::Model m = pdf::build_model(c);
  const auto r = pdf::run_fatigue(m, {});
  CHECK(r.stop == pdf::StopReason::separated);
  CHECK(r.records.back().da > 0.010);  // past the hole (its far rim is 9 mm beyond the notch tip)
}

TEST_CASE("crack paths do not jump onto another notch the crack has not reached") {
  // A cut from edge to edge (no tip of its own) 4 mm ahead of the notch tip.
  pdf::Config c = small_fatigue();
  c.geometry.notches = {{{0.012, 0.0}, {0.012, c.geometry.height}}};
  c.fatigue.target_crack_extension = 0.004;
  pdf::Model m = pdf::build_model(c);
  const auto r = pdf::run_fatigue(m, {});
  double far = 0.0;  // the furthest fatigue-broken bond's midpoint, x
  const pdf::Model m0 = pdf::build_model(c);
  for (std::uint32_t e = 0; e < m.bonds.size(); ++e)
    if (!m.bs.intact[e] && m0.bs.intact[e])
      far = std::max(far, 0.5 * (m.cloud.X[m.bonds.nbr[e]].x() + m.cloud.X[m.bonds.nbr[m.bonds.rev[e]]].x()));
  CHECK(r.records.back().da <= far - 0.008 + c.dx());
  for (std::size_t k = 1; k < r.records.size(); ++k) CHECK(r.records[k].da - r.records[k - 1].da <= 2 * c.dx());
}

TEST_CASE("holes: no point inside and no bond across") {
  pdf::Config c = small_notched_sheet();
  c.geometry.holes = {{{0.015, 0.002}, 0.001}};
  const pdf::Model m = pdf::build_model(c);
  const pdf::Model full = pdf::build_model(small_notched_sheet());
  const Eigen::Vector2d o(0.015, 0.002);
  std::size_t inside = 0;
  for (const auto& x : full.cloud.X) inside += (x - o).norm() < 0.001;
  CHECK(inside > 0);
  CHECK(m.points() == full.points() - inside);
  for (std::size_t i = 0; i < m.points(); ++i) {
    CHECK((m.cloud.X[i] - o).norm() >= 0.001);
    for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e)
      CHECK(pdf::segment_distance(m.cloud.X[i], m.cloud.X[m.bonds.nbr[e]], o) >= 0.001);
  }
}

TEST_CASE("bad geometry and blocks are refused, naming the key") {
  const std::string g = "[geometry]\nlength = 0.02\nheight = 0.004\nnx = 60\nny = 12\nnotch_length = 0.008\n";
  CHECK(refusal(g + "[[geometry.notch]]\nstart = [0.0, 0.002]\nend = [0.025, 0.002]\n").find("geometry.notch[1].end") !=
        std::string::npos);
  CHECK(refusal(g + "[[geometry.notch]]\nstart = [0.005, 0.002]\nend = [0.006, 0.0045]\n").find("geometry.notch[1].end") !=
        std::string::npos);  // into the top grip
  CHECK(refusal(g + "[[geometry.notch]]\nstart = [0.005, 0.002]\nend = [0.005, 0.002]\n").find("geometry.notch[1]") !=
        std::string::npos);  // zero length
  CHECK(refusal(g + "[[geometry.notch]]\nstart = [0.005, 0.002]\n").find("geometry.notch[1].end") != std::string::npos);
  CHECK(refusal(g + "[[geometry.notch]]\nstart = [0.005, 0.002]\nend = [0.006, 0.002]\ndepth = 1\n")
            .find("geometry.notch[1].depth") != std::string::npos);
  CHECK(refusal(g + "[[geometry.hole]]\ncenter = [0.019, 0.002]\nradius = 0.002\n").find("geometry.hole[1]") !=
        std::string::npos);  // outside the sheet
  CHECK(refusal(g + "[[geometry.hole]]\ncenter = [0.01, 0.0035]\nradius = 0.001\n").find("geometry.hole[1]") !=
        std::string::npos);  // into the grip
  CHECK(refusal(g + "[[geometry.hole]]\ncenter = [0.014, 0.002]\nradius = 0.001\n[[geometry.hole]]\ncenter = "
                    "[0.0155, 0.002]\nradius = 0.001\n")
            .find("geometry.hole[2] overlaps geometry.hole[1]") != std::string::npos);
  CHECK(refusal(g + "[[geometry.hole]]\ncenter = [0.01, 0.002]\nradius = 0.0\n").find("geometry.hole[1].radius") !=
        std::string::npos);
  CHECK(refusal(g + "[[geometry.hole]]\ncenter = [0.0015, 0.002]\nradius = 0.0012\n").find("geometry.hole[1]") !=
        std::string::npos);  // a strip thinner than the horizon at the left edge
  CHECK(refusal(g + "[[geometry.hole]]\ncenter = [0.0095, 0.002]\nradius = 0.0012\n").find("notch_length") !=
        std::string::npos);  // a ligament thinner than the horizon ahead of the notch tip
  CHECK(refusal(g + "[[geometry.hole]]\ncenter = [0.014, 0.002]\nradius = 0.001\n[[geometry.hole]]\ncenter = "
                    "[0.0165, 0.002]\nradius = 0.001\n").find("geometry.hole[2] is") != std::string::npos);
  CHECK(refusal(g + "[loading]\nblocks = [[1.6, 100]]\n").find("fatigue.enabled") != std::string::npos);
  CHECK(refusal(g + "[loading]\nrepeat = 3\n").find("loading.repeat") != std::string::npos);
  const std::string f = "[fatigue]\nenabled = true\ntarget_crack_extension = 0.005\n";
  CHECK(refusal(g + f + "[loading]\nblocks = [[1.6, 100], [1.5, 0]]\n").find("loading.blocks") != std::string::npos);
  CHECK(refusal(g + f + "[loading]\nblocks = [[1.6, 100]]\nlambda_bulk = 1.5\n").find("loading.lambda_bulk") !=
        std::string::npos);
  // Accepted: the first block's load is lambda_bulk; the geometry reads back from scene_toml.
  pdf::Config ok = pdf::load_scene_from_string(
      g + f + "[loading]\nblocks = [[1.6, 100], [1.5, 50]]\n[[geometry.notch]]\nstart = [0.0, 0.001]\nend = [0.005, "
          "0.003]\n[[geometry.hole]]\ncenter = [0.014, 0.002]\nradius = 0.001\n",
      "ok.toml");
  CHECK(ok.loading.lambda_bulk == 1.6);
  const pdf::Config back = pdf::load_scene_from_string(pdf::scene_toml(ok, ""), "back.toml");
  CHECK(pdf::scene_json(back) == pdf::scene_json(ok));
  REQUIRE(back.geometry.notches.size() == 1);
  CHECK(back.geometry.notches[0].end[1] == 0.003);
  CHECK(back.geometry.holes[0].radius == 0.001);
}

TEST_CASE("a notch through a row of points cuts as the same notch moved a hair to its right") {
  // The notch runs left to right along the row y = (5 + 1/2) dx: it cuts the bonds from the row
  // downwards (its right side) and none upwards, exactly as the notch 0.01 dx lower does.
  pdf::Config c = small_notched_sheet();
  c.geometry.notch_length = 0.0;
  const double dx = c.dx(), y = 5.5 * dx;
  auto intact_with_notch_at = [&](double yy) {
    pdf::Config k = c;
    k.geometry.notches = {{{0.0, yy}, {24.1 * dx, yy}}};  // its tip clear of where bonds cross the row
    return pdf::count_intact(pdf::build_model(k));
  };
  const pdf::Model m0 = pdf::build_model(c);
  bool on_row = false;  // the row really holds points
  for (const auto& x : m0.cloud.X) on_row = on_row || std::abs(x.y() - y) < 1e-12;
  REQUIRE(on_row);
  const std::size_t on = intact_with_notch_at(y), below = intact_with_notch_at(y - 0.01 * dx);
  CHECK(on == below);
  CHECK(on < pdf::count_intact(m0));
}
