// The intact pure-shear sheet against the material law; thread independence; both solvers;
// VTU output read back by VTK.
#include <doctest/doctest.h>

#include "small_sheet.hpp"
#include "temp_dir.hpp"

#include <filesystem>

#include <omp.h>
#include <vtkDataArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkCellType.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridReader.h>

#include "pdfatigue/model/kernel.hpp"
#include "pdfatigue/model/model.hpp"
#include "pdfatigue/cli/run.hpp"
#include "pdfatigue/solve/solver.hpp"
#include "pdfatigue/io/output.hpp"
#include <vtkFieldData.h>

namespace fs = std::filesystem;

TEST_CASE("intact sheet: centre F = diag(1, lambda) within 1 %, P_yy = material law within 2 %") {
  for (double lam : {1.2, 1.4, 1.65}) {
    pdf::Config c;
    c.geometry.notch_length = 0.0;
    c.loading.lambda_bulk = lam;
    pdf::Model m = pdf::build_model(c);
    const pdf::SolveResult s = pdf::solve_initial(m);
    CHECK(s.residual <= c.solver.tolerance);
    const pdf::Mat2 F = pdf::mean_deformation(m, 0.3, 0.7, 0.3, 0.7);
    CAPTURE(lam);
    CAPTURE(F);
    CHECK(F(0, 0) == doctest::Approx(1.0).epsilon(0.01));
    CHECK(F(1, 1) == doctest::Approx(lam).epsilon(0.01));
    CHECK(std::abs(F(0, 1)) < 0.01);
    CHECK(std::abs(F(1, 0)) < 0.01);
    // Point-averaged P over the centre against P(F) of the material law.
    std::vector<pdf::Mat2> P;
    std::vector<double> W;
    pdf::point_stress_fields(m, P, W);
    double pyy = 0;
    int cnt = 0;
    for (std::size_t i = 0; i < m.points(); ++i) {
      const auto& X = m.cloud.X[i];
      if (!m.is_free(i) || X.x() < 0.3 * c.geometry.length || X.x() > 0.7 * c.geometry.length ||
          X.y() < 0.3 * c.geometry.height || X.y() > 0.7 * c.geometry.height) continue;
      pyy += P[i](1, 1);
      ++cnt;
    }
    pyy /= cnt;
    pdf::Mat2 Plaw = pdf::Mat2::Zero();
    REQUIRE(pdf::pk1_stress(m.mat, F, Plaw));
    CHECK(pyy == doctest::Approx(Plaw(1, 1)).epsilon(0.02));
  }
}

TEST_CASE("results identical for 1 and 2 threads; adr, damped_explicit and auto (chord) reach the tolerance") {
  pdf::Config c = small_notched_sheet();
  for (auto method : {pdf::SolverMethod::adr, pdf::SolverMethod::damped_explicit, pdf::SolverMethod::automatic}) {
    c.solver.method = method;
    // The paper's damped dynamics overshoots (J < 0 at the notch faces) when the notch is
    // released from the affine field at once; it loads the grips gradually instead.
    c.loading.ramp_iterations = method == pdf::SolverMethod::damped_explicit ? 400 : 0;
    std::vector<pdf::Vec2> u[2];
    int iters[2];
    for (int t = 1; t <= 2; ++t) {
      omp_set_num_threads(t);
      pdf::Model m = pdf::build_model(c);
      const auto s = pdf::solve_initial(m);
      CHECK(s.residual <= c.solver.tolerance);
      CHECK(s.method == (method == pdf::SolverMethod::automatic ? pdf::SolverMethod::chord : method));
      u[t - 1] = m.u;
      iters[t - 1] = s.iterations;
    }
    omp_set_num_threads(2);
    CHECK(iters[0] == iters[1]);
    bool same = true;
    for (std::size_t i = 0; i < u[0].size(); ++i) same = same && (u[0][i] == u[1][i]);
    CHECK(same);
  }
}

