#include "pdfatigue/model/discretization.hpp"

#include <cmath>

namespace pdf {

bool in_hole(const Config& c, const Eigen::Vector2d& x) {
  for (const HoleSpec& h : c.geometry.holes)
    if ((x - Eigen::Vector2d(h.center[0], h.center[1])).norm() < h.radius) return true;
  return false;
}

Cloud build_sheet(const Config& c) {
  Cloud cl;
  const double dx = c.dx();
  cl.dx = dx;
  cl.grip_rows = static_cast<int>(std::floor(c.peridynamics.horizon_factor + 1e-9));
  const int nx = c.geometry.nx, ny = c.geometry.ny, g = cl.grip_rows;
  const std::size_t n = static_cast<std::size_t>(nx) * (ny + 2 * g);
  cl.X.reserve(n);
  cl.volume.reserve(n);
  cl.kind.reserve(n);
  for (int j = -g; j < ny + g; ++j) {
    const PointKind k = j < 0 ? PointKind::grip_bottom : j >= ny ? PointKind::grip_top : PointKind::free;
    for (int i = 0; i < nx; ++i) {
      const Eigen::Vector2d x((i + 0.5) * dx, (j + 0.5) * dx);
      if (in_hole(c, x)) continue;
      cl.X.push_back(x);
      cl.volume.push_back(dx * dx);
      cl.kind.push_back(k);
    }
  }
  return cl;
}

Eigen::Vector2d grip_displacement(const Eigen::Vector2d& X, double lambda, double height) {
  return {0.0, (lambda - 1.0) * (X.y() - 0.5 * height)};
}

}  // namespace pdf
