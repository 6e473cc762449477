#include "pdfatigue/fatigue/calibration.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <numeric>

#include <fmt/format.h>

#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/model/material.hpp"
#include "pdfatigue/io/output.hpp"
#include "pdfatigue/model/paper.hpp"
#include "pdfatigue/fatigue/side_by_side.hpp"
#include "pdfatigue/solve/solver.hpp"
#include "pdfatigue/version.hpp"

namespace pdf {

namespace fs = std::filesystem;

namespace {
using Clock = std::chrono::steady_clock;
// At most this many bonds torn in one iteration of the crack-tip study (as kMaxTornPerStep in
// the fatigue loop).
constexpr int kMaxTornPerIteration = 64;
}  // namespace

namespace {
// The pairs the study may break (one direction each, with its stretch): between sheet points,
// at least one direction carrying force.
void breakable_pairs(const Model& m, std::vector<std::pair<double, std::uint32_t>>& cand) {
  const Bonds& B = m.bonds;
  cand.clear();
  for (std::size_t i = 0; i < m.points(); ++i) {
    if (!m.is_free(i)) continue;
    for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e) {
      const std::uint32_t j = B.nbr[e];
      if (j < i || !m.is_free(j) || !(m.bs.active[e] || m.bs.active[B.rev[e]])) continue;
      cand.emplace_back(bond_stretch(m, e), e);
    }
  }
}

// The re-solve after an iteration's breaks, from u_eq. With `tear`, a bond that no equilibrium
// keeps in a plane-stress state (a ligament at the tip turned inside out) tears, as in the
// fatigue loop (fatigue.break_inverted), and the iteration is solved again; a failure that names
// no bond tears the most stretched pair left (the study's own next break); up to
// kMaxTornPerIteration. Otherwise, or past that, the SolverError propagates (u back at u_eq).
SolveResult resolve(Model& m, SolverState& solver, const std::vector<Vec2>& u_eq, double lambda, bool tear,
                    TipRecord& rec, std::vector<std::pair<double, std::uint32_t>>& cand) {
  for (;;) {
    try {
      return solve_with_recovery(m, solver, u_eq, lambda, 0, rec.retries);
    } catch (const SolverError& e) {
      m.u = u_eq;
      if (!tear || rec.bonds_torn >= kMaxTornPerIteration) throw;
      std::uint32_t b = e.bond;
      if (b == SolverError::kNoBond) {
        breakable_pairs(m, cand);
        double top = -INFINITY;
        for (const auto& [l, f] : cand)
          if (l > top) top = l, b = f;
      }
      if (b == SolverError::kNoBond || !break_bond(m, b)) throw;
      ++rec.bonds_torn;
    }
  }
}
}  // namespace

StudyResult tip_stretch_study(Model& m, const CalibrationConfig& opt,
                              const std::function<void(const TipRecord&)>& progress, bool keep_partial) {
  const auto t0 = Clock::now();
  StudyResult out;
  const double lambda = m.cfg.loading.lambda_bulk;
  SolverState solver(m.cfg.solver);  // kept from one re-solve to the next (chord's factor)
  SolveResult s0;
  try {
    s0 = solve_initial(m, solver);
  } catch (const SolverError& e) {
    if (!keep_partial) throw;
    out.stopped = fmt::format("the first equilibrium at lambda_bulk {:g}: no equilibrium", lambda);
    out.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
    return out;
  }
  out.initial_solver_iterations = s0.iterations;
  out.bond_steps += s0.bond_steps;
  out.kernel_s += s0.kernel_s;
  std::vector<Vec2> u_eq = m.u;
  const double tip0 = crack_tip_x(m);
  // A study that keeps its partial records (the toughness studies of critical_energy) does not
  // tear: it ends where it finds no equilibrium, and eps_c comes from the loads it reaches
  // (extrapolated in G), as documented for Gamma = 71 J/m^2 on the paper's grid.
  const bool tear = !keep_partial && m.cfg.fatigue.break_inverted;
  std::vector<std::pair<double, std::uint32_t>> cand;
  cand.reserve(m.bonds.size() / 2);
  for (int it = 1; it <= opt.max_iterations; ++it) {
    breakable_pairs(m, cand);
    const std::size_t n = std::min<std::size_t>(opt.bonds_per_iteration, cand.size());
    if (n == 0) throw SolverError("crack-tip study: no active bond left to break");
    std::partial_sort(cand.begin(), cand.begin() + n, cand.end(), [](const auto& a, const auto& b) {
      return a.first > b.first || (a.first == b.first && a.second < b.second);
    });
    TipRecord rec;
    rec.iteration = it;
    for (std::size_t k = 0; k < n; ++k) {
      rec.tip_stretch += cand[k].first / n;
      rec.max_stretch = std::max(rec.max_stretch, cand[k].first);
      break_bond(m, cand[k].second);
    }
    rec.bonds_broken = static_cast<int>(n);
    rec.tip_x = crack_tip_x(m);
    SolveResult s;
    try {
      s = resolve(m, solver, u_eq, lambda, tear, rec, cand);
    } catch (const SolverError& e) {
      if (!keep_partial) throw;
      out.stopped = fmt::format("iteration {}, tip at {:.2f} mm: {}", it, 1e3 * rec.tip_x, e.what());
      break;
    }
    if (rec.bonds_torn > 0) rec.tip_x = crack_tip_x(m);
    rec.solver_iterations = s.iterations;
    out.bond_steps += s.bond_steps;
    out.kernel_s += s.kernel_s;
    u_eq = m.u;
    out.records.push_back(rec);
    if (progress) progress(rec);
    if (rec.tip_x - tip0 >= opt.target_advance) {
      out.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
      return out;
    }
  }
  const std::string why = fmt::format(
      "crack-tip study at lambda_bulk {:g}: the tip advanced only {:.3g} mm in "
      "calibration.max_iterations = {} iterations (target {:.3g} mm)", lambda,
      1e3 * (crack_tip_x(m) - tip0), opt.max_iterations, 1e3 * opt.target_advance);
  if (!keep_partial) throw SolverError(why);
  if (out.stopped.empty()) out.stopped = why;
  out.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return out;
}

