#include "pdfatigue/cli/run.hpp"

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cmath>

#include <omp.h>
#include <unistd.h>

#include <fmt/format.h>

#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/fatigue/fatigue.hpp"
#include "pdfatigue/model/kernel.hpp"
#include "pdfatigue/io/output.hpp"

namespace pdf {

nlohmann::json equilibrium_results(const Model& m, const SolveResult& s) {
  const double lam = m.cfg.loading.lambda_bulk, mu = m.mat.mu;
  const Mat2 far = mean_deformation(m, 0.75, 0.9, 0.3, 0.7);
  const Mat2 mid = mean_deformation(m, 0.3, 0.7, 0.3, 0.7);
  auto mat = [](const Mat2& F) {
    return nlohmann::json::array({nlohmann::json::array({F(0, 0), F(0, 1)}),
                                  nlohmann::json::array({F(1, 0), F(1, 1)})});
  };
  nlohmann::json r;
  r["lambda_bulk"] = lam;
  r["reaction_force_N_per_m"] = s.reaction_force;
  r["nominal_stress_Pa"] = s.reaction_force / m.cfg.geometry.length;
  r["nominal_stress_incompressible_pure_shear_Pa"] = mu * (lam - 1.0 / (lam * lam * lam));
  r["far_field_F"] = mat(far);
  r["far_field_box"] = "x 75-90 % of length, y 30-70 % of height";
  r["centre_F"] = mat(mid);
  r["solver_method"] = method_name(s.method);
  r["iterations"] = s.iterations;
  r["final_residual"] = s.residual;
  r["solve_wall_s"] = s.wall_s;
  r["ns_per_bond_step"] = s.bond_steps ? 1e9 * s.kernel_s / static_cast<double>(s.bond_steps) : 0.0;
  r["points"] = m.points();
  r["bonds"] = m.bonds.size();
  r["intact_bond_pairs"] = count_intact(m);
  r["threads"] = omp_get_max_threads();
  return r;
}

namespace {
// SIGINT / SIGTERM during a fatigue run: the loop ends after the step in progress (FatigueOutput::
// interrupt); a second signal ends the process at once (the handler restores the default).
volatile std::sig_atomic_t g_interrupt = 0;
extern "C" void on_interrupt(int sig) {
  g_interrupt = sig;
  std::signal(sig, SIG_DFL);
}
struct InterruptWatch {
  InterruptWatch() {
    g_interrupt = 0;
    std::signal(SIGINT, on_interrupt);
    std::signal(SIGTERM, on_interrupt);
  }
  ~InterruptWatch() {
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);
  }
};

nlohmann::json run_fatigue_scene(Model& m, const RunOptions& opt, std::chrono::steady_clock::time_point t0,
                                 const nlohmann::json& eps_c) {
  const Config& cfg = m.cfg;
  FatigueOutput out{opt.out, opt.resume};
  // On a terminal, a progress line on stderr: step, da, N and the time left.
  const bool tty = !opt.quiet && isatty(fileno(stderr));
  const auto t1 = std::chrono::steady_clock::now();
  out.after_step = [&](const FatigueRecord& r) {
    if (tty) {
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
      const double frac = std::clamp(r.da / cfg.fatigue.target_crack_extension, 1e-9, 1.0);
      fmt::print(stderr, "\r  step {:5d}  da {:6.2f} mm  N {:9.1f}  dN {:7.2f}  {:5.1f} s, ~{:.0f} s left   ", r.step,
                 1e3 * r.da, r.cycles, r.dN, wall, wall * (1.0 - frac) / frac);
    }
    if (opt.after_step) opt.after_step(r);
  };
  const InterruptWatch watch;
  out.interrupt = &g_interrupt;
  const FatigueRun run = run_fatigue(m, out);
  if (tty) fmt::print(stderr, "\n");
  nlohmann::json res = fatigue_results(m, run);
  if (!eps_c.is_null()) res["eps_c_from_fracture_energy"] = eps_c;
  res["fatigue_wall_s_all_parts"] = run.wall_s;  // a resumed run adds its earlier parts
  res["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  write_summary(opt.out, cfg, res);
  if (run.stop == StopReason::solver_failed) throw SolverError(run.failure);
  if (run.stop == StopReason::interrupted)
    throw Interrupted(fmt::format("{}: stopped by signal {} after fatigue step {} (N = {:.1f}); checkpoint and summary "
                                  "written; continue with `run {} --out {} --resume`",
                                  cfg.source, static_cast<int>(g_interrupt), run.records.back().step,
                                  run.records.back().cycles, cfg.source, opt.out.string()),
                      static_cast<int>(g_interrupt));
  if (!opt.quiet) {
    auto val = [&](const char* k) {
      const auto& v = res["cycles_at_da_mm"][k];
      return v.is_number() ? fmt::format("{:9.1f}", v.get<double>()) : fmt::format("{:>9}", "-");
    };
    const auto& spread = res["cycles_to_failure_spread"];
    const std::string life =
        is_failure(run.stop) ? fmt::format(", cycles to failure {:.1f}{}", run.cycles_to_failure,
                                           spread.is_number() ? fmt::format(" +- {:.1f} (the law's spread)", spread.get<double>()) : "")
                             : "";
    fmt::print("{}: fatigue at lambda_bulk {:.4g}, stopped by {} at da = {:.2f} mm, N = {:.1f}{}\n"
               "  da [mm]   N (ours)   N (paper)\n", cfg.source, cfg.loading.lambda_bulk,
               stop_name(run.stop), res["final_crack_extension_mm"].get<double>(), res["final_cycles"].get<double>(),
               life);
    const auto& G = res["G_J_per_m2_range"], Gc = res["G_calibrated_J_per_m2_range"];
    if (G[1].is_number() && Gc[1].is_number() &&
        (G[1].get<double>() > 1.1 * Gc[1].get<double>() || G[0].get<double>() < 0.9 * Gc[0].get<double>()))
      fmt::print("  warning: G per step ran from {:.3g} to {:.3g} J/m^2, outside the {:.3g}-{:.3g} J/m^2 the fatigue "
                 "law was calibrated on (calibration.fit_loads): the rates there are extrapolated\n",
                 G[0].get<double>(), G[1].get<double>(), Gc[0].get<double>(), Gc[1].get<double>());
    for (const char* k : {"5", "10", "15"})
      fmt::print("  {:>6}  {}  {:9.0f}\n", k, val(k), res["paper_cycles_at_da_mm"][k].get<double>());
    const auto& rate = res["dadN_mm_per_cycle"];
    fmt::print("  da/dN {} mm/cycle (fit over da >= {:g} mm; experiment, Eq. 4: {:.4e}); {} steps, "
               "{} solver iterations, {:.1f} ns/bond/step, wall {:.1f} s -> {}\n",
               rate.is_number() ? fmt::format("{:.4e}", rate.get<double>()) : "-", res["dadN_fit_from_mm"].get<double>(),
               res["dadN_experiment_mm_per_cycle"].get<double>(), res["steps"].get<int>(),
               res["solver_iterations_total"].get<int>(), res["ns_per_bond_step"].get<double>(),
               res["wall_s"].get<double>(), opt.out.string());
  }
  return res;
}
}  // namespace

nlohmann::json run_scene(const RunOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  Config cfg = load_command_scene(opt);
  if (opt.resume && !std::filesystem::exists(opt.out / "checkpoint.bin"))
    throw InputError(fmt::format("--resume: no checkpoint {} (fatigue runs write one every "
                                 "output.checkpoint_every steps and at the end)", (opt.out / "checkpoint.bin").string()));
  if (opt.resume && !cfg.fatigue.enabled)
    throw InputError(fmt::format("{}: --resume continues fatigue runs only (fatigue.enabled = false)", cfg.source));
  const nlohmann::json eps_c = cfg.fatigue.enabled ? fill_eps_c(cfg, opt.quiet) : nullptr;
  Model m = build_model(cfg);
  check_carries_load(m);
  prepare_output_dir(opt.out, opt.resume, cfg.source);
  if (cfg.fatigue.enabled) return run_fatigue_scene(m, opt, t0, eps_c);
  int restarts = 0;
  const SolveResult s = solve_initial(m, &restarts);
  nlohmann::json res = equilibrium_results(m, s);
  res["restarts"] = restarts;  // iterations and bond steps are those of the last attempt
  if (cfg.output.vtu) {
    SnapshotInfo info;
    info.time = 0.0;
    info.field = {{"lambda_bulk", cfg.loading.lambda_bulk}, {"residual", s.residual}};
    write_vtu(opt.out / "sheet_0000.vtu", m, info);
    PvdSeries(opt.out / "sheet.pvd").add(0.0, "sheet_0000.vtu");
  }
  res["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  write_summary(opt.out, cfg, res);
  if (!opt.quiet)
    fmt::print("{}: lambda_bulk {:.4g}, nominal stress {:.5g} Pa, far-field F_yy {:.4f}, "
               "{} iterations, residual {:.2e}, {:.1f} ns/bond/step, wall {:.2f} s -> {}\n",
               cfg.source, cfg.loading.lambda_bulk, res["nominal_stress_Pa"].get<double>(),
               res["far_field_F"][1][1].get<double>(), s.iterations, s.residual,
               res["ns_per_bond_step"].get<double>(), res["wall_s"].get<double>(), opt.out.string());
  return res;
}

}  // namespace pdf
