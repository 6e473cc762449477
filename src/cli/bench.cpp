#include "pdfatigue/cli/bench.hpp"

#include <fmt/format.h>
#include <omp.h>

#include "pdfatigue/model/kernel.hpp"
#include "pdfatigue/model/model.hpp"
#include "pdfatigue/io/output.hpp"
#include "pdfatigue/cli/run.hpp"
#include "pdfatigue/solve/solver.hpp"

namespace pdf {

nlohmann::json bench(const BenchOptions& opt) {
  const Config cfg = load_command_scene(opt);
  const double tb = omp_get_wtime();
  Model m = build_model(cfg);
  refresh_shapes(m);
  const double build_s = omp_get_wtime() - tb;
  check_carries_load(m);
  prepare_output_dir(opt.out, false, cfg.source);
  const double td = omp_get_wtime();
  const std::vector<double> rho = fictitious_density(m, cfg.solver.density_safety);
  const double density_s = omp_get_wtime() - td;
  const std::size_t n = m.points();
  std::size_t active = 0;
  for (auto a : m.bs.active) active += a;
  std::size_t free_points = 0;
  for (std::size_t i = 0; i < n; ++i) free_points += m.is_free(i);
  // The damped explicit update (solver.hpp) with a small damping, so the state stays near the
  // affine field and every step does the same work.
  const double c = 0.5;
  auto step = [&](ForceTiming* ft, double& update_s) {
    compute_forces(m, ft);
    const double t0 = omp_get_wtime();
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      if (!m.is_free(i)) continue;
      m.v[i] = ((2.0 - c) * m.v[i] + 2.0 * m.f[i] / rho[i]) / (2.0 + c);
      m.u[i] += m.v[i];
    }
    update_s += omp_get_wtime() - t0;
  };
  double dummy = 0.0;
  for (int k = 0; k < 5; ++k) step(nullptr, dummy);  // warm caches and the Newton warm starts
  ForceTiming ft;
  double update_s = 0.0;
  const double t0 = omp_get_wtime();
  for (int k = 0; k < opt.steps; ++k) step(&ft, update_s);
  const double total = omp_get_wtime() - t0;
  const double steps = opt.steps;
  nlohmann::json r;
  r["scene"] = cfg.source;
  r["points"] = n;
  r["free_points"] = free_points;
  r["bonds"] = m.bonds.size();
  r["active_bonds"] = active;
  r["bonds_per_point"] = static_cast<double>(m.bonds.size()) / n;
  r["baf_patterns"] = m.bonds.patterns();
  r["threads"] = omp_get_max_threads();
  r["steps"] = opt.steps;
  r["wall_s"] = total;
  r["point_steps_per_s"] = static_cast<double>(n) * steps / total;
  r["ns_per_bond_step"] = 1e9 * total / (static_cast<double>(active) * steps);
  r["ns_per_point_step"] = 1e9 * total / (static_cast<double>(n) * steps);
  r["phase_s"] = {{"bond_pass", ft.bond_pass_s}, {"point_pass", ft.point_pass_s}, {"update", update_s}};
  r["phase_fraction"] = {{"bond_pass", ft.bond_pass_s / total}, {"point_pass", ft.point_pass_s / total},
                         {"update", update_s / total}};
  r["setup_s"] = {{"build_model", build_s}, {"fictitious_density", density_s}};
  nlohmann::json j = {{"scene", scene_json(cfg)}, {"results", r}};
  write_file_atomic(opt.out / "bench.json", json_text(j));
  if (!opt.quiet)
    fmt::print("{}: {} points, {} bonds ({:.1f} per point), {} threads, {} steps: {:.4g} point-steps/s, "
               "{:.2f} ns/bond/step (bond pass {:.0f} %, point pass {:.0f} %, update {:.0f} %) -> {}\n",
               cfg.source, n, m.bonds.size(), r["bonds_per_point"].get<double>(), r["threads"].get<int>(), opt.steps,
               r["point_steps_per_s"].get<double>(), r["ns_per_bond_step"].get<double>(), 100 * ft.bond_pass_s / total,
               100 * ft.point_pass_s / total, 100 * update_s / total, (opt.out / "bench.json").string());
  return j;
}

}  // namespace pdf
