// Output: VTU snapshots (VTK XML, raw appended data, LZ4-compressed), a .pvd collection, and the run's
// summary.json. Every file is written to a temporary name in the same directory and renamed
// into place, so a run killed at any moment leaves only complete files.
// Single threaded; call between solves.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdfatigue/model/model.hpp"

namespace pdf {

struct SnapshotInfo {
  double time = 0.0;                      // the .pvd timestep (cycles in fatigue runs)
  std::map<std::string, double> field;    // field data (lambda_bulk, residual, ...)
  // Extra point arrays (one value per point), e.g. remaining_life.
  std::map<std::string, std::vector<double>> point_scalars;
};

// What a snapshot's cells are made of, from the grid alone: every square of the point grid
// (point (i, j) at ((i + 1/2) dx, (j + 1/2) dx)) whose four corners exist, and the bonds of its
// six corner pairs (4 edges, 2 diagonals; kNoBond where the pair is no bond). A series builds
// it once; each snapshot keeps the squares none of whose pairs is a broken bond.
struct SnapshotCells {
  static constexpr std::uint32_t kNoBond = 0xffffffffu;
  std::vector<std::array<std::uint32_t, 4>> quads;  // corners, counter-clockwise from (i, j)
  std::vector<std::array<std::uint32_t, 6>> pairs;  // per quad: the bonds (a, b), a < b corners
};
SnapshotCells snapshot_cells(const Model& m);

// Writes one VTU of the model's current state with point arrays displacement (3), damage,
// point_kind, and (if cfg.output.stress) first_pk_stress (9) and strain_energy_density.
// `cells`: snapshot_cells(m), if the caller keeps it (a series); else built here.
void write_vtu(const std::filesystem::path& file, const Model& m, const SnapshotInfo& info,
               const SnapshotCells* cells = nullptr);

// A .pvd collection, rewritten (atomically, Replace::rebuildable) after every added snapshot.
class PvdSeries {
 public:
  explicit PvdSeries(std::filesystem::path pvd) : pvd_(std::move(pvd)) {}
  void add(double time, const std::string& vtu_name);
  const std::vector<std::pair<double, std::string>>& entries() const { return entries_; }
  void restore(std::vector<std::pair<double, std::string>> e);
  void write() const;  // (re)writes the .pvd from the entries

 private:
  std::filesystem::path pvd_;
  std::vector<std::pair<double, std::string>> entries_;
  std::string lines_;  // the entries' <DataSet> lines, each formatted once
};

// How write_file_atomic puts the new file under the name of an existing one. Either way a
// process that is killed leaves the old content or the new one under the name, never a part.
enum class Replace {
  // rename over it: ext4 writes the new data back to disk inside the rename (auto_da_alloc), so
  // after a power loss too the name holds the old or the new content
  durable,
  // exchange the two, then unlink the old: no write-back inside the call (~4x cheaper here), but
  // after a power loss the name may hold an empty file. For the files a fatigue run rewrites
  // every step and rebuilds from its checkpoint on --resume (the CSVs, the .pvd).
  rebuildable,
};
// Writes text to `file` via a temporary (a name unique to the process) put under the name as `how` says.
void write_file_atomic(const std::filesystem::path& file, const std::string& text, Replace how = Replace::durable);
// The same with the bytes written by `write` to the temporary file's stream.
void write_file_atomic(const std::filesystem::path& file, const std::function<void(std::ostream&)>& write,
                       Replace how = Replace::durable);

// Creates `dir` if needed and checks it can be written; throws InputError naming it if not, or
// if another process is writing it (DIR/.pdfatigue.lock, held until this process ends). Unless
// keep_outputs (a --resume), removes what an earlier run wrote there (pdfatigue's own file names
// only), so a folder never mixes two runs. Either way it removes the temp files a killed run left
// (".NAME.PID.tmp" of those names). A `scene` that is itself one of the outputs a new run would
// remove there (calibrate-fatigue's DIR/calibrated.toml run with --out DIR) is refused
// (InputError) before anything is removed.
void prepare_output_dir(const std::filesystem::path& dir, bool keep_outputs = false,
                        const std::filesystem::path& scene = {});

// Writes DIR/summary.json = {version, scene (every key, resolved), scene_file, results}, atomically.
void write_summary(const std::filesystem::path& dir, const Config& cfg, const nlohmann::json& results);

// JSON text of j (indent < 0: one line); bytes that are not UTF-8 (a scene path's, say) become
// U+FFFD instead of an exception at the end of a run.
inline std::string json_text(const nlohmann::json& j, int indent = 2) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace) + (indent < 0 ? "" : "\n");
}

}  // namespace pdf
