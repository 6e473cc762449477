// The pure-shear sheet as a uniform grid of material points at cell centres, plus the grips.
//
// The sheet occupies [0, length] x [0, height]; point (i, j) sits at ((i+1/2) dx, (j+1/2) dx)
// with volume dx^2 (unit thickness, 1 m). The grips are floor(delta/dx) extra rows of points
// below y = 0 and above y = height: every sheet point then has its full horizon in y. Grip
// points are held: u_x = 0 (clamped) and u_y = (lambda_bulk - 1)(y - height/2), i.e. the
// affine pure-shear field, so the grip faces sit lambda_bulk * height apart and the far field
// reaches F_yy = lambda_bulk.
// Points inside a hole (geometry.hole: |x - center| < radius) are not created.
// Single threaded; called once per run.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "pdfatigue/model/config.hpp"

namespace pdf {

// fragment: material cut free from the grips during a fatigue run (separation.hpp), out of the solve.
enum class PointKind : std::uint8_t { free = 0, grip_bottom = 1, grip_top = 2, fragment = 3 };

struct Cloud {
  std::vector<Eigen::Vector2d> X;  // reference positions [m]
  std::vector<double> volume;      // [m^3] (per metre of thickness)
  std::vector<PointKind> kind;
  double dx = 0.0;
  int grip_rows = 0;
  std::size_t size() const { return X.size(); }
};

Cloud build_sheet(const Config& c);

// x lies inside one of the scene's holes.
bool in_hole(const Config& c, const Eigen::Vector2d& x);

// The held displacement of a grip point at the given stretch (zero x, affine y).
Eigen::Vector2d grip_displacement(const Eigen::Vector2d& X, double lambda, double height);

}  // namespace pdf
