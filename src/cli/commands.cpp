#include "pdfatigue/cli/commands.hpp"

#include <chrono>
#include <cmath>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "pdfatigue/fatigue/calibration.hpp"
#include "pdfatigue/fatigue/fatigue.hpp"
#include "pdfatigue/fatigue/fatigue_fit.hpp"
#include "pdfatigue/fatigue/ramp.hpp"
#include "pdfatigue/fatigue/separation.hpp"
#include "pdfatigue/io/output.hpp"
#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/model/paper.hpp"
#include "pdfatigue/solve/solver.hpp"
#include "pdfatigue/version.hpp"

namespace pdf {

namespace fs = std::filesystem;

Config load_command_scene(const SceneCommand& opt) {
  Config cfg = load_scene(opt.scene, opt.overrides);
  check_memory(cfg);
  return cfg;
}

void check_carries_load(Model& m) {
  refresh_shapes(m);
  const auto& p = m.cfg.peridynamics;
  const std::string keys = fmt::format("peridynamics.horizon_factor = {:g}, peridynamics.min_shape_rcond = {:g}, "
                                       "peridynamics.min_family_fraction = {:g}",
                                       p.horizon_factor, p.min_shape_rcond, p.min_family_fraction);
  if (!grip_links(m, 0).joined) {  // joined at all (hinges do not matter here)
    std::size_t active = 0;
    for (const std::uint8_t a : m.bs.active) active += a;
    if (active == 0)
      throw InputError(fmt::format(
          "{}: no bond carries force (every family's shape tensor is singular or too small), so the sheet computes "
          "nothing; keys {}: accepted: a horizon of at least ~2 dx (the paper's 3.015)",
          m.cfg.source, keys));
    throw InputError(fmt::format(
        "{}: no force-carrying bond path joins the bottom grip to the top one ({} of {} bonds carry force): the "
        "notches (geometry.notch_length, [[geometry.notch]]) cut the sheet from a grip or in two, or the keys {} "
        "leave too few bonds active; the sheet would carry no load",
        m.cfg.source, active, m.bonds.size(), keys));
  }
  // Invariants of a model that computes the material law: every sheet point carries force, and an
  // interior point's bonds give a homogeneous deformation the law's stress within 10 %.
  const AffineCheck a = affine_check(m);
  if (a.lonely > 0) {
    const Vec2& x = m.cloud.X[a.first_lonely];
    throw InputError(fmt::format(
        "{}: {} sheet point(s) keep no force-carrying bond (the first at ({:.4g}, {:.4g}) mm) and would carry nothing; "
        "keys {}: accepted: the defaults (min_shape_rcond 1e-3, min_family_fraction 0.5) or notches that do not "
        "cut a point from the sheet",
        m.cfg.source, a.lonely, 1e3 * x.x(), 1e3 * x.y(), keys));
  }
  if (!(std::abs(a.ratio - 1.0) <= 0.1))
    throw InputError(fmt::format(
        "{}: the bonds reproduce {:.0f} % of the material law's stress under a homogeneous deformation (mean over "
        "{} interior points; 97 % at the defaults), so the sheet's stiffness would be wrong; keys {}: accepted: a "
        "horizon of at least ~2.3 dx with min_shape_rcond well below 0.5",
        m.cfg.source, 100.0 * a.ratio, a.interior, keys));
}

namespace {
nlohmann::json critical_energy_json(const CriticalEnergy& ce) {
  nlohmann::json pts = nlohmann::json::array();
  for (const auto& p : ce.studies)
    pts.push_back({{"lambda_bulk", p.lambda_bulk}, {"G_J_per_m2", p.G},
                   {"trough_energy_J_per_m3", std::isfinite(p.trough) ? nlohmann::json(p.trough) : nlohmann::json(nullptr)},
                   {"steady_periods", p.periods}, {"stopped_early", p.stopped}});
  return {{"fracture_energy_J_per_m2", ce.fracture_energy}, {"lambda_c", ce.lambda_c}, {"eps_c", ce.eps_c},
          {"extrapolated", ce.extrapolated}, {"how", ce.how}, {"studies", pts}, {"wall_s", ce.wall_s}};
}
}  // namespace

nlohmann::json fill_eps_c(Config& cfg, bool quiet) {
  const double gamma = cfg.material.fracture_energy;
  if (!(gamma > 0.0) || cfg.fatigue.eps_c > 0.0) return nullptr;
  // The study runs on the paper's pure-shear sheet at the scene's dx (150 x 30 points, notch 2/5 of
  // the length at mid-height), whatever the scene's own shape: eps_c is the material's on this grid.
  Config study = cfg;
  const double dx = cfg.dx();
  study.geometry = GeometryConfig{};
  study.geometry.nx = 150;
  study.geometry.ny = 30;
  study.geometry.length = 150 * dx;
  study.geometry.height = 30 * dx;
  study.geometry.notch_length = 60 * dx;
  study.loading.blocks.clear();
  if (!quiet)
    fmt::print(stderr, "  fatigue.eps_c from material.fracture_energy = {:g} J/m^2: crack-tip study on the 150 x 30 "
                       "pure-shear sheet of dx = {:.4g} mm at lambda_bulk {:.4f} (set fatigue.eps_c to skip it)\n", gamma,
               1e3 * dx, threshold_stretch(cfg.material.shear_modulus, study.geometry.height, gamma));
  const CriticalEnergy ce = critical_energy(study, gamma);
  if (!quiet)
    fmt::print(stderr, "  fatigue.eps_c = {:.5g} J/m^3{} ({}; {:.1f} s)\n", ce.eps_c,
               ce.extrapolated ? ", extrapolated" : "", ce.how, ce.wall_s);
  if (cfg.fatigue.enabled && !(ce.eps_c > cfg.fatigue.eps_inf))
    throw InputError(fmt::format("{}: key material.fracture_energy = {:g} J/m^2 gives eps_c = {:g} J/m^3, not above "
                                 "fatigue.eps_inf = {:g}; raise material.fracture_energy or set fatigue.eps_c",
                                 cfg.source, gamma, ce.eps_c, cfg.fatigue.eps_inf));
  cfg.fatigue.eps_c = ce.eps_c;
  return critical_energy_json(ce);
}

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// The calibration commands run constant loads (each at a load they choose), and the crack-tip
// study (`tip_study`) follows the one crack of geometry.notch_length along the crack line.
Config load_calibration_scene(const SceneCommand& opt, const char* command, bool tip_study) {
  Config cfg = load_command_scene(opt);
  if (!cfg.loading.blocks.empty())
    throw InputError(fmt::format("{}: key loading.blocks is set, but {} runs constant loads; accepted: [] "
                                 "(`--set loading.blocks=[]`)", cfg.source, command));
  if (tip_study && (!cfg.geometry.notches.empty() || !cfg.geometry.holes.empty()))
    throw InputError(fmt::format("{}: key {} is set, but {} runs the crack-tip study on the sheet with "
                                 "geometry.notch_length alone; accepted: []", cfg.source,
                                 cfg.geometry.notches.empty() ? "geometry.hole" : "geometry.notch", command));
  {  // the scene's own sheet must compute the material law, whatever sheets the command derives from it
    Model m = build_model(cfg);
    check_carries_load(m);
  }
  return cfg;
}
nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

void print_tip_progress(double load, const TipRecord& r) {
  if (r.iteration % 20 == 0)
    fmt::print(stderr, "  lambda_bulk {:.4f}: iteration {:4d}, tip stretch {:.3f}, tip at {:.2f} mm\n", load,
               r.iteration, r.tip_stretch, 1e3 * r.tip_x);
}

const paper::Table1Row* paper_row(double lam) {
  for (const auto& r : paper::kTable1)
    if (std::abs(r.lambda_bulk - lam) < 5e-3) return &r;
  return nullptr;
}

// table1.csv, the printed table and the summary rows of a Table 1 study.
struct Table1Text {
  std::string csv, table;
  nlohmann::json rows = nlohmann::json::array();
};
Table1Text table1_text(const Table1Result& t) {
  Table1Text o;
  o.csv = "lambda_bulk,lambda_tip,eps_bulk,eps_tip,eps_tip_minus_eps_inf,dadN_mm_per_cycle,"
          "lambda_tip_spread,period,transient_end,periods,iterations,"
          "paper_lambda_tip,paper_eps_bulk,paper_eps_tip,paper_eps_tip_minus_eps_inf,paper_dadN_mm_per_cycle\n";
  o.table = fmt::format("{:>8} {:>9} {:>9} {:>8} {:>8} {:>9} {:>9} {:>10} {:>10}\n", "lambda", "lam_tip", "paper",
                        "eps_tip", "paper", "d_eps", "paper", "da/dN", "paper");
  for (std::size_t k = 0; k < t.rows.size(); ++k) {
    const Table1Row& r = t.rows[k];
    const StudyResult& s = t.studies[k];
    const double de = r.eps_tip - t.eps_inf;
    const paper::Table1Row* p = paper_row(r.lambda_bulk);
    auto pv = [&](double v) { return p ? fmt::format("{:g}", v) : std::string(); };
    o.csv += fmt::format("{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.4g},{},{},{},{},{},{},{},{},{}\n", r.lambda_bulk,
                         r.lambda_tip, r.eps_bulk / 1e3, r.eps_tip / 1e3, de / 1e3, r.dadN, r.pm.spread, r.pm.period,
                         r.pm.transient_end + 1, r.pm.periods, s.records.size(), pv(p ? p->lambda_tip : 0),
                         pv(p ? p->eps_bulk : 0), pv(p ? p->eps_tip : 0), pv(p ? p->eps_tip - paper::kEpsInf / 1e3 : 0),
                         pv(p ? p->dadN * 1e-4 : 0));
    o.table += fmt::format("{:8.4f} {:9.3f} {:>9} {:8.2f} {:>8} {:9.2f} {:>9} {:10.3e} {:>10}\n", r.lambda_bulk,
                           r.lambda_tip, pv(p ? p->lambda_tip : 0), r.eps_tip / 1e3, pv(p ? p->eps_tip : 0), de / 1e3,
                           pv(p ? p->eps_tip - paper::kEpsInf / 1e3 : 0), r.dadN,
                           p ? fmt::format("{:.3e}", p->dadN * 1e-4) : "");
    nlohmann::json row = {{"lambda_bulk", r.lambda_bulk},  {"lambda_tip", r.lambda_tip},
                          {"lambda_tip_spread", r.pm.spread}, {"period", r.pm.period},
                          {"transient_end", r.pm.transient_end + 1}, {"periods", r.pm.periods},
                          {"eps_bulk_J_per_m3", r.eps_bulk}, {"eps_tip_J_per_m3", r.eps_tip},
                          {"dadN_mm_per_cycle", r.dadN}, {"iterations", s.records.size()},
                          {"study_wall_s", s.wall_s}};
    if (p) row["paper_lambda_tip"] = p->lambda_tip;
    o.rows.push_back(row);
  }
  return o;
}
}  // namespace

