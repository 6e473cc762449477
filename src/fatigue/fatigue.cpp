#include "pdfatigue/fatigue/fatigue.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <optional>

#include <fmt/format.h>

#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/model/material.hpp"
#include "pdfatigue/io/output.hpp"
#include "pdfatigue/model/paper.hpp"
#include "pdfatigue/solve/solver.hpp"
#include "model/bytes.hpp"
#include "io/checkpoint.hpp"

namespace pdf {

namespace fs = std::filesystem;

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::uint32_t pair_of(const Bonds& B, std::uint32_t e) { return std::min(e, B.rev[e]); }

}  // namespace

FatigueState::FatigueState(const Model& m)
    : life_(m.bonds.size(), 1.0),
      phase2_flag_(m.bonds.size(), 0),
      broken_volume_(m.points(), 0.0),
      family_volume_(m.points(), 0.0),
      near_(m.points(), 0),
      over_(m.points(), 0) {
  A_ = m.cfg.fatigue.A;
  const Bonds& B = m.bonds;
  for (std::size_t i = 0; i < m.points(); ++i)
    for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e) {
      const double V = m.cloud.volume[B.nbr[e]];
      family_volume_[i] += V;
      if (!m.bs.intact[e]) {
        broken_volume_[i] += V;
        life_[e] = 0.0;
      }
    }
  for (std::uint32_t i = 0; i < m.points(); ++i) update_damage(m, i);
}

void FatigueState::mark_near(const Model& m, std::uint32_t p) {
  if (near_[p]) return;
  near_[p] = 1;
  const Bonds& B = m.bonds;
  for (std::uint32_t e = B.offset[p]; e < B.offset[p + 1]; ++e) {
    const std::uint32_t q = pair_of(B, e);
    if (phase2_flag_[q] || !m.bs.intact[q]) continue;
    phase2_flag_[q] = 1;
    phase2_.push_back(q);
  }
}

void FatigueState::update_damage(const Model& m, std::uint32_t i) {
  if (over_[i] || family_volume_[i] <= 0.0) return;
  if (broken_volume_[i] / family_volume_[i] < m.cfg.fatigue.D0) return;
  over_[i] = 1;
  mark_near(m, i);
  for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e) mark_near(m, m.bonds.nbr[e]);
}

bool FatigueState::advance(Model& m, FatigueRecord& rec) {
  const FatigueConfig& fc = m.cfg.fatigue;
  const Bonds& B = m.bonds;
  const double mu = m.mat.mu;
  // Candidates: phase-II pairs above the fatigue limit. Broken pairs leave the list here.
  cand_.clear();
  std::size_t keep = 0;
  for (std::size_t k = 0; k < phase2_.size(); ++k) {
    const std::uint32_t e = phase2_[k];
    if (!m.bs.intact[e]) continue;
    phase2_[keep++] = e;
    const std::uint32_t j = B.nbr[e], i = B.nbr[B.rev[e]];
    if (!m.is_free(i) || !m.is_free(j) || !(m.bs.active[e] || m.bs.active[B.rev[e]])) continue;
    const double l = bond_stretch(m, e);
    const double eps = bond_energy_density(mu, l);
    if (!(l > 1.0 && eps > fc.eps_inf)) continue;  // stretched bonds only: compression never fatigues
    // Eq. 14 and 18 per unit A: A only sets the unit of N (see fatigue.hpp).
    const double rate = std::pow(eps - fc.eps_inf, fc.B);
    cand_.push_back({life_[e] / rate, rate, e});
  }
  phase2_.resize(keep);
  if (cand_.empty()) return false;

  const std::size_t k = std::min<std::size_t>(fc.bonds_per_step, cand_.size());
  auto less = [](const Candidate& a, const Candidate& b) {
    return a.remaining < b.remaining || (a.remaining == b.remaining && a.bond < b.bond);
  };
  std::nth_element(cand_.begin(), cand_.begin() + (k - 1), cand_.end(), less);
  const double dN = cand_[k - 1].remaining;  // in units of 1/A cycles

  rec = FatigueRecord{};
  rec.step = ++step_;
  rec.dN = dN / fc.A;
  cycles_ += dN;
  rec.cycles = cycles_ / fc.A;
  // Break in bond order so the damage bookkeeping (and thus phase II) is order independent.
  std::vector<std::uint32_t>& broken = broken_;
  broken.clear();
  for (const Candidate& c : cand_) {
    const double left = c.remaining <= dN ? 0.0 : life_[c.bond] - c.rate * dN;
    if (left > 0.0) {
      life_[c.bond] = life_[B.rev[c.bond]] = left;
    } else {
      broken.push_back(c.bond);
    }
  }
  std::sort(broken.begin(), broken.end());
  for (const std::uint32_t e : broken) rec.mean_stretch += bond_stretch(m, e);
  for (const std::uint32_t e : broken) {
    life_[e] = life_[B.rev[e]] = 0.0;
    break_bond(m, e);
    const std::uint32_t j = B.nbr[e], i = B.nbr[B.rev[e]];
    broken_volume_[i] += m.cloud.volume[j];
    broken_volume_[j] += m.cloud.volume[i];
  }
  for (const std::uint32_t e : broken) {
    update_damage(m, B.nbr[e]);
    update_damage(m, B.nbr[B.rev[e]]);
  }
  rec.bonds_broken = static_cast<int>(broken.size());
  rec.mean_stretch /= static_cast<double>(broken.size());
  return true;
}

