// pdfatigue command line: parses arguments, calls the library, maps errors to exit codes
// (1 internal, 2 bad input, 3 solver failure).
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "pdfatigue/bench.hpp"
#include "pdfatigue/calibration.hpp"
#include "pdfatigue/config.hpp"
#include "pdfatigue/errors.hpp"
#include "pdfatigue/fatigue.hpp"
#include "pdfatigue/run.hpp"
#include "pdfatigue/version.hpp"

int main(int argc, char** argv) {
  CLI::App app{"pdfatigue: bond-associated peridynamics of fatigue crack growth in hydrogel sheets"};
  app.set_version_flag("--version", std::string("pdfatigue ") + pdf::kVersion);
  app.require_subcommand(1);

  pdf::RunOptions run;
  auto* cmd_run = app.add_subcommand("run", "solve a scene: equilibrium at loading.lambda_bulk, or the fatigue loop if fatigue.enabled");
  cmd_run->add_option("scene", run.scene, "scene file (TOML)")->required();
  cmd_run->add_option("--out", run.out, "output directory (default out/<scene name>)");
  cmd_run->add_option("--set", run.overrides, "override a key: section.key=value")->take_all();
  cmd_run->add_flag("--quiet", run.quiet, "no summary line on stdout");
  cmd_run->add_flag("--resume", run.resume, "fatigue scenes: continue from DIR/checkpoint.bin (same scene; the stopping keys may change)");

  pdf::CalibrateOptions cal;
  auto* cmd_cal = app.add_subcommand("calibrate", "crack-tip stretch study at the threshold load and calibration.loads: Table 1, eps_inf, B");
  cmd_cal->add_option("scene", cal.scene, "scene file (TOML) with a notch")->required();
  cmd_cal->add_option("--out", cal.out, "output directory (default out/<scene name>)");
  cmd_cal->add_option("--set", cal.overrides, "override a key: section.key=value")->take_all();
  cmd_cal->add_flag("--quiet", cal.quiet, "no table on stdout, no progress on stderr");

  pdf::CalibrateAOptions cala;
  auto* cmd_cala = app.add_subcommand("calibrate-A", "Eq. 15: run the fatigue scene with its A as the trial, fit da/dN, write the A that gives the experimental rate (Eq. 4)");
  cmd_cala->add_option("scene", cala.scene, "fatigue scene file (TOML)")->required();
  cmd_cala->add_option("--out", cala.out, "output directory (default out/<scene name>_calibrate_A)");
  cmd_cala->add_option("--set", cala.overrides, "override a key: section.key=value")->take_all();
  cmd_cala->add_flag("--quiet", cala.quiet, "no result on stdout, no progress on stderr");

  pdf::BenchOptions ben;
  auto* cmd_bench = app.add_subcommand("bench", "time the explicit step (F, P, forces, update) on a scene; writes DIR/bench.json");
  cmd_bench->add_option("scene", ben.scene, "scene file (TOML)")->required();
  cmd_bench->add_option("--steps", ben.steps, "timed steps (default 200)")->check(CLI::Range(1, 100000000));
  cmd_bench->add_option("--out", ben.out, "output directory (default out/<scene name>_bench)");
  cmd_bench->add_option("--set", ben.overrides, "override a key: section.key=value")->take_all();
  cmd_bench->add_flag("--quiet", ben.quiet, "no result line on stdout");

  auto* cmd_keys = app.add_subcommand("keys", "print every scene key as a Markdown table");

  CLI11_PARSE(app, argc, argv);
  try {
    if (*cmd_keys) {
      std::cout << pdf::schema_markdown();
      return 0;
    }
    if (*cmd_cal) {
      if (cal.out.empty()) cal.out = (std::filesystem::path("out") / std::filesystem::path(cal.scene).stem()).string();
      pdf::calibrate(cal);
    }
    if (*cmd_bench) {
      if (ben.out.empty()) ben.out = std::filesystem::path("out") / (std::filesystem::path(ben.scene).stem().string() + "_bench");
      pdf::bench(ben);
    }
    if (*cmd_cala) {
      if (cala.out.empty()) cala.out = std::filesystem::path("out") / (std::filesystem::path(cala.scene).stem().string() + "_calibrate_A");
      pdf::calibrate_A(cala);
    }
    if (*cmd_run) {
      if (run.out.empty()) run.out = std::filesystem::path("out") / std::filesystem::path(run.scene).stem();
      pdf::run_scene(run);
    }
  } catch (const pdf::InputError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 2;
  } catch (const pdf::SolverError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 1;
  }
  return 0;
}