nlohmann::json calibrate(const SceneCommand& opt) {
  const auto t0 = Clock::now();
  const Config cfg = load_calibration_scene(opt, "calibrate", true);
  if (cfg.geometry.notch_length <= 0.0)
    throw InputError(fmt::format("{}: the crack-tip study needs a notch; geometry.notch_length = 0", cfg.source));
  prepare_output_dir(opt.out, false, cfg.source);
  std::function<void(double, const TipRecord&)> progress;
  if (!opt.quiet) progress = print_tip_progress;
  const Table1Result t = table1_study(cfg, progress);
  for (std::size_t k = 0; k < t.rows.size(); ++k) {
    const fs::path dir = opt.out / fmt::format("lambda_{:.4f}", t.rows[k].lambda_bulk);
    fs::create_directories(dir);
    write_tip_csv((dir / "tip_stretch.csv").string(), t.studies[k]);
  }
  const Table1Text text = table1_text(t);
  write_file_atomic(opt.out / "table1.csv", text.csv);
  // Fast fracture: eps_c of material.fracture_energy by the same study at lambda_c.
  Config with_c = cfg;
  with_c.fatigue.enabled = false;
  const nlohmann::json ce = fill_eps_c(with_c, opt.quiet);
  write_file_atomic(opt.out / "calibration.toml",
                    fmt::format("# Written by pdfatigue calibrate from {} (threshold load {:.4f}).\n"
                                "[fatigue]\neps_inf = {:.10g}  # J/m^3\nB = {:.10g}\n{}",
                                cfg.source, t.rows[0].lambda_bulk, t.eps_inf, t.B,
                                ce.is_null() ? "" : fmt::format("eps_c = {:.10g}  # J/m^3, material.fracture_energy = {:g} J/m^2\n",
                                                                with_c.fatigue.eps_c, cfg.material.fracture_energy)));
  nlohmann::json res;
  if (!ce.is_null()) res["eps_c_from_fracture_energy"] = ce;
  res["threshold_load"] = t.rows[0].lambda_bulk;
  res["eps_inf"] = t.eps_inf;
  res["eps_inf_paper"] = paper::kEpsInf;
  res["B"] = number(t.B);
  res["B_R2"] = number(t.B_R2);
  res["table1"] = text.rows;
  res["parallel_loads"] = t.parallel;
  res["threads_per_load"] = t.threads_per_load;
  res["wall_s"] = since(t0);
  write_summary(opt.out, cfg, res);
  if (!opt.quiet) {
    fmt::print("Table 1 (eps in kJ/m^3, da/dN in mm/cycle), ours beside the paper's:\n{}", text.table);
    fmt::print("eps_inf = {:.3f} kJ/m^3 (paper {:g}), B = {:.3f} (paper 1), R^2 = {:.4f}; wall {:.1f} s -> {}\n",
               t.eps_inf / 1e3, paper::kEpsInf / 1e3, t.B, t.B_R2, res["wall_s"].get<double>(), opt.out.string());
  }
  return res;
}