int lattice_period(const std::vector<TipRecord>& r, double dx) {
  if (r.size() < 4) return 1;
  const std::size_t a = r.size() / 2, b = r.size() - 1;
  const double adv = (r[b].tip_x - r[a].tip_x) / dx;
  if (adv <= 0.0) return 1;
  return std::max(1, static_cast<int>(std::lround(static_cast<double>(b - a) / adv)));
}

PeriodicMean periodic_mean(const std::vector<double>& x, int period) {
  PeriodicMean pm;
  const int n = static_cast<int>(x.size());
  const int p = std::clamp(period, 1, std::max(1, n));
  pm.period = p;
  if (n == 0) return pm;
  std::vector<double> pre(n + 1, 0.0);
  for (int i = 0; i < n; ++i) pre[i + 1] = pre[i] + x[i];
  auto win = [&](int j, int len) { return (pre[j + len] - pre[j]) / len; };
  auto blocks = [&](int from, std::vector<double>& means) {
    means.clear();
    const int count = (n - from) / p;
    const int start = n - count * p;  // align whole periods to the end of the series
    for (int k = 0; k < count; ++k) means.push_back(win(start + k * p, p));
  };
  auto stats = [](const std::vector<double>& v, double& mean, double& sd) {
    mean = std::accumulate(v.begin(), v.end(), 0.0) / std::max<std::size_t>(1, v.size());
    double s2 = 0;
    for (double y : v) s2 += (y - mean) * (y - mean);
    sd = v.size() > 1 ? std::sqrt(s2 / (v.size() - 1)) : 0.0;
  };
  std::vector<double> means;
  blocks(n / 2, means);
  if (means.empty()) {
    pm.mean = win(0, n);
    pm.transient_end = 0;
    pm.periods = 0;
    return pm;
  }
  double ref, sd;
  stats(means, ref, sd);
  const double band = std::max(3.0 * sd, 0.02 * std::abs(ref));
  int k = n - p;
  for (int j = 0; j <= n - p; ++j)
    if (std::abs(win(j, p) - ref) <= band) {
      k = j;
      break;
    }
  pm.transient_end = k;
  blocks(pm.transient_end, means);
  stats(means, pm.mean, pm.spread);
  pm.periods = static_cast<int>(means.size());
  return pm;
}

double threshold_stretch(double mu, double height, double g_threshold) {
  // mu/2 (l^2 + l^-2 - 2) H = G is increasing in l > 1: bisection.
  double lo = 1.0, hi = 10.0;
  for (int i = 0; i < 200; ++i) {
    const double l = 0.5 * (lo + hi);
    const double G = 0.5 * mu * (l * l + 1.0 / (l * l) - 2.0) * height;
    (G < g_threshold ? lo : hi) = l;
  }
  return 0.5 * (lo + hi);
}

double threshold_load(const Config& c) {
  const auto& cal = c.calibration;
  return cal.threshold_load > 0.0 ? cal.threshold_load
                                  : threshold_stretch(c.material.shear_modulus, c.geometry.height, cal.fatigue_threshold);
}

StudyResult tip_stretch_at(const Config& cfg, double lambda_bulk, const std::function<void(const TipRecord&)>& progress,
                           bool keep_partial) {
  Config c = cfg;
  c.loading.lambda_bulk = lambda_bulk;
  Model m = build_model(c);
  return tip_stretch_study(m, c.calibration, progress, keep_partial);
}

