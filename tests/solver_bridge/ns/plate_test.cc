// Thin moving plates (plate.h): mesh queries, translating / revolving flat plates at Re 20,
// symmetry, power vs force x velocity, a two-grid convergence check, clap, bad meshes.
// The three-grid study is `wingbeat cfd plate-study` (too slow for the suite).
#include <cmath>

#include <gtest/gtest.h>
#include <petscsys.h>

#include <Eigen/Geometry>

#include "solver_bridge/ns/plate.h"
#include "solver_bridge/ns/solver.h"
#include "solver_bridge/ns/validation.h"

namespace wingbeat::ns {
namespace {

PlateCallback Static(PlateMesh m) {
  return [m](double, PlateMesh& out) { out = m; };
}

// A fast coarse plate case (h = c/6, far field 2 c).
PlateCase Coarse(double alpha, bool revolving) {
  PlateCase c;
  c.re = 20;
  c.alpha_deg = alpha;
  c.span = revolving ? 1.0 : 2.0;
  c.revolving = revolving;
  c.h = 1.0 / 6;
  c.far = 2;
  c.ratio = 1.3;
  c.t_end = revolving ? 1.5 : 1.5;
  c.t_mean = 0.75;
  return c;
}

}  // namespace

TEST(NsPlate, DistanceVelocityAndMarkersOfAMesh) {
  PlateMesh m = RectangularPlate(1, 2, 4, 8);
  for (size_t v = 0; v < m.vertices.size(); ++v)  // u = (y, 0, 0): linear along the span
    m.velocities[v] = Eigen::Vector3d(m.vertices[v].y(), 0, 0);
  PlateBody p("p", Static(m));
  p.SetTime(0);
  p.SetGridScale(0.1);
  EXPECT_NEAR(p.EffectiveThickness(), 0.105, 1e-12);  // clamped to 1.05 h
  int tri;
  Eigen::Vector3d w;
  EXPECT_NEAR(p.Distance({0.1, 0.7, 0.2}, &tri, &w), 0.2, 1e-12);  // above the face
  EXPECT_NEAR(p.Distance({0.7, 0.7, 0.0}, &tri, &w), 0.2, 1e-12);  // beyond the edge
  EXPECT_NEAR(p.Distance({0.6, 2.1, 0.0}, &tri, &w), std::sqrt(0.02), 1e-12);  // corner
  EXPECT_NEAR(p.Phi({0.1, 0.7, 0.2}), 0.2 - 0.0525, 1e-12);
  EXPECT_LT(p.Phi({0.1, 0.7, 0.01}), 0);
  EXPECT_NEAR(p.Velocity({0.13, 1.37, 0.02}).x(), 1.37, 1e-12);  // barycentric: exact if linear
  const SurfaceMesh s = p.Surface(0.1);
  double area = 0;
  Eigen::Vector3d nsum = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < s.size(); ++k) {
    area += s.areas[k];
    nsum += s.areas[k] * s.normals[k];
  }
  EXPECT_NEAR(area, 2 * p.Area(), 1e-9);  // both faces
  EXPECT_NEAR(p.Area(), 2.0, 1e-12);
  EXPECT_LT(nsum.norm(), 1e-9);  // closed: opposite normals cancel
}

TEST(NsPlate, BadMeshFromTheCallbackIsAClearError) {
  PlateMesh m = RectangularPlate(1, 1, 2, 2);
  m.triangles[1][2] = 99;
  PlateBody p("left wing", Static(m));
  try {
    p.SetTime(0.5);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("left wing"), std::string::npos) << w;
    EXPECT_NE(w.find("triangle 1"), std::string::npos) << w;
  }
  PlateMesh n = RectangularPlate(1, 1, 2, 2);
  n.velocities.pop_back();
  PlateBody q("q", Static(n));
  EXPECT_THROW(q.SetTime(0), Error);
  EXPECT_THROW(RectangularPlate(0, 1, 2, 2), Error);
}