nlohmann::json calibrate_A(const SceneCommand& opt) {
  const Config cfg = load_calibration_scene(opt, "calibrate-A", false);
  if (!cfg.fatigue.enabled)
    throw InputError(fmt::format("{}: calibrate-A needs a fatigue scene (fatigue.enabled = true)", cfg.source));
  if (cfg.geometry.notch_length <= 0.0)
    throw InputError(fmt::format("{}: calibrate-A needs a notch; geometry.notch_length = 0", cfg.source));
  prepare_output_dir(opt.out, false, cfg.source);
  Model m = build_model(cfg);
  const FatigueRun run = run_fatigue(m, {opt.out});
  const RateCalibration c = calibrate_A(cfg, run);
  nlohmann::json res = fatigue_results(m, run);
  res["A_trial"] = c.A_trial;
  res["dadN_trial_mm_per_cycle"] = c.trial;
  res["dadN_target_mm_per_cycle"] = c.target;
  res["A"] = c.A;
  res["A_per_kJ_per_m3_calibrated"] = c.A * std::pow(1e3, cfg.fatigue.B);
  write_file_atomic(opt.out / "calibrated_A.toml",
                    fmt::format("# Written by pdfatigue calibrate-A from {} (Eq. 15: A_trial {:.6g} x target "
                                "{:.6g} / trial {:.6g} mm/cycle at lambda_bulk {:g}).\n[fatigue]\nA = {:.10g}\n",
                                cfg.source, c.A_trial, c.target, c.trial, cfg.loading.lambda_bulk, c.A));
  write_summary(opt.out, cfg, res);
  if (!opt.quiet)
    fmt::print("{}: trial A {:.6g} gave da/dN {:.5g} mm/cycle; experiment (Eq. 4) {:.5g} mm/cycle at "
               "lambda_bulk {:g}\ncalibrated A = {:.6g} (J/m^3)^-B per cycle = {:.6g} per (kJ/m^3)^B "
               "(paper {:g}, B = 1); wall {:.1f} s -> {}\n",
               cfg.source, c.A_trial, c.trial, c.target, cfg.loading.lambda_bulk, c.A,
               c.A * std::pow(1e3, cfg.fatigue.B), paper::kA_per_kJ_per_m3, run.wall_s, opt.out.string());
  return res;
}

