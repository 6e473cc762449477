// Commands of the pdfatigue executable as library functions (main.cpp only parses the command
// line and maps exceptions to exit codes).
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdfatigue/cli/scene_command.hpp"
#include "pdfatigue/model/config.hpp"
#include "pdfatigue/model/model.hpp"
#include "pdfatigue/fatigue/fatigue.hpp"
#include "pdfatigue/solve/solver.hpp"

namespace pdf {

struct RunOptions : SceneCommand {
  bool resume = false;  // fatigue scenes: continue from DIR/checkpoint.bin
  std::function<void(const FatigueRecord&)> after_step;  // fatigue scenes: also FatigueOutput::after_step
};

// `pdfatigue run`: equilibrium of the scene at loading.lambda_bulk; writes DIR/sheet.pvd,
// DIR/sheet_0000.vtu and DIR/summary.json. Returns the summary.
nlohmann::json run_scene(const RunOptions& opt);

// The physical results of an equilibrium state, as summary.json "results" entries.
nlohmann::json equilibrium_results(const Model& m, const SolveResult& s);


}  // namespace pdf
