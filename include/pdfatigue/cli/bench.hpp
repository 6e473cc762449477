// `pdfatigue bench`: throughput of the explicit step (bond pass: F, P, t; point pass: f; the
// integrator update) on a scene's model at its affine initial state, without solving.
// Writes DIR/bench.json; results do not depend on the solver state (the step count is fixed).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdfatigue/cli/scene_command.hpp"

namespace pdf {

struct BenchOptions : SceneCommand {
  int steps = 200;
};

nlohmann::json bench(const BenchOptions& opt);

}  // namespace pdf
