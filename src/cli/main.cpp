// pdfatigue command line: parses arguments, calls the library, maps errors to exit codes
// (1 internal, 2 bad input or usage, 3 solver failure, 4 the machine failed: disk full, no memory,
// 130 / 143 interrupted after a checkpoint).
#include <csignal>
#include <filesystem>
#include <functional>
#include <cstdio>
#include <iostream>
#include <new>

#include <malloc.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "pdfatigue/cli/bench.hpp"
#include "pdfatigue/cli/commands.hpp"
#include "pdfatigue/model/config.hpp"
#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/cli/run.hpp"
#include "pdfatigue/version.hpp"

namespace {
void default_out(pdf::SceneCommand& o, const std::string& suffix) {
  if (o.out.empty()) o.out = std::filesystem::path("out") / (std::filesystem::path(o.scene).stem().string() + suffix);
}

// The subcommands and what each runs once parsed.
struct Commands {
  CLI::App& app;
  std::vector<std::pair<CLI::App*, std::function<void()>>> actions;

  // A scene command: the scene, --out (default out/<scene name><suffix>), --set overrides and
  // --quiet, then `run` with the options filled in.
  CLI::App* scene(const char* name, const char* help, pdf::SceneCommand& o, const char* scene_help,
                  const std::string& suffix, const char* quiet_help, std::function<void()> run) {
    auto* cmd = app.add_subcommand(name, help);
    cmd->add_option("scene", o.scene, scene_help)->required();
    cmd->add_option("--out", o.out, "output directory (default out/<scene name>" + suffix + ")");
    cmd->add_option("--set", o.overrides, "override a key: section.key=value (one per --set)")
        ->expected(1)
        ->allow_extra_args(false)
        ->take_all();
    cmd->add_flag("--quiet", o.quiet, quiet_help);
    actions.emplace_back(cmd, [&o, suffix, run] {
      default_out(o, suffix);
      run();
    });
    return cmd;
  }
};
}  // namespace

// Runs a command, mapping the library's exceptions to the exit-code contract (README): 0 done,
// 2 bad input or usage, 3 no equilibrium, 4 the machine failed us, 128 + signal interrupted,
// 1 anything else (an internal error).
static int with_exit_codes(const std::function<void()>& command) {
  try {
    command();
  } catch (const pdf::InputError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 2;
  } catch (const pdf::SolverError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 3;
  } catch (const pdf::Interrupted& e) {
    fmt::print(stderr, "{}\n", e.what());
    return 128 + e.signal;
  } catch (const pdf::MachineError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 4;
  } catch (const std::bad_alloc&) {
    fmt::print(stderr, "error: out of memory (a limit such as ulimit -v below what the scene needs, or the machine's "
                       "memory): use a coarser grid or free memory\n");
    return 4;
  } catch (const std::filesystem::filesystem_error& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 4;
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 1;
  }
  return 0;
}

