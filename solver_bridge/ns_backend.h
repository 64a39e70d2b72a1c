#pragma once
// The "ns" aero backend: the analysed wingbeat in the bundled Navier–Stokes solver
// (solver_bridge/ns). Both wings are thin moving plates (ns/plate.h) whose meshes come from
// AeroCase::WingSurface every step; the body's ellipsoids are closed immersed bodies.
//
// Frame: the solver runs in the frame translating with the body (Galilean: the case's body
// moves at a constant velocity V and does not rotate), so the body is fixed and the air comes
// at −V through Dirichlet far-field faces, leaving through an outflow face below the insect
// (run in z-mirrored coordinates, see ns_backend.cc). Wing points x' = x − (p(t) − p(0)),
// velocities u' = u − V. Forces are frame-invariant; power in L (air at rest, as the QS backend) is
//   P = P' − V·F   (P' = −Σ f·u', the solver's power in the moving frame).
// Dimensionless units of the solver: length c̄, velocity U, time c̄/U, force ρU²c̄²,
// power ρU³c̄² (converted to µN / µW for AeroResult).
//
// Grid: uniform spacing h near the insect (the box around the stroke envelope sampled over a
// cycle, plus a margin), stretched geometrically (ratio ≤ `ratio`) to a far field `far` c̄
// beyond it on every side. Adaptive time step (CFL ~ `cfl`); the forces of the analysed
// wingbeat are interpolated linearly between steps onto `samples_per_cycle` uniform t/T.

#include <array>
#include <string>
#include <vector>

#include "solver_bridge/aero.h"

namespace wingbeat::aero {

struct NsOptions {
  double h = 1.0 / 3;          // near-field cell width, c̄
  double far = 20;             // far field beyond the near box, c̄
  double ratio = 1.3;          // max growth of the stretched cells
  double margin = 0.75;        // near box beyond the stroke envelope, c̄
  double cfl = 0.5;            // CFL the adaptive time step keeps
  int samples_per_cycle = 200; // resampled force history of the analysed wingbeat
  double cycles = 3;           // wingbeats run; < 1: a fraction (tests), the whole run analysed
  bool include_body = true;
  // Outflow face below the insect (else Dirichlet −V all round: a closed box in which the
  // wings' downward jet must recirculate).
  bool outflow_below = true;
  int span_cells = 0, chord_cells = 0;  // wing mesh; 0: ~ 2 triangles per h
  std::string plate_model = "sharp";    // ns::ParsePlateModel: sharp or slab (plate.h)
  // Grid sequencing: the first warm_cycles of the `cycles` wingbeats run on a grid
  // warm_coarsening × coarser, whose flow then starts the run on this grid (the wake and the
  // downwash take wingbeats to build up, and are large-scale). 0: from rest on this grid.
  int warm_cycles = 0;
  double warm_coarsening = 2;
};

// The preset's grid: quick h = c̄/3, ratio 1.3 (a smoke run: under-resolved, see the
// warning), 3 wingbeats from rest; standard h = c̄/6, ratio 1.2, 3 wingbeats at 2h then 2 at
// h (on the sample within 0.5 % of 4 at h from rest, in 55 % of the time); fine h = c̄/10,
// ratio 1.15, likewise 3 + 2; far field 20 c̄ for all. `o.cycles` > 0 (all wingbeats, warm
// ones included), `o.warm_cycles` >= 0 and `o.include_body` override; with `o.cycles` given and
// `o.warm_cycles` not, the warm cycles leave at least two on the final grid.
NsOptions NsPresetOptions(const AeroOptions& o);

// Cells per mean chord below which the grid is too coarse for Re (warning): ≥ 3 cells across
// the boundary layer δ ≈ 5 c̄/√Re gives c̄/h ≥ 0.6 √Re; and ≥ 8 because on the sample the
// wings' mean vertical force still changes 3.6 % from c̄/6 to c̄/8 with the sharp plates and
// the clap's contact (power 0.3 %).
double NsMinCellsPerChord(double reynolds);

struct NsRunInfo {
  std::string grid;           // the solver's grid description
  long cells = 0;
  int steps = 0, steps_per_cycle = 0;  // steps per cycle: the mean
  double h = 0, dt_min = 0, dt_max = 0, cells_per_chord = 0, far = 0;
  double force_unit_uN = 0, power_unit_uW = 0;  // ρU²c̄², ρU³c̄² in µN, µW
  std::vector<double> cycle_vertical_uN;        // mean vertical force of the wings per cycle
  double vertical_change = 0;  // |last − previous| / |last| of those (0 with one cycle)
  // Periodicity diagnostics at the end of each full cycle: the domain's kinetic energy
  // (ρU²c̄³ units) and half the pressure range (ρU²); the body's mean vertical force per cycle.
  std::vector<double> cycle_end_kinetic_energy, cycle_end_pressure_spread, cycle_body_vertical_uN;
  double max_cfl = 0;
  // Grid sequencing (NsOptions::warm_cycles): the coarser grid's h, cells, steps and wall time.
  int warm_cycles = 0, warm_steps = 0;
  double warm_h = 0, warm_seconds = 0;
  long warm_cells = 0;
  // The wings' closest approach over the cycle (c̄; the clap) and its t/T: a gap below h is
  // not resolved, and the forces of the clap converge slowly with h.
  double wing_gap_min = 0, wing_gap_t_over_T = 0;
  // How far the wings' surfaces would cross the body's midplane without the clap's contact
  // (AeroCase::clap_gap_c), c̄, and the first and last t/T at which they would (−1: never).
  double wing_crossing_max = 0;
  std::array<double, 2> wing_crossing_t_over_T{-1, -1};
};

// Initialises PETSc for this process unless something already has (finalised at exit); throws
// when PETSc was finalised already (it cannot start twice).
void EnsurePetsc();
// Whether this process is rank 0 of PETSC_COMM_WORLD (initialises PETSc first): under mpirun
// every rank runs the solver and rank 0 reports.
bool NsIsRootRank();

// Runs the case. Throws wingbeat::Error (naming the case) for bad input, divergence, NaN
// forces or a stop request. Initialises PETSc (once per process) when nobody has.
AeroResult RunNs(const AeroCase& c, const NsOptions& o, const Progress& progress,
                 NsRunInfo* info = nullptr);

}  // namespace wingbeat::aero
