#include "checkpoint.hpp"

#include <cstring>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

#include "pdfatigue/errors.hpp"
#include "bytes.hpp"

namespace pdf {

namespace fs = std::filesystem;

namespace {
// Format 6: named sections, each owner writing its own (format 5: one block of raw structs).
constexpr char kMagic[8] = {'P', 'D', 'F', 'C', 'K', 'P', 'T', '6'};

// The scene a checkpoint belongs to: everything but the stopping keys and [output].
std::string scene_identity(const Config& c) {
  nlohmann::json j = scene_json(c);
  j.erase("output");
  j["fatigue"].erase("target_crack_extension");
  j["fatigue"].erase("max_cycles");
  j["fatigue"].erase("max_steps");
  return j.dump();
}

void section(std::string& b, const char* name, const std::function<void(std::string&)>& body) {
  std::string s;
  body(s);
  bytes::Writer w{b};
  w.str(name);
  w.str(s);
}

// Reads the next section, which must be `name`, with `body`, which must consume it exactly.
void read_section(bytes::Reader& r, const char* name, const std::function<void(const char*&, const char*)>& body) {
  const std::string got = r.str();
  if (got != name) throw std::runtime_error(fmt::format("section \"{}\" where \"{}\" belongs", got, name));
  const std::string s = r.str();
  const char* p = s.data();
  const char* end = p + s.size();
  body(p, end);
  if (p != end) throw std::runtime_error(fmt::format("section \"{}\" has trailing bytes", name));
}

void save_record(bytes::Writer& w, const FatigueRecord& x) {
  w.pod(x.step);
  w.pod(x.bonds_broken);
  w.pod(x.solver_iterations);
  w.pod(x.restarts);
  w.pod(x.continuation_cuts);
  for (const double v : {x.cycles, x.dN, x.da, x.mean_stretch, x.residual, x.wall_s}) w.pod(v);
}
FatigueRecord load_record(bytes::Reader& r) {
  FatigueRecord x;
  x.step = r.pod<int>();
  x.bonds_broken = r.pod<int>();
  x.solver_iterations = r.pod<int>();
  x.restarts = r.pod<int>();
  x.continuation_cuts = r.pod<int>();
  for (double* v : {&x.cycles, &x.dN, &x.da, &x.mean_stretch, &x.residual, &x.wall_s}) *v = r.pod<double>();
  return x;
}

void save_run(std::string& s, const FatigueRun& run, const RunHeader& h, const PvdSeries& pvd) {
  bytes::Writer w{s};
  w.pod(h.tip0);
  w.pod(h.wall_offset);
  w.pod(h.kernel_s);
  w.pod(h.bond_steps);
  w.pod(h.initial_solver_iterations);
  w.pod<std::uint64_t>(run.records.size());
  for (const auto& x : run.records) save_record(w, x);
  w.pod<std::uint64_t>(pvd.entries().size());
  for (const auto& [time, name] : pvd.entries()) {
    w.pod(time);
    w.str(name);
  }
}
void load_run(const char*& p, const char* end, FatigueRun& run, RunHeader& h,
              std::vector<std::pair<double, std::string>>& entries) {
  bytes::Reader r{p, end};
  h.tip0 = r.pod<double>();
  h.wall_offset = r.pod<double>();
  h.kernel_s = r.pod<double>();
  h.bond_steps = r.pod<std::uint64_t>();
  h.initial_solver_iterations = r.pod<std::int32_t>();
  const auto n = r.pod<std::uint64_t>();
  if (n == 0 || n > static_cast<std::uint64_t>(end - p)) throw std::runtime_error("it holds no or too many records");
  run.records.clear();
  for (std::uint64_t k = 0; k < n; ++k) run.records.push_back(load_record(r));
  const auto n_entries = r.pod<std::uint64_t>();
  if (n_entries > static_cast<std::uint64_t>(end - p)) throw std::runtime_error("checkpoint is truncated");
  entries.resize(n_entries);
  for (auto& [time, name] : entries) {
    time = r.pod<double>();
    name = r.str();
  }
}
}  // namespace

void write_checkpoint(const fs::path& file, const Model& m, const FatigueState& st, const FatigueRun& run,
                      const RunHeader& h, const PvdSeries& pvd, const SolverState& solver) {
  std::string b(kMagic, sizeof kMagic);
  section(b, "scene", [&](std::string& s) {
    bytes::Writer w{s};
    w.str(scene_identity(m.cfg));
    w.pod<std::uint64_t>(m.points());
    w.pod<std::uint64_t>(m.bonds.size());
  });
  section(b, "model", [&](std::string& s) { save_model_state(m, s); });
  section(b, "run", [&](std::string& s) { save_run(s, run, h, pvd); });
  section(b, "fatigue", [&](std::string& s) { st.save(s); });
  section(b, "solver", [&](std::string& s) { solver.save(s); });
  write_file_atomic(file, b);
}

void read_checkpoint(const fs::path& file, Model& m, FatigueState& st, FatigueRun& run, RunHeader& h, PvdSeries& pvd,
                     SolverState& solver) {
  std::ifstream in(file, std::ios::binary);
  if (!in)
    throw InputError(fmt::format("--resume: no checkpoint {} (fatigue runs write one every "
                                 "output.checkpoint_every steps and at the end)", file.string()));
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string b = ss.str();
  const char* p = b.data();
  const char* end = p + b.size();
  try {
    if (b.size() < sizeof kMagic || std::memcmp(p, kMagic, sizeof kMagic) != 0)
      throw std::runtime_error(b.size() >= sizeof kMagic && std::memcmp(p, kMagic, sizeof kMagic - 1) == 0
                                   ? fmt::format("it was written by another pdfatigue (checkpoint format {:?}, this one "
                                                 "reads {:?}); rerun without --resume", p[7], kMagic[7])
                                   : "not a pdfatigue checkpoint");
    p += sizeof kMagic;
    bytes::Reader r{p, end};
    read_section(r, "scene", [&](const char*& q, const char* e) {
      bytes::Reader s{q, e};
      if (s.str() != scene_identity(m.cfg))
        throw std::runtime_error("it was written for a different scene (only fatigue.target_crack_extension, "
                                 "max_cycles, max_steps and [output] may change on resume)");
      if (s.pod<std::uint64_t>() != m.points() || s.pod<std::uint64_t>() != m.bonds.size())
        throw std::runtime_error("it does not match the model's size");
    });
    read_section(r, "model", [&](const char*& q, const char* e) { load_model_state(m, q, e); });
    std::vector<std::pair<double, std::string>> entries;
    read_section(r, "run", [&](const char*& q, const char* e) { load_run(q, e, run, h, entries); });
    read_section(r, "fatigue", [&](const char*& q, const char* e) { st.load(q, e); });
    read_section(r, "solver", [&](const char*& q, const char* e) { solver.load(q, e, m); });
    if (p != end) throw std::runtime_error("trailing bytes");
    pvd.restore(std::move(entries));
  } catch (const std::exception& e) {  // runtime_error, SolverError, bad_alloc / length_error on corrupt sizes
    throw InputError(fmt::format("--resume: cannot use checkpoint {}: {}", file.string(), e.what()));
  }
}

}  // namespace pdf
