#pragma once
// Validation cases as library functions (used by the tests and `wingbeat cfd validate`).
//  * Taylor-Green vortex (2-D, periodic, exact: u = sin x cos y e^{-2t/Re}, v = -cos x sin y
//    e^{-2t/Re}): velocity error at t_end on grids n, 2n, 4n with dt ~ h -> observed order.
//  * Sphere drag (D = 1, U = 1): C_D = F_x / (1/2 rho U^2 pi D^2/4) against White (1991)
//    C_D = 24/Re + 6/(1 + sqrt(Re)) + 0.4; far field on a stretched grid, uniform near field.

#include <string>
#include <vector>

#include <mpi.h>

#include "core/progress.h"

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

struct SphereCase {
  double re = 10;
  double h = 1.0 / 16;   // near-field cell width (D = 1)
  double far = 20;       // distance from the centre to the lateral / inflow far field
  double ratio = 1.12;   // maximum stretching ratio
  double t_end = 20;
  double cfl = 0.5;
};
struct SphereResult {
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

}  // namespace wingbeat::ns
