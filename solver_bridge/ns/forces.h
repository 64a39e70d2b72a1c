#pragma once
// Forces on a body (dimensionless: rho = 1, U = 1, length c̄; F* = F / (rho U^2 c̄^2)).
//   total    F = -sum_{IB rows} f V + d/dt sum_{inside} u_b V       (momentum balance of the
//              direct forcing f, exact for the discrete equations; computed in the solver)
//   surface  F_p = -int p n dS,  F_v = int tau . n dS,  tau.n = (1/Re) du_rel/dn on a no-slip
//              rigid wall (div u = 0 makes the normal part vanish),
//   moment   M = int (x - x_ref) x (sigma . n) dS,  power  P = -int (sigma . n) . u_b dS
//              (the power the body spends on the fluid).
// The solver reports viscous = total - pressure (the probe wall shear, viscous_surface, is
// kept as a diagnostic: at 8-16 cells per diameter the probes sit too far out). For the same
// reason moment and power come from the forcing f_r of each IB row r at x_r (f_r: force on
// the body, F = sum f_r): M = sum (x_r - x_ref) x f_r, P = -sum f_r . u_b(x_r) (the solid's
// internal angular momentum and kinetic energy changes are neglected: thin plates, steady
// rotation); the probe integrals are moment_surface / power_surface.
// Surface values come from probes along the outward normal at 1.8 h and 2.8 h (outside the
// forcing layer): p is extrapolated linearly to the wall, du/dn from the quadratic through
// u_rel(0) = 0 and the two probes.

#include <vector>

#include "solver_bridge/ns/grid.h"
#include "solver_bridge/ns/immersed_boundary.h"
#include "solver_bridge/ns/motion.h"

namespace wingbeat::ns {

struct BodyForce {
  Eigen::Vector3d total = Eigen::Vector3d::Zero();     // momentum balance (IB forcing)
  Eigen::Vector3d pressure = Eigen::Vector3d::Zero();  // surface integral
  Eigen::Vector3d viscous = Eigen::Vector3d::Zero();   // total - pressure
  Eigen::Vector3d viscous_surface = Eigen::Vector3d::Zero();  // probe wall-shear integral
  Eigen::Vector3d pressure_surface = Eigen::Vector3d::Zero(); // probe pressure integral
  Eigen::Vector3d pressure_jump = Eigen::Vector3d::Zero();    // PressureJumpForce
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();    // about x_ref, from the IB forcing
  double power = 0;                                    // -int (sigma.n).u dS, IB forcing
  // The share of total, moment and power on a sharp plate's second part (PlateMesh::part:
  // a wing's hindwing), from the forcing alone (a plate's own momentum is not split); 0
  // for a plate with one part and for other bodies.
  Eigen::Vector3d part1_total = Eigen::Vector3d::Zero();
  Eigen::Vector3d part1_moment = Eigen::Vector3d::Zero();
  double part1_power = 0;
  Eigen::Vector3d moment_surface = Eigen::Vector3d::Zero();  // probe integral (diagnostic)
  double power_surface = 0;                                  // probe integral (diagnostic)
  Eigen::Vector3d SurfaceTotal() const { return pressure + viscous; }
};

// Trilinear interpolation of field c (0..2 velocity, 3 pressure) at x from ghosted arrays.
// Returns false (value untouched) unless this rank owns the interpolation cell.
bool Interpolate(const Grid& grid, int c, const PetscScalar* ghosted, const Eigen::Vector3d& x,
                 double* value);

// Surface-stress part of BodyForce (collective over the grid's communicator).
void SurfaceStress(const Grid& grid, const Vec ul[3], Vec pl, const SurfaceMesh& surface,
                   double re, const Eigen::Vector3d& x_ref, BodyForce* out);

// Pressure force on a thin body from the pressure jump (this rank's part; sum over ranks):
//   F_p,c = -int_solid d_c p dV ~ -sum_faces A_c (p_R - p_L)
// over the c-faces whose point or either adjacent cell centre lies inside the body (phi < 0):
// along each grid line it telescopes to p(first fluid centre after) - p(last fluid centre
// before the solid), i.e. the jump across the plate between fluid values. `pl` ghosted.
Eigen::Vector3d PressureJumpForce(const Grid& grid, Vec pl, const Body& body);

}  // namespace wingbeat::ns
