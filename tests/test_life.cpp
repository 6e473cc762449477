// The end of a fatigue life (fatigue.hpp, separation.hpp): separation, fragments, fast fracture,
// G per step and the summary of a run the solver could not finish.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <utility>
#include <vector>

#include "pdfatigue/fatigue/fatigue.hpp"
#include "pdfatigue/fatigue/separation.hpp"
#include "pdfatigue/model/config.hpp"
#include "pdfatigue/model/kernel.hpp"
#include "pdfatigue/solve/solver.hpp"
#include "small_sheet.hpp"

namespace {
// Whether a force-carrying bond pair crosses the crack line (the only cut of the sheet).
bool active_across(const pdf::Model& m) {
  const double y0 = m.cfg.crack_line_y();
  for (std::uint32_t e = 0; e < m.bonds.size(); ++e) {
    const std::uint32_t i = m.bonds.nbr[m.bonds.rev[e]], j = m.bonds.nbr[e];
    if ((m.cloud.X[i].y() - y0) * (m.cloud.X[j].y() - y0) < 0 && m.bs.intact[e] && m.bs.active[e]) return true;
  }
  return false;
}
// The intact pairs (lower bond of each) across the crack line, by the x of their midpoints.
std::vector<std::uint32_t> pairs_across_crack_line(const pdf::Model& m) {
  const double y0 = m.cfg.crack_line_y();
  std::vector<std::pair<double, std::uint32_t>> across;
  for (std::uint32_t e = 0; e < m.bonds.size(); ++e) {
    const std::uint32_t i = m.bonds.nbr[m.bonds.rev[e]], j = m.bonds.nbr[e];
    if (e < m.bonds.rev[e] && m.bs.intact[e] && (m.cloud.X[i].y() - y0) * (m.cloud.X[j].y() - y0) < 0)
      across.push_back({0.5 * (m.cloud.X[i].x() + m.cloud.X[j].x()), e});
  }
  std::sort(across.begin(), across.end());
  std::vector<std::uint32_t> out;
  for (const auto& [x, e] : across) out.push_back(e);
  return out;
}
}  // namespace

TEST_CASE("separation is found on the break of the last force-carrying bond that joins the grips") {
  pdf::Model m = pdf::build_model(small_notched_sheet());
  int restarts = 0;
  const double r0 = pdf::solve_with_recovery(m, m.u, m.cfg.loading.lambda_bulk, 0, restarts).reaction_force;
  REQUIRE(r0 > 0.0);
  // Every pair across the crack line, by the x of its midpoint: the notch extended bond by bond.
  const std::vector<std::uint32_t> across = pairs_across_crack_line(m);
  REQUIRE(across.size() > 100);
  std::size_t separated_at = across.size();
  for (std::size_t k = 0; k < across.size(); ++k) {
    pdf::break_bond(m, across[k]);
    pdf::refresh_shapes(m);
    const bool joined = pdf::grip_links(m).joined;
    CHECK(joined == active_across(m));
    if (!joined) {
      separated_at = k;
      break;
    }
  }
  REQUIRE(separated_at < across.size());
  CHECK(separated_at > across.size() / 2);  // not before the crack has crossed most of the sheet
  // The reaction is gone once the pieces hang from their grips (below 1 % of the intact sheet's).
  const double r1 = pdf::solve_with_recovery(m, m.u, m.cfg.loading.lambda_bulk, 0, restarts).reaction_force;
  CHECK(std::abs(r1) < 0.01 * r0);
}

namespace {
// Force-carrying pairs (separation.hpp's links) with one end in `in` and the other not.
std::vector<std::uint32_t> links_across(const pdf::Model& m, const std::function<bool(std::uint32_t)>& in) {
  std::vector<std::uint32_t> out;
  for (std::uint32_t e = 0; e < m.bonds.size(); ++e) {
    const std::uint32_t i = m.bonds.nbr[m.bonds.rev[e]], j = m.bonds.nbr[e];
    if (e < m.bonds.rev[e] && in(i) != in(j) && m.bs.intact[e] && (m.bs.active[e] || m.bs.active[m.bonds.rev[e]]))
      out.push_back(e);
  }
  return out;
}
}  // namespace

