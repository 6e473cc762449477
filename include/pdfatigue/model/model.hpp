// The discrete model: point state (struct of arrays), bond topology and bond state.
//
// Who touches what:
//   - build_model() creates everything once (grid, families, bond-associated families, notch);
//   - break_bond() is the only way a bond dies (both directions at once) and marks both end
//     points so refresh_shapes() recomputes K_xi only where a family changed. A broken bond is
//     never revived, except transiently by the solver's continuation fallback (solver.hpp):
//     fade_bond() revives the bonds of a fatigue step at a share s of their weight and force
//     and ends in break_bond(); fade_force() scales the force of a bond that breaking them
//     deactivates. Outside that fallback `fading` is empty and every share is 1;
//   - the kernel (kernel.hpp) reads the bond state and writes per-bond force densities t and
//     per-point forces f and energy densities w; the solvers (solver.hpp) move u and v of free points only.
//
// Bond b = (i -> j) carries force ("active") when it is intact, the intact share (by volume)
// of its bond-associated family is >= min_family_fraction, and the shape tensor K_xi over the
// intact members is well conditioned (lambda_min / lambda_max >= min_shape_rcond). An inactive
// intact bond carries no force but still counts as material in other bonds' F (its end points
// are still connected) and in the damage (Eq. 17 counts only broken bonds).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "pdfatigue/model/bonds.hpp"
#include "pdfatigue/model/config.hpp"
#include "pdfatigue/model/discretization.hpp"
#include "pdfatigue/model/material.hpp"

namespace pdf {

// A symmetric 2x2 tensor (K_xi and its inverse are symmetric: 24 bytes instead of 32).
struct Sym2 {
  double xx = 0.0, xy = 0.0, yy = 0.0;
  Mat2 full() const {
    Mat2 M;
    M << xx, xy, xy, yy;
    return M;
  }
};

struct BondState {
  std::vector<std::uint8_t> intact;  // gamma of Eq. 16 (1 until broken)
  std::vector<std::uint8_t> active;  // carries force (see above)
  std::vector<Vec2> g;               // w V_j xi if intact, else 0: the bond as a family member (s w V_j xi while fading)
  std::vector<Sym2> kinv;            // K_xi^-1 over intact members (Eq. 8), zero if inactive
  std::vector<Vec2> a;               // 1/2 (phi_xi/phi) w K_xi^-1 xi (Eq. 9), 0 if inactive (x s while fading)
  std::vector<double> stiff;         // |a| * sum_m |K^-1 g_m|: kernel stiffness per unit modulus
  std::vector<double> z;             // plane-stress unknown of the last force evaluation (warm start)
  std::vector<Vec2> t;               // force density of the bond [N/m^6 * m^3 = N/m^3 per m^3]
};

struct Model {
  explicit Model(Config c) : cfg(std::move(c)) {}
  const Config cfg;  // the scene, immutable once built (a different scene is a different Model)
  Cloud cloud;
  Bonds bonds;
  BondState bs;
  NeoHookean mat;
  std::vector<double> weight;  // w(|xi|) per bond

  // Point state.
  std::vector<Vec2> u, v, f;  // displacement [m], velocity, force density [N/m^3]
  std::vector<double> w;      // mean W(F_xi) over the active bonds at the last force evaluation [J/m^3]
  std::vector<std::uint8_t> dirty;  // family changed since the last refresh_shapes()
  // Bonds being faded out by a continuation solve (fade_bond, fade_force): (bond, share in
  // (0, 1)) per direction; refresh_shapes() scales their force factor a by the share. Empty
  // otherwise.
  std::vector<std::pair<std::uint32_t, double>> fading;
  // What the last whole force evaluation saw, for compute_forces_since (kernel.hpp): u then
  // (empty: no such evaluation, or one since that is not known to match), and the points whose
  // bonds refresh_shapes() recomputed after it.
  std::vector<Vec2> u_at_forces;
  std::vector<std::uint32_t> changed_since_forces;

