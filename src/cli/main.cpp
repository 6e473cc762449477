// pdfatigue command line: parses arguments, calls the library, maps errors to exit codes
// (1 internal, 2 bad input, 3 solver failure).
#include <csignal>
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "pdfatigue/cli/bench.hpp"
#include "pdfatigue/cli/commands.hpp"
#include "pdfatigue/model/config.hpp"
#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/cli/run.hpp"
#include "pdfatigue/version.hpp"

namespace {
// The options every scene command shares: the scene, --out (default out/<scene name><suffix>),
// --set overrides and --quiet.
template <class Opts>
CLI::App* add_scene_command(CLI::App& app, const char* name, const char* help, Opts& o, const char* scene_help,
                            const std::string& suffix, const char* quiet_help) {
  auto* cmd = app.add_subcommand(name, help);
  cmd->add_option("scene", o.scene, scene_help)->required();
  cmd->add_option("--out", o.out, "output directory (default out/<scene name>" + suffix + ")");
  cmd->add_option("--set", o.overrides, "override a key: section.key=value")->take_all();
  cmd->add_flag("--quiet", o.quiet, quiet_help);
  return cmd;
}
template <class Opts>
void default_out(Opts& o, const std::string& suffix) {
  if (o.out.empty()) o.out = std::filesystem::path("out") / (std::filesystem::path(o.scene).stem().string() + suffix);
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"pdfatigue: bond-associated peridynamics of fatigue crack growth in hydrogel sheets"};
  app.set_version_flag("--version", std::string("pdfatigue ") + pdf::kVersion);
  app.require_subcommand(1);

  pdf::RunOptions run;
  auto* cmd_run = add_scene_command(app, "run", "solve a scene: equilibrium at loading.lambda_bulk, or the fatigue loop if fatigue.enabled",
                                    run, "scene file (TOML)", "", "no summary line on stdout");
  cmd_run->add_flag("--resume", run.resume, "fatigue scenes: continue from DIR/checkpoint.bin (same scene; the stopping keys may change)");
  // Test hook (hidden from --help): SIGKILL right after fatigue step N is recorded, as a crash
  // would, so that tests can check --resume (tests/cli_smoke.sh).
  int kill_at_step = -1;
  cmd_run->add_option("--test-kill-at-step", kill_at_step, "")->group("");

  pdf::SceneCommand cal;
  auto* cmd_cal = add_scene_command(app, "calibrate", "crack-tip stretch study at the threshold load and calibration.loads: Table 1, eps_inf, B",
                                    cal, "scene file (TOML) with a notch", "", "no table on stdout, no progress on stderr");

  pdf::SceneCommand cala;
  auto* cmd_cala = add_scene_command(app, "calibrate-A", "Eq. 15: run the fatigue scene with its A as the trial, fit da/dN, write the A that gives the experimental rate (Eq. 4)",
                                     cala, "fatigue scene file (TOML)", "_calibrate_A", "no result on stdout, no progress on stderr");

  pdf::SceneCommand calf;
  auto* cmd_calf = add_scene_command(app, "calibrate-fatigue", "fit the fatigue law's A and B (Eq. 14) so that simulated da/dN matches the measured rates at calibration.fit_loads; predict the other loads; writes DIR/fatigue_fit.json and DIR/calibrated.toml",
                                     calf, "fatigue scene file (TOML) with a notch", "_fit", "no table on stdout, no progress on stderr");
  pdf::SceneCommand calall;
  auto* cmd_calall = add_scene_command(app, "calibrate-all", "the whole calibration at the scene's grid: eps_inf from the crack-tip study at the threshold load, then calibrate-fatigue; writes DIR/calibrated.toml",
                                       calall, "fatigue scene file (TOML) with a notch", "_calibrated", "no table on stdout, no progress on stderr");

  pdf::BenchOptions ben;
  auto* cmd_bench = add_scene_command(app, "bench", "time the explicit step (F, P, forces, update) on a scene; writes DIR/bench.json",
                                      ben, "scene file (TOML)", "_bench", "no result line on stdout");
  cmd_bench->add_option("--steps", ben.steps, "timed steps (default 200)")->check(CLI::Range(1, 100000000));

  auto* cmd_keys = app.add_subcommand("keys", "print every scene key as a Markdown table");

  CLI11_PARSE(app, argc, argv);
  try {
    if (*cmd_keys) {
      std::cout << pdf::schema_markdown();
      return 0;
    }
    if (*cmd_cal) {
      default_out(cal, "");
      pdf::calibrate(cal);
    }
    if (*cmd_calf) {
      default_out(calf, "_fit");
      pdf::calibrate_fatigue(calf);
    }
    if (*cmd_calall) {
      default_out(calall, "_calibrated");
      pdf::calibrate_all(calall);
    }
    if (*cmd_bench) {
      default_out(ben, "_bench");
      pdf::bench(ben);
    }
    if (*cmd_cala) {
      default_out(cala, "_calibrate_A");
      pdf::calibrate_A(cala);
    }
    if (*cmd_run) {
      default_out(run, "");
      if (kill_at_step >= 0)
        run.after_step = [kill_at_step](const pdf::FatigueRecord& r) {
          if (r.step == kill_at_step) std::raise(SIGKILL);
        };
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