double tip_energy(const Config& c, const StudyResult& s, PeriodicMean* pm) {
  std::vector<double> series;
  for (const auto& r : s.records) series.push_back(r.tip_stretch);
  const PeriodicMean p = periodic_mean(series, lattice_period(s.records, c.dx()));
  if (pm) *pm = p;
  return bond_energy_density(c.material.shear_modulus, p.mean);
}

double trough_energy(const Config& c, const StudyResult& s, int* periods) {
  PeriodicMean pm;
  tip_energy(c, s, &pm);
  if (periods) *periods = pm.periods;
  double low = INFINITY;
  for (std::size_t k = static_cast<std::size_t>(pm.transient_end); k < s.records.size(); ++k)
    low = std::min(low, s.records[k].max_stretch);
  return std::isfinite(low) ? bond_energy_density(c.material.shear_modulus, low) : NAN;
}

namespace {
constexpr int kMinPeriods = 3;

CriticalEnergy::Point critical_point(const Config& cfg, double lam,
                                     const std::function<void(double, const TipRecord&)>& progress) {
  const double mu = cfg.material.shear_modulus, H = cfg.geometry.height;
  const StudyResult s = tip_stretch_at(cfg, lam, [&](const TipRecord& r) { if (progress) progress(lam, r); }, true);
  CriticalEnergy::Point p{lam, 0.5 * mu * (lam * lam + 1.0 / (lam * lam) - 2.0) * H, NAN, 0, s.stopped};
  p.trough = trough_energy(cfg, s, &p.periods);
  // The solver's detail stays out of the one-line account: what stopped it and where.
  if (const auto k = p.stopped.find(" mm: "); k != std::string::npos) p.stopped.replace(k, std::string::npos, " mm: no equilibrium");
  return p;
}
}  // namespace

CriticalEnergy critical_energy_extrapolated(const Config& cfg, double gamma,
                                            const std::function<void(double, const TipRecord&)>& progress) {
  const auto t0 = Clock::now();
  const double mu = cfg.material.shear_modulus, H = cfg.geometry.height;
  CriticalEnergy ce;
  ce.fracture_energy = gamma;
  ce.lambda_c = threshold_stretch(mu, H, gamma);
  ce.extrapolated = true;
  const std::vector<double> frac = {0.75, 0.5, 0.3};
  ce.studies.resize(frac.size());
  run_side_by_side(static_cast<int>(frac.size()), [&](int k) {
    ce.studies[k] = critical_point(cfg, threshold_stretch(mu, H, frac[k] * gamma), progress);
  });
  std::vector<const CriticalEnergy::Point*> use;
  for (const auto& p : ce.studies)
    if (p.periods >= kMinPeriods && use.size() < 2) use.push_back(&p);
  if (use.size() < 2)
    throw InputError(fmt::format(
        "{}: key material.fracture_energy = {:g} J/m^2 is beyond what the crack-tip study reaches on this grid "
        "(fewer than 3 steady lattice periods at Gamma and at two of 0.75, 0.5, 0.3 Gamma, lambda_bulk {:.3f} to "
        "{:.3f}); accepted: a lower toughness, or set fatigue.eps_c directly", cfg.source, gamma,
        ce.studies.back().lambda_bulk, ce.studies.front().lambda_bulk));
  const auto& a = *use[0];
  const auto& b = *use[1];
  ce.eps_c = a.trough + (gamma - a.G) * (a.trough - b.trough) / (a.G - b.G);
  ce.how = fmt::format("extrapolated linearly in G from the crack-tip studies at G = {:.4g} and {:.4g} J/m^2 "
                       "(lambda_bulk {:.4f}, {:.4f})", a.G, b.G, a.lambda_bulk, b.lambda_bulk);
  ce.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return ce;
}

