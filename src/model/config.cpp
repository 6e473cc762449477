// Scene parsing and validation (see config.hpp).
#include "pdfatigue/model/config.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <filesystem>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#define TOML_EXCEPTIONS 1
#include <toml++/toml.h>

#include "pdfatigue/model/bonds.hpp"
#include "pdfatigue/model/errors.hpp"

namespace pdf {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

std::string range_text(const KeySpec& k) {
  if (!k.choices.empty()) {
    std::string out = "one of";
    for (const auto& c : k.choices) out += " \"" + c + "\"";
    return out;
  }
  if (std::holds_alternative<bool*>(k.target)) return "true or false";
  if (std::holds_alternative<std::vector<double>*>(k.target))
    return fmt::format("a list of numbers in {}{:g}, {:g}]", k.lo_open ? "(" : "[", k.lo, k.hi);
  if (std::holds_alternative<std::vector<std::array<double, 2>>*>(k.target))
    return fmt::format("a list of pairs [a, b], a in {}{:g}, {:g}], b in {}{:g}, {:g}]", k.lo_open ? "(" : "[", k.lo,
                       k.hi, k.lo2_open ? "(" : "[", k.lo2, k.hi2);
  if (std::holds_alternative<std::vector<NotchSegment>*>(k.target))
    return "tables {start = [x, y], end = [x, y]} with both ends in the sheet [0, length] x [0, height] [m], "
           "at least dx long";
  if (std::holds_alternative<std::vector<HoleSpec>*>(k.target))
    return "tables {center = [x, y], radius = r} inside the sheet (center +- r within [0, length] x "
           "[0, height]) [m], r >= dx, holes not overlapping";
  auto f = [](double v) { return std::isinf(v) ? std::string("inf") : fmt::format("{:g}", v); };
  const bool is_int = std::holds_alternative<int*>(k.target);
  return fmt::format("{}{}{}, {}]", is_int ? "an integer in " : "", k.lo_open ? "(" : "[",
                     f(k.lo), f(k.hi));
}

std::string value_text(const toml::node& v) {
  std::ostringstream os;
  v.visit([&](auto&& x) {
    if constexpr (toml::is_string<decltype(x)>) os << '"' << x.get() << '"';
    else os << x;
  });
  // One line: toml++ prints arrays and tables over several; runs of white space become one space.
  std::string t;
  for (const char ch : os.str()) {
    const bool space = ch == ' ' || ch == '\n' || ch == '\t' || ch == '\r';
    if (space && (t.empty() || t.back() == ' ')) continue;
    t += space ? ' ' : ch;
  }
  if (!t.empty() && t.back() == ' ') t.pop_back();
  return t;
}

// A TOML number as a double. toml++ refuses to convert integers beyond +-2^53 to double
// (value<double>() is empty), so integers go through int64.
double as_double(const toml::node& v) {
  if (v.is_integer()) return static_cast<double>(v.as_integer()->get());
  return v.as_floating_point()->get();
}

// Where a key's value came from, for error messages.
struct Origin {
  std::string where;  // file path or "--set a.b=c"
};

// The entries of an array-of-tables key ([[geometry.notch]] or notch = [{...}, ...]), each a
// table with exactly the keys `keys`, passed to f with its name for messages ("geometry.notch[2]").
template <class F>
void for_each_table(const KeySpec& k, const toml::node& v, const std::string& where,
                    const std::vector<std::string>& keys, F&& f) {
  const auto* arr = v.as_array();
  if (!arr)
    throw InputError(fmt::format("{}: key {} is not an array of tables ([[{}]] blocks); accepted: {}", where, k.full(),
                                 k.full(), range_text(k)));
  for (std::size_t q = 0; q < arr->size(); ++q) {
    const std::string name = fmt::format("{}[{}]", k.full(), q + 1);
    const auto* t = (*arr)[q].as_table();
    if (!t) throw InputError(fmt::format("{}: {} is not a table; accepted: {}", where, name, range_text(k)));
    for (auto&& [key, val] : *t)
      if (std::find(keys.begin(), keys.end(), std::string(key.str())) == keys.end())
        throw InputError(fmt::format("{}: unknown key {}.{}; known: {}", where, name, key.str(), fmt::join(keys, ", ")));
    f(*t, name);
  }
}

// A point [x, y] of a geometry table.
std::array<double, 2> point_of(const toml::table& t, const char* key, const std::string& name, const std::string& where) {
  const auto* a = t.get(key) ? t.get(key)->as_array() : nullptr;
  if (!a || a->size() != 2 || !(*a)[0].is_number() || !(*a)[1].is_number() || !std::isfinite(as_double((*a)[0])) ||
      !std::isfinite(as_double((*a)[1])))
    throw InputError(fmt::format("{}: key {}.{} is missing or not a point [x, y] of two numbers [m]", where, name, key));
  return {as_double((*a)[0]), as_double((*a)[1])};
}

void assign(const KeySpec& k, const toml::node& v, const std::string& where) {
  auto fail = [&](const std::string& why) {
    throw InputError(fmt::format("{}: key {} = {} {}; accepted: {}", where, k.full(),
                                 value_text(v), why, range_text(k)));
  };
  if (auto* pd = std::get_if<double*>(&k.target)) {
    if (!v.is_number()) fail("is not a number");
    const double x = as_double(v);
    if (!std::isfinite(x) || x < k.lo || x > k.hi || (k.lo_open && x == k.lo)) fail("is out of range");
    **pd = x;
  } else if (auto* pi = std::get_if<int*>(&k.target)) {
    // An integer, or a float with an integer's value (1e5 for 100000, as the ranges are printed).
    const double x = v.is_number() ? as_double(v) : NAN;
    if (!std::isfinite(x) || std::floor(x) != x) fail("is not an integer");
    if (x < k.lo || x > k.hi) fail("is out of range");
    **pi = static_cast<int>(x);
  } else if (auto* pb = std::get_if<bool*>(&k.target)) {
    if (!v.is_boolean()) fail("is not a boolean");
    **pb = *v.value<bool>();
  } else if (auto* pv = std::get_if<std::vector<double>*>(&k.target)) {
    const auto* arr = v.as_array();
    if (!arr || arr->empty()) fail("is not a non-empty array of numbers");
    std::vector<double> out;
    for (const auto& e : *arr) {
      if (!e.is_number()) fail("holds a value that is not a number");
      const double x = as_double(e);
      if (!std::isfinite(x) || x < k.lo || x > k.hi || (k.lo_open && x == k.lo)) fail("holds a value out of range");
      out.push_back(x);
    }
    **pv = out;
  } else if (auto* pp = std::get_if<std::vector<std::array<double, 2>>*>(&k.target)) {
    const auto* arr = v.as_array();
    if (!arr) fail("is not an array of pairs");
    auto in = [](double x, double lo, double hi, bool open) { return std::isfinite(x) && x >= lo && x <= hi && !(open && x == lo); };
    std::vector<std::array<double, 2>> out;
    for (const auto& e : *arr) {
      const auto* pair = e.as_array();
      if (!pair || pair->size() != 2 || !(*pair)[0].is_number() || !(*pair)[1].is_number())
        fail("holds an entry that is not a pair of numbers [a, b]");
      const std::array<double, 2> x{as_double((*pair)[0]), as_double((*pair)[1])};
      if (!in(x[0], k.lo, k.hi, k.lo_open) || !in(x[1], k.lo2, k.hi2, k.lo2_open))
        fail(fmt::format("holds the pair [{:g}, {:g}], out of range", x[0], x[1]));
      out.push_back(x);
    }
    **pp = out;
  } else if (auto* pn = std::get_if<std::vector<NotchSegment>*>(&k.target)) {
    std::vector<NotchSegment> out;
    for_each_table(k, v, where, {"start", "end"}, [&](const toml::table& t, const std::string& name) {
      out.push_back({point_of(t, "start", name, where), point_of(t, "end", name, where)});
    });
    **pn = out;
  } else if (auto* ph = std::get_if<std::vector<HoleSpec>*>(&k.target)) {
    std::vector<HoleSpec> out;
    for_each_table(k, v, where, {"center", "radius"}, [&](const toml::table& t, const std::string& name) {
      const toml::node* r = t.get("radius");
      if (!r || !r->is_number() || !std::isfinite(as_double(*r)) || !(as_double(*r) > 0.0))
        throw InputError(fmt::format("{}: key {}.radius is missing or not a positive number; accepted: {}", where, name,
                                     range_text(k)));
      out.push_back({point_of(t, "center", name, where), as_double(*r)});
    });
    **ph = out;
  } else if (auto* pe = std::get_if<EnumRef>(&k.target)) {
    if (!v.is_string()) fail("is not a string");
    const auto x = *v.value<std::string>();
    const auto it = std::find(k.choices.begin(), k.choices.end(), x);
    if (it == k.choices.end()) fail("is not accepted");
    pe->set(static_cast<int>(it - k.choices.begin()));
  }
}

// Splits "section.key=value" and parses value as TOML (a bare word becomes a string).
std::pair<std::string, toml::table> parse_override(const std::string& ov) {
  const auto eq = ov.find('=');
  const auto dot = ov.find('.');
  if (eq == std::string::npos || dot == std::string::npos || dot > eq)
    throw InputError(fmt::format("--set {}: expected section.key=value", ov));
  const std::string key = ov.substr(0, eq);
  const std::string value = ov.substr(eq + 1);
  toml::table frag;
  try {
    frag = toml::parse("v = " + value);
  } catch (const toml::parse_error&) {
    frag.insert_or_assign("v", value);
  }
  return {key, std::move(frag)};
}

// Notches and holes lie in the sheet: [0, length] x [0, height], whose top and bottom are the
// grips' faces.
// The crack extension the pre-notches can reach by straight growth: for every crack tip (a notch
// end off the boundary), the distance from it along its notch's direction to the sheet's
// rectangle, summed (geometry.notch_length alone: length - notch_length).
double notch_ligament(const Config& c) {
  const double L = c.geometry.length, H = c.geometry.height;
  double sum = 0.0;
  // The straight run from the tip to the sheet's edge along the unit direction (ux, uy).
  auto run = [&](const std::array<double, 2>& tip, double ux, double uy) {
    double t = std::numeric_limits<double>::infinity();
    if (ux > 0) t = std::min(t, (L - tip[0]) / ux);
    if (ux < 0) t = std::min(t, -tip[0] / ux);
    if (uy > 0) t = std::min(t, (H - tip[1]) / uy);
    if (uy < 0) t = std::min(t, -tip[1] / uy);
    return std::isfinite(t) ? std::max(t, 0.0) : 0.0;
  };
  // The longest straight run ahead of a tip: to the farthest point of the sheet within 90 degrees
  // of the notch's direction (a corner, or where the perpendicular through the tip meets the edge),
  // so a crack that turns (an inclined notch turning to mode I) is not refused a reachable target.
  auto ahead = [&](const std::array<double, 2>& from, const std::array<double, 2>& tip) {
    const double dx = tip[0] - from[0], dy = tip[1] - from[1], n = std::hypot(dx, dy);
    if (!(n > 0.0)) return 0.0;
    const double ux = dx / n, uy = dy / n;
    double best = std::max(run(tip, -uy, ux), run(tip, uy, -ux));
    for (const double cx : {0.0, L})
      for (const double cy : {0.0, H})
        if ((cx - tip[0]) * ux + (cy - tip[1]) * uy >= 0.0) best = std::max(best, std::hypot(cx - tip[0], cy - tip[1]));
    return best;
  };
  for (const NotchSegment& s : c.notch_segments()) {
    if (!c.on_boundary(s.end)) sum += ahead(s.start, s.end);
    if (!c.on_boundary(s.start)) sum += ahead(s.end, s.start);
  }
  return sum;
}

void check_geometry(const Config& c, const std::string& where) {
  const auto& g = c.geometry;
  const double dx = c.dx();
  auto in_sheet = [&](const std::array<double, 2>& p) {
    return p[0] >= 0.0 && p[0] <= g.length && p[1] >= 0.0 && p[1] <= g.height;
  };
  const std::string sheet = fmt::format("the sheet [0, {:g}] x [0, {:g}] m (geometry.length x geometry.height; "
                                        "beyond y = 0 and y = height are the grips)", g.length, g.height);
  for (std::size_t q = 0; q < g.notches.size(); ++q) {
    const auto& n = g.notches[q];
    for (const auto& [key, p] : {std::pair{"start", n.start}, std::pair{"end", n.end}})
      if (!in_sheet(p))
        throw InputError(fmt::format("{}: key geometry.notch[{}].{} = [{:g}, {:g}] lies outside the sheet; accepted: "
                                     "points in {}", where, q + 1, key, p[0], p[1], sheet));
    const double len = std::hypot(n.end[0] - n.start[0], n.end[1] - n.start[1]);
    if (len < dx)
      throw InputError(fmt::format("{}: geometry.notch[{}] is {:g} m long, shorter than one grid spacing; accepted: "
                                   "length >= dx = {:g} m", where, q + 1, len, dx));
  }
  for (std::size_t q = 0; q < g.holes.size(); ++q) {
    const auto& h = g.holes[q];
    const auto& o = h.center;
    if (h.radius < dx)
      throw InputError(fmt::format("{}: key geometry.hole[{}].radius = {:g} m is smaller than one grid spacing; "
                                   "accepted: radius >= dx = {:g} m", where, q + 1, h.radius, dx));
    if (!in_sheet({o[0] - h.radius, o[1] - h.radius}) || !in_sheet({o[0] + h.radius, o[1] + h.radius}))
      throw InputError(fmt::format("{}: geometry.hole[{}] (center [{:g}, {:g}], radius {:g}) reaches outside the "
                                   "sheet; accepted: center +- radius within {}", where, q + 1, o[0], o[1], h.radius,
                                   sheet));
    // A strip thinner than the horizon between a hole and a free edge, another hole or a notch
    // has bonds that turn inside out in the first solve: refused.
    const double gap = c.delta();
    if (o[0] - h.radius < gap || o[0] + h.radius > g.length - gap)
      throw InputError(fmt::format("{}: geometry.hole[{}] (center [{:g}, {:g}], radius {:g}) leaves less than the "
                                   "horizon delta = {:g} m to the sheet's left or right edge; accepted: center.x - "
                                   "radius >= delta and center.x + radius <= length - delta", where, q + 1, o[0], o[1],
                                   h.radius, gap));
    for (std::size_t r = 0; r < q; ++r) {
      const auto& o2 = g.holes[r].center;
      const double d = std::hypot(o[0] - o2[0], o[1] - o2[1]) - h.radius - g.holes[r].radius;
      if (d < 0.0)
        throw InputError(fmt::format("{}: geometry.hole[{}] overlaps geometry.hole[{}]; accepted: holes apart "
                                     "(distance of centres >= sum of radii + delta)", where, q + 1, r + 1));
      if (d < gap)
        throw InputError(fmt::format("{}: geometry.hole[{}] is {:g} m from geometry.hole[{}], less than the horizon "
                                     "delta = {:g} m; accepted: holes apart by at least delta", where, q + 1, d, r + 1, gap));
    }
    const Eigen::Vector2d oc(o[0], o[1]);
    const auto segs = c.notch_segments();
    for (std::size_t k = 0; k < segs.size(); ++k) {
      const double d = segment_distance({segs[k].start[0], segs[k].start[1]}, {segs[k].end[0], segs[k].end[1]}, oc) - h.radius;
      if (d > 0.0 && d < gap)
        throw InputError(fmt::format("{}: geometry.hole[{}] is {:g} m from {}, less than the horizon delta = {:g} m; "
                                     "accepted: a notch that reaches into the hole, or one at least delta away", where,
                                     q + 1, d, g.notch_length > 0.0 && k == 0 ? std::string("the notch of geometry.notch_length")
                                     : fmt::format("geometry.notch[{}]", k + (g.notch_length > 0.0 ? 0 : 1)), gap));
    }
  }
}

void check_consistency(const Config& c, const std::string& where) {
  const auto& g = c.geometry;
  const double dx = g.length / g.nx, dy = g.height / g.ny;
  if (std::abs(dx - dy) > 1e-9 * dx)
    throw InputError(fmt::format(
        "{}: geometry.length/geometry.nx = {:g} m differs from geometry.height/geometry.ny = "
        "{:g} m; the grid must be square (choose nx/ny = length/height = {:g})",
        where, dx, dy, g.length / g.height));
  if (g.notch_length >= g.length)
    throw InputError(fmt::format(
        "{}: key geometry.notch_length = {:g} reaches past the sheet; accepted: [0, {:g}) "
        "(geometry.length)", where, g.notch_length, g.length));
  check_geometry(c, where);
  if (uses_tangent(c.solver.method) && c.loading.ramp_iterations > 0)
    throw InputError(fmt::format(
        "{}: key loading.ramp_iterations = {} is a ramp of relaxation iterations, which "
        "solver.method = {} does not take; accepted with {}: 0 (start from the affine field)",
        where, c.loading.ramp_iterations, method_name(c.solver.method), method_name(c.solver.method)));
  const auto& f = c.fatigue;
  const double lig = notch_ligament(c);
  if (f.enabled && f.stop == FatigueStop::target && f.target_crack_extension > lig)
    throw InputError(fmt::format(
        "{}: key fatigue.target_crack_extension = {:g} m is longer than the ligament the notches leave; "
        "accepted: (0, {:g}] (each crack tip's longest straight run to the sheet's edge within 90 degrees of its "
        "notch's direction, summed; "
        "fatigue.stop = \"separation\" runs until the sheet fails instead)", where, f.target_crack_extension, lig));
  if (f.enabled && f.eps_c > 0.0 && f.eps_c <= f.eps_inf)
    throw InputError(fmt::format(
        "{}: key fatigue.eps_c = {:g} J/m^3 is not above fatigue.eps_inf = {:g}; accepted: 0 (off) or "
        "(fatigue.eps_inf, 1e12]", where, f.eps_c, f.eps_inf));
  const double gamma = c.material.fracture_energy, g0 = c.calibration.fatigue_threshold;
  if (gamma > 0.0 && gamma <= g0)
    throw InputError(fmt::format(
        "{}: key material.fracture_energy = {:g} J/m^2 is not above calibration.fatigue_threshold = {:g} J/m^2 "
        "(a crack below its fatigue threshold cannot break by fast fracture); accepted: 0 (off) or ({:g}, 1e6]",
        where, gamma, g0, g0));
  if (f.enabled && f.fit_from >= f.target_crack_extension)
    throw InputError(fmt::format(
        "{}: key fatigue.fit_from = {:g} m leaves nothing to fit; accepted: [0, {:g}) "
        "(below fatigue.target_crack_extension; for a short run lower fatigue.fit_from too)",
        where, f.fit_from, f.target_crack_extension));
}

Config load_table(toml::table root, const std::string& source,
                  const std::vector<std::string>& overrides) {
  Config c;
  c.source = source;
  auto specs = schema(c);
  std::map<std::string, const KeySpec*> by_name;
  std::set<std::string> sections;
  for (const auto& k : specs) {
    by_name[k.full()] = &k;
    sections.insert(k.section);
  }
  auto known_in = [&](const std::string& sec) {
    std::string out;
    for (const auto& k : specs)
      if (k.section == sec) out += (out.empty() ? "" : ", ") + k.name;
    return out;
  };
  auto lookup = [&](const std::string& full, const std::string& where) -> const KeySpec& {
    auto it = by_name.find(full);
    if (it != by_name.end()) return *it->second;
    const auto dot = full.find('.');
    const std::string sec = full.substr(0, dot);
    if (!sections.count(sec)) {
      std::string all;
      for (const auto& s : sections) all += (all.empty() ? "" : ", ") + s;
      throw InputError(fmt::format("{}: unknown section [{}]; known sections: {}", where, sec, all));
    }
    throw InputError(fmt::format("{}: unknown key {}; known keys in [{}]: {}", where, full, sec,
                                 known_in(sec)));
  };

  std::set<std::string> given;  // keys the file or --set assigned
  for (auto&& [sec, node] : root) {
    const std::string s(sec.str());
    if (!node.is_table()) {
      if (!sections.count(s))
        throw InputError(fmt::format("{}: unknown key {} at top level; keys belong in sections "
                                     "such as [geometry]", source, s));
      throw InputError(fmt::format("{}: {} must be a table [{}]", source, s, s));
    }
    for (auto&& [key, v] : *node.as_table()) {
      const KeySpec& k = lookup(s + "." + std::string(key.str()), source);
      assign(k, v, source);
      given.insert(k.full());
    }
  }
  for (const auto& ov : overrides) {
    auto [full, frag] = parse_override(ov);
    const KeySpec& k = lookup(full, "--set " + ov);
    assign(k, *frag.get("v"), "--set " + ov);
    given.insert(k.full());
  }
  // Checks across keys name the scene file; where a key they name came from --set, say so.
  try {
    if (!c.loading.blocks.empty() && !c.fatigue.enabled)
      throw InputError(fmt::format("{}: key loading.blocks is a load history for the fatigue loop, which this scene does "
                                   "not run (fatigue.enabled = false); accepted: [] or fatigue.enabled = true", source));
    if (c.loading.blocks.empty() && c.loading.repeat != 1)
      throw InputError(fmt::format("{}: key loading.repeat = {} repeats loading.blocks, which this scene does not set; "
                                   "accepted: 1 without blocks", source, c.loading.repeat));
    if (!c.loading.blocks.empty()) {
      const double first = c.loading.blocks.front()[0];
      if (given.count("loading.lambda_bulk") && c.loading.lambda_bulk != first)
        throw InputError(fmt::format("{}: key loading.lambda_bulk = {:g} contradicts loading.blocks, whose first block is "
                                     "at {:g}; accepted: leave lambda_bulk out (it is the first block's load) or "
                                     "set it to {:g}", source, c.loading.lambda_bulk, first, first));
      c.loading.lambda_bulk = first;
    }
    check_consistency(c, source);
  } catch (const InputError& e) {
    std::string msg = e.what(), from;
    for (const auto& ov : overrides) {
      const std::string full = parse_override(ov).first;
      if (msg.find("key " + full + " ") != std::string::npos || msg.find(" " + full + " =") != std::string::npos)
        from += (from.empty() ? "" : ", ") + ("--set " + ov);
    }
    if (from.empty()) throw;
    throw InputError(msg + " (the value comes from " + from + ")");
  }
  return c;
}
}  // namespace