TEST_CASE("a run writes a VTU that VTK reads back with its arrays, and summary.json") {
  const TempDir tmp("vtu");
  const fs::path dir = tmp.path / "run";
  pdf::RunOptions opt;
  opt.scene = std::string(PDF_SOURCE_DIR) + "/input/pure_shear_notched.toml";
  opt.out = dir;
  opt.overrides = {"geometry.nx=60", "geometry.ny=12", "geometry.length=0.02", "geometry.height=0.004",
                   "geometry.notch_length=0.008"};
  opt.quiet = true;
  const auto res = pdf::run_scene(opt);
  CHECK(res["final_residual"].get<double>() <= 1e-4);
  REQUIRE(fs::exists(dir / "summary.json"));
  REQUIRE(fs::exists(dir / "sheet.pvd"));
  vtkNew<vtkXMLUnstructuredGridReader> r;
  r->SetFileName((dir / "sheet_0000.vtu").string().c_str());
  r->Update();
  vtkUnstructuredGrid* g = r->GetOutput();
  REQUIRE(g != nullptr);
  CHECK(g->GetNumberOfPoints() == 60 * (12 + 6));
  // Cells: a quad over every grid square whose corner pairs are not broken bonds (the sheet as a
  // surface, the crack open), a vertex for each point no quad covers. 59 x 17 squares, minus
  // those across the notch: the notch line cuts the squares of the middle row up to its tip.
  int quads = 0, vertices = 0, other = 0;
  for (vtkIdType k = 0; k < g->GetNumberOfCells(); ++k) {
    const int t = g->GetCellType(k);
    quads += t == VTK_QUAD;
    vertices += t == VTK_VERTEX;
    other += t != VTK_QUAD && t != VTK_VERTEX;
  }
  CHECK(other == 0);
  CHECK(quads > 59 * 17 - 30);
  CHECK(quads < 59 * 17);
  CHECK(vertices == 0);  // every point is a corner of some quad
  auto* pd = g->GetPointData();
  for (const char* name : {"displacement", "damage", "first_pk_stress", "strain_energy_density"})
    CHECK_MESSAGE(pd->GetArray(name) != nullptr, name);
  CHECK(pd->GetArray("displacement")->GetNumberOfComponents() == 3);
  CHECK(pd->GetArray("first_pk_stress")->GetNumberOfComponents() == 9);
  double range[2];
  pd->GetArray("damage")->GetRange(range);
  CHECK(range[0] == 0.0);
  CHECK(range[1] > 0.2);  // the notch faces lost bonds
  fs::remove_all(dir);
}

TEST_CASE("a VTU's arrays hold the model's values: displacement, damage, point kind, stress, energy, extra scalars") {
  // Read back by VTK's reader, every array equals what the model computes, to the bit (binary
  // Float64), and the field data and the extra point scalars are the ones given.
  const TempDir tmp("vtu_values");
  pdf::Config c = small_notched_sheet();
  pdf::Model m = pdf::build_model(c);
  cut_random_bonds(m, 0.03, 5);
  pdf::solve_equilibrium(m, c.solver, c.loading.lambda_bulk);
  pdf::SnapshotInfo info;
  info.field = {{"cycles", 123.5}, {"lambda_bulk", 1.65}};
  std::vector<double> life(m.points());
  for (std::size_t i = 0; i < life.size(); ++i) life[i] = 0.001 * static_cast<double>(i);
  info.point_scalars["remaining_life"] = life;
  const fs::path file = tmp.path / "v.vtu";
  pdf::write_vtu(file, m, info);
  vtkNew<vtkXMLUnstructuredGridReader> r;
  r->SetFileName(file.string().c_str());
  r->Update();
  vtkUnstructuredGrid* g = r->GetOutput();
  REQUIRE(g->GetNumberOfPoints() == static_cast<vtkIdType>(m.points()));
  auto* pd = g->GetPointData();
  const std::vector<double> D = pdf::damage(m);
  std::vector<pdf::Mat2> P;
  std::vector<double> W;
  pdf::point_stress_fields(m, P, W);
  int bad = 0;
  for (vtkIdType i = 0; i < g->GetNumberOfPoints(); ++i) {
    double x[3];
    g->GetPoint(i, x);
    bad += x[0] != m.cloud.X[i].x() || x[1] != m.cloud.X[i].y() || x[2] != 0.0;
    const double* u = pd->GetArray("displacement")->GetTuple3(i);
    bad += u[0] != m.u[i].x() || u[1] != m.u[i].y() || u[2] != 0.0;
    bad += pd->GetArray("damage")->GetTuple1(i) != D[i];
    bad += pd->GetArray("point_kind")->GetTuple1(i) != static_cast<double>(m.cloud.kind[i]);
    const double* p = pd->GetArray("first_pk_stress")->GetTuple9(i);
    bad += p[0] != P[i](0, 0) || p[1] != P[i](0, 1) || p[3] != P[i](1, 0) || p[4] != P[i](1, 1);
    bad += p[2] != 0.0 || p[5] != 0.0 || p[6] != 0.0 || p[7] != 0.0 || p[8] != 0.0;
    bad += pd->GetArray("strain_energy_density")->GetTuple1(i) != W[i];
    bad += pd->GetArray("remaining_life")->GetTuple1(i) != life[static_cast<std::size_t>(i)];
  }
  CHECK(bad == 0);
  double dr[2];
  pd->GetArray("damage")->GetRange(dr);
  CHECK(dr[1] > 0.0);  // the values compared are not all zero
  auto* fd = g->GetFieldData();
  REQUIRE(fd->GetArray("cycles") != nullptr);
  CHECK(fd->GetArray("cycles")->GetTuple1(0) == 123.5);
  CHECK(fd->GetArray("lambda_bulk")->GetTuple1(0) == 1.65);
}