namespace {
// fatigue_fit.json of a fit.
nlohmann::json fit_json(const Config& cfg, const FatigueFitResult& r, const std::string& command) {
  nlohmann::json loads = nlohmann::json::array(), history = nlohmann::json::array();
  for (const FitLoad& l : r.loads) {
    loads.push_back({{"lambda_bulk", l.lambda_bulk}, {"role", l.fit ? "fit" : "predicted"},
                     {"dadN_experiment", l.measured}, {"dadN_simulated", l.simulated},
                     {"dadN_simulated_spread", l.spread},
                     {"error", l.simulated / l.measured - 1.0}});
    if (l.simulated == 0.0) loads.back()["arrested"] = true;  // the model predicts no growth there
  }
  for (const auto& e : r.fit.history)
    history.push_back({{"B", e.B}, {"notch_shift_dx", static_cast<double>(e.shift) / r.fit.shifts}, {"misfit", e.misfit}, {"dadN_at_A_trial", e.rates}});
  nlohmann::json j;
  j["version"] = kVersion;
  j["command"] = command;
  j["A"] = r.fit.A;
  j["A_per_kJ_per_m3"] = r.fit.A * std::pow(1e3, r.fit.B);
  j["B"] = r.fit.B;
  // One standard deviation from the simulated rate's roughness (its spread over notch shifts).
  j["A_spread"] = r.fit.log_A_spread;
  j["B_spread"] = r.fit.B_spread;
  j["rate_roughness"] = r.fit.roughness;
  j["rates_averaged_over_shifts"] = r.fit.averaged;
  j["spread_note"] = "A_spread: of log A; B_spread: of B; rate_roughness (of one run) and dadN_simulated_spread: of "
                     "log da/dN, over runs with the notch tip shifted by 0, 1/3 and 2/3 dx; where "
                     "rates_averaged_over_shifts > 1 (B's spread from one run above calibration.max_B_spread), each "
                     "rate is the mean log rate over the shifts, its roughness rate_roughness / sqrt(shifts)";
  j["eps_inf"] = r.eps_inf;
  if (r.threshold) {
    // Both ways side by side: the law at the static eps_inf, and eps_inf fitted with A and B.
    const ThresholdFit& t = *r.threshold;
    nlohmann::json scan = nlohmann::json::array();
    for (const auto& e : t.scan) {
      scan.push_back({{"eps_inf", e.eps_inf}, {"A", e.A}, {"B", e.B}});
      scan.back()["misfit"] = std::isfinite(e.misfit) ? nlohmann::json(e.misfit) : nlohmann::json(nullptr);
      if (!e.failure.empty()) scan.back()["failure"] = e.failure;
    }
    const auto misfit_at = [](const PowerLawFit& f) {
      return f.history.empty() ? nlohmann::json(nullptr) : nlohmann::json(f.misfit);
    };
    j["eps_inf_fit"] = {
        {"static", {{"eps_inf", t.eps_start}, {"fitted", t.start_fitted}, {"A", t.at_start.A}, {"B", t.at_start.B},
                    {"B_spread", t.at_start.B_spread}, {"misfit", misfit_at(t.at_start)}}},
        {"fitted", {{"eps_inf", t.eps_inf}, {"eps_inf_spread", t.eps_inf_spread}, {"A", t.fit.A}, {"B", t.fit.B},
                    {"B_spread", t.fit.B_spread}, {"misfit", misfit_at(t.fit)}}},
        {"misfit_note", "sum over the fit loads of the squared log residual (A at its best for each B)"},
        {"scan", scan}};
  }
  j["grid"] = {{"nx", cfg.geometry.nx}, {"ny", cfg.geometry.ny}, {"dx_m", cfg.dx()},
               {"horizon_factor", cfg.peridynamics.horizon_factor}, {"horizon_m", cfg.delta()}};
  j["rate_window_mm"] = {1e3 * cfg.fatigue.fit_from, 1e3 * cfg.calibration.fit_extension};
  j["loads"] = loads;
  j["A_trial"] = r.a_trial;
  j["history"] = history;
  j["evaluations"] = static_cast<int>(r.fit.history.size());
  j["fatigue_runs"] = r.runs;
  j["scene"] = scene_json(cfg);
  return j;
}

// calibrated.toml: the scene with the fitted law; checked to read back to the same law.
std::string calibrated_toml(const Config& cfg, const FatigueFitResult& r, const std::string& command,
                            const fs::path& file) {
  Config fitted = cfg;
  fitted.fatigue.eps_inf = r.eps_inf;
  fitted.fatigue.A = r.fit.A;
  fitted.fatigue.B = r.fit.B;
  fitted.fatigue.enabled = true;
  fitted.fatigue.rate_spread.clear();
  for (const FitLoad& l : r.loads)
    if (l.simulated > 0.0 && std::isfinite(l.run_spread) && l.run_spread <= 10.0)  // the key's range
      fitted.fatigue.rate_spread.push_back({l.lambda_bulk, l.run_spread});
  std::string loads;
  for (const FitLoad& l : r.loads)
    loads += fmt::format("#   lambda_bulk {:g} ({}): experiment {:.4e}, model {:.4e} mm/cycle\n", l.lambda_bulk,
                         l.fit ? "fit" : "predicted", l.measured, l.simulated);
  const std::string header = fmt::format(
      "# Written by pdfatigue {} {} from {}: the scene with the fatigue law fitted to the measured\n"
      "# rates at calibration.fit_loads (A = {:.6g} (J/m^3)^-B per cycle, B = {:.6g}, eps_inf = {:.6g} J/m^3{};\n"
      "# rates over {:g} <= da <= {:g} mm on the {} x {} grid). `pdfatigue run` takes it as it is.\n{}",
      kVersion, command, cfg.source, r.fit.A, r.fit.B, r.eps_inf, r.threshold ? ", fitted with them" : "",
      1e3 * cfg.fatigue.fit_from,
      1e3 * cfg.calibration.fit_extension, cfg.geometry.nx, cfg.geometry.ny, loads);
  const std::string toml = scene_toml(fitted, header);
  const Config back = load_scene_from_string(toml, file.string());
  if (back.fatigue.A != r.fit.A || back.fatigue.B != r.fit.B || back.fatigue.eps_inf != r.eps_inf ||
      back.fatigue.rate_spread != fitted.fatigue.rate_spread)
    throw std::logic_error("calibrated.toml does not read back to the fitted law");
  return toml;
}

std::string history_csv(const Config& cfg, const FatigueFitResult& r) {
  std::string h = "evaluation,B,notch_shift_dx,misfit";
  for (const double l : cfg.calibration.fit_loads) h += fmt::format(",dadN_at_{:g}", l);
  h += "\n";
  for (std::size_t k = 0; k < r.fit.history.size(); ++k) {
    const auto& e = r.fit.history[k];
    h += fmt::format("{},{:.10g},{:.4f},{:.6e}", k, e.B, static_cast<double>(e.shift) / r.fit.shifts, e.misfit);
    for (const double x : e.rates) h += fmt::format(",{:.10g}", x);
    h += "\n";
  }
  return h;
}

// The fit and its files, for both commands.
nlohmann::json fit_command(const Config& cfg, const SceneCommand& opt, const std::string& command,
                           Clock::time_point t0, nlohmann::json extra) {
  FitProgress progress;
  if (!opt.quiet)
    progress = [&](double B, int shift, const std::vector<double>& rates, double seconds) {
      std::string text;
      for (std::size_t i = 0; i < rates.size(); ++i) text += fmt::format("  {:g}: {:.4e}", cfg.calibration.fit_loads[i], rates[i]);
      fmt::print(stderr, "  fit: B = {:.5f}{}, da/dN at A = {:.4g}:{}  ({:.1f} s)\n", B,
                 shift ? fmt::format(" (notch shift {})", shift) : "", cfg.fatigue.A, text, seconds);
    };
  ThresholdProgress threshold_progress;
  if (!opt.quiet)
    threshold_progress = [](double e) { fmt::print(stderr, "  eps_inf fit: trying eps_inf = {:.5g} J/m^3\n", e); };
  const FatigueFitResult r = fit_fatigue_law(cfg, opt.out, progress, threshold_progress);
  nlohmann::json j = fit_json(cfg, r, command);
  j.update(extra);
  j["wall_s"] = since(t0);
  write_file_atomic(opt.out / "calibrated.toml", calibrated_toml(cfg, r, command, opt.out / "calibrated.toml"));
  write_file_atomic(opt.out / "fit_history.csv", history_csv(cfg, r));
  write_file_atomic(opt.out / "fatigue_fit.json", json_text(j));
  if (!opt.quiet) {
    std::string table;
    for (const FitLoad& l : r.loads)
      table += fmt::format("  {:11.4f}  {:9}  {:12.4e}  {:12.4e}  {:+7.2f} % +- {:.2f} %\n", l.lambda_bulk,
                           l.fit ? "fit" : "predicted", l.measured, l.simulated, 1e2 * (l.simulated / l.measured - 1.0),
                           1e2 * std::expm1(l.spread));
    fmt::print("{}: fatigue law fitted at lambda_bulk [{}] on the {} x {} grid (eps_inf {}):\n"
               "  A = {:.6g} (J/m^3)^-B per cycle ({:.6g} per (kJ/m^3)^B) +- {:.1f} %, B = {:.5f} +- {:.5f} ({:.1f} %; A and B are "
               "correlated: A alone is uncertain through B, the rates at the fit loads are not); "
               "{} evaluations, {} fatigue runs{}, wall {:.1f} s\n"
               "  lambda_bulk  role       da/dN exp.   da/dN model   error (+- one spread of the model)\n{}  -> {}\n",
               cfg.source, fmt::join(cfg.calibration.fit_loads, ", "), cfg.geometry.nx, cfg.geometry.ny,
               r.threshold ? fmt::format("{:.4g} +- {:.2g} J/m^3 fitted", r.eps_inf, r.threshold->eps_inf_spread)
                           : fmt::format("{:.4g} J/m^3", r.eps_inf),
               r.fit.A, j["A_per_kJ_per_m3"].get<double>(), 1e2 * std::expm1(r.fit.log_A_spread),
               r.fit.B, r.fit.B_spread, 1e2 * r.fit.B_spread / r.fit.B, r.fit.history.size(), r.runs,
               r.fit.averaged > 1 ? fmt::format(" (rates averaged over {} notch shifts: one run's roughness gave B a "
                                                "spread above calibration.max_B_spread = {:g})",
                                                r.fit.averaged, cfg.calibration.max_B_spread)
                                  : "",
               j["wall_s"].get<double>(), table, (opt.out / "calibrated.toml").string());
    if (r.threshold) {
      const ThresholdFit& t = *r.threshold;
      const auto line = [](const char* what, double e, const PowerLawFit& f, bool ok) {
        if (!ok) return fmt::format("  {:<22} eps_inf {:9.4g} J/m^3: no fit of A and B\n", what, e);
        return fmt::format("  {:<22} eps_inf {:9.4g} J/m^3: A = {:.5g}, B = {:.5f} +- {:.5f}, misfit {:.3e}\n", what, e,
                           f.A, f.B, f.B_spread, f.misfit);
      };
      fmt::print("  both ways (misfit: sum of squared log residuals at the fit loads; {} trial eps_inf):\n{}{}", t.scan.size(),
                 line("static (the scene's)", t.eps_start, t.at_start, t.start_fitted),
                 line("fitted (calibrated.toml)", t.eps_inf, t.fit, true));
    }
  }
  return j;
}
}  // namespace

