// Scene parsing: defaults, overrides, and the messages bad input gets.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "temp_dir.hpp"

#include "pdfatigue/io/output.hpp"
#include "pdfatigue/model/config.hpp"
#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/solve/solver.hpp"

namespace {
std::string error_of(const std::string& text, const std::vector<std::string>& ov = {}) {
  try {
    pdf::load_scene_from_string(text, "scene.toml", ov);
  } catch (const pdf::InputError& e) {
    return e.what();
  }
  return "";
}
bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
}  // namespace

TEST_CASE("defaults are the paper's sheet and overrides are typed") {
  const auto c = pdf::load_scene_from_string("", "empty.toml");
  CHECK(c.geometry.nx == 150);
  CHECK(c.dx() == doctest::Approx(1e-3 / 3));
  CHECK(c.delta() == doctest::Approx(3.015e-3 / 3));
  const auto d = pdf::load_scene_from_string("[solver]\nmethod = \"adr\"\n", "s.toml",
                                             {"solver.method=damped_explicit", "loading.lambda_bulk=1.5",
                                              "geometry.nx=300", "geometry.ny=60"});
  CHECK(d.solver.method == pdf::SolverMethod::damped_explicit);
  CHECK(d.loading.lambda_bulk == 1.5);
  CHECK(d.geometry.nx == 300);
}

TEST_CASE("bad input gets one message naming file, key, value and accepted range") {
  auto e = error_of("[solver]\ntolerence = 1e-4\n");
  CHECK(has(e, "scene.toml"));
  CHECK(has(e, "unknown key solver.tolerence"));
  CHECK(has(e, "tolerance"));  // lists the known keys
  e = error_of("[solver]\ntolerance = -1.0\n");
  CHECK(has(e, "solver.tolerance"));
  CHECK(has(e, "-1"));
  CHECK(has(e, "(0, 1]"));
  e = error_of("[geometry]\nnx = 2.5\n");
  CHECK(has(e, "geometry.nx"));
  CHECK(has(e, "not an integer"));
  CHECK(pdf::load_scene_from_string("[fatigue]\nmax_steps = 1e5\n", "s.toml").fatigue.max_steps == 100000);
  CHECK(has(error_of("[fatigue]\nmax_steps = 1e9\n"), "out of range"));  // a whole float is an integer
  CHECK(has(error_of("[fatigue]\nmax_steps = inf\n"), "not an integer"));
  e = error_of("[peridynamics]\nweight = \"cubic\"\n");
  CHECK(has(e, "\"inverse_distance\""));
  e = error_of("[geometry]\nnx = \n");
  CHECK(has(e, "scene.toml:2:"));
  CHECK(has(e, "malformed TOML"));
  e = error_of("[geometry]\nnotch_length = 0.06\n");
  CHECK(has(e, "geometry.notch_length"));
  e = error_of("[geometry]\nnx = 100\n");
  CHECK(has(e, "square"));
  e = error_of("", {"loading.lambda_bulk=0.5"});
  CHECK(has(e, "--set loading.lambda_bulk=0.5"));
  CHECK(has(e, "[1, 10]"));
  e = error_of("", {"solver.nope=1"});
  CHECK(has(e, "unknown key solver.nope"));
  e = error_of("[wrong]\na = 1\n");
  CHECK(has(e, "unknown section [wrong]"));
  try {  // the memory check, which every command makes right after loading (solver.hpp)
    pdf::check_memory(pdf::load_scene_from_string("", "big.toml", {"geometry.nx=90000", "geometry.ny=18000"}));
    FAIL("a 90000 x 18000 grid was accepted");
  } catch (const pdf::InputError& x) {
    CHECK(has(x.what(), "big.toml"));
    CHECK(has(x.what(), "GiB"));
  }
  CHECK_THROWS_AS(pdf::load_scene("/nonexistent/scene.toml"), pdf::InputError);
}

