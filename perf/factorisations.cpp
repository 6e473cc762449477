// The chord solver's linear solve K x = b by each candidate factorisation, on the tangent of a
// scene's loaded equilibrium (perf/factorisations.sh, docs/scaling.md "Which factorisation at
// 1200 x 240"). Built only with -DPDF_PERF_FACTORISATIONS=ON (UMFPACK, MUMPS and METIS from
// Debian's libsuitesparse-dev, libmumps-seq-dev, libmetis-dev); the solver itself uses none of
// them.
//
//   pdf_factorisations SCENE [--set key=value]... [--methods band,umfpack,mumps,ilu]
//                      [--budget-mb MB]
//
// Every method factorises the same matrix: K at the first solve's equilibrium (with the
// pre-notch). Each exact factorisation preconditions chord equally well (the iteration count
// is set by how far K0 is from the current tangent, not by who factorised it), so a chord
// iteration costs one force evaluation plus one solve with that factor. The table gives, per
// method: analysis and factorisation seconds, the memory it added (the process's peak resident
// set over it, /proc/self/status VmHWM after a reset), the solve's seconds (median of 3), and
// its relative error against a known solution. A method whose own estimate exceeds the budget
// is reported and skipped.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCore>

#include <smumps_c.h>
#include <suitesparse/umfpack.h>

#include "pdfatigue/model/config.hpp"
#include "pdfatigue/model/kernel.hpp"
#include "pdfatigue/model/model.hpp"
#include "pdfatigue/solve/band_lu.hpp"
#include "pdfatigue/solve/solver.hpp"
#include "pdfatigue/solve/tangent.hpp"
#include "solve/solver_detail.hpp"

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// A "Key:  value kB" line of /proc/self/status or /proc/meminfo, in MB.
double proc_mb(const char* file, const char* key) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key, 0) == 0) return std::stod(line.substr(std::string(key).size())) / 1024.0;
  return 0.0;
}
double status_mb(const char* key) { return proc_mb("/proc/self/status", key); }
// Resets VmHWM, the peak resident set, to the current one.
void reset_peak() { std::ofstream("/proc/self/clear_refs") << "5"; }

struct Row {
  std::string method;
  double analyse_s = 0, factor_s = 0, added_mb = 0, solve_s = 0, error = 0;
  double factor_mb = 0;  // the factor's own size, as the method reports it
  std::string note;
};

struct Problem {
  const pdf::Model* m = nullptr;
  const pdf::Stiffness* S = nullptr;
  Eigen::VectorXd x, b;
  double budget_mb = 0;
};

double rel_error(const Eigen::VectorXd& y, const Eigen::VectorXd& x) { return (y - x).norm() / x.norm(); }

template <class Solve>
double median_solve(Solve solve, Eigen::VectorXd& y) {
  std::vector<double> t;
  for (int k = 0; k < 3; ++k) {
    const auto t0 = Clock::now();
    y = solve();
    t.push_back(since(t0));
  }
  std::sort(t.begin(), t.end());
  return t[1];
}

Row run_band(const Problem& P) {
  Row r;
  r.method = "band LU (float, this code)";
  const pdf::Model& m = *P.m;
  const double est = pdf::chord_factor_bytes(m) / 1e6;
  if (est > P.budget_mb) {
    r.factor_mb = est;
    r.note = fmt::format("skipped: {:.0f} MB over the budget", est);
    return r;
  }
  const double rss0 = status_mb("VmRSS:");
  reset_peak();
  std::vector<int> order = pdf::solver_detail::band_order(m, *P.S);
  pdf::BandLU lu;
  auto t0 = Clock::now();
  lu.analyse(P.S->rows(), std::move(order));
  r.analyse_s = since(t0);
  t0 = Clock::now();
  if (!lu.factorize(P.S->rows())) r.note = fmt::format("bad pivot at row {}", lu.pivot_row());
  r.factor_s = since(t0);
  r.factor_mb = lu.bytes() / 1e6;
  Eigen::VectorXd y;
  r.solve_s = median_solve([&] { return lu.solve(P.b); }, y);
  r.error = rel_error(y, P.x);
  r.added_mb = status_mb("VmHWM:") - rss0;
  r.note = fmt::format("bands {} + {}", lu.lower(), lu.upper());
  return r;
}