TEST_CASE("grips joined through one or two force-carrying pairs only are severed (a hinge), through three not") {
  pdf::Model m = pdf::build_model(small_notched_sheet());
  const double y0 = m.cfg.crack_line_y();
  auto below = [&](std::uint32_t i) { return m.cloud.X[i].y() < y0; };
  std::vector<std::pair<double, std::uint32_t>> across;
  for (const std::uint32_t e : links_across(m, below)) {
    const std::uint32_t i = m.bonds.nbr[m.bonds.rev[e]], j = m.bonds.nbr[e];
    across.push_back({0.5 * (m.cloud.X[i].x() + m.cloud.X[j].x()), e});
  }
  std::sort(across.begin(), across.end());
  bool seen_severed = false;
  for (const auto& [x, e] : across) {
    pdf::break_bond(m, e);
    pdf::refresh_shapes(m);
    const std::size_t left = links_across(m, below).size();
    const pdf::GripLinks g = pdf::grip_links(m, 2);
    if (left == 0) {
      CHECK(!g.joined);
      break;
    }
    REQUIRE(g.joined);
    if (left <= 2) {
      seen_severed = true;
      CHECK(g.severing == links_across(m, below));
      // one link fewer than it hangs on: joined
      CHECK(pdf::grip_links(m, static_cast<int>(left) - 1).severing.empty());
    } else {
      CHECK(g.severing.empty());
    }
  }
  CHECK(seen_severed);
}

TEST_CASE("a piece that hangs on one or two force-carrying pairs is cut free; on three it stays") {
  for (int keep = 1; keep <= 3; ++keep) {
    CAPTURE(keep);
    pdf::Config c = small_notched_sheet();
    c.geometry.notch_length = 0.0;
    pdf::Model m = pdf::build_model(c);
    // A box at x = 12-16 mm, y = 1-3 mm cut out of the sheet but for its `keep` shortest pairs to the rest.
    auto in = [&](std::uint32_t i) {
      const auto& X = m.cloud.X[i];
      return X.x() > 0.012 && X.x() < 0.016 && X.y() > 0.001 && X.y() < 0.003;
    };
    std::vector<std::pair<double, std::uint32_t>> cut;
    for (const std::uint32_t e : links_across(m, in)) cut.push_back({m.bonds.xi[e].norm(), e});
    std::sort(cut.begin(), cut.end());
    REQUIRE(cut.size() > 10);
    for (std::size_t k = keep; k < cut.size(); ++k) pdf::break_bond(m, cut[k].second);
    pdf::refresh_shapes(m);
    const std::size_t left = links_across(m, in).size();
    REQUIRE(left == static_cast<std::size_t>(keep));  // the kept pairs still carry force
    std::size_t inside = 0;
    for (std::uint32_t i = 0; i < m.points(); ++i) inside += in(i);
    const pdf::GripLinks g = pdf::grip_links(m, 2);
    CHECK(g.joined);
    CHECK(g.severing.empty());
    if (keep <= 2) {
      CHECK(g.hinged == inside);
      CHECK(g.cut_free.size() == inside);
      for (const std::uint32_t i : g.cut_free) CHECK(in(i));
    } else {
      CHECK(g.cut_free.empty());
    }
    CHECK(pdf::grip_links(m, 0).cut_free.empty());  // off: joined to the sheet, so not cut free
    if (keep <= 2) {  // and as fragments they leave the solve, which converges
      pdf::make_fragments(m, g.cut_free);
      pdf::refresh_shapes(m);
      CHECK(links_across(m, in).empty());
      int restarts = 0;
      const auto s = pdf::solve_with_recovery(m, m.u, m.cfg.loading.lambda_bulk, 0, restarts);
      CHECK(s.residual <= m.cfg.solver.tolerance);
    }
  }
}