int main(int argc, char** argv) {
  // Freed memory stays with the process for the next allocation instead of going back to the
  // system: a page of fresh memory costs a fault on first touch, and the solvers' per-iteration
  // vectors were returned and faulted in again every iteration (docs/performance.md, "Page
  // faults"). Allocations below 32 MB come from the heap and it is trimmed only past 256 MB
  // free. Results are unchanged.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  CLI::App app{"pdfatigue: bond-associated peridynamics of fatigue crack growth in hydrogel sheets"};
  app.set_version_flag("--version", std::string("pdfatigue ") + pdf::kVersion);
  app.require_subcommand(1);
  Commands c{app, {}};
  const char* quiet_table = "no table on stdout, no progress on stderr";

  pdf::RunOptions run;
  // Test hooks (hidden from --help): SIGKILL right after fatigue step N is recorded, as a crash
  // would, or SIGINT, as Ctrl-C would, so that tests can check --resume (tests/cli_smoke.sh).
  int kill_at_step = -1, interrupt_at_step = -1;
  auto* cmd_run = c.scene("run", "solve a scene: equilibrium at loading.lambda_bulk, or the fatigue loop if fatigue.enabled",
                          run, "scene file (TOML)", "", "no summary line on stdout", [&] {
                            if (kill_at_step >= 0 || interrupt_at_step >= 0)
                              run.after_step = [kill_at_step, interrupt_at_step](const pdf::FatigueRecord& r) {
                                if (r.step == kill_at_step) std::raise(SIGKILL);
                                if (r.step == interrupt_at_step) std::raise(SIGINT);
                              };
                            pdf::run_scene(run);
                          });
  cmd_run->add_flag("--resume", run.resume, "fatigue scenes: continue from DIR/checkpoint.bin (same scene; the stopping keys may change)");
  cmd_run->add_option("--test-kill-at-step", kill_at_step, "")->group("");
  cmd_run->add_option("--test-interrupt-at-step", interrupt_at_step, "")->group("");

  pdf::SceneCommand cal, cala, calf, calall;
  c.scene("calibrate", "crack-tip stretch study at the threshold load and calibration.loads: Table 1, eps_inf, B",
          cal, "scene file (TOML) with a notch", "", quiet_table, [&] { pdf::calibrate(cal); });
  c.scene("calibrate-A", "Eq. 15: run the fatigue scene with its A as the trial, fit da/dN, write the A that gives the experimental rate (Eq. 4)",
          cala, "fatigue scene file (TOML)", "_calibrate_A", quiet_table, [&] { pdf::calibrate_A(cala); });
  c.scene("calibrate-fatigue", "fit the fatigue law's A and B (Eq. 14) so that simulated da/dN matches the measured rates at calibration.fit_loads; predict the other loads; writes DIR/fatigue_fit.json and DIR/calibrated.toml",
          calf, "fatigue scene file (TOML) with a notch", "_fit", quiet_table, [&] { pdf::calibrate_fatigue(calf); });
  c.scene("calibrate-all", "the whole calibration at the scene's grid: eps_inf from the crack-tip study at the threshold load, then calibrate-fatigue; writes DIR/calibrated.toml",
          calall, "fatigue scene file (TOML) with a notch", "_calibrated", quiet_table, [&] { pdf::calibrate_all(calall); });

  pdf::RampCommand rmp;
  auto* cmd_ramp = c.scene("ramp", "toughness test: raise lambda_bulk step by step, breaking the bonds at or above fatigue.eps_c (or the eps_c of material.fracture_energy) at each load, until the crack runs away; writes DIR/ramp.csv",
                           rmp, "scene file (TOML)", "_ramp", "no result line on stdout", [&] { pdf::ramp(rmp); });
  cmd_ramp->add_option("--from", rmp.from, "first lambda_bulk (default 1)");
  cmd_ramp->add_option("--to", rmp.to, "last lambda_bulk (default 4)");
  cmd_ramp->add_option("--step", rmp.step, "load step (default 0.01)");

  pdf::BenchOptions ben;
  auto* cmd_bench = c.scene("bench", "time the explicit step (F, P, forces, update) on a scene; writes DIR/bench.json",
                            ben, "scene file (TOML)", "_bench", "no result line on stdout", [&] { pdf::bench(ben); });
  cmd_bench->add_option("--steps", ben.steps, "timed steps (default 200)")->check(CLI::Range(1, 100000000));

  auto* cmd_keys = app.add_subcommand("keys", "print every scene key as a Markdown table");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version end with code 0; every other command-line error is bad usage: exit 2.
    if (e.get_exit_code() == 0) return app.exit(e);
    fmt::print(stderr, "error: {} (see {} --help)\n", e.what(), argv[0]);
    return 2;
  }
  return with_exit_codes([&] {
    if (*cmd_keys) {
      std::cout << pdf::schema_markdown();
      return;
    }
    for (const auto& [cmd, action] : c.actions)
      if (*cmd) action();
  });
}
