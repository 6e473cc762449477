#include "pdfatigue/io/output.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <set>
#include <unordered_map>
#include <cerrno>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <fmt/format.h>
#include <vtkCellArray.h>
#include <vtkCellType.h>
#include <vtkDoubleArray.h>
#include <vtkFieldData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkTypeInt32Array.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include "io/vtk_smp.hpp"
#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/model/kernel.hpp"

namespace pdf {

namespace fs = std::filesystem;

namespace {
vtkNew<vtkDoubleArray> make_array(const char* name, int comps, vtkIdType n) {
  vtkNew<vtkDoubleArray> a;
  a->SetName(name);
  a->SetNumberOfComponents(comps);
  a->SetNumberOfTuples(n);
  return a;
}
// A temporary name beside `file`, unique to this process (two runs into one folder do not share one).
fs::path temp_name(const fs::path& file) {
  return file.parent_path() / fmt::format(".{}.{}.tmp", file.filename().string(), static_cast<long>(getpid()));
}
}  // namespace

void write_file_atomic(const fs::path& file, const std::function<void(std::ostream&)>& write, Replace how) {
  const fs::path tmp = temp_name(file);
  std::error_code ec;
  auto failed = [&](int err) {
    fs::remove(tmp, ec);
    return MachineError(fmt::format("cannot write {}: {}; the previous {} (if any) is kept", file.string(),
                                    err ? std::strerror(err) : "write failed", file.filename().string()));
  };
  {
    errno = 0;
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw failed(errno);
    try {
      write(out);
    } catch (...) {
      out.close();
      fs::remove(tmp, ec);
      throw;
    }
    out.flush();
    if (!out) throw failed(errno);
    out.close();
    if (!out) throw failed(errno);
  }
  // The new file takes the old one's name in one step (Replace; docs/performance.md, "The VTU
  // snapshots"). By exchange, the old content (then under the temp name) is unlinked after it. No
  // file yet, something else than a file under the name, or a file system without exchange: a
  // plain rename.
  const auto old = how == Replace::rebuildable ? fs::symlink_status(file, ec) : fs::file_status{};
  if ((fs::is_regular_file(old) || fs::is_symlink(old)) &&
      ::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, file.c_str(), RENAME_EXCHANGE) == 0) {
    fs::remove(tmp, ec);  // a kill before this leaves a temp file, which the next run removes
    return;
  }
  fs::rename(tmp, file, ec);
  if (ec) throw failed(ec.value());
}

void write_file_atomic(const fs::path& file, const std::string& text, Replace how) {
  write_file_atomic(file, [&](std::ostream& out) { out << text; }, how);
}

namespace {
// What pdfatigue writes into an output folder: the files of every command, and the per-load
// folders of the calibration commands (lambda_<load>/, threshold/) that hold only such files.
bool is_output_name(const std::string& n) {
  static const std::set<std::string> files = {
      "summary.json", "crack_growth.csv", "crack_path.csv", "checkpoint.bin", "damage.pvd", "sheet.pvd", "ramp.csv",
      "ramp_end.vtu", "bench.json", "table1.csv", "calibration.toml", "calibrated.toml", "calibrated_A.toml",
      "fatigue_fit.json", "fit_history.csv", "tip_stretch.csv"};
  auto numbered = [&](const char* stem) {  // stem + digits + ".vtu"
    const std::string s = stem;
    if (n.size() <= s.size() + 4 || n.compare(0, s.size(), s) != 0 || n.compare(n.size() - 4, 4, ".vtu") != 0) return false;
    return std::all_of(n.begin() + static_cast<long>(s.size()), n.end() - 4, [](char c) { return c >= '0' && c <= '9'; });
  };
  return files.count(n) || numbered("damage_") || numbered("sheet_");
}
// A temp file of write_file_atomic (".NAME.PID.tmp" for an output NAME): left only by a process
// that was killed while writing it.
bool is_temp_name(const std::string& n) {
  if (n.size() < 8 || n[0] != '.' || n.compare(n.size() - 4, 4, ".tmp") != 0) return false;
  const std::string inner = n.substr(1, n.size() - 5);  // NAME.PID
  const auto dot = inner.rfind('.');
  if (dot == std::string::npos || dot + 1 == inner.size()) return false;
  return std::all_of(inner.begin() + static_cast<long>(dot) + 1, inner.end(), [](char c) { return c >= '0' && c <= '9'; }) &&
         is_output_name(inner.substr(0, dot));
}
// The per-load folders of the calibration commands, which the runs of a calibration write into.
bool is_run_folder(const std::string& n) { return n.rfind("lambda_", 0) == 0 || n == "threshold"; }
// The temp files in `dir` and in its run folders (a calibration killed in one of its runs); a
// run folder with a lock of its own is another run's --out, which may be writing it now.
void remove_stale_temps(const fs::path& dir) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (e.is_regular_file(ec) && is_temp_name(n)) fs::remove(e.path(), ec);
    if (e.is_directory(ec) && !e.is_symlink(ec) && is_run_folder(n) && !fs::exists(e.path() / ".pdfatigue.lock", ec))
      for (const auto& f : fs::directory_iterator(e.path(), ec))
        if (f.is_regular_file(ec) && is_temp_name(f.path().filename().string())) fs::remove(f.path(), ec);
  }
}
void remove_outputs(const fs::path& dir) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (e.is_regular_file(ec) && is_output_name(n)) {
      fs::remove(e.path(), ec);
    } else if (e.is_directory(ec) && !e.is_symlink(ec) && is_run_folder(n)) {
      // Ours: only our files (no symlink, folder or other file; empty once a killed run's temps
      // are swept).
      bool ours = true;
      for (const auto& f : fs::directory_iterator(e.path(), ec))
        ours = ours && f.symlink_status(ec).type() == fs::file_type::regular && is_output_name(f.path().filename().string());
      if (ours) fs::remove_all(e.path(), ec);
    }
  }
}
}  // namespace

