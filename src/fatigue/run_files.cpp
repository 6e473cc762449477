// The files of a fatigue run (run_files.hpp): the CSV rows, the snapshots and the checkpoint's
// sections.
#include "fatigue/run_files.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cmath>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdfatigue/fatigue/separation.hpp"
#include "io/checkpoint.hpp"
#include "model/bytes.hpp"

namespace pdf {

namespace fs = std::filesystem;

namespace {
// The scene a checkpoint belongs to: everything but the stopping keys and [output].
std::string scene_identity(const Config& c) {
  nlohmann::json j = scene_json(c);
  j.erase("output");
  for (const char* k : {"target_crack_extension", "max_cycles", "max_steps", "stop", "rate_spread"}) j["fatigue"].erase(k);
  return json_text(j, -1);
}

// Why a checkpoint's scene is not this one, in words: the keys whose values differ, and the keys
// only one of them has (a checkpoint of a pdfatigue version with other keys).
std::string scene_difference(const std::string& theirs, const Config& c) {
  const nlohmann::json a = nlohmann::json::parse(theirs, nullptr, false), b = nlohmann::json::parse(scene_identity(c));
  if (!a.is_object()) return "it was written for a different scene (its scene record is not readable)";
  std::vector<std::string> differ, only_there, only_here;
  for (const auto& [sec, keys] : b.items())
    for (const auto& [k, v] : keys.items()) {
      const std::string name = sec + "." + k;
      if (!a.contains(sec) || !a[sec].contains(k)) only_here.push_back(name);
      else if (a[sec][k] != v) differ.push_back(fmt::format("{} = {} there, {} here", name, a[sec][k].dump(), v.dump()));
    }
  for (const auto& [sec, keys] : a.items())
    for (const auto& [k, v] : keys.items())
      if (!b.contains(sec) || !b[sec].contains(k)) only_there.push_back(sec + "." + k);
  std::string why;
  if (!only_here.empty() || !only_there.empty())
    why = fmt::format("it was written by a pdfatigue version with other scene keys (only here: {}; only there: {}); "
                      "resume it with that version or start the run again",
                      only_here.empty() ? "none" : fmt::format("{}", fmt::join(only_here, ", ")),
                      only_there.empty() ? "none" : fmt::format("{}", fmt::join(only_there, ", ")));
  if (!differ.empty() || why.empty())
    why += fmt::format("{}it was written for a different scene{} (only fatigue.target_crack_extension, max_cycles, "
                       "max_steps, stop, rate_spread and [output] may change on resume)",
                       why.empty() ? "" : "; ", differ.empty() ? "" : fmt::format(" ({})", fmt::join(differ, "; ")));
  return why;
}

void save_record(bytes::Writer& w, const FatigueRecord& x) {
  w.pod(x.step);
  w.pod(x.bonds_broken);
  w.pod(x.solver_iterations);
  w.pod(x.restarts);
  w.pod(x.continuation_cuts);
  w.pod(x.bonds_broken_inverted);
  w.pod(x.bonds_broken_fragment);
  w.pod(x.bonds_broken_fast);
  w.pod<std::uint8_t>(x.block_end);
  for (const double v : {x.cycles, x.dN, x.da, x.mean_stretch, x.residual, x.wall_s, x.lambda_bulk, x.energy, x.G,
                         x.reaction})
    w.pod(v);
}
FatigueRecord load_record(bytes::Reader& r) {
  FatigueRecord x;
  x.step = r.pod<int>();
  x.bonds_broken = r.pod<int>();
  x.solver_iterations = r.pod<int>();
  x.restarts = r.pod<int>();
  x.continuation_cuts = r.pod<int>();
  x.bonds_broken_inverted = r.pod<int>();
  x.bonds_broken_fragment = r.pod<int>();
  x.bonds_broken_fast = r.pod<int>();
  x.block_end = r.pod<std::uint8_t>() != 0;
  for (double* v : {&x.cycles, &x.dN, &x.da, &x.mean_stretch, &x.residual, &x.wall_s, &x.lambda_bulk, &x.energy,
                    &x.G, &x.reaction})
    *v = r.pod<double>();
  return x;
}

std::string csv_header() {
  return "step,cycles,dN,da_mm,bonds_broken,mean_stretch,solver_iterations,restarts,residual,wall_s,"
         "continuation_cuts,lambda_bulk,bonds_broken_inverted,G_J_per_m2,reaction_N_per_m,bonds_broken_fragment,"
         "bonds_broken_fast\n";
}
std::string csv_row(const FatigueRecord& r) {
  const std::string G = std::isfinite(r.G) ? fmt::format("{:.6g}", r.G) : std::string();
  return fmt::format("{},{:.10g},{:.10g},{:.10g},{},{:.8g},{},{},{:.4e},{:.4f},{},{:.6g},{},{},{:.6g},{},{}\n", r.step,
                     r.cycles, r.dN, 1e3 * r.da, r.bonds_broken, r.mean_stretch, r.solver_iterations, r.restarts,
                     r.residual, r.wall_s, r.continuation_cuts, r.lambda_bulk, r.bonds_broken_inverted, G, r.reaction,
                     r.bonds_broken_fragment, r.bonds_broken_fast);
}
// crack_path.csv: a row per tip (crack_paths.hpp), positions and lengths in mm.
std::string path_header() { return "step,cycles,crack,tip,x,y,length\n"; }
std::string path_rows(const FatigueRecord& r, const CrackPaths& c) {
  std::string out;
  for (const CrackTip& t : c.tips())
    out += fmt::format("{},{:.10g},{},{},{:.6f},{:.6f},{:.6f}\n", r.step, r.cycles, t.crack, t.tip, 1e3 * t.x.x(),
                       1e3 * t.x.y(), 1e3 * t.length);
  return out;
}

// The "run" section: the run's cost counters, its records and the PVD entries.
void save_run(std::string& s, const FatigueRun& run, double wall_offset, const PvdSeries& pvd) {
  bytes::Writer w{s};
  w.pod(wall_offset);
  w.pod(run.kernel_s);
  w.pod<std::uint64_t>(run.bond_steps);
  w.pod<std::uint64_t>(run.factorizations);
  w.pod<std::int32_t>(run.initial_solver_iterations);
  w.pod<std::uint8_t>(static_cast<std::uint8_t>(run.stop));
  w.pod<std::int32_t>(run.pop_ins);
  w.pod<std::uint64_t>(run.records.size());
  for (const auto& x : run.records) save_record(w, x);
  w.pod<std::uint64_t>(pvd.entries().size());
  for (const auto& [time, name] : pvd.entries()) {
    w.pod(time);
    w.str(name);
  }
}
void load_run(const char*& p, const char* end, FatigueRun& run, PvdSeries& pvd) {
  bytes::Reader r{p, end};
  r.pod<double>();  // the wall offset when it was written; a resume starts from the last record's
  run.kernel_s = r.pod<double>();
  run.bond_steps = r.pod<std::uint64_t>();
  run.factorizations = r.pod<std::uint64_t>();
  run.initial_solver_iterations = r.pod<std::int32_t>();
  const auto stop = r.pod<std::uint8_t>();
  if (stop > static_cast<std::uint8_t>(StopReason::interrupted)) throw std::runtime_error("its stop reason is out of range");
  run.stop = static_cast<StopReason>(stop);
  run.pop_ins = r.pod<std::int32_t>();
  const auto n = r.pod<std::uint64_t>();
  if (n == 0 || n > static_cast<std::uint64_t>(end - p)) throw std::runtime_error("it holds no or too many records");
  run.records.clear();
  for (std::uint64_t k = 0; k < n; ++k) run.records.push_back(load_record(r));
  const auto n_entries = r.pod<std::uint64_t>();
  if (n_entries > static_cast<std::uint64_t>(end - p)) throw std::runtime_error("checkpoint is truncated");
  std::vector<std::pair<double, std::string>> entries(n_entries);
  for (auto& [time, name] : entries) {
    time = r.pod<double>();
    name = r.str();
  }
  pvd.restore(std::move(entries));
}

// A fatigue run's checkpoint (checkpoint.hpp), one section per owner: the scene it belongs to,
// the model state (model.hpp), the run's records, the fatigue state, the crack paths with the
// rows of crack_path.csv so far, the solver state (chord's factor, rebuilt on load: after the
// model state, whose intact bonds it needs).
std::vector<CheckpointSection> run_sections(const RunParts& s, double& wall_offset, PvdSeries& pvd,
                                            std::string& path_csv) {
  Model& m = s.m;
  return {
      {"scene",
       [&m](std::string& out) {
         bytes::Writer w{out};
         w.str(scene_identity(m.cfg));
         w.pod<std::uint64_t>(m.points());
         w.pod<std::uint64_t>(m.bonds.size());
       },
       [&m](const char*& p, const char* end) {
         bytes::Reader r{p, end};
         if (const std::string theirs = r.str(); theirs != scene_identity(m.cfg))
           throw std::runtime_error(scene_difference(theirs, m.cfg));
         if (r.pod<std::uint64_t>() != m.points() || r.pod<std::uint64_t>() != m.bonds.size())
           throw std::runtime_error("it does not match the model's size");
       }},
      {"model", [&m](std::string& out) { save_model_state(m, out); },
       [&m](const char*& p, const char* end) {
         load_model_state(m, p, end);
         // The fragments: the points no force-carrying bond joins to a grip (their cut bonds are
         // broken in the state just read), out of the solve as when the checkpoint was written.
         make_fragments(m, grip_links(m).cut_free);
       }},
      {"run", [&s, &wall_offset, &pvd](std::string& out) { save_run(out, s.run, wall_offset, pvd); },
       [&s, &pvd](const char*& p, const char* end) { load_run(p, end, s.run, pvd); }},
      {"fatigue", [&s](std::string& out) { s.st.save(out); },
       [&s](const char*& p, const char* end) { s.st.load(p, end); }},
      {"cracks",
       [&s, &path_csv](std::string& out) {
         s.cracks.save(out);
         bytes::Writer{out}.str(path_csv);
       },
       [&s, &path_csv](const char*& p, const char* end) {
         s.cracks.load(p, end);
         path_csv = bytes::Reader{p, end}.str();
       }},
      {"solver", [&s](std::string& out) { s.solver.save(out); },
       [&s](const char*& p, const char* end) { s.solver.load(p, end, s.m); }},
  };
}
}  // namespace

RunFiles::RunFiles(const Model& m, fs::path dir)
    : m_(m), dir_(std::move(dir)), files_(!dir_.empty()), vtu_(files_ && m.cfg.output.vtu), pvd_(dir_ / "damage.pvd"),
      cells_(vtu_ ? snapshot_cells(m) : SnapshotCells{}), csv_(csv_header()), path_csv_(path_header()) {}

void RunFiles::record(const FatigueRecord& r, const CrackPaths& cracks) {
  csv_ += csv_row(r);
  path_csv_ += path_rows(r, cracks);
  if (!files_) return;
  write_file_atomic(dir_ / "crack_growth.csv", csv_, Replace::rebuildable);
  write_file_atomic(dir_ / "crack_path.csv", path_csv_, Replace::rebuildable);
}

void RunFiles::snapshot(const FatigueRecord& r, const Model& m, const FatigueState& st, double lambda) {
  if (!vtu_) return;
  SnapshotInfo info;
  info.time = r.cycles;
  info.field = {{"cycles", r.cycles}, {"crack_extension_mm", 1e3 * r.da}, {"lambda_bulk", lambda}, {"step", r.step}};
  info.point_scalars["remaining_life"] = st.point_remaining_life(m);
  info.point_scalars["bond_energy_max"] = FatigueState::point_bond_energy_max(m);
  const std::string name = fmt::format("damage_{:05d}.vtu", r.step);
  write_vtu(dir_ / name, m, info, &cells_);
  pvd_.add(r.cycles, name);
}

// The checkpoint carries chord's factor (its origin), so the resumed run goes on with the same
// one; writing a checkpoint leaves the solver's state alone.
void RunFiles::checkpoint(const RunParts& s) {
  if (!files_) return;
  write_checkpoint(dir_ / "checkpoint.bin", run_sections(s, wall_offset_, pvd_, path_csv_), &ckpt_buffer_);
  s.run.checkpoint_solver = s.solver.carried();
}

std::string RunFiles::finished_message(const fs::path& dir, const FatigueRecord& r, StopReason again,
                                       const FatigueConfig& fc) {
  std::string why;
  switch (again) {
    case StopReason::target:
      why = fmt::format("past fatigue.target_crack_extension = {:g} m; raise it to go on", fc.target_crack_extension);
      break;
    case StopReason::max_cycles: why = fmt::format("past fatigue.max_cycles = {:g}; raise it to go on", fc.max_cycles); break;
    case StopReason::max_steps: why = fmt::format("at fatigue.max_steps = {}; raise it to go on", fc.max_steps); break;
    case StopReason::end_of_loading: why = "at the end of its loading history; raise loading.repeat to go on"; break;
    default: why = fmt::format("its life ended ({}), so it cannot go on", stop_name(again)); break;
  }
  return fmt::format("{}: --resume: the checkpoint is at step {} (N = {:.6g}, da = {:.4g} mm), {}; "
                     "nothing resumed, the folder's results are unchanged",
                     dir.string(), r.step, r.cycles, 1e3 * r.da, why);
}

void RunFiles::resume(const RunParts& s) {
  read_checkpoint(dir_ / "checkpoint.bin", run_sections(s, wall_offset_, pvd_, path_csv_));
  wall_offset_ = s.run.records.back().wall_s;
  csv_ = csv_header();
  for (const auto& r : s.run.records) csv_ += csv_row(r);
}

void RunFiles::restore_files() {
  if (files_) {
    write_file_atomic(dir_ / "crack_growth.csv", csv_);
    write_file_atomic(dir_ / "crack_path.csv", path_csv_);
  }
  if (vtu_) pvd_.write();
}

}  // namespace pdf