TEST_CASE("material cut free by notches leaves the solve and the solve converges") {
  pdf::Config c = small_fatigue();
  c.solver.method = pdf::SolverMethod::chord;  // a floating piece would make its tangent singular
  c.geometry.notch_length = 0.0;
  // A box of four notches around x = 12-16 mm, y = 1-3 mm, and an edge notch that grows.
  // Each side runs half a spacing past the corners, so no bond slips between two sides.
  const double a = 0.012, b = 0.016, lo = 0.001, hi = 0.003, o = 0.5 * c.dx();
  c.geometry.notches = {{{a - o, lo}, {b + o, lo}}, {{b, lo - o}, {b, hi + o}}, {{b + o, hi}, {a - o, hi}},
                        {{a, hi + o}, {a, lo - o}},
                        {{0.0, c.crack_line_y()}, {0.006, c.crack_line_y()}}};
  c.fatigue.target_crack_extension = 0.0005;
  pdf::Model m = pdf::build_model(c);
  const auto r = pdf::run_fatigue(m, {});
  CHECK(r.stop == pdf::StopReason::target);
  REQUIRE(pdf::count_fragments(m) > 0);
  for (std::uint32_t i = 0; i < m.points(); ++i) {
    const auto& X = m.cloud.X[i];
    const bool inside = X.x() > a && X.x() < b && X.y() > lo && X.y() < hi;
    CHECK((m.cloud.kind[i] == pdf::PointKind::fragment) == inside);
  }
  for (std::uint32_t i = 0; i < m.points(); ++i)  // no intact bond ties a fragment to the sheet
    if (m.cloud.kind[i] == pdf::PointKind::fragment)
      for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e)
        if (m.bs.intact[e]) CHECK(m.cloud.kind[m.bonds.nbr[e]] == pdf::PointKind::fragment);
  for (const auto& x : r.records) CHECK(x.residual <= c.solver.tolerance);
}

TEST_CASE("a sheet run to separation: the life ends separated with the cycles to failure") {
  pdf::Config c = small_fatigue();
  c.fatigue.stop = pdf::FatigueStop::separation;
  pdf::Model m = pdf::build_model(c);
  const auto r = pdf::run_fatigue(m, {});
  REQUIRE(r.stop == pdf::StopReason::separated);
  CHECK(r.cycles_to_failure == r.records.back().cycles);
  CHECK(r.cycles_to_failure > r.records[r.records.size() / 2].cycles);
  CHECK(std::abs(r.records.back().reaction) < 0.01 * r.records[0].reaction);
  CHECK(!pdf::grip_links(m).joined);
  for (std::size_t k = 0; k + 1 < r.records.size(); ++k) CHECK(r.records[k].reaction > 0.0);
}

TEST_CASE("fast fracture: bonds above eps_c on the first loading run away, ending the life at N = 0") {
  pdf::Config c = small_fatigue();
  c.fatigue.eps_c = 1.2 * c.fatigue.eps_inf;
  pdf::Model m = pdf::build_model(c);
  const auto r = pdf::run_fatigue(m, {});
  CHECK(r.stop == pdf::StopReason::fast_fracture);
  CHECK(r.cycles_to_failure == 0.0);
  CHECK(r.records.size() == 1);
  CHECK(r.records[0].bonds_broken_fast > 0);
  // Without it the same sheet grows its crack by fatigue.
  pdf::Config off = small_fatigue();
  pdf::Model m2 = pdf::build_model(off);
  CHECK(pdf::run_fatigue(m2, {}).stop == pdf::StopReason::target);
}

TEST_CASE("G per step of a straight crack in pure shear: Rivlin-Thomas H W(lambda)") {
  const std::string src = PDF_SOURCE_DIR;
  const pdf::Config c = pdf::load_scene(src + "/input/fatigue_paper.toml",
                                        {"fatigue.target_crack_extension=0.006", "fatigue.fit_from=0", "output.vtu=false"});
  pdf::Model m = pdf::build_model(c);
  const auto r = pdf::run_fatigue(m, {});
  const double lam = c.loading.lambda_bulk;
  const double HW = c.geometry.height * 0.5 * c.material.shear_modulus * (lam * lam + 1.0 / (lam * lam) - 2.0);
  int n = 0;
  double sum = 0.0;
  for (const auto& x : r.records)
    if (std::isfinite(x.G)) {
      CAPTURE(x.step);
      CHECK(x.G == doctest::Approx(HW).epsilon(0.05));  // each step (a secant over 4 delta)
      sum += x.G;
      ++n;
    }
  REQUIRE(n > 40);
  CHECK(sum / n == doctest::Approx(HW).epsilon(0.02));  // their mean
  CHECK(std::isnan(r.records[5].G));  // no G before the crack has grown 4 delta
}

