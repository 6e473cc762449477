// What every scene command of the pdfatigue executable takes (main.cpp fills it from the command
// line): the scene, the output directory, --set overrides, --quiet.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace pdf {

struct SceneCommand {
  std::string scene;                   // scene file
  std::filesystem::path out;           // output directory
  std::vector<std::string> overrides;  // --set section.key=value
  bool quiet = false;
};

}  // namespace pdf