void prepare_output_dir(const fs::path& dir, bool keep_outputs, const fs::path& scene) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  const fs::path probe = dir / ".pdfatigue-write-test";
  std::ofstream out(probe);
  if (ec || !out)
    throw InputError(fmt::format("output directory {} cannot be created or written", dir.string()));
  out.close();
  fs::remove(probe, ec);
  // One writer per folder: an exclusive lock on DIR/.pdfatigue.lock, held until the process ends
  // (a folder this process has locked already is its own).
  static std::set<fs::path> held;
  const fs::path canon = fs::weakly_canonical(dir, ec);
  if (held.count(canon)) return;
  const fs::path lock = dir / ".pdfatigue.lock";
  const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError(fmt::format("output directory {} cannot be created or written", dir.string()));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    throw InputError(fmt::format("output directory {} is being written by another pdfatigue run (it holds {}); "
                                 "wait for it to end or choose another --out", dir.string(), lock.string()));
  }
  held.insert(canon);  // fd stays open: the lock lasts as long as the process
  remove_stale_temps(dir);  // no other run writes here now: a temp file is a killed run's
  if (keep_outputs) return;
  // A scene under an output's name in the folder (a calibration's calibrated.toml, run from
  // where it was written) would be deleted with the earlier run's outputs.
  if (!scene.empty() && is_output_name(scene.filename().string())) {
    const fs::path parent = scene.has_parent_path() ? scene.parent_path() : fs::path(".");
    if (fs::equivalent(parent, dir, ec) ||
        (is_run_folder(parent.filename().string()) && fs::equivalent(parent.has_parent_path() ? parent.parent_path() : fs::path("."), dir, ec)))
      throw InputError(fmt::format("{}: the scene is one of the outputs of an earlier run in --out {}, which a new run "
                                   "there removes first; copy the scene elsewhere or choose another --out",
                                   scene.string(), dir.string()));
  }
  remove_outputs(dir);
}