// Normal plate (alpha = 90): drag only, lateral forces vanish by symmetry; power = -F.U for a
// rigid translation (checks the per-row body velocities), the probe power agrees roughly.
TEST(NsPlate, TranslatingNormalPlateDragIsSymmetricAndPowerIsForceTimesVelocity) {
  const PlateResult r = PlateRun(PETSC_COMM_WORLD, Coarse(90, false));
  std::printf("alpha 90: C_D %.3f (pressure %.3f), C_L %.4f, Fy %.2e, P %.4f (-F.U %.4f, probes "
              "%.4f), %ld cells, %d steps, %.1f s\n",
              r.cd, r.cd_pressure, r.cl, r.mean_force[1], r.mean_power, -r.mean_force[0],
              r.mean_power_surface, r.cells, r.steps, r.seconds);
  for (const BodyForce& f : r.forces) ASSERT_TRUE(f.total.allFinite() && std::isfinite(f.power));
  // Steady normal flat plate at Re 20 and AR 2: C_D ~ 2-4 (2-D: ~3.2; early times are higher).
  EXPECT_GT(r.cd, 1.5);
  EXPECT_LT(r.cd, 6.0);
  EXPECT_GT(r.cd_pressure, 0.4 * r.cd);  // thin normal plate: mostly pressure drag
  EXPECT_LT(std::abs(r.mean_force[1]), 0.02 * std::abs(r.mean_force[0]));
  EXPECT_LT(std::abs(r.mean_force[2]), 0.02 * std::abs(r.mean_force[0]));
  // U = (1, 0, 0) from t = 0 on (the solid momentum is constant): P = -F . U exactly for the
  // forcing power, every step.
  for (size_t k = 0; k < r.forces.size(); ++k)
    EXPECT_NEAR(r.forces[k].power, -r.forces[k].total[0], 1e-9 * r.forces[k].total.norm());
  // The probe power misses most of the viscous part on this grid; it must still be positive.
  EXPECT_GT(r.mean_power_surface, 0);
}

// alpha = 45: the pressure force on a flat plate is normal to it (C_L,p = C_D,p) and friction
// along it adds drag and removes lift, so 0 < C_L < C_D; the span is symmetric about y = 0,
// so Fy vanishes.
TEST(NsPlate, TranslatingPlateAt45DegreesHasLiftAndSymmetricSpan) {
  const PlateResult r = PlateRun(PETSC_COMM_WORLD, Coarse(45, false));
  std::printf("alpha 45: C_D %.3f C_L %.3f (pressure %.3f %.3f), Fy %.2e, %.1f s\n", r.cd, r.cl,
              r.cd_pressure, r.cl_pressure, r.mean_force[1], r.seconds);
  for (const BodyForce& f : r.forces) ASSERT_TRUE(f.total.allFinite());
  EXPECT_GT(r.cl, 0.3);
  EXPECT_GT(r.cd, r.cl);
  EXPECT_NEAR(r.cl_pressure, r.cd_pressure, 0.05 * r.cd_pressure);
  EXPECT_LT(std::abs(r.mean_force[1]), 0.02 * r.mean_force.norm());
}

// Revolving plate (alpha 45, about -z through the origin): lift up, drag against the motion,
// and for a rigid rotation P = -sum f . (omega x x) = -omega . M about the axis (up to the
// body velocity being taken at the nearest plate point, O(h / r)).
TEST(NsPlate, RevolvingPlatePowerIsMinusOmegaDotMoment) {
  PlateCase c = Coarse(45, true);
  c.t_end = 1.2;
  c.t_mean = 0.6;
  const PlateResult r = PlateRun(PETSC_COMM_WORLD, c);
  const Eigen::Vector3d omega(0, 0, -1.0 / (0.25 + 0.75 * c.span));
  Eigen::Vector3d mean_m = Eigen::Vector3d::Zero();
  int n = 0;
  for (size_t k = 0; k < r.forces.size(); ++k)
    if (r.time[k] >= c.t_mean - 1e-9) mean_m += r.forces[k].moment, ++n;
  mean_m /= n;
  std::printf("revolving 45: C_L %.3f, Fz %.3f, P %.4f, -omega.M %.4f, P probes %.4f, %.1f s\n",
              r.cl, r.mean_force[2], r.mean_power, -omega.dot(mean_m), r.mean_power_surface,
              r.seconds);
  for (const BodyForce& f : r.forces) ASSERT_TRUE(f.total.allFinite() && f.moment.allFinite());
  EXPECT_GT(r.mean_force[2], 0.1);  // lift
  EXPECT_GT(r.mean_power, 0);        // the wing does work on the fluid
  EXPECT_NEAR(r.mean_power, -omega.dot(mean_m), 0.05 * r.mean_power);
}