void FatigueState::save(std::string& out) const {
  bytes::Writer w{out};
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
  bytes::Reader r{p, end};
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
    throw std::runtime_error("its fatigue state does not match the model's size");
  for (const std::uint32_t e : phase2_)
    if (e >= nb) throw std::runtime_error("its fatigue state holds a bond index out of range");
}

std::vector<double> FatigueState::point_remaining_life(const Model& m) const {
  std::vector<double> out(m.points(), 0.0);
  for (std::size_t i = 0; i < m.points(); ++i) {
    double lo = std::numeric_limits<double>::infinity();
    for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e)
      if (m.bs.intact[e]) lo = std::min(lo, life_[e]);
    out[i] = std::isfinite(lo) ? lo : 0.0;
  }
  return out;
}

std::vector<double> FatigueState::point_bond_energy_max(const Model& m) {
  std::vector<double> out(m.points(), 0.0);
  for (std::size_t i = 0; i < m.points(); ++i) {
    if (!m.is_free(i)) continue;
    double hi = 0.0;
    for (std::uint32_t e = m.bonds.offset[i]; e < m.bonds.offset[i + 1]; ++e)
      if (m.bs.intact[e] && m.is_free(m.bonds.nbr[e]))
        hi = std::max(hi, bond_energy_density(m.mat.mu, bond_stretch(m, e)));
    out[i] = hi;
  }
  return out;
}

double fit_rate_mm_per_cycle(const std::vector<FatigueRecord>& r, double from) {
  double n = 0, sx = 0, sy = 0;
  for (const auto& x : r)
    if (x.da >= from) {
      n += 1;
      sx += x.cycles;
      sy += 1e3 * x.da;
    }
  if (n < 3) return NAN;
  const double mx = sx / n, my = sy / n;
  double sxx = 0, sxy = 0;
  for (const auto& x : r)
    if (x.da >= from) {
      sxx += (x.cycles - mx) * (x.cycles - mx);
      sxy += (x.cycles - mx) * (1e3 * x.da - my);
    }
  return sxx > 0 ? sxy / sxx : NAN;
}

double cycles_at(const std::vector<FatigueRecord>& r, double x) {
  for (const auto& rec : r)
    if (rec.da >= x) return rec.cycles;
  return NAN;
}

double experimental_rate(const Config& c, double lam) {
  const double W = 0.5 * c.material.shear_modulus * (lam * lam + 1.0 / (lam * lam) - 2.0);  // Eq. 2
  const double G = c.geometry.height * W;                                                  // Eq. 3
  return std::max(0.0, c.calibration.rate_slope * (G - c.calibration.fatigue_threshold));  // Eq. 4
}