namespace {
// The bond (a, b) of a's list, or kNoBond.
std::uint32_t bond_of(const Model& m, std::uint32_t a, std::uint32_t b) {
  const auto first = m.bonds.nbr.begin() + m.bonds.offset[a], last = m.bonds.nbr.begin() + m.bonds.offset[a + 1];
  const auto it = std::lower_bound(first, last, b);
  return it != last && *it == b ? static_cast<std::uint32_t>(it - m.bonds.nbr.begin()) : SnapshotCells::kNoBond;
}

// The cells of a snapshot: the quads of `c` none of whose corner pairs is a broken bond, so
// that ParaView's default Surface view of the warped output is a continuous sheet with the
// crack open; a vertex for every point no quad covers.
void add_cells(vtkUnstructuredGrid* grid, const Model& m, const SnapshotCells& c) {
  // 32-bit connectivity and offsets (VTK writes a cell array's storage as it is, 64-bit by
  // default).
  const std::size_t n = m.points();
  std::vector<std::uint8_t> covered(n, 0);
  vtkNew<vtkTypeInt32Array> offsets, conn;
  vtkNew<vtkUnsignedCharArray> types;
  conn->Allocate(static_cast<vtkIdType>(4 * c.quads.size() + n));
  offsets->Allocate(static_cast<vtkIdType>(c.quads.size() + n + 1));
  types->Allocate(static_cast<vtkIdType>(c.quads.size() + n));
  offsets->InsertNextValue(0);
  for (std::size_t q = 0; q < c.quads.size(); ++q) {
    bool ok = true;
    for (const std::uint32_t e : c.pairs[q]) ok = ok && (e == SnapshotCells::kNoBond || m.bs.intact[e]);
    if (!ok) continue;
    for (const auto p : c.quads[q]) {
      conn->InsertNextValue(static_cast<std::int32_t>(p));
      covered[p] = 1;
    }
    offsets->InsertNextValue(static_cast<std::int32_t>(conn->GetNumberOfValues()));
    types->InsertNextValue(VTK_QUAD);
  }
  for (std::size_t p = 0; p < n; ++p)
    if (!covered[p]) {
      conn->InsertNextValue(static_cast<std::int32_t>(p));
      offsets->InsertNextValue(static_cast<std::int32_t>(conn->GetNumberOfValues()));
      types->InsertNextValue(VTK_VERTEX);
    }
  vtkNew<vtkCellArray> cells;
  cells->SetData(offsets, conn);
  grid->SetCells(types, cells);
}
}  // namespace

SnapshotCells snapshot_cells(const Model& m) {
  const double dx = m.cloud.dx;
  const std::size_t n = m.points();
  constexpr long kOff = 1 << 20;
  auto key = [](long i, long j) { return (i + kOff) * (2 * kOff) + (j + kOff); };
  std::unordered_map<long, std::uint32_t> at;
  at.reserve(n);
  for (std::uint32_t p = 0; p < n; ++p)
    at[key(std::lround(m.cloud.X[p].x() / dx - 0.5), std::lround(m.cloud.X[p].y() / dx - 0.5))] = p;
  SnapshotCells c;
  for (std::uint32_t p = 0; p < n; ++p) {
    const long i = std::lround(m.cloud.X[p].x() / dx - 0.5), j = std::lround(m.cloud.X[p].y() / dx - 0.5);
    std::array<std::uint32_t, 4> k{p, 0, 0, 0};
    bool ok = true;
    const long di[3] = {1, 1, 0}, dj[3] = {0, 1, 1};
    for (int s = 0; s < 3 && ok; ++s) {
      const auto it = at.find(key(i + di[s], j + dj[s]));
      ok = it != at.end();
      if (ok) k[s + 1] = it->second;
    }
    if (!ok) continue;
    std::array<std::uint32_t, 6> e{};
    int q = 0;
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b) e[q++] = bond_of(m, k[a], k[b]);
    c.quads.push_back(k);
    c.pairs.push_back(e);
  }
  return c;
}

