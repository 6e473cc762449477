#include "checkpoint.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include <fmt/format.h>

#include "pdfatigue/errors.hpp"

namespace pdf {

namespace fs = std::filesystem;

namespace {
// Checkpoint bytes: raw little-endian PODs and length-prefixed arrays (same machine/build).
struct Writer {
  std::string& s;
  template <class T>
  void pod(const T& x) {
    static_assert(std::is_trivially_copyable_v<T>);
    s.append(reinterpret_cast<const char*>(&x), sizeof(T));
  }
  template <class T>
  void vec(const std::vector<T>& v) {
    pod<std::uint64_t>(v.size());
    if (!v.empty()) s.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void str(const std::string& x) {
    pod<std::uint64_t>(x.size());
    s.append(x);
  }
};
struct Reader {
  const char*& p;
  const char* end;
  void need(std::size_t n) {
    if (static_cast<std::size_t>(end - p) < n) throw std::runtime_error("checkpoint is truncated");
  }
  template <class T>
  T pod() {
    need(sizeof(T));
    T x;
    std::memcpy(&x, p, sizeof(T));
    p += sizeof(T);
    return x;
  }
  template <class T>
  void vec(std::vector<T>& v) {
    const auto n = pod<std::uint64_t>();
    if (n > static_cast<std::size_t>(end - p) / sizeof(T)) throw std::runtime_error("checkpoint is truncated");
    v.resize(n);
    if (n) std::memcpy(v.data(), p, n * sizeof(T));
    p += n * sizeof(T);
  }
  std::string str() {
    const auto n = pod<std::uint64_t>();
    need(n);
    std::string x(p, n);
    p += n;
    return x;
  }
};
// Format 2: FatigueRecord with continuation_cuts; 3: the chord factor's origin; 4: with its
// Anderson history; 5: FatigueState's cycle count in units of 1/A.
constexpr char kMagic[8] = {'P', 'D', 'F', 'C', 'K', 'P', 'T', '5'};

// The scene a checkpoint belongs to: everything but the stopping keys and [output].
std::string scene_identity(const Config& c) {
  nlohmann::json j = scene_json(c);
  j.erase("output");
  j["fatigue"].erase("target_crack_extension");
  j["fatigue"].erase("max_cycles");
  j["fatigue"].erase("max_steps");
  return j.dump();
}

// A stored state (u, z, intact flags) that a run could have: finite, flags 0 or 1.
void check_state(const std::vector<Vec2>& u, const std::vector<double>& z, const std::vector<std::uint8_t>& intact,
                 const char* what) {
  for (const Vec2& x : u)
    if (!x.allFinite()) throw std::runtime_error(fmt::format("{} holds a non-finite displacement", what));
  for (const double x : z)
    if (!std::isfinite(x)) throw std::runtime_error(fmt::format("{} holds a non-finite z", what));
  for (const std::uint8_t f : intact)
    if (f > 1) throw std::runtime_error(fmt::format("{} holds a bond flag that is not 0/1", what));
}

}  // namespace

void FatigueState::save(std::string& out) const {
  Writer w{out};
  w.vec(life_);
  w.vec(phase2_flag_);
  w.vec(phase2_);
  w.vec(broken_volume_);
  w.vec(near_);
  w.vec(over_);
  w.pod(cycles_);
  w.pod(step_);
}

void FatigueState::load(const char*& p, const char* end) {
  Reader r{p, end};
  const std::size_t nb = life_.size(), n = near_.size();
  r.vec(life_);
  r.vec(phase2_flag_);
  r.vec(phase2_);
  r.vec(broken_volume_);
  r.vec(near_);
  r.vec(over_);
  cycles_ = r.pod<double>();
  step_ = r.pod<int>();
  if (life_.size() != nb || phase2_flag_.size() != nb || near_.size() != n || over_.size() != n ||
      broken_volume_.size() != n)
    throw std::runtime_error("checkpoint does not match the model's size");
  for (const std::uint32_t e : phase2_)
    if (e >= nb) throw std::runtime_error("checkpoint holds a bond index out of range");
}

void write_checkpoint(const fs::path& file, const Model& m, const FatigueState& st, const FatigueRun& run,
                      const RunHeader& h, const PvdSeries& pvd, const ChordOrigin* chord) {
  std::string b;
  Writer w{b};
  b.append(kMagic, sizeof kMagic);
  w.str(scene_identity(m.cfg));
  w.pod<std::uint64_t>(m.points());
  w.pod<std::uint64_t>(m.bonds.size());
  w.pod(h);
  w.vec(run.records);
  w.vec(m.u);
  w.vec(m.bs.z);
  w.vec(m.bs.intact);
  st.save(b);
  w.pod<std::uint64_t>(pvd.entries().size());
  for (const auto& [time, name] : pvd.entries()) {
    w.pod(time);
    w.str(name);
  }
  w.pod<std::uint8_t>(chord != nullptr);
  if (chord) {
    w.vec(chord->u);
    w.vec(chord->z);
    w.vec(chord->intact);
    w.pod(chord->solves);
    w.pod(chord->iterations);
    w.pod(chord->best);
    w.pod<std::uint64_t>(chord->du.size());
    for (std::size_t j = 0; j < chord->du.size(); ++j) {
      w.vec(chord->du[j]);
      w.vec(chord->dg[j]);
    }
  }
  write_file_atomic(file, b);
}

std::optional<ChordOrigin> read_checkpoint(const fs::path& file, Model& m, FatigueState& st, FatigueRun& run,
                                           RunHeader& h, PvdSeries& pvd) {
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
    Reader r{p, end};
    if (r.str() != scene_identity(m.cfg))
      throw std::runtime_error("it was written for a different scene (only fatigue.target_crack_extension, "
                               "max_cycles, max_steps and [output] may change on resume)");
    if (r.pod<std::uint64_t>() != m.points() || r.pod<std::uint64_t>() != m.bonds.size())
      throw std::runtime_error("it does not match the model's size");
    h = r.pod<RunHeader>();
    r.vec(run.records);
    std::vector<Vec2> u;
    std::vector<double> z;
    std::vector<std::uint8_t> intact;
    r.vec(u);
    r.vec(z);
    r.vec(intact);
    if (u.size() != m.points() || z.size() != m.bonds.size() || intact.size() != m.bonds.size() || run.records.empty())
      throw std::runtime_error("it does not match the model's size");
    check_state(u, z, intact, "it");
    st.load(p, end);
    const auto n_entries = r.pod<std::uint64_t>();
    if (n_entries > static_cast<std::size_t>(end - p) / (sizeof(double) + 8)) throw std::runtime_error("checkpoint is truncated");
    std::vector<std::pair<double, std::string>> entries(n_entries);
    for (auto& [time, name] : entries) {
      time = r.pod<double>();
      name = r.str();
    }
    std::optional<ChordOrigin> chord;
    if (r.pod<std::uint8_t>()) {
      chord.emplace();
      r.vec(chord->u);
      r.vec(chord->z);
      r.vec(chord->intact);
      chord->solves = r.pod<std::int64_t>();
      chord->iterations = r.pod<std::int64_t>();
      chord->best = r.pod<std::int64_t>();
      if (chord->u.size() != m.points() || chord->z.size() != m.bonds.size() || chord->intact.size() != m.bonds.size())
        throw std::runtime_error("its chord factor state does not match the model's size");
      check_state(chord->u, chord->z, chord->intact, "its chord factor state");
      for (std::uint32_t e = 0; e < m.bonds.size(); ++e)
        if (intact[e] && !chord->intact[e])
          throw std::runtime_error("its chord factor state has a bond broken that the checkpoint has intact");
      // The counts of a real run: at most ~1e9 iterations, the fewest per solve times the
      // solves at most all of them (keeps the rule's arithmetic far from overflow).
      if (chord->solves < 0 || chord->best < 0 || chord->iterations < 0 || chord->iterations > 1000000000 ||
          chord->solves > chord->iterations + 1 || chord->best * chord->solves > chord->iterations)
        throw std::runtime_error("its chord factor state has counts no run can have");
      const auto pairs = r.pod<std::uint64_t>();
      if (pairs > 16) throw std::runtime_error("its chord factor state has an Anderson history no run can have");
      std::size_t dofs = 0;
      for (std::size_t i = 0; i < m.points(); ++i) dofs += 2 * m.is_free(i);
      chord->du.resize(pairs);
      chord->dg.resize(pairs);
      for (std::size_t j = 0; j < pairs; ++j) {
        r.vec(chord->du[j]);
        r.vec(chord->dg[j]);
        if (chord->du[j].size() != dofs || chord->dg[j].size() != dofs)
          throw std::runtime_error("its chord factor state has an Anderson history that does not match the model's size");
        for (const auto* v : {&chord->du[j], &chord->dg[j]})
          for (const double x : *v)
            if (!std::isfinite(x)) throw std::runtime_error("its chord factor state holds a non-finite Anderson history");
      }
    }
    if (p != end) throw std::runtime_error("trailing bytes");
    for (std::uint32_t e = 0; e < m.bonds.size(); ++e)
      if (m.bs.intact[e] && !intact[e]) break_bond(m, e);
    refresh_shapes(m);
    m.u = std::move(u);
    m.bs.z = std::move(z);
    for (auto& v : m.v) v.setZero();
    pvd.restore(std::move(entries));
    return chord;
  } catch (const std::exception& e) {  // runtime_error, and bad_alloc / length_error on corrupt sizes
    throw InputError(fmt::format("--resume: cannot use checkpoint {}: {}", file.string(), e.what()));
  }
}

}  // namespace pdf
