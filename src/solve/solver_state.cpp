// SolverState (solver.hpp): what the solves of one model keep, and its checkpoint section.
#include <cmath>
#include <cstdlib>
#include <stdexcept>

#include <fmt/format.h>

#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/solve/solver.hpp"
#include "model/bytes.hpp"
#include "solve/solver_detail.hpp"

namespace pdf {

using namespace solver_detail;

SolverState::SolverState(const SolverConfig& options) : opt_(options) {}
SolverState::~SolverState() = default;
SolverState::SolverState(SolverState&&) noexcept = default;
SolverState& SolverState::operator=(SolverState&&) noexcept = default;

namespace {

// Reads a ChordOrigin and checks that a run on m could have written it.
ChordOrigin read_origin(bytes::Reader& r, const Model& m) {
  ChordOrigin o;
  r.vec(o.u);
  r.vec(o.z);
  r.vec(o.intact);
  o.solves = r.pod<std::int64_t>();
  o.iterations = r.pod<std::int64_t>();
  o.best = r.pod<std::int64_t>();
  o.first = r.pod<std::int64_t>();
  check_stored_state(m, o.u, o.z, o.intact, "its chord factor state");
  for (std::uint32_t e = 0; e < m.bonds.size(); ++e)
    if (m.bs.intact[e] && !o.intact[e])
      throw std::runtime_error("its chord factor state has a bond broken that the checkpoint has intact");
  // The counts of a real run: at most ~1e9 iterations, the fewest per solve times the solves at
  // most all of them (keeps the rule's arithmetic far from overflow).
  if (o.solves < 0 || o.best < 0 || o.iterations < 0 || o.iterations > 1000000000 || o.solves > o.iterations + 1 ||
      o.best > o.iterations || o.best * o.solves > o.iterations || o.first < 0 || o.first > o.iterations)
    throw std::runtime_error("its chord factor state has counts no run can have");
  const auto pairs = r.pod<std::uint64_t>();
  if (pairs > static_cast<std::uint64_t>(kAndersonDepth))
    throw std::runtime_error("its chord factor state has an Anderson history no run can have");
  std::size_t dofs = 0;
  for (std::size_t i = 0; i < m.points(); ++i) dofs += 2 * m.is_free(i);
  o.du.resize(pairs);
  o.dg.resize(pairs);
  for (std::size_t j = 0; j < pairs; ++j) {
    r.vec(o.du[j]);
    r.vec(o.dg[j]);
    if (o.du[j].size() != dofs || o.dg[j].size() != dofs)
      throw std::runtime_error("its chord factor state has an Anderson history that does not match the model's size");
    for (const auto* v : {&o.du[j], &o.dg[j]})
      for (const double x : *v)
        if (!std::isfinite(x)) throw std::runtime_error("its chord factor state holds a non-finite Anderson history");
  }
  return o;
}

// Rebuilds chord's factor from `origin` on m (whose intact bonds include the origin's).
std::shared_ptr<ChordFactor> rebuild_factor(const Model& m, ChordOrigin origin) {
  // m at the factorisation: the bonds broken since then revived (a bond is never revived
  // otherwise, so none can be intact now and broken then), its shapes refreshed, u and z as then.
  Model at = m;
  for (std::uint32_t e = 0; e < m.bonds.size(); ++e)
    if (origin.intact[e] != at.bs.intact[e]) fade_bond(at, e, 1.0);
  refresh_shapes(at);
  at.u = std::move(origin.u);
  at.bs.z = std::move(origin.z);
  auto C = std::make_shared<ChordFactor>(at);
  const std::size_t nd = static_cast<std::size_t>(C->S.size());
  for (std::size_t j = 0; j < origin.du.size(); ++j)
    if (origin.du[j].size() != nd || origin.dg[j].size() != nd)
      throw SolverError("solver (chord): the kept factor's Anderson history does not match the free dofs");
  factorize_chord(*C, at, 0, std::getenv("PDF_TRACE") != nullptr);
  C->origin.solves = origin.solves;
  C->origin.iterations = origin.iterations;
  C->origin.best = origin.best;
  C->origin.first = origin.first;
  C->origin.du = std::move(origin.du);
  C->origin.dg = std::move(origin.dg);
  return C;
}
}  // namespace

namespace {
const ChordOrigin* carried_origin(const ChordFactor* C) { return C && !C->stale && C->carryable ? &C->origin : nullptr; }
}  // namespace

SolverState::Carried SolverState::carried() const {
  const ChordOrigin* o = carried_origin(chord.get());
  return o ? Carried{true, o->solves, o->du.size()} : Carried{};
}

void SolverState::save(std::string& out) const {
  bytes::Writer w{out};
  const ChordOrigin* o = carried_origin(chord.get());
  // auto's choice (it follows the machine's memory): a resumed run keeps the method it ran with.
  w.pod<std::uint8_t>(static_cast<std::uint8_t>(auto_choice));
  w.pod<std::uint8_t>(o != nullptr);
  if (!o) return;
  w.vec(o->u);
  w.vec(o->z);
  w.vec(o->intact);
  w.pod(o->solves);
  w.pod(o->iterations);
  w.pod(o->best);
  w.pod(o->first);
  w.pod<std::uint64_t>(o->du.size());
  for (std::size_t j = 0; j < o->du.size(); ++j) {
    w.vec(o->du[j]);
    w.vec(o->dg[j]);
  }
  // The intact flags after the last chord solve (the tip patch's seeds): under auto a step
  // that chord failed and adr solved leaves them behind the model's.
  w.vec(chord->last_intact);
}

void SolverState::load(const char*& p, const char* end, const Model& m) {
  bytes::Reader r{p, end};
  chord.reset();
  const auto choice = r.pod<std::uint8_t>();
  if (choice > static_cast<std::uint8_t>(SolverMethod::automatic))
    throw std::runtime_error("its solver section names no solver method");
  auto_choice = static_cast<SolverMethod>(choice);
  if (!r.pod<std::uint8_t>()) return;
  ChordOrigin o = read_origin(r, m);
  std::vector<std::uint8_t> last;
  r.vec(last);
  if (last.size() != m.bonds.size())
    throw std::runtime_error("its chord factor state has last-solve flags that do not match the model's bonds");
  for (std::uint32_t e = 0; e < m.bonds.size(); ++e)  // broken then -> broken at the last solve -> broken now
    if (last[e] > 1 || (!o.intact[e] && last[e]) || (!last[e] && m.bs.intact[e]))
      throw std::runtime_error("its chord factor state has last-solve flags no run can have");
  try {
    chord = rebuild_factor(m, std::move(o));
    chord->last_intact = std::move(last);
  } catch (const SolverError& e) {  // a state that solved once cannot fail now: corrupt bytes
    throw std::runtime_error(fmt::format("its chord factor cannot be rebuilt ({})", e.what()));
  }
}

}  // namespace pdf