Config load_scene(const std::string& path, const std::vector<std::string>& overrides) {
  toml::table root;
  if (std::error_code ec; std::filesystem::is_directory(path, ec))
    throw InputError(fmt::format("{}: is a directory, not a scene file; give a .toml file (input/ has the examples)", path));
  try {
    root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    if (b.line == 0)
      throw InputError(fmt::format("{}: cannot read scene: {}", path, e.description()));
    throw InputError(fmt::format("{}:{}:{}: malformed TOML: {}", path, b.line, b.column,
                                 e.description()));
  }
  if (root.empty())
    throw InputError(fmt::format("{}: the scene sets no key (the file is empty or holds only comments); a scene "
                                 "names at least one section and key, e.g. [loading] lambda_bulk = 1.65 "
                                 "(input/README.md lists them)", path));
  std::size_t keys = 0;
  for (auto&& [sec, node] : root) keys += node.is_table() ? node.as_table()->size() : 1;
  if (keys == 0)
    throw InputError(fmt::format("{}: the scene sets no key (its sections are empty); a scene names at least one "
                                 "key, e.g. [loading] lambda_bulk = 1.65 (input/README.md lists them)", path));
  return load_table(std::move(root), path, overrides);
}

Config load_scene_from_string(const std::string& text, const std::string& source_name,
                              const std::vector<std::string>& overrides) {
  toml::table root;
  try {
    root = toml::parse(text, source_name);
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw InputError(fmt::format("{}:{}:{}: malformed TOML: {}", source_name, b.line, b.column,
                                 e.description()));
  }
  return load_table(std::move(root), source_name, overrides);
}