namespace {
// What a checkpoint's "run" section carries besides the records and the PVD entries.
struct RunHeader {
  double tip0 = 0.0, wall_offset = 0.0, kernel_s = 0.0;
  std::uint64_t bond_steps = 0;
  std::int32_t initial_solver_iterations = 0;
};

// The scene a checkpoint belongs to: everything but the stopping keys and [output].
std::string scene_identity(const Config& c) {
  nlohmann::json j = scene_json(c);
  j.erase("output");
  j["fatigue"].erase("target_crack_extension");
  j["fatigue"].erase("max_cycles");
  j["fatigue"].erase("max_steps");
  return j.dump();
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
void load_run(const char*& p, const char* end, FatigueRun& run, RunHeader& h, PvdSeries& pvd) {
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
  std::vector<std::pair<double, std::string>> entries(n_entries);
  for (auto& [time, name] : entries) {
    time = r.pod<double>();
    name = r.str();
  }
  pvd.restore(std::move(entries));
}

// A fatigue run's checkpoint (checkpoint.hpp), one section per owner: the scene it belongs to,
// the model state (model.hpp), the run's records, the fatigue state, the solver state (chord's
// factor, rebuilt on load: after the model state, whose intact bonds it needs).
std::vector<CheckpointSection> run_sections(Model& m, FatigueState& st, FatigueRun& run, RunHeader& h, PvdSeries& pvd,
                                            SolverState& solver) {
  return {
      {"scene",
       [&m](std::string& s) {
         bytes::Writer w{s};
         w.str(scene_identity(m.cfg));
         w.pod<std::uint64_t>(m.points());
         w.pod<std::uint64_t>(m.bonds.size());
       },
       [&m](const char*& p, const char* end) {
         bytes::Reader r{p, end};
         if (r.str() != scene_identity(m.cfg))
           throw std::runtime_error("it was written for a different scene (only fatigue.target_crack_extension, "
                                    "max_cycles, max_steps and [output] may change on resume)");
         if (r.pod<std::uint64_t>() != m.points() || r.pod<std::uint64_t>() != m.bonds.size())
           throw std::runtime_error("it does not match the model's size");
       }},
      {"model", [&m](std::string& s) { save_model_state(m, s); },
       [&m](const char*& p, const char* end) { load_model_state(m, p, end); }},
      {"run", [&](std::string& s) { save_run(s, run, h, pvd); },
       [&](const char*& p, const char* end) { load_run(p, end, run, h, pvd); }},
      {"fatigue", [&st](std::string& s) { st.save(s); }, [&st](const char*& p, const char* end) { st.load(p, end); }},
      {"solver", [&solver](std::string& s) { solver.save(s); },
       [&solver, &m](const char*& p, const char* end) { solver.load(p, end, m); }},
  };
}

std::string csv_header() {
  return "step,cycles,dN,da_mm,bonds_broken,mean_stretch,solver_iterations,restarts,residual,wall_s,"
         "continuation_cuts\n";
}
std::string csv_row(const FatigueRecord& r) {
  return fmt::format("{},{:.10g},{:.10g},{:.10g},{},{:.8g},{},{},{:.4e},{:.4f},{}\n", r.step, r.cycles, r.dN,
                     1e3 * r.da, r.bonds_broken, r.mean_stretch, r.solver_iterations, r.restarts, r.residual,
                     r.wall_s, r.continuation_cuts);
}
}  // namespace

FatigueRun run_fatigue(Model& m, const FatigueOutput& out) {
  const auto t0 = Clock::now();
  const FatigueConfig& fc = m.cfg.fatigue;
  const double lambda = m.cfg.loading.lambda_bulk;
  FatigueRun run;
  const bool files = !out.dir.empty();
  const bool vtu = files && m.cfg.output.vtu;
  const fs::path ckpt = out.dir / "checkpoint.bin";
  PvdSeries pvd(out.dir / "damage.pvd");
  FatigueState st(m);
  SolverState solver;  // the re-solves' solver, kept from step to step (chord's factor)
  RunHeader h;
  std::string csv = csv_header();

  auto snapshot = [&](const FatigueRecord& r) {
    if (!vtu) return;
    SnapshotInfo info;
    info.time = r.cycles;
    info.field = {{"cycles", r.cycles}, {"crack_extension_mm", 1e3 * r.da}, {"lambda_bulk", lambda}, {"step", r.step}};
    info.point_scalars["remaining_life"] = st.point_remaining_life(m);
    info.point_scalars["bond_energy_max"] = FatigueState::point_bond_energy_max(m);
    const std::string name = fmt::format("damage_{:05d}.vtu", r.step);
    write_vtu(out.dir / name, m, info);
    pvd.add(r.cycles, name);
  };
  auto checkpoint = [&] {
    // The checkpoint carries chord's factor (its origin), so the resumed run goes on with the
    // same one; writing a checkpoint leaves the solver's state alone.
    if (!files) return;
    h.kernel_s = run.kernel_s;
    h.bond_steps = run.bond_steps;
    h.initial_solver_iterations = run.initial_solver_iterations;
    write_checkpoint(ckpt, run_sections(m, st, run, h, pvd, solver));
    run.checkpoint_solver = solver.carried();
  };
  auto record = [&](FatigueRecord r) {
    r.wall_s = h.wall_offset + since(t0);
    run.records.push_back(r);
    csv += csv_row(r);
    if (files) write_file_atomic(out.dir / "crack_growth.csv", csv);
  };

  run.solver_method = method_name(resolve_method(m, solver, m.cfg.solver));
  if (out.resume) {
    read_checkpoint(ckpt, run_sections(m, st, run, h, pvd, solver));
    run.kernel_s = h.kernel_s;
    run.bond_steps = h.bond_steps;
    run.initial_solver_iterations = h.initial_solver_iterations;
    h.wall_offset = run.records.back().wall_s;
    for (const auto& r : run.records) csv += csv_row(r);
    if (files) write_file_atomic(out.dir / "crack_growth.csv", csv);
    if (vtu) pvd.write();  // drops snapshots written after the checkpoint; they are redone
  } else {
    FatigueRecord r0;
    const SolveResult s = solve_initial(m, solver, &r0.restarts);
    r0.solver_iterations = run.initial_solver_iterations = s.iterations;
    r0.residual = s.residual;
    run.kernel_s += s.kernel_s;
    run.bond_steps += s.bond_steps;
    h.tip0 = crack_tip_x(m);
    record(r0);
    snapshot(r0);
  }
  std::vector<Vec2> u_eq = m.u;
  int last_snapshot = run.records.back().step;

  auto finished = [&](const FatigueRecord& r) {
    if (r.da >= fc.target_crack_extension) return "target_crack_extension";
    if (r.cycles > fc.max_cycles) return "max_cycles";
    return "";
  };
  run.stop_reason = finished(run.records.back());
  for (int step = run.records.back().step + 1; run.stop_reason.empty(); ++step) {
    if (step > fc.max_steps) {
      checkpoint();  // so `--resume --set fatigue.max_steps=...` loses nothing
      throw SolverError(fmt::format("fatigue: the crack grew only {:.3g} mm in fatigue.max_steps = {} steps "
                                    "(target {:.3g} mm)", 1e3 * run.records.back().da, fc.max_steps,
                                    1e3 * fc.target_crack_extension));
    }
    FatigueRecord r;
    if (!st.advance(m, r)) {
      run.stop_reason = "arrested";
      break;
    }
    SolveResult s;
    try {
      if (step == out.fail_resolve_at_step) throw SolverError("re-solve skipped (test hook fail_resolve_at_step)");
      s = solve_with_recovery(m, solver, u_eq, lambda, 0, r.restarts);
    } catch (const SolverError& e) {
      if (m.cfg.solver.continuation_steps <= 0) throw;
      // Fade this step's bonds out from the last equilibrium instead (solver.hpp).
      int more = 0;
      try {
        s = solve_by_continuation(m, solver, u_eq, lambda, st.last_broken(), more);
      } catch (const SolverError& c) {
        throw SolverError(fmt::format("fatigue step {}: {}; then: {}", step, e.what(), c.what()));
      }
      r.restarts += more;
      r.continuation_cuts = s.cuts;
    }
    u_eq = m.u;
    r.solver_iterations = s.iterations;
    r.residual = s.residual;
    r.da = crack_tip_x(m) - h.tip0;
    run.kernel_s += s.kernel_s;
    run.bond_steps += s.bond_steps;
    record(r);
    run.stop_reason = finished(r);
    if (step % m.cfg.output.every == 0 || !run.stop_reason.empty()) {
      snapshot(run.records.back());
      last_snapshot = step;
    }
    const int ce = m.cfg.output.checkpoint_every;
    if (ce > 0 && step % ce == 0 && run.stop_reason.empty()) checkpoint();
    if (out.after_step) out.after_step(run.records.back());
  }
  if (last_snapshot != run.records.back().step) snapshot(run.records.back());
  checkpoint();
  run.wall_s = h.wall_offset + since(t0);
  return run;
}

nlohmann::json fatigue_results(const Model& m, const FatigueRun& run) {
  const FatigueConfig& fc = m.cfg.fatigue;
  const auto& r = run.records;
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  nlohmann::json res;
  nlohmann::json at = nlohmann::json::object(), paper = nlohmann::json::object(), rel = nlohmann::json::object();
  for (int k = 0; k < 3; ++k) {
    const std::string key = fmt::format("{:g}", paper::kMilestonesMm[k]);
    const double n = cycles_at(r, 1e-3 * paper::kMilestonesMm[k]);
    at[key] = num(n);
    paper[key] = paper::kCyclesAtMilestone[k];
    rel[key] = num(n / paper::kCyclesAtMilestone[k] - 1.0);
  }
  res["cycles_at_da_mm"] = at;
  res["paper_cycles_at_da_mm"] = paper;
  res["relative_difference_to_paper"] = rel;
  res["dadN_mm_per_cycle"] = num(fit_rate_mm_per_cycle(r, fc.fit_from));
  res["dadN_fit_from_mm"] = 1e3 * fc.fit_from;
  res["dadN_experiment_mm_per_cycle"] = experimental_rate(m.cfg, m.cfg.loading.lambda_bulk);
  res["final_cycles"] = r.back().cycles;
  res["final_crack_extension_mm"] = 1e3 * r.back().da;
  res["stop_reason"] = run.stop_reason;
  res["solver_method"] = run.solver_method;
  res["steps"] = static_cast<int>(r.size()) - 1;
  int broken = 0, iters = 0, restarts = 0, continued = 0;
  double stretch = 0.0;
  int nst = 0;
  for (const auto& x : r) {
    broken += x.bonds_broken;
    iters += x.solver_iterations;
    restarts += x.restarts;
    continued += x.continuation_cuts > 0;
    if (x.step > 0 && x.da >= fc.fit_from) {  // bond-weighted, over the fitted (steady) part
      stretch += x.mean_stretch * x.bonds_broken;
      nst += x.bonds_broken;
    }
  }
  res["bond_pairs_broken"] = broken;
  res["solver_iterations_total"] = iters;
  res["initial_solver_iterations"] = run.initial_solver_iterations;
  res["solver_restarts"] = restarts;
  res["steps_solved_by_continuation"] = continued;
  res["mean_stretch_of_broken_bonds"] = num(nst ? stretch / nst : NAN);
  res["A_per_kJ_per_m3"] = fc.A * std::pow(1e3, fc.B);
  res["paper_A_per_kJ_per_m3"] = paper::kA_per_kJ_per_m3;
  res["points"] = m.points();
  res["bonds"] = m.bonds.size();
  res["wall_s"] = run.wall_s;
  res["kernel_s"] = run.kernel_s;
  res["ns_per_bond_step"] = run.bond_steps ? 1e9 * run.kernel_s / static_cast<double>(run.bond_steps) : 0.0;
  return res;
}

RateCalibration calibrate_A(const Config& cfg, const FatigueRun& run) {
  RateCalibration c;
  c.A_trial = cfg.fatigue.A;
  c.trial = fit_rate_mm_per_cycle(run.records, cfg.fatigue.fit_from);
  c.target = experimental_rate(cfg, cfg.loading.lambda_bulk);
  if (!(c.trial > 0.0))
    throw SolverError(fmt::format("{}: the trial run gave no steady crack growth to fit (stop: {}, da = {:.3g} mm); "
                                  "raise fatigue.target_crack_extension or lower fatigue.fit_from",
                                  cfg.source, run.stop_reason, 1e3 * run.records.back().da));
  if (!(c.target > 0.0))
    throw InputError(fmt::format("{}: at loading.lambda_bulk = {:g} the energy release rate is below "
                                 "calibration.fatigue_threshold: the experiment predicts no growth to calibrate against",
                                 cfg.source, cfg.loading.lambda_bulk));
  c.A = c.A_trial * c.target / c.trial;  // Eq. 15
  return c;
}

}  // namespace pdf