Row run_umfpack(const Problem& P, int ordering, const char* name) {
  Row r;
  r.method = fmt::format("UMFPACK (double, {})", name);
  const Eigen::SparseMatrix<double>& K = P.S->matrix();
  const int n = static_cast<int>(K.rows());
  double control[UMFPACK_CONTROL], info[UMFPACK_INFO];
  umfpack_di_defaults(control);
  control[UMFPACK_ORDERING] = ordering;
  control[UMFPACK_IRSTEP] = 0;  // no iterative refinement: chord needs the preconditioner only
  const double rss0 = status_mb("VmRSS:");
  reset_peak();
  void* symbolic = nullptr;
  void* numeric = nullptr;
  auto t0 = Clock::now();
  int status = umfpack_di_symbolic(n, n, K.outerIndexPtr(), K.innerIndexPtr(), K.valuePtr(), &symbolic, control, info);
  r.analyse_s = since(t0);
  if (status != UMFPACK_OK) {
    r.note = fmt::format("symbolic failed ({})", status);
    return r;
  }
  const double unit = info[UMFPACK_SIZE_OF_UNIT];
  const double est = info[UMFPACK_PEAK_MEMORY_ESTIMATE] * unit / 1e6;
  if (est > P.budget_mb) {
    r.factor_mb = info[UMFPACK_NUMERIC_SIZE_ESTIMATE] * unit / 1e6;
    r.note = fmt::format("skipped: peak estimate {:.0f} MB over the budget, {:.3g} flops", est, info[UMFPACK_FLOPS_ESTIMATE]);
    umfpack_di_free_symbolic(&symbolic);
    return r;
  }
  t0 = Clock::now();
  status = umfpack_di_numeric(K.outerIndexPtr(), K.innerIndexPtr(), K.valuePtr(), symbolic, &numeric, control, info);
  r.factor_s = since(t0);
  umfpack_di_free_symbolic(&symbolic);
  if (status != UMFPACK_OK) {
    r.note = fmt::format("numeric failed ({})", status);
    return r;
  }
  r.factor_mb = info[UMFPACK_NUMERIC_SIZE] * unit / 1e6;
  Eigen::VectorXd y;
  r.solve_s = median_solve(
      [&] {
        Eigen::VectorXd out(n);
        umfpack_di_solve(UMFPACK_A, K.outerIndexPtr(), K.innerIndexPtr(), K.valuePtr(), out.data(), P.b.data(),
                         numeric, control, info);
        return out;
      },
      y);
  r.error = rel_error(y, P.x);
  r.added_mb = status_mb("VmHWM:") - rss0;
  r.note = fmt::format("L + U {:.3g} non-zeros, {:.3g} flops", info[UMFPACK_LNZ] + info[UMFPACK_UNZ], info[UMFPACK_FLOPS]);
  umfpack_di_free_numeric(&numeric);
  return r;
}

Row run_mumps(const Problem& P) {
  Row r;
  r.method = "MUMPS (float, METIS)";
  const auto K = P.S->rows();
  const int n = static_cast<int>(K.rows());
  std::vector<int> irn, jcn;
  std::vector<float> a;
  irn.reserve(K.nonZeros());
  jcn.reserve(K.nonZeros());
  a.reserve(K.nonZeros());
  for (int i = 0; i < n; ++i)
    for (decltype(K)::InnerIterator it(K, i); it; ++it) {
      irn.push_back(i + 1);
      jcn.push_back(static_cast<int>(it.col()) + 1);
      a.push_back(static_cast<float>(it.value()));
    }
  const double rss0 = status_mb("VmRSS:");
  reset_peak();
  SMUMPS_STRUC_C id{};
  id.comm_fortran = -987654;  // MUMPS's USE_COMM_WORLD (the sequential library has no MPI)
  id.par = 1;
  id.sym = 0;
  id.job = -1;
  smumps_c(&id);
  id.icntl[0] = id.icntl[1] = id.icntl[2] = -1;  // no output
  id.icntl[3] = 0;
  id.icntl[6] = 5;  // ICNTL(7): METIS ordering
  id.n = n;
  id.nnz = static_cast<MUMPS_INT8>(a.size());
  id.irn = irn.data();
  id.jcn = jcn.data();
  id.a = a.data();
  auto t0 = Clock::now();
  id.job = 1;
  smumps_c(&id);
  r.analyse_s = since(t0);
  const double est = id.infog[16];  // INFOG(17): estimated total MB in core
  if (id.infog[0] < 0 || est > P.budget_mb) {
    r.factor_mb = est;
    r.note = id.infog[0] < 0 ? fmt::format("analysis failed ({})", id.infog[0])
                             : fmt::format("skipped: estimate {:.0f} MB over the budget", est);
  } else {
    t0 = Clock::now();
    id.job = 2;
    smumps_c(&id);
    r.factor_s = since(t0);
    if (id.infog[0] < 0) {
      r.note = fmt::format("factorisation failed ({}, {})", id.infog[0], id.infog[1]);
    } else {
      // RINFOG(3) is the flops of the elimination; INFOG(29) the entries in the factors.
      r.factor_mb = static_cast<double>(id.infog[28]) * sizeof(float) / 1e6;
      std::vector<float> rhs(n);
      Eigen::VectorXd y;
      r.solve_s = median_solve(
          [&] {
            for (int i = 0; i < n; ++i) rhs[i] = static_cast<float>(P.b[i]);
            id.rhs = rhs.data();
            id.job = 3;
            smumps_c(&id);
            Eigen::VectorXd out(n);
            for (int i = 0; i < n; ++i) out[i] = rhs[i];
            return out;
          },
          y);
      r.error = rel_error(y, P.x);
      r.note = fmt::format("{:.3g} factor entries, {:.3g} flops", static_cast<double>(id.infog[28]), id.rinfog[2]);
    }
  }
  r.added_mb = status_mb("VmHWM:") - rss0;
  id.job = -2;
  smumps_c(&id);
  return r;
}