void to_json(nlohmann::json& j, const NotchSegment& n) { j = {{"start", n.start}, {"end", n.end}}; }
void to_json(nlohmann::json& j, const HoleSpec& h) { j = {{"center", h.center}, {"radius", h.radius}}; }

nlohmann::json scene_json(const Config& c0) {
  Config c = c0;
  nlohmann::json j = nlohmann::json::object();
  for (const auto& k : schema(c)) {
    std::visit(
        [&](const auto& t) {
          if constexpr (std::is_same_v<std::decay_t<decltype(t)>, EnumRef>) j[k.section][k.name] = k.choices[t.get()];
          else j[k.section][k.name] = *t;
        },
        k.target);
  }
  return j;
}

namespace {
// A key's value in TOML syntax: numbers in their shortest exact form (`exact`, which reads back
// to the same double) or with 6 significant digits (for tables).
std::string toml_value(const KeySpec& k, bool exact) {
  auto n = [exact](double x) { return exact ? fmt::format("{}", x) : fmt::format("{:g}", x); };
  return std::visit(
      [&](const auto& t) -> std::string {
        using P = std::decay_t<decltype(t)>;
        if constexpr (std::is_same_v<P, EnumRef>) {
          return "\"" + k.choices[t.get()] + "\"";
        } else {
          using T = std::decay_t<decltype(*t)>;
          if constexpr (std::is_same_v<T, bool>) return *t ? "true" : "false";
          else if constexpr (std::is_same_v<T, int>) return fmt::format("{}", *t);
          else if constexpr (std::is_same_v<T, double>) return n(*t);
          else if constexpr (std::is_same_v<T, std::vector<double>>) {
            std::string v;
            for (std::size_t q = 0; q < t->size(); ++q) v += (q ? ", " : "") + n((*t)[q]);
            return "[" + v + "]";
          } else if constexpr (std::is_same_v<T, std::vector<NotchSegment>>) {
            std::string v;
            for (std::size_t q = 0; q < t->size(); ++q) {
              const auto& x = (*t)[q];
              v += fmt::format("{}{{start = [{}, {}], end = [{}, {}]}}", q ? ", " : "", n(x.start[0]), n(x.start[1]),
                               n(x.end[0]), n(x.end[1]));
            }
            return "[" + v + "]";
          } else if constexpr (std::is_same_v<T, std::vector<HoleSpec>>) {
            std::string v;
            for (std::size_t q = 0; q < t->size(); ++q) {
              const auto& x = (*t)[q];
              v += fmt::format("{}{{center = [{}, {}], radius = {}}}", q ? ", " : "", n(x.center[0]), n(x.center[1]),
                               n(x.radius));
            }
            return "[" + v + "]";
          } else {
            std::string v;
            for (std::size_t q = 0; q < t->size(); ++q) v += fmt::format("{}[{}, {}]", q ? ", " : "", n((*t)[q][0]), n((*t)[q][1]));
            return "[" + v + "]";
          }
        }
      },
      k.target);
}
}  // namespace

