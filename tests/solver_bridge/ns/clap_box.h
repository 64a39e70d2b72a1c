#pragma once
// The closed box the approaching-plates (clap) cases run in, and its two plates.

#include <array>
#include <vector>

#include <Eigen/Core>
#include <petscsys.h>

#include "solver_bridge/ns/plate.h"
#include "solver_bridge/ns/solver.h"

namespace wingbeat::ns {

// The closed box (±2, cells of kH = c/8 in ±0.75, stretching 1.3) and Re 20 solver at a
// fixed step dt that the approaching-plates cases run in.
struct ClapBox {
  static constexpr double kH = 1.0 / 8;
  static std::array<Axis, 3> Axes() {
    const Axis a = Axis::Stretched(-2, 2, -0.75, 0.75, kH, 1.3);
    return {a, a, a};
  }
  static SolverOptions Options(double dt) {
    SolverOptions o;
    o.re = 20;
    o.dt = dt;
    o.cfl_max = 2;
    return o;
  }
  explicit ClapBox(double dt)
      : grid(PETSC_COMM_WORLD, Axes(), std::array<std::array<BoundaryCondition, 2>, 3>{}),
        solver(grid, Options(dt)) {}
  Grid grid;
  Solver solver;
};

// A unit plate in the plane x = 0: normal along x, chord along z, span along y.
inline PlateMesh ClapPlate() {
  PlateMesh m = RectangularPlate(1, 1, 6, 6);
  for (auto& v : m.vertices) v = Eigen::Vector3d(0, v.y() - 0.5, v.x());
  return m;
}

// Two plates `m` (ClapPlate, maybe with parts) in planes x = -/+(x0 - speed t) ("left",
// "right") approaching each other while both rise at `rise`.
inline void AddApproachingPlates(Solver& s, double x0, double speed, double rise,
                                 const PlateMesh& m = ClapPlate()) {
  for (int side = 0; side < 2; ++side) {
    const double sgn = side ? 1 : -1;
    s.AddPlate(side ? "right" : "left", [m, sgn, x0, speed, rise](double t, PlateMesh& out) {
      out = m;
      for (size_t v = 0; v < out.vertices.size(); ++v) {
        out.vertices[v].x() += sgn * (x0 - speed * t);
        out.vertices[v].z() += rise * t;
        out.velocities[v] = Eigen::Vector3d(-sgn * speed, 0, rise);
      }
    });
  }
}

}  // namespace wingbeat::ns