nlohmann::json calibrate_fatigue(const SceneCommand& opt) {
  const auto t0 = Clock::now();
  const Config cfg = load_calibration_scene(opt, "calibrate-fatigue", false);
  check_fit_input(cfg);
  check_threshold_start(cfg);
  prepare_output_dir(opt.out, false, cfg.source);
  return fit_command(cfg, opt, "calibrate-fatigue", t0, nlohmann::json::object());
}

nlohmann::json calibrate_all(const SceneCommand& opt) {
  const auto t0 = Clock::now();
  Config cfg = load_calibration_scene(opt, "calibrate-all", true);
  check_fit_input(cfg);
  prepare_output_dir(opt.out, false, cfg.source);
  const double lam_th = threshold_load(cfg);
  std::function<void(const TipRecord&)> progress;
  if (!opt.quiet) progress = [lam_th](const TipRecord& r) { print_tip_progress(lam_th, r); };
  const ThresholdEnergy th = threshold_energy(cfg, progress);
  cfg.fatigue.eps_inf = th.eps_inf;
  fs::create_directories(opt.out / "threshold");
  write_tip_csv((opt.out / "threshold" / "tip_stretch.csv").string(), th.study);
  if (!opt.quiet)
    fmt::print(stderr, "  threshold: lambda_bulk {:.4f}, tip stretch {:.4f}, eps_inf {:.4g} J/m^3 ({:.1f} s)\n",
               th.lambda_bulk, th.pm.mean, th.eps_inf, th.study.wall_s);
  nlohmann::json extra;
  if (const nlohmann::json ce = fill_eps_c(cfg, opt.quiet); !ce.is_null()) extra["eps_c_from_fracture_energy"] = ce;
  extra["threshold"] = {{"lambda_bulk", th.lambda_bulk}, {"lambda_tip", th.pm.mean},
                        {"lambda_tip_spread", th.pm.spread}, {"iterations", th.study.records.size()},
                        {"eps_inf", th.eps_inf}, {"wall_s", th.study.wall_s}};
  return fit_command(cfg, opt, "calibrate-all", t0, extra);
}

