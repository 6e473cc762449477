#include "pdfatigue/run.hpp"

#include <chrono>
#include <cmath>

#include <fmt/format.h>

#include "pdfatigue/errors.hpp"
#include "pdfatigue/output.hpp"

namespace pdf {

nlohmann::json run_scene(const RunOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  const Config cfg = load_scene(opt.scene, opt.overrides);
  prepare_output_dir(opt.out);
  Model m = build_model(cfg);
  const SolveResult s = solve_initial(m);
  nlohmann::json res = equilibrium_results(m, s);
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