// A Krylov method on the assembled K: BiCGSTAB with an incomplete LU (Eigen's ILUT, fill 2,
// drop 1e-4), to the band factor's accuracy. Its "factorisation" is the ILU, its "solve" the
// iterations of one right-hand side.
Row run_ilu(const Problem& P) {
  Row r;
  r.method = "BiCGSTAB + ILUT (double)";
  Eigen::SparseMatrix<double, Eigen::RowMajor> K = P.S->rows();
  const double rss0 = status_mb("VmRSS:");
  reset_peak();
  Eigen::BiCGSTAB<Eigen::SparseMatrix<double, Eigen::RowMajor>, Eigen::IncompleteLUT<double>> solver;
  solver.preconditioner().setFillfactor(2);
  solver.preconditioner().setDroptol(1e-4);
  solver.setTolerance(1e-6);
  solver.setMaxIterations(400);
  auto t0 = Clock::now();
  solver.compute(K);
  r.factor_s = since(t0);
  Eigen::VectorXd y;
  t0 = Clock::now();
  y = solver.solve(P.b);
  r.solve_s = since(t0);
  r.error = rel_error(y, P.x);
  r.added_mb = status_mb("VmHWM:") - rss0;
  r.note = fmt::format("{} iterations, {}", solver.iterations(), solver.info() == Eigen::Success ? "converged" : "not converged");
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s SCENE [--set key=value]... [--methods band,umfpack,mumps,ilu] [--budget-mb MB]\n", argv[0]);
    return 2;
  }
  std::vector<std::string> sets;
  std::string methods = "band,umfpack,mumps,ilu";
  double budget_mb = 0.75 * proc_mb("/proc/meminfo", "MemTotal:");
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--set" && i + 1 < argc) sets.push_back(argv[++i]);
    else if (a == "--methods" && i + 1 < argc) methods = argv[++i];
    else if (a == "--budget-mb" && i + 1 < argc) budget_mb = std::stod(argv[++i]);
    else {
      std::fprintf(stderr, "%s: unknown argument '%s'\n", argv[0], a.c_str());
      return 2;
    }
  }
  pdf::Config cfg = pdf::load_scene(argv[1], sets);
  auto t0 = Clock::now();
  pdf::Model m = pdf::build_model(cfg);
  const double build_s = since(t0);
  t0 = Clock::now();
  const pdf::SolveResult first = pdf::solve_initial(m);
  const double solve_s = since(t0);
  std::vector<double> tf;
  for (int k = 0; k < 5; ++k) {
    t0 = Clock::now();
    pdf::compute_forces(m);
    tf.push_back(since(t0));
  }
  std::sort(tf.begin(), tf.end());
  const double force_s = tf[2];

  pdf::Stiffness S(m);
  t0 = Clock::now();
  if (!S.assemble(m)) {
    std::fprintf(stderr, "no plane-stress state at the first equilibrium\n");
    return 3;
  }
  const double assemble_s = since(t0);
  Problem P{&m, &S, {}, {}, budget_mb};
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  P.x.resize(S.size());
  for (int i = 0; i < S.size(); ++i) P.x[i] = U(rng);
  P.b = S.rows() * P.x;

  fmt::print("# {} points, {} unknowns, {} non-zeros; build {:.1f} s, first solve ({}) {:.1f} s, assembly {:.2f} s,"
             " force evaluation {:.4f} s (median of 5), budget {:.0f} MB\n",
             m.points(), S.size(), S.nonzeros(), build_s, pdf::method_name(first.method), solve_s, assemble_s, force_s,
             budget_mb);
  fmt::print("| method | analyse s | factorise s | factor MB | added peak MB | solve s | chord iteration s | rel. error | note |\n");
  fmt::print("|---|---|---|---|---|---|---|---|---|\n");
  std::stringstream list(methods);
  std::string k;
  while (std::getline(list, k, ',')) {
    std::vector<Row> rows;
    if (k == "band") rows.push_back(run_band(P));
    else if (k == "umfpack") {
      rows.push_back(run_umfpack(P, UMFPACK_ORDERING_METIS, "METIS"));
    } else if (k == "umfpack-amd") rows.push_back(run_umfpack(P, UMFPACK_ORDERING_AMD, "AMD"));
    else if (k == "mumps") rows.push_back(run_mumps(P));
    else if (k == "ilu") rows.push_back(run_ilu(P));
    else {
      std::fprintf(stderr, "unknown method '%s' (band, umfpack, umfpack-amd, mumps, ilu)\n", k.c_str());
      return 2;
    }
    for (const Row& r : rows) {
      const bool ran = r.solve_s > 0;
      fmt::print("| {} | {:.2f} | {:.2f} | {:.0f} | {:.0f} | {:.4f} | {} | {:.1e} | {} |\n", r.method, r.analyse_s, r.factor_s,
                 r.factor_mb, r.added_mb, r.solve_s, ran ? fmt::format("{:.4f}", force_s + r.solve_s) : "-", r.error, r.note);
      std::fflush(stdout);
    }
  }
  return 0;
}