  std::size_t points() const { return cloud.size(); }
  bool is_free(std::size_t i) const { return cloud.kind[i] == PointKind::free; }
};

// Builds grid, families, bond-associated families and the pre-notch, and sets the affine
// initial guess at cfg.loading.lambda_bulk (grips held there).
Model build_model(const Config& cfg);

// The checkpoint's "model" section (src/io/checkpoint.hpp): u, z and the intact flags. load checks
// them (sizes, finite values, 0/1 flags; std::runtime_error otherwise), breaks the bonds broken
// since build_model, refreshes the shapes and sets u and z (velocities zero).
void save_model_state(const Model& m, std::string& out);
// Throws std::runtime_error ("<what> does not match the model's size", "<what> holds ...") unless
// (u, z, intact) is a state a run on m could have: m's sizes, finite values, flags 0 or 1.
void check_stored_state(const Model& m, const std::vector<Vec2>& u, const std::vector<double>& z,
                        const std::vector<std::uint8_t>& intact, const char* what);
void load_model_state(Model& m, const char*& p, const char* end);

// Rough peak memory of build_model's Model for this scene [bytes], and its number of bonds
// (both directions), before anything is built.
double estimate_model_bytes(const Config& c);
double estimate_bonds(const Config& c);

// Recomputes K_xi, activity and the force factors a for every bond of every dirty point
// (all points at the first call). Returns the number of bonds recomputed.
std::size_t refresh_shapes(Model& m);

// Breaks bond b and its reverse. Returns false if it was already broken.
bool break_bond(Model& m, std::uint32_t b);

// Bond b and its reverse carry the fraction s in [0, 1] of their force and of their weight as
// members of other bonds' families (g and a scaled by s; both end points refreshed at the next
// refresh_shapes()). A broken bond is revived for s > 0; s = 0 is break_bond(). Only the
// solver's continuation (solve_by_continuation) uses it: a bond at s < 1 is transitional.
void fade_bond(Model& m, std::uint32_t b, double s);

// Bond b (this direction only) carries the fraction s in (0, 1) of its force; s <= 0 or >= 1
// ends that. For the bonds that a step's breaking deactivates (min_family_fraction): while the
// step's bonds are revived at s > 0 they are active anyway, so the continuation removes their
// force gradually too, and the activity rule drops them at s = 0.
void fade_force(Model& m, std::uint32_t b, double s);

// Sets grips (and, if `affine_all`, every point) to the pure-shear field at lambda.
void apply_grips(Model& m, double lambda, bool affine_all);

// Damage per Eq. 17 at every point.
std::vector<double> damage(const Model& m);

// Current stretch |y_j - y_i| / |xi| of bond b.
double bond_stretch(const Model& m, std::uint32_t b);

// Crack tip: the largest x at which a broken bond between two sheet points crosses the crack
// line y = cfg.crack_line_y() (the pre-notch gives notch_length minus a fraction of dx). 0 if none.
double crack_tip_x(const Model& m);

// Number of intact bond pairs and of active bonds.
std::size_t count_intact(const Model& m);

// How well the active bonds reproduce a homogeneous deformation. For an affine field u = (F - I) X
// every active bond has F_xi = F, so the virtual work of the forces (Eq. 6, 9) in a virtual affine
// field G X is -P(F) : G sum_i V_i M_i with M_i = sum_j V_j a_ij (x) xi_ij; a consistent
// discretisation has M_i = I, and the model's stress under a homogeneous deformation is then the
// material law's. `ratio` is the mean of tr(M_i) / 2 over interior points (free, every bond intact,
// at least one horizon from the sheet's edges and holes): 0.974 on the paper's grid (horizon
// 3.015 dx), 0.65 when min_shape_rcond = 0.8 leaves a third of the bonds inactive. `lonely` counts
// the free points without an active bond (material that carries nothing); `first_lonely` is one.
struct AffineCheck {
  double ratio = 1.0;          // 1 if there is no interior point
  std::size_t interior = 0;
  std::size_t lonely = 0;
  std::size_t first_lonely = 0;
};
AffineCheck affine_check(const Model& m);

}  // namespace pdf