void write_vtu(const fs::path& file, const Model& m, const SnapshotInfo& info, const SnapshotCells* cells) {
  vtk_smp_sequential();
  const vtkIdType n = static_cast<vtkIdType>(m.points());
  for (const auto& u : m.u)
    if (!std::isfinite(u.x()) || !std::isfinite(u.y()))
      throw SolverError(fmt::format("refusing to write {}: the displacement holds NaN/Inf", file.string()));
  vtkNew<vtkPoints> pts;
  pts->SetDataTypeToDouble();
  pts->SetNumberOfPoints(n);
  // The 3-component arrays filled through their pointers (SetPoint and SetTuple3 are virtual
  // calls per point).
  double* xyz = vtkDoubleArray::SafeDownCast(pts->GetData())->GetPointer(0);
  for (vtkIdType i = 0; i < n; ++i) {
    xyz[3 * i] = m.cloud.X[i].x();
    xyz[3 * i + 1] = m.cloud.X[i].y();
    xyz[3 * i + 2] = 0.0;
  }
  vtkNew<vtkUnstructuredGrid> grid;
  grid->SetPoints(pts);
  if (cells) add_cells(grid, m, *cells);
  else add_cells(grid, m, snapshot_cells(m));

  auto disp = make_array("displacement", 3, n);
  double* uvw = disp->GetPointer(0);
  for (vtkIdType i = 0; i < n; ++i) {
    uvw[3 * i] = m.u[i].x();
    uvw[3 * i + 1] = m.u[i].y();
    uvw[3 * i + 2] = 0.0;
  }
  grid->GetPointData()->AddArray(disp);
  const auto D = damage(m);
  auto dmg = make_array("damage", 1, n);
  for (vtkIdType i = 0; i < n; ++i) dmg->SetValue(i, D[i]);
  grid->GetPointData()->AddArray(dmg);
  grid->GetPointData()->SetActiveScalars("damage");
  vtkNew<vtkUnsignedCharArray> kind;
  kind->SetName("point_kind");
  kind->SetNumberOfTuples(n);
  for (vtkIdType i = 0; i < n; ++i) kind->SetValue(i, static_cast<unsigned char>(m.cloud.kind[i]));
  grid->GetPointData()->AddArray(kind);

  if (m.cfg.output.stress) {
    std::vector<Mat2> P;
    std::vector<double> W;
    point_stress_fields(m, P, W);
    auto pk = make_array("first_pk_stress", 9, n);
    auto we = make_array("strain_energy_density", 1, n);
    for (vtkIdType i = 0; i < n; ++i) {
      const Mat2& p = P[i];
      const double t[9] = {p(0, 0), p(0, 1), 0.0, p(1, 0), p(1, 1), 0.0, 0.0, 0.0, 0.0};
      pk->SetTuple(i, t);
      we->SetValue(i, W[i]);
    }
    grid->GetPointData()->AddArray(pk);
    grid->GetPointData()->AddArray(we);
  }
  for (const auto& [name, values] : info.point_scalars) {
    auto a = make_array(name.c_str(), 1, n);
    for (vtkIdType i = 0; i < n; ++i) a->SetValue(i, values[i]);
    grid->GetPointData()->AddArray(a);
  }
  for (const auto& [name, value] : info.field) {
    vtkNew<vtkDoubleArray> a;
    a->SetName(name.c_str());
    a->InsertNextValue(value);
    grid->GetFieldData()->AddArray(a);
  }

  // VTK writes into memory and write_file_atomic writes the file: VTK's own file-error path
  // (a full disk) aborted the process, and this one reports and cleans up.
  vtkNew<vtkXMLUnstructuredGridWriter> w;
  w->WriteToOutputStringOn();
  w->SetInputData(grid);
  // Raw appended data, LZ4-compressed (ParaView 5.11 and VTK 9.1 read it): against base64
  // inline data with zlib at level 1, the main job 8.0 s instead of 9.4 s on 2 threads and its
  // 404 snapshots 101 MB instead of 88 MB (docs/performance.md, "The VTU snapshots").
  w->SetDataModeToAppended();
  w->EncodeAppendedDataOff();
  w->SetCompressorTypeToLZ4();
  if (w->Write() != 1) throw std::runtime_error(fmt::format("VTK could not build {}", file.string()));
  const std::string xml = w->GetOutputString();
  write_file_atomic(file, [&](std::ostream& out) { out.write(xml.data(), static_cast<std::streamsize>(xml.size())); });
}

namespace {
void add_line(std::string& lines, double t, const std::string& f) {
  fmt::format_to(std::back_inserter(lines), "    <DataSet timestep=\"{:.17g}\" group=\"\" part=\"0\" file=\"{}\"/>\n", t, f);
}
}  // namespace

void PvdSeries::add(double time, const std::string& vtu_name) {
  entries_.emplace_back(time, vtu_name);
  add_line(lines_, time, vtu_name);
  write();
}

void PvdSeries::restore(std::vector<std::pair<double, std::string>> e) {
  entries_ = std::move(e);
  lines_.clear();
  for (const auto& [t, f] : entries_) add_line(lines_, t, f);
}

void PvdSeries::write() const {
  write_file_atomic(pvd_,
                    "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n" + lines_ +
                        "  </Collection>\n</VTKFile>\n",
                    Replace::rebuildable);
}

}  // namespace pdf
