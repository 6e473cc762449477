#include <omp.h>

#include "pdfatigue/kernel.hpp"
#include "pdfatigue/output.hpp"
#include "pdfatigue/run.hpp"
#include "pdfatigue/version.hpp"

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

void write_summary(const std::filesystem::path& dir, const Config& cfg, const nlohmann::json& results) {
  nlohmann::json j;
  j["version"] = kVersion;
  j["scene"] = scene_json(cfg);
  j["scene_file"] = cfg.source;
  j["results"] = results;
  write_file_atomic(dir / "summary.json", j.dump(2) + "\n");
}

}  // namespace pdf