std::string scene_toml(const Config& c0, const std::string& header) {
  Config c = c0;
  std::string out = header, section;
  for (const auto& k : schema(c)) {
    if (k.section != section) {
      section = k.section;
      out += fmt::format("\n[{}]\n", section);
    }
    out += fmt::format("{} = {}\n", k.name, toml_value(k, true));
  }
  return out;
}

std::string schema_markdown() {
  Config c;
  std::string out = "| key | unit | default | accepted | meaning |\n|---|---|---|---|---|\n";
  for (const auto& k : schema(c))
    out += fmt::format("| `{}` | {} | {} | {} | {} |\n", k.full(), k.unit, toml_value(k, false), range_text(k), k.doc);
  return out;
}

std::vector<NotchSegment> Config::notch_segments() const {
  std::vector<NotchSegment> out;
  if (geometry.notch_length > 0.0) out.push_back({{-delta(), crack_line_y()}, {geometry.notch_length, crack_line_y()}});
  out.insert(out.end(), geometry.notches.begin(), geometry.notches.end());
  return out;
}

bool Config::on_boundary(const std::array<double, 2>& p) const {
  const double tol = 0.5 * dx();
  if (p[0] <= tol || p[0] >= geometry.length - tol || p[1] <= tol || p[1] >= geometry.height - tol) return true;
  for (const HoleSpec& h : geometry.holes)  // a hole's rim is a boundary too
    if (std::hypot(p[0] - h.center[0], p[1] - h.center[1]) <= h.radius + tol) return true;
  return false;
}

const char* method_name(SolverMethod k) {
  switch (k) {
    case SolverMethod::adr: return "adr";
    case SolverMethod::damped_explicit: return "damped_explicit";
    case SolverMethod::newton: return "newton";
    case SolverMethod::chord: return "chord";
    case SolverMethod::automatic: return "auto";
  }
  return "?";
}

}  // namespace pdf