TEST_CASE("a written summary.json lists exactly the keys of input/README.md's table") {
  // The documented keys (the table's rows "| `section.key` | ...") against the "scene" object of
  // a summary.json that write_summary wrote for the default scene: neither has a key the other
  // lacks, so a key added to the code and not to the table (or dropped from the output) fails.
  std::ifstream in(std::string(PDF_SOURCE_DIR) + "/input/README.md");
  REQUIRE(in.good());
  std::set<std::string> documented;
  bool table = false;  // the rows after the "| key |" header, up to the first line that is not a row
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("| key |", 0) == 0) table = true;
    else if (line.rfind('|', 0) != 0) table = false;
    if (table && line.rfind("| `", 0) == 0) {
      const auto end = line.find('`', 3);
      REQUIRE(end != std::string::npos);
      documented.insert(line.substr(3, end - 3));
    }
  }
  REQUIRE(documented.size() > 40);
  const TempDir tmp("summary_keys");
  const auto c = pdf::load_scene_from_string("", "empty.toml");
  pdf::write_summary(tmp.path, c, nlohmann::json::object());
  std::ifstream js(tmp.path / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(js);
  std::set<std::string> written;
  for (const auto& [section, keys] : j.at("scene").items())
    for (const auto& [key, value] : keys.items()) written.insert(section + "." + key);
  for (const auto& k : written) CHECK_MESSAGE(documented.count(k) == 1, "written, not documented: " << k);
  for (const auto& k : documented) CHECK_MESSAGE(written.count(k) == 1, "documented, not written: " << k);
}

TEST_CASE("input/README.md documents every key") {
  std::ifstream in(std::string(PDF_SOURCE_DIR) + "/input/README.md");
  REQUIRE(in.good());
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  pdf::Config tmp;
  for (const auto& k : pdf::schema(tmp)) {
    std::string quoted = "`";  // appended, not "`" + ... + "`" (GCC 12's false -Wrestrict)
    quoted += k.full();
    quoted += '`';
    CHECK_MESSAGE(has(text, quoted), k.full());
  }
}

TEST_CASE("bad input: sizes, moduli, horizon, fatigue keys") {
  CHECK(has(error_of("[geometry]\nlength = 0.0\n"), "geometry.length"));
  CHECK(has(error_of("[material]\nshear_modulus = -3060.0\n"), "(0, 1e+12]"));
  CHECK(has(error_of("[material]\nbulk_modulus = 0.0\n"), "material.bulk_modulus"));
  CHECK(has(error_of("[peridynamics]\nhorizon_factor = 0.9\n"), "(1, 8]"));  // delta < dx
  CHECK(has(error_of("[geometry]\nnotch_length = -0.001\n"), "geometry.notch_length"));
  CHECK(has(error_of("[fatigue]\nenabled = true\ntarget_crack_extension = 0.04\n"), "ligament"));
  CHECK(has(error_of("[fatigue]\nenabled = true\nfit_from = 0.02\n"), "fatigue.fit_from"));
  CHECK(has(error_of("[fatigue]\nD0 = 1.5\n"), "fatigue.D0"));
  CHECK(has(error_of("[fatigue]\nenabled = 1\n"), "not a boolean"));
  CHECK(has(error_of("[fatigue]\nA = nan\n"), "fatigue.A"));
  CHECK(has(error_of("[solver]\nmethod = \"newton\"\n[loading]\nramp_iterations = 100\n"), "loading.ramp_iterations"));
  CHECK(has(error_of("[solver]\nmethod = \"chord\"\n[loading]\nramp_iterations = 100\n"), "solver.method = chord"));
  CHECK(has(error_of("[solver]\ncontinuation_steps = -1\n"), "solver.continuation_steps"));
  // Integers beyond 2^53 (found by fuzzing: they used to slip through unconverted).
  CHECK(has(error_of("[material]\nshear_modulus = 10000000000000000\n"), "out of range"));
  CHECK(has(error_of("[calibration]\nloads = [1.5, 9007199254740993]\n"), "calibration.loads"));
  CHECK(pdf::load_scene_from_string("[fatigue]\nmax_cycles = 10000000000000000\n", "s.toml").fatigue.max_cycles == 1e16);
}

TEST_CASE("every scene in input/ loads and passes the scene checks") {
  int n = 0;
  for (const auto& f : std::filesystem::directory_iterator(std::string(PDF_SOURCE_DIR) + "/input")) {
    if (f.path().extension() != ".toml") continue;
    CAPTURE(f.path().string());
    CHECK_NOTHROW(pdf::load_scene(f.path().string(), {}));
    ++n;
  }
  CHECK(n >= 15);
}
