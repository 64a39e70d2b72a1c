#pragma once
// Forces on a body (dimensionless: rho = 1, U = 1, length c̄; F* = F / (rho U^2 c̄^2)).
//   total    F = -sum_{IB rows} f V + d/dt sum_{inside} u_b V       (momentum balance of the
//              direct forcing f, exact for the discrete equations; computed in the solver)
//   surface  F_p = -int p n dS,  F_v = int tau . n dS,  tau.n = (1/Re) du_rel/dn on a no-slip
//              rigid wall (div u = 0 makes the normal part vanish),
//   moment   M = int (x - x_ref) x (sigma . n) dS,  power  P = -int (sigma . n) . u_b dS
//              (the power the body spends on the fluid).
// The solver reports viscous = total - pressure (the probe wall shear, viscous_surface, is
// kept as a diagnostic: at 8-16 cells per diameter the probes sit too far out).
// Surface values come from probes along the outward normal at 1.8 h and 2.8 h (outside the
// forcing layer): p is extrapolated linearly to the wall, du/dn from the quadratic through
// u_rel(0) = 0 and the two probes.

#include <vector>

#include "solver_bridge/ns/grid.h"
#include "solver_bridge/ns/motion.h"

namespace wingbeat::ns {

struct BodyForce {
  Eigen::Vector3d total = Eigen::Vector3d::Zero();     // momentum balance (IB forcing)
  Eigen::Vector3d pressure = Eigen::Vector3d::Zero();  // surface integral
  Eigen::Vector3d viscous = Eigen::Vector3d::Zero();   // total - pressure
  Eigen::Vector3d viscous_surface = Eigen::Vector3d::Zero();  // probe wall-shear integral
  Eigen::Vector3d moment = Eigen::Vector3d::Zero();    // of pressure + viscous about x_ref
  double power = 0;                                    // -int (sigma.n).u dS
  Eigen::Vector3d SurfaceTotal() const { return pressure + viscous; }
};

// Trilinear interpolation of field c (0..2 velocity, 3 pressure) at x from ghosted arrays.
// Returns false (value untouched) unless this rank owns the interpolation cell.
bool Interpolate(const Grid& grid, int c, const PetscScalar* ghosted, const Eigen::Vector3d& x,
                 double* value);

// Surface-stress part of BodyForce (collective over the grid's communicator).
void SurfaceStress(const Grid& grid, const Vec ul[3], Vec pl, const SurfaceMesh& surface,
                   double re, const Eigen::Vector3d& x_ref, BodyForce* out);

}  // namespace wingbeat::ns
