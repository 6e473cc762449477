// summary.json (output.hpp).
#include <nlohmann/json.hpp>

#include "pdfatigue/io/output.hpp"
#include "pdfatigue/version.hpp"

namespace pdf {

void write_summary(const std::filesystem::path& dir, const Config& cfg, const nlohmann::json& results) {
  nlohmann::json j;
  j["version"] = kVersion;
  j["scene"] = scene_json(cfg);
  j["scene_file"] = cfg.source;
  j["results"] = results;
  write_file_atomic(dir / "summary.json", json_text(j));
}

}  // namespace pdf
