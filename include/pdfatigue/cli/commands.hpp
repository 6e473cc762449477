// The calibration commands of the pdfatigue executable. Each loads and checks its scene
// (load_scene, check_memory, the command's own checks: bad input is an InputError before
// anything is written), calls the physics of fatigue/, writes DIR's files and, unless quiet,
// prints its table on stdout and progress on stderr. main.cpp maps their errors to exit codes.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdfatigue/cli/scene_command.hpp"

namespace pdf {

// `calibrate`: Table 1 (table1_study). Writes DIR/lambda_<load>/tip_stretch.csv, DIR/table1.csv,
// DIR/calibration.toml (eps_inf, B) and DIR/summary.json.
nlohmann::json calibrate(const SceneCommand& opt);

// `calibrate-A`: the fatigue scene run at its own A (files as `run` writes them), then Eq. 15
// (calibrate_A). Writes DIR/calibrated_A.toml and DIR/summary.json.
nlohmann::json calibrate_A(const SceneCommand& opt);

// `calibrate-fatigue` (eps_inf from the scene) and `calibrate-all` (eps_inf from the crack-tip
// study at the threshold load first, threshold_energy): fit_fatigue_law. Write
// DIR/fatigue_fit.json (A, B, eps_inf, grid, per load lambda_bulk, role, dadN_experiment,
// dadN_simulated, error), DIR/fit_history.csv, DIR/lambda_<load>/crack_growth.csv (the final
// runs), DIR/calibrated.toml (the scene with the fitted law and fatigue.enabled = true, which
// `run` takes as it is) and, for calibrate-all, DIR/threshold/tip_stretch.csv.
nlohmann::json calibrate_fatigue(const SceneCommand& opt);
nlohmann::json calibrate_all(const SceneCommand& opt);

// `ramp`: the toughness test (fatigue/ramp.hpp) with fatigue.eps_c, or with the eps_c of
// material.fracture_energy (fill_eps_c). Writes DIR/ramp.csv (one row per load), DIR/summary.json
// (the load it ran away at, H W there against the fracture energy) and, with output.vtu, the
// damage at the end in DIR/ramp_end.vtu. Exit as `run`: 3 when a load has no equilibrium.
struct RampCommand : SceneCommand {
  double from = 1.0, to = 4.0, step = 0.01;
};
nlohmann::json ramp(const RampCommand& opt);

}  // namespace pdf
