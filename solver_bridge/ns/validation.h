#pragma once
// Validation cases as library functions (used by the tests and `wingbeat cfd validate`).
//  * Taylor-Green vortex (2-D, periodic, exact: u = sin x cos y e^{-2t/Re}, v = -cos x sin y
//    e^{-2t/Re}): velocity error at t_end on grids n, 2n, 4n with dt ~ h -> observed order.
//  * Sphere drag (D = 1, U = 1): C_D = F_x / (1/2 rho U^2 pi D^2/4) against White (1991)
//    C_D = 24/Re + 6/(1 + sqrt(Re)) + 0.4; far field on a stretched grid, uniform near field.
//  * Flat plate (chord c = 1, span = aspect ratio, zero thickness, plate.h), impulsively started
//    in fluid at rest: translating at U = 1 along +x, or revolving about the z axis (root at
//    r0 = 0.25 from the axis, U = 1 at r_ref = r0 + 0.75 span). Angle of attack alpha: the
//    leading edge raised by alpha about the span axis. C_D = -F_x / (1/2 U^2 S), C_L = F_z /
//    (1/2 U^2 S), S = c span; means over [t_mean, t_end]; grid study on three grids.

#include <string>
#include <vector>

#include <mpi.h>

#include <Eigen/Core>

#include "core/progress.h"
#include "solver_bridge/ns/forces.h"
#include "solver_bridge/ns/plate.h"

namespace wingbeat::ns {

struct TaylorGreenResult {
  int n = 0;
  double h = 0, dt = 0, l2 = 0, linf = 0, seconds = 0;
};
struct ConvergenceResult {
  std::vector<TaylorGreenResult> runs;
  std::vector<double> l2_order, linf_order;  // between consecutive grids
};
// n cells per 2 pi in x and y (4 cells in z); stretched: smooth periodic non-uniform spacing.
TaylorGreenResult TaylorGreen(MPI_Comm comm, int n, double re, double t_end, double cfl,
                              bool stretched);
ConvergenceResult TaylorGreenConvergence(MPI_Comm comm, int n0, double re, double t_end,
                                         double cfl, bool stretched);

double WhiteSphereDrag(double re);

// Files a validation run may write or read: the final flow field for ParaView (legacy VTK),
// periodic checkpoints, and a checkpoint to continue from (the run then goes on to t_end).
struct RunFiles {
  std::string vtk_path;
  std::string checkpoint_path;
  int checkpoint_every = 0;
  std::string restart_path;
};

struct SphereCase {
  double re = 10;
  double h = 1.0 / 16;   // near-field cell width (D = 1)
  double far = 20;       // distance from the centre to the lateral / inflow far field
  double ratio = 1.12;   // maximum stretching ratio
  double t_end = 20;
  double cfl = 0.5;
  RunFiles files;
};
struct SphereResult {
  double cd_pressure_jump = 0;  // pressure drag from PressureJumpForce (diagnostic)
  double re = 0, cd = 0, cd_pressure = 0, cd_viscous = 0, cd_white = 0, rel_error = 0;
  double cd_drift = 0;   // |C_D(t_end) - C_D(t_end - 1)| / C_D: steadiness
  double blockage = 0;   // frontal area / cross-section of the domain
  long cells = 0;
  int steps = 0;
  double seconds = 0;
  std::string grid;
};
SphereResult SphereDrag(MPI_Comm comm, const SphereCase& c, const Progress& progress = Progress());

// Short impulsively-started sphere run whose drag history is compared across rank counts.
std::vector<double> SphereDragHistory(MPI_Comm comm, double re, double h, int steps);

struct PlateCase {
  double re = 20;          // U c / nu
  double alpha_deg = 90;   // angle of attack
  double span = 2;         // chord 1
  double thickness = 0;
  PlateModel plate_model = PlateModel::kSharp;
  bool revolving = false;
  double root = 0.25;      // revolving: axis to plate root (chords)
  double h = 1.0 / 8;      // near-field cell width (chords)
  double far = 4;          // far-field margin beyond the near field (chords)
  double ratio = 1.2;      // maximum stretching ratio
  double t_end = 2;
  double t_mean = 1;       // mean forces over [t_mean, t_end]
  double cfl = 0.5;        // adaptive dt keeps CFL ~ cfl (dt ~ h: space and time refined together)
  // Revolving: angular speed about -z that gives U = 1 at r_ref = root + 0.75 span.
  double Omega() const { return 1.0 / (root + 0.75 * span); }
  RunFiles files;
};
struct PlateResult {
  std::vector<double> time;
  std::vector<BodyForce> forces;                  // per step
  Eigen::Vector3d mean_force = Eigen::Vector3d::Zero(), mean_pressure = Eigen::Vector3d::Zero();
  // Mean force in the frame moving with the plate: x along its motion (for a revolving plate
  // the instantaneous tangent), y spanwise-out, z up. Equal to mean_force when translating.
  Eigen::Vector3d mean_force_moving = Eigen::Vector3d::Zero();
  double mean_power = 0, mean_power_surface = 0;
  double cd = 0, cl = 0, cd_pressure = 0, cl_pressure = 0;  // of the means
  double cd_moving = 0;    // -mean_force_moving.x / (1/2 U^2 S)
  double t_eff = 0;        // effective (clamped) thickness
  double s_momentum = 0, s_poisson = 0, s_ib = 0, s_forces = 0;  // solver timings (wall s)
  long cells = 0;
  int steps = 0;
  double seconds = 0;
  std::string grid;
};
PlateResult PlateRun(MPI_Comm comm, const PlateCase& c, const Progress& progress = Progress());

// Short plate start-up (alpha 45, translating, coarse) whose force history (Fx, Fz, power per
// step) is compared across rank counts.
std::vector<double> PlateForceHistory(MPI_Comm comm, int steps);

struct PlateStudy {
  std::vector<double> h;
  std::vector<PlateResult> runs;
  // |mean F(h_k) - mean F(h_{k-1})| / |mean F(h_k)| for k = 1, 2 (force vector, C_D, C_L).
  std::vector<double> change, cd_change, cl_change;
};
PlateStudy PlateGridStudy(MPI_Comm comm, const PlateCase& c, const std::vector<double>& hs,
                          const Progress& progress = Progress());

}  // namespace wingbeat::ns
