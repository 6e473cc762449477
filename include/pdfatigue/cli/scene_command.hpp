// What every scene command of the pdfatigue executable takes (main.cpp fills it from the command
// line): the scene, the output directory, --set overrides, --quiet.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdfatigue/model/config.hpp"
#include "pdfatigue/model/model.hpp"

namespace pdf {

struct SceneCommand {
  std::string scene;                   // scene file
  std::filesystem::path out;           // output directory
  std::vector<std::string> overrides;  // --set section.key=value
  bool quiet = false;
};

// The command's scene: load_scene with the overrides, then check_memory (solver.hpp), so a grid
// this machine cannot hold is refused before anything is allocated or written.
Config load_command_scene(const SceneCommand& opt);

// Refuses (InputError) a model whose sheet carries no load: no force-carrying bond path joins
// the two grips (separation.hpp) - every bond inactive (a horizon too small for a shape tensor,
// peridynamics.horizon_factor or min_shape_rcond), or notches that cut the sheet from a grip.
void check_carries_load(Model& m);

// Fast fracture from the toughness: when material.fracture_energy is set and fatigue.eps_c is
// not, sets fatigue.eps_c from the crack-tip study (calibration.hpp, critical_energy), says how
// on stderr unless quiet, and returns that record as JSON for summary.json (null otherwise).
// InputError when the eps_c found is not above fatigue.eps_inf of a fatigue scene.
nlohmann::json fill_eps_c(Config& cfg, bool quiet);

}  // namespace pdf