CriticalEnergy critical_energy(const Config& cfg, double gamma,
                               const std::function<void(double, const TipRecord&)>& progress) {
  const auto t0 = Clock::now();
  const double mu = cfg.material.shear_modulus, H = cfg.geometry.height;
  if (0.5 * mu * (100.0 + 0.01 - 2.0) * H < gamma)
    throw InputError(fmt::format("{}: key material.fracture_energy = {:g} J/m^2 needs lambda_bulk > 10 on the "
                                 "calibration sheet (H W(10) = {:.4g} J/m^2); accepted: (fatigue threshold, {:.4g}]",
                                 cfg.source, gamma, 0.5 * mu * 98.01 * H, 0.5 * mu * 98.01 * H));
  const double lam_c = threshold_stretch(mu, H, gamma);
  const CriticalEnergy::Point direct = critical_point(cfg, lam_c, progress);
  CriticalEnergy ce;
  if (direct.periods >= kMinPeriods) {
    ce.fracture_energy = gamma;
    ce.lambda_c = lam_c;
    ce.eps_c = direct.trough;
    ce.studies = {direct};
    ce.how = fmt::format("crack-tip study at lambda_bulk {:.4f} (H W = {:g} J/m^2), trough of {} lattice periods{}",
                         lam_c, gamma, direct.periods, direct.stopped.empty() ? "" : "; it stopped early: " + direct.stopped);
  } else {
    ce = critical_energy_extrapolated(cfg, gamma, progress);
    ce.how += fmt::format(": the study at lambda_c = {:.4f} held {} steady periods ({})", lam_c, direct.periods,
                          direct.stopped.empty() ? "too short" : direct.stopped);
    ce.studies.insert(ce.studies.begin(), direct);
  }
  ce.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return ce;
}

void write_tip_csv(const std::string& file, const StudyResult& s) {
  std::string t = "iteration,tip_stretch,max_stretch,tip_x_mm,bonds_broken,solver_iterations,retries,bonds_torn\n";
  for (const auto& r : s.records)
    t += fmt::format("{},{:.10g},{:.10g},{:.10g},{},{},{},{}\n", r.iteration, r.tip_stretch, r.max_stretch,
                     1e3 * r.tip_x, r.bonds_broken, r.solver_iterations, r.retries, r.bonds_torn);
  write_file_atomic(file, t);
}

namespace {
// B and R^2 of the least-squares line log y = log c + B log x.
std::pair<double, double> log_log_fit(const std::vector<double>& lx, const std::vector<double>& ly) {
  if (lx.size() < 2) return {NAN, NAN};
  const double n = static_cast<double>(lx.size());
  const double mx = std::accumulate(lx.begin(), lx.end(), 0.0) / n, my = std::accumulate(ly.begin(), ly.end(), 0.0) / n;
  double sxx = 0, sxy = 0, syy = 0;
  for (std::size_t i = 0; i < lx.size(); ++i) {
    sxx += (lx[i] - mx) * (lx[i] - mx);
    sxy += (lx[i] - mx) * (ly[i] - my);
    syy += (ly[i] - my) * (ly[i] - my);
  }
  return {sxy / sxx, syy > 0 ? sxy * sxy / (sxx * syy) : 1.0};
}
}  // namespace

Table1Result table1_study(const Config& cfg, const std::function<void(double, const TipRecord&)>& progress) {
  const auto& cal = cfg.calibration;
  const double mu = cfg.material.shear_modulus, H = cfg.geometry.height;
  std::vector<double> loads = {threshold_load(cfg)};
  loads.insert(loads.end(), cal.loads.begin(), cal.loads.end());
  const int nl = static_cast<int>(loads.size());
  // Loads are independent: run them side by side, one thread each where there are enough (a
  // study's solves are short and serial phases - bond selection, density, shape refresh - do
  // not scale). Each study is deterministic for any thread count.
  Table1Result t;
  t.studies.resize(nl);
  const SideBySide placed = run_side_by_side(nl, [&](int k) {
    try {
      t.studies[k] = tip_stretch_at(cfg, loads[k], [&](const TipRecord& r) {
        if (progress) progress(loads[k], r);
      });
    } catch (const std::exception& e) {
      throw SolverError(fmt::format("lambda_bulk {:.4f}: {}", loads[k], e.what()));
    }
  });
  t.parallel = placed.parallel;
  t.threads_per_load = placed.threads_per_job;
  std::vector<double> lx, ly;
  for (int k = 0; k < nl; ++k) {
    Table1Row row;
    row.lambda_bulk = loads[k];
    row.eps_tip = tip_energy(cfg, t.studies[k], &row.pm);
    row.lambda_tip = row.pm.mean;
    const double lam = loads[k];
    row.eps_bulk = 0.5 * mu * (lam * lam + 1.0 / (lam * lam) - 2.0);  // Eq. 2
    const double dG = H * row.eps_bulk - cal.fatigue_threshold;        // Eq. 3
    row.dadN = dG > 1e-9 * cal.fatigue_threshold ? cal.rate_slope * dG : 0.0;  // Eq. 4
    if (k == 0) t.eps_inf = row.eps_tip;
    const double de = row.eps_tip - t.eps_inf;
    if (k > 0 && de > 0 && row.dadN > 0) {
      lx.push_back(std::log(de));
      ly.push_back(std::log(row.dadN));
    }
    t.rows.push_back(row);
  }
  std::tie(t.B, t.B_R2) = log_log_fit(lx, ly);
  return t;
}

}  // namespace pdf