TEST_CASE("each record's strain energy from its last solve equals a pass over the bonds") {
  // Through a separation and its last relaxation, and through fast fracture (an avalanche's
  // breaks and re-solves at constant N).
  pdf::Config sep = small_fatigue();
  sep.fatigue.stop = pdf::FatigueStop::separation;
  pdf::Config fast = small_fatigue();
  fast.fatigue.eps_c = 1.2 * fast.fatigue.eps_inf;
  const std::pair<pdf::Config, pdf::StopReason> cases[] = {{sep, pdf::StopReason::separated},
                                                          {fast, pdf::StopReason::fast_fracture}};
  for (const auto& [c, stop] : cases) {
    pdf::FatigueOutput by_pass;
    by_pass.energy_by_pass = true;
    pdf::Model m1 = pdf::build_model(c), m2 = pdf::build_model(c);
    const auto a = pdf::run_fatigue(m1, {}), b = pdf::run_fatigue(m2, by_pass);
    REQUIRE(a.records.size() == b.records.size());
    REQUIRE(a.records.size() > 0);
    CHECK(a.stop == stop);
    int differ = 0;  // the two ways round differently: the solve's energy was the one taken
    for (std::size_t k = 0; k < a.records.size(); ++k) {
      CAPTURE(k);
      CHECK(a.records[k].energy == doctest::Approx(b.records[k].energy).epsilon(1e-12));
      CHECK(a.records[k].bonds_broken == b.records[k].bonds_broken);
      differ += a.records[k].energy != b.records[k].energy;
    }
    CHECK(differ > 0);
  }
}

TEST_CASE("a re-solve that finds no equilibrium ends the run as solver_failed with the records so far") {
  pdf::Config c = small_fatigue();
  c.solver.continuation_steps = 0;
  c.fatigue.break_inverted = false;
  pdf::Model m = pdf::build_model(c);
  pdf::FatigueOutput out;
  out.fail_resolve_at_step = 3;
  const auto r = pdf::run_fatigue(m, out);
  CHECK(r.stop == pdf::StopReason::solver_failed);
  CHECK(r.records.size() == 3);  // steps 0-2
  CHECK(r.failure.rfind("fatigue step 3 ", 0) == 0);
  CHECK(std::isnan(r.cycles_to_failure));
}

TEST_CASE("after a tear in a step, a re-solve that fails tears the next bond without a continuation") {
  // Every re-solve of step 3 fails (test hook). Naming no bond, the first failure goes into the
  // continuation, which solves the step without a tear. Naming a bond, the first failure tears at
  // once, and every failure after that, naming none, tears again without a continuation (one
  // would have solved the step after the first tear, as it does above) up to the loop's cap on
  // tears in a step, where the run ends solver_failed at step 3.
  pdf::Config c = small_fatigue();
  c.fatigue.stop = pdf::FatigueStop::separation;
  REQUIRE(c.solver.continuation_steps > 0);
  auto run = [&](bool names_bond) {
    pdf::Model m = pdf::build_model(c);
    pdf::FatigueOutput out;
    out.fail_resolve_at_step = 3;
    out.fail_resolve_names_bond = names_bond;
    return pdf::run_fatigue(m, out);
  };
  const auto plain = run(false);
  REQUIRE(plain.records.size() > 3);
  CHECK(plain.records[3].continuation_cuts > 0);
  CHECK(plain.records[3].bonds_broken_inverted == 0);
  const auto named = run(true);
  CHECK(named.stop == pdf::StopReason::solver_failed);
  CHECK(named.records.size() == 3);  // steps 0-2
  REQUIRE(named.failure.rfind("fatigue step 3 ", 0) == 0);
  const auto at = named.failure.find(" torn)");
  REQUIRE(at != std::string::npos);
  const int torn = std::stoi(named.failure.substr(named.failure.rfind('(', at) + 1));
  MESSAGE("step 3 with a named bond: ", torn, " pairs torn before the cap");
  CHECK(torn > 100);
}