// At a fixed grid the momentum-balance force must converge as the step shrinks, not drift.
// The force includes the projection's impulse at cut faces, and only points within half a step
// of the plate are forced (Solver::Step, ImmersedBoundary::AddSharpPlateRows); without either
// the revolving plate's C_D falls roughly as dt while the pressure probes stay put.
TEST(NsPlate, RevolvingPlateForceDoesNotDriftWithTheTimeStep) {
  PlateCase c = Coarse(45, true);
  c.t_end = 1.2;
  c.t_mean = 0.6;
  c.cfl = 0.5;
  const PlateResult coarse = PlateRun(PETSC_COMM_WORLD, c);
  c.cfl = 0.125;
  const PlateResult fine = PlateRun(PETSC_COMM_WORLD, c);
  std::printf("CFL 0.5 -> 0.125: C_D,mov %.4f -> %.4f, C_L %.4f -> %.4f, P %.4f -> %.4f\n",
              coarse.cd_moving, fine.cd_moving, coarse.cl, fine.cl, coarse.mean_power,
              fine.mean_power);
  EXPECT_NEAR(fine.cd_moving, coarse.cd_moving, 0.04 * coarse.cd_moving);
  EXPECT_NEAR(fine.cl, coarse.cl, 0.04 * coarse.cl);
  EXPECT_NEAR(fine.mean_power, coarse.mean_power, 0.04 * coarse.mean_power);
}

// Two grids (h = c/6, c/8, dt ~ h): mean drag and lift of the 45 deg plate change by less than
// the coarse-grid tolerance; the three-grid study (< 3 % on the last refinement) is
// `wingbeat cfd plate-study`.
TEST(NsPlate, TwoGridChangeOfTheMeanForceIsSmall) {
  PlateCase c = Coarse(45, false);
  const PlateStudy st = PlateGridStudy(PETSC_COMM_WORLD, c, {1.0 / 6, 1.0 / 8});
  std::printf("two grids: C_D %.3f -> %.3f, C_L %.3f -> %.3f, |dF|/|F| %.2f%%\n", st.runs[0].cd,
              st.runs[1].cd, st.runs[0].cl, st.runs[1].cl, 100 * st.change[0]);
  EXPECT_LT(st.change[0], 0.15);
}

// Clap: two parallel plates (normals along x) approach each other at 0.5 U each until the gap
// is a third of a cell, then overlap; the solver must neither fail nor produce NaN.
TEST(NsPlate, TwoPlatesCloserThanACellDoNotFail) {
  const double h = 1.0 / 8;
  std::array<Axis, 3> axes{Axis::Stretched(-2, 2, -0.75, 0.75, h, 1.3),
                           Axis::Stretched(-2, 2, -0.75, 0.75, h, 1.3),
                           Axis::Stretched(-2, 2, -0.75, 0.75, h, 1.3)};
  std::array<std::array<BoundaryCondition, 2>, 3> bc;
  Grid grid(PETSC_COMM_WORLD, axes, bc);
  SolverOptions o;
  o.re = 20;
  o.dt = 0.25 * h;
  o.cfl_max = 2;
  Solver s(grid, o);
  // Body frame: the plate in the y-z plane (chord along z, span along y, normal x).
  PlateMesh m = RectangularPlate(1, 1, 6, 6);
  for (auto& v : m.vertices) v = Eigen::Vector3d(0, v.y() - 0.5, v.x());
  const double x0 = 0.15, speed = 0.5;
  for (int side = 0; side < 2; ++side) {
    const double sgn = side ? 1 : -1;
    s.AddPlate(side ? "right" : "left", [m, sgn, x0, speed](double t, PlateMesh& out) {
      out = m;
      for (size_t v = 0; v < out.vertices.size(); ++v) {
        out.vertices[v].x() += sgn * (x0 - speed * t);
        out.velocities[v] = Eigen::Vector3d(-sgn * speed, 0, 0);
      }
    });
  }
  // Gap 2 (x0 - speed t) reaches h / 3 at t = (x0 - h / 6) / speed.
  const double t_end = (x0 - h / 6) / speed;
  ASSERT_NO_THROW(s.Run(t_end));
  const double gap = 2 * (x0 - speed * s.time());
  std::printf("clap: gap %.3f h after %d steps, F_left %.3f F_right %.3f\n", gap / h, s.step(),
              s.history().back().forces[0].total[0], s.history().back().forces[1].total[0]);
  EXPECT_LT(gap, 0.5 * h);
  EXPECT_GT(gap, 0.0);
  for (const StepRecord& rec : s.history())
    for (const BodyForce& f : rec.forces) ASSERT_TRUE(f.total.allFinite() && f.pressure.allFinite());
  EXPECT_TRUE(std::isfinite(s.MaxVelocity()));
}

}  // namespace wingbeat::ns