nlohmann::json ramp(const RampCommand& opt) {
  const auto t0 = Clock::now();
  Config cfg = load_command_scene(opt);
  if (!(opt.from >= 1.0 && opt.to > opt.from && opt.step > 0.0 && opt.step <= opt.to - opt.from))
    throw InputError(fmt::format("ramp: --from {:g} --to {:g} --step {:g}; accepted: 1 <= from < to, 0 < step <= to - from",
                                 opt.from, opt.to, opt.step));
  if (!(cfg.fatigue.eps_c > 0.0) && !(cfg.material.fracture_energy > 0.0))
    throw InputError(fmt::format("{}: ramp needs fatigue.eps_c or material.fracture_energy; both are 0 (off)", cfg.source));
  const bool fatigue = cfg.fatigue.enabled;
  cfg.fatigue.enabled = false;  // no eps_inf check: the ramp has no fatigue
  const nlohmann::json ce = fill_eps_c(cfg, opt.quiet);
  cfg.fatigue.enabled = fatigue;
  Model m = build_model(cfg);
  check_carries_load(m);
  prepare_output_dir(opt.out, false, cfg.source);
  RampOptions ro;
  ro.from = opt.from;
  ro.to = opt.to;
  ro.step = opt.step;
  ro.eps_c = cfg.fatigue.eps_c;
  std::function<void(const RampLevel&)> progress;
  if (!opt.quiet)
    progress = [](const RampLevel& l) {
      if (l.pairs_broken + l.pairs_torn > 0)
        fmt::print(stderr, "  lambda_bulk {:.4f} (H W = {:.4g} J/m^2): {} pairs at or above eps_c, {} torn, da {:.2f} mm\n",
                   l.lambda_bulk, l.G_rivlin_thomas, l.pairs_broken, l.pairs_torn, 1e3 * l.crack_extension);
    };
  const RampResult r = toughness_ramp(m, ro, progress);
  std::string csv = "lambda_bulk,G_rivlin_thomas_J_per_m2,crack_extension_mm,reaction_N_per_m,pairs_broken,pairs_torn,"
                    "pairs_fragment,solver_iterations\n";
  for (const auto& l : r.levels)
    csv += fmt::format("{:.6g},{:.8g},{:.8g},{:.8g},{},{},{},{}\n", l.lambda_bulk, l.G_rivlin_thomas,
                       1e3 * l.crack_extension, l.reaction, l.pairs_broken, l.pairs_torn, l.pairs_fragment,
                       l.solver_iterations);
  write_file_atomic(opt.out / "ramp.csv", csv);
  if (cfg.output.vtu) {
    SnapshotInfo info;
    info.field = {{"lambda_bulk", r.levels.back().lambda_bulk}};
    write_vtu(opt.out / "ramp_end.vtu", m, info);
  }
  const RampLevel& end = r.levels.back();
  const double gamma = cfg.material.fracture_energy;
  nlohmann::json res;
  res["eps_c"] = cfg.fatigue.eps_c;
  if (!ce.is_null()) res["eps_c_from_fracture_energy"] = ce;
  res["ran_away"] = r.ran_away;
  res["separated"] = r.separated;
  res["lambda_run"] = r.ran_away ? nlohmann::json(end.lambda_bulk) : nlohmann::json(nullptr);
  res["G_rivlin_thomas_run_J_per_m2"] = r.ran_away ? nlohmann::json(end.G_rivlin_thomas) : nlohmann::json(nullptr);
  res["fracture_energy_J_per_m2"] = gamma > 0.0 ? nlohmann::json(gamma) : nlohmann::json(nullptr);
  res["G_run_over_fracture_energy"] =
      r.ran_away && gamma > 0.0 ? nlohmann::json(end.G_rivlin_thomas / gamma) : nlohmann::json(nullptr);
  res["pop_ins"] = r.pop_ins;
  res["loads"] = r.levels.size();
  res["ramp_wall_s"] = r.wall_s;
  res["wall_s"] = since(t0);
  write_summary(opt.out, cfg, res);
  if (!opt.quiet) {
    if (r.ran_away)
      fmt::print("{}: ran away at lambda_bulk {:.4f} (H W = {:.4g} J/m^2{}){}, after {} pop-ins; wall {:.1f} s -> {}\n",
                 cfg.source, end.lambda_bulk, end.G_rivlin_thomas,
                 gamma > 0.0 ? fmt::format(", {:.3f} x material.fracture_energy", end.G_rivlin_thomas / gamma) : "",
                 r.separated ? ", separated" : "", r.pop_ins, res["wall_s"].get<double>(), opt.out.string());
    else
      fmt::print("{}: no runaway up to lambda_bulk {:.4f} (H W = {:.4g} J/m^2), {} pop-ins; wall {:.1f} s -> {}\n",
                 cfg.source, end.lambda_bulk, end.G_rivlin_thomas, r.pop_ins, res["wall_s"].get<double>(), opt.out.string());
  }
  return res;
}

}  // namespace pdf