TEST_CASE("torn ligaments (fatigue.break_inverted): the last ligament tears instead of ending the run") {
  // Run to separation, the small sheet's last ligament loses its plane-stress state in a few
  // steps; each torn bond breaks and the step is solved again. Without break_inverted the same
  // run ends solver_failed at the first such step, with the same records before it.
  pdf::Config c = small_fatigue();
  c.fatigue.stop = pdf::FatigueStop::separation;
  pdf::Model m = pdf::build_model(c);
  const auto r = pdf::run_fatigue(m, {});
  REQUIRE(r.stop == pdf::StopReason::separated);
  std::size_t first = 0;
  int torn = 0;
  for (const auto& x : r.records) {
    if (x.bonds_broken_inverted > 0 && first == 0) first = static_cast<std::size_t>(x.step);
    torn += x.bonds_broken_inverted;
  }
  REQUIRE(torn > 0);
  REQUIRE(first > 0);
  c.fatigue.break_inverted = false;
  pdf::Model m2 = pdf::build_model(c);
  const auto r2 = pdf::run_fatigue(m2, {});
  CHECK(r2.stop == pdf::StopReason::solver_failed);
  REQUIRE(r2.records.size() == first);  // steps 0 .. first - 1
  for (std::size_t k = 0; k < first; ++k) {
    CHECK(r2.records[k].cycles == r.records[k].cycles);
    CHECK(r2.records[k].da == r.records[k].da);
  }
}

namespace {
// Breaks `pairs` one by one and after each asks GripLinkCheck and grip_links, which must agree;
// material cut free becomes fragments (as in the fatigue loop) and is asked again. Stops when the
// grips part. Returns the check.
pdf::GripLinkCheck agree_over(pdf::Model& m, const std::vector<std::uint32_t>& pairs) {
  pdf::GripLinkCheck check;
  auto same = [&]() {
    pdf::refresh_shapes(m);
    const pdf::GripLinks a = check(m), b = pdf::grip_links(m);
    CHECK(a.joined == b.joined);
    CHECK(a.cut_free == b.cut_free);
    CHECK(a.severing == b.severing);
    CHECK(a.hinged == b.hinged);
    if (a.joined && a.severing.empty()) {
      CHECK(a.bottom == b.bottom);
      CHECK(a.side == b.side);
    }
    return a;
  };
  for (std::size_t k = 0; k <= pairs.size(); ++k) {
    if (k > 0 && m.bs.intact[pairs[k - 1]]) pdf::break_bond(m, pairs[k - 1]);
    pdf::GripLinks g = same();
    while (g.joined && g.severing.empty() && !g.cut_free.empty()) {
      pdf::make_fragments(m, g.cut_free);
      g = same();
    }
    if (!g.joined || !g.severing.empty()) break;
  }
  return check;
}
}  // namespace

TEST_CASE("GripLinkCheck gives grip_links' answer on every break and skips the search where nothing can change") {
  for (int hinge = 0; hinge <= 2; ++hinge) {  // fatigue.hinge_links
    CAPTURE(hinge);
    {  // a crack across the sheet, bond by bond, until the grips part
      pdf::Config cfg = small_notched_sheet();
      cfg.fatigue.hinge_links = hinge;
      pdf::Model m = pdf::build_model(cfg);
      const std::vector<std::uint32_t> pairs = pairs_across_crack_line(m);
      const pdf::GripLinkCheck c = agree_over(m, pairs);
      const pdf::GripLinks end = pdf::grip_links(m);
      CHECK((!end.joined || !end.severing.empty()));  // it ran until the grips parted
      CHECK(c.skipped() > pairs.size() / 2);          // most breaks need no search
      CHECK(c.searches() >= 2);                       // the first, and where the grips part
    }
    {  // a box cut free link by link, in a scrambled order: on a hinge (k > 0) or when cut off
      pdf::Config cfg = small_notched_sheet();
      cfg.geometry.notch_length = 0.0;
      cfg.fatigue.hinge_links = hinge;
      pdf::Model m = pdf::build_model(cfg);
      auto in = [&](std::uint32_t i) {
        const auto& X = m.cloud.X[i];
        return X.x() > 0.012 && X.x() < 0.016 && X.y() > 0.001 && X.y() < 0.003;
      };
      std::vector<std::uint32_t> pairs = links_across(m, in);
      REQUIRE(pairs.size() > 10);
      for (std::size_t k = 0; k < pairs.size(); ++k) std::swap(pairs[k], pairs[(k * 7919) % pairs.size()]);
      const std::size_t before = pdf::count_fragments(m);
      const pdf::GripLinkCheck c = agree_over(m, pairs);
      CHECK(pdf::count_fragments(m) > before);  // the box left the solve
      CHECK(c.skipped() > 0);
      CHECK(c.searches() >= 2);
    }
  }
}
