// auto's cost model (solver.hpp, auto_cost; docs/scaling.md "What auto picks"), chord's band
// from the bond topology or the scene, and the memory check every command makes.
#include <algorithm>
#include <cmath>
#include <tuple>

#include <cstdio>
#include <sys/resource.h>
#include <unistd.h>

#include <fmt/format.h>

#include "pdfatigue/model/errors.hpp"
#include "pdfatigue/solve/band_lu.hpp"
#include "pdfatigue/solve/solver.hpp"
#include "solve/solver_detail.hpp"

namespace pdf {

using namespace solver_detail;

// The band ordering: free points by their grid column along the longer side of the sheet, then
// by the coordinate across it; rank[i] is free point i's place (-1: held). The stiffness's
// bandwidth is then set by the short side: 2 * (delta / dx = 3 columns) * 30 + 1 = 181 on the
// paper's grid.
void solver_detail::band_sort(const Model& m, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi,
                              std::vector<std::uint32_t>& points) {
  const int along = (hi - lo).x() >= (hi - lo).y() ? 0 : 1;
  auto key = [&](std::uint32_t i) {
    const Eigen::Vector2d& x = m.cloud.X[i];
    return std::make_tuple(std::llround((x[along] - lo[along]) / m.cloud.dx), x[1 - along], i);
  };
  std::sort(points.begin(), points.end(), [&](std::uint32_t a, std::uint32_t b) { return key(a) < key(b); });
}

std::vector<int> solver_detail::band_ranks(const Model& m) {
  Eigen::Vector2d lo = m.cloud.X[0], hi = lo;
  for (const auto& x : m.cloud.X) {
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  std::vector<std::uint32_t> free;
  for (std::uint32_t i = 0; i < m.points(); ++i)
    if (m.is_free(i)) free.push_back(i);
  band_sort(m, lo, hi, free);
  std::vector<int> rank(m.points(), -1);
  for (std::size_t k = 0; k < free.size(); ++k) rank[free[k]] = static_cast<int>(k);
  return rank;
}


namespace {
// chord's band on a grid scene before it is built: both bands 2 * (delta / dx columns) *
// (points across) + 1 over 2 nx ny unknowns (what chord_band finds on the built model).
BandShape grid_band(const Config& c) {
  const auto n = static_cast<std::size_t>(2) * c.geometry.nx * c.geometry.ny;
  const auto band = static_cast<std::size_t>(
      2 * static_cast<long>(std::floor(c.peridynamics.horizon_factor + 1e-9)) * std::min(c.geometry.nx, c.geometry.ny) + 1);
  return {n, band};
}

double physical_memory() { return static_cast<double>(sysconf(_SC_PHYS_PAGES)) * sysconf(_SC_PAGE_SIZE); }

// What this process may still allocate under an address-space limit (ulimit -v): the limit less
// the address space it maps already (libraries, VTK, the scene); infinite without a limit.
double address_space_left() {
  rlimit r{};
  if (getrlimit(RLIMIT_AS, &r) != 0 || r.rlim_cur == RLIM_INFINITY) return INFINITY;
  long pages = 0;
  if (std::FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld", &pages) != 1) pages = 0;
    std::fclose(f);
  }
  return static_cast<double>(r.rlim_cur) - static_cast<double>(pages) * sysconf(_SC_PAGE_SIZE);
}

// The memory a scene may use: the machine's, or less under an address-space limit.
double usable_memory(double fraction) { return std::min(fraction * physical_memory(), address_space_left()); }

AutoCost cost_of(const BandShape& b, double points, double bonds, double model_bytes, const SolverConfig& opt) {
  AutoCost a;
  const double n = static_cast<double>(b.n), p = static_cast<double>(b.band);
  a.factor_bytes = BandLU::bytes(b.n, b.band, b.band);
  a.model_bytes = model_bytes;
  a.memory_limit = usable_memory(opt.memory_fraction);
  a.fits = model_bytes + static_cast<double>(a.factor_bytes) <= a.memory_limit &&
           (opt.chord_max_mb <= 0.0 || static_cast<double>(a.factor_bytes) <= opt.chord_max_mb * 1e6);
  const double t_it = chord_iteration_seconds(n, p, p, bonds), t_fac = factorization_seconds(n, p, p);
  const bool patch = opt.chord_patch_hops > 0 && t_it >= opt.chord_patch_from_s;
  const double i_chord = chord_iterations(points, patch), i_adr = adr_iterations(points);
  a.chord_s = t_it > 0.0 ? t_it * (i_chord + std::sqrt(kFactorAgeing * t_fac / t_it)) : 0.0;
  a.adr_s = i_adr * force_seconds(bonds);
  a.choice = a.fits && a.chord_s <= kChordMargin * a.adr_s ? SolverMethod::chord : SolverMethod::adr;
  return a;
}
}  // namespace

AutoCost auto_cost(const Model& m, const SolverConfig& opt) {
  return cost_of(chord_band(m), static_cast<double>(m.points()), static_cast<double>(m.bonds.size()),
                 estimate_model_bytes(m.cfg), opt);
}

AutoCost auto_cost(const Config& c) {
  const double grip_rows = 2.0 * std::floor(c.peridynamics.horizon_factor + 1e-9);
  return cost_of(grid_band(c), c.geometry.nx * (c.geometry.ny + grip_rows), estimate_bonds(c), estimate_model_bytes(c),
                 c.solver);
}

double estimate_chord_bytes(const Config& c) {
  const SolverMethod k = c.solver.method;
  if (k == SolverMethod::chord) return static_cast<double>(BandLU::bytes(grid_band(c).n, grid_band(c).band, grid_band(c).band));
  if (k == SolverMethod::automatic) {
    const AutoCost a = auto_cost(c);
    if (a.choice == SolverMethod::chord) return static_cast<double>(a.factor_bytes);
  }
  return 0.0;
}

void check_memory(const Config& c) {
  const auto& g = c.geometry;
  const double chord = estimate_chord_bytes(c);
  const double need = estimate_model_bytes(c) + chord;
  const double have = physical_memory(), left = address_space_left();
  // Address space runs ahead of the estimate (the fatigue and solver state, thread stacks and
  // malloc arenas): 600 x 120 with adr, estimated 348 MB, needs 450-500 MB of it.
  const double need_as = 1.3 * need + 32.0 * (1 << 20);
  if (need <= 0.8 * have && need_as <= left) return;
  const std::string limit =
      need <= 0.8 * have ? fmt::format("more than the {:.2f} GiB that this process's address-space limit (ulimit -v) leaves (or raise the limit)",
                                       left / (1 << 30))
                         : fmt::format("more than 80 % of this machine's {:.1f} GiB", have / (1 << 30));
  const std::string msg = fmt::format(
      "{}: a {} x {} grid with horizon_factor {:g} needs about {:.2f} GiB, {}; reduce geometry.nx/geometry.ny{}",
      c.source, g.nx, g.ny, c.peridynamics.horizon_factor, (need <= 0.8 * have ? need_as : need) / (1 << 30), limit,
      chord > 0.5 * need
          ? fmt::format(" (most of it, {:.1f} GiB, is the band factor of solver.method = {}: use adr)", chord / (1 << 30),
                        method_name(c.solver.method))
          : "");
  // Too large for the machine is the scene's doing (exit 2); a limit on this process is the
  // machine's (exit 4).
  if (need > 0.8 * have) throw InputError(msg);
  throw MachineError(msg);
}

BandShape chord_band(const Model& m) {
  // The stiffness couples free points within one family hop (tangent.hpp): the widest such
  // pair in band order sets both bandwidths, as BandLU::analyse finds them.
  const std::vector<int> rank = band_ranks(m);
  const Bonds& B = m.bonds;
  int reach = 0, free = 0;
  for (std::size_t i = 0; i < m.points(); ++i) {
    if (rank[i] < 0) continue;
    ++free;
    for (std::uint32_t e = B.offset[i]; e < B.offset[i + 1]; ++e)
      if (rank[B.nbr[e]] >= 0) reach = std::max(reach, std::abs(rank[B.nbr[e]] - rank[i]));
  }
  return {2 * static_cast<std::size_t>(free), 2 * static_cast<std::size_t>(reach) + 1};
}

std::size_t chord_factor_bytes(const Model& m) {
  const BandShape b = chord_band(m);
  return BandLU::bytes(b.n, b.band, b.band);
}

}  // namespace pdf
