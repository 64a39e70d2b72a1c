// Periodicity of a flapping plate (issue: the NS aero run's cycle-mean force kept growing).
#include <cmath>
#include <cstdlib>

#include <gtest/gtest.h>
#include <petscsys.h>

#include <Eigen/Geometry>

#include "solver_bridge/ns/plate.h"
#include "solver_bridge/ns/solver.h"
#include "tests/solver_bridge/ns/clap_box.h"

namespace wingbeat::ns {
namespace {

struct FlapCase {
  double h = 0.25, re = 10, period = 4, amplitude = 1, pitch_deg = 45;
  double near = 1.5, far = 2, ratio = 1.3;
  int cycles = 3;
  bool adaptive = false, outflow = false;
  double dt = 0;  // 0: 0.4 h / u_max
};

struct CycleStats {
  std::vector<Eigen::Vector3d> mean_force;  // per cycle
  std::vector<double> ke, momentum_z, max_div;  // fluid at the end of each cycle
  std::vector<double> p_spread;  // Solver::PressureSpread at the end of each cycle
};

// Fluid kinetic energy and z momentum (volume-weighted over the MAC control volumes).
void FluidIntegrals(const Solver& s, double* ke, double* mz) {
  const Grid& g = s.grid();
  const auto lo = g.lo(), m = g.m();
  double loc[2] = {0, 0};
  for (int c = 0; c < 3; ++c) {
    VecArray a(s.velocity(c), true);
    const View v = g.OwnedView(a.data());
    for (PetscInt k = lo[2]; k < lo[2] + m[2]; ++k)
      for (PetscInt j = lo[1]; j < lo[1] + m[1]; ++j)
        for (PetscInt i = lo[0]; i < lo[0] + m[0]; ++i) {
          const PetscInt idx[3] = {i, j, k};
          if (g.IsBoundaryFace(c, idx[c])) continue;
          double V = 1;
          for (int d = 0; d < 3; ++d) V *= g.CvWidth(c, d, int(idx[d]));
          loc[0] += 0.5 * v(i, j, k) * v(i, j, k) * V;
          if (c == 2) loc[1] += v(i, j, k) * V;
        }
  }
  double glob[2];
  MPI_Allreduce(loc, glob, 2, MPI_DOUBLE, MPI_SUM, g.comm());
  *ke = glob[0];
  *mz = glob[1];
}

// A rigid flat plate (chord 1 along x, span 1 along y) sweeping along x, x_c = A cos(w t),
// pitching about its span axis by pitch * sin(w t) (wing-like: a net vertical force), in a
// closed box (Dirichlet u = 0 all round) or with an outflow face at z high.
CycleStats Flap(const FlapCase& fc) {
  const double h = fc.h, N = fc.near;
  std::array<Axis, 3> axes{Axis::Stretched(-N - fc.amplitude - fc.far, N + fc.amplitude + fc.far,
                                           -N - fc.amplitude, N + fc.amplitude, h, fc.ratio),
                           Axis::Stretched(-N - fc.far, N + fc.far, -N, N, h, fc.ratio),
                           Axis::Stretched(-N - fc.far, N + fc.far, -N, N, h, fc.ratio)};
  std::array<std::array<BoundaryCondition, 2>, 3> bc;
  if (fc.outflow) bc[2][1].type = BcType::kOutflow;
  Grid grid(PETSC_COMM_WORLD, axes, bc);
  const double w = 2 * M_PI / fc.period, umax = fc.amplitude * w + 0.5 * w * fc.pitch_deg / 57.3;
  SolverOptions o;
  o.re = fc.re;
  o.dt = fc.dt > 0 ? fc.dt : 0.4 * h / umax;
  o.cfl_max = 2;
  o.adaptive_dt = fc.adaptive;
  o.cfl_target = 0.4;
  Solver s(grid, o);
  PlateMesh m = RectangularPlate(1, 1, 6, 6);
  for (auto& v : m.vertices) v.y() -= 0.5;
  const double A = fc.amplitude, beta = fc.pitch_deg * M_PI / 180;
  auto motion = std::make_shared<FunctionMotion>([A, w, beta](double t) {
    RigidState st;
    const double th = beta * std::sin(w * t);
    st.pose = Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(th, Eigen::Vector3d::UnitY())),
                      Eigen::Vector3d(A * std::cos(w * t), 0, 0));
    st.velocity = Eigen::Vector3d(-A * w * std::sin(w * t), 0, 0);
    st.omega = Eigen::Vector3d(0, beta * w * std::cos(w * t), 0);
    return st;
  });
  s.AddPlate("plate", RigidPlateCallback(m, motion));
  CycleStats out;
  for (int cyc = 0; cyc < fc.cycles; ++cyc) {
    const size_t first = s.history().size();
    s.Run((cyc + 1) * fc.period);
    // Time-weighted mean (trapezoid in time between the step records).
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double tsum = 0, dmax = 0;
    for (size_t k = first; k < s.history().size(); ++k) {
      const StepRecord& r = s.history()[k];
      sum += r.dt * r.forces[0].total;
      tsum += r.dt;
      dmax = std::max(dmax, r.max_div);
    }
    out.mean_force.push_back(sum / tsum);
    double ke, mz;
    FluidIntegrals(s, &ke, &mz);
    out.ke.push_back(ke);
    out.momentum_z.push_back(mz);
    out.max_div.push_back(dmax);
    out.p_spread.push_back(s.PressureSpread());
  }
  return out;
}

void Print(const char* what, const CycleStats& st) {
  for (size_t k = 0; k < st.mean_force.size(); ++k)
    std::printf("%s cycle %zu: F = (%.5f, %.5f, %.5f), KE %.5f, Pz %.5f, p half-range %.4f, max "
                "div %.2e\n", what, k + 1, st.mean_force[k].x(), st.mean_force[k].y(),
                st.mean_force[k].z(), st.ke[k], st.momentum_z[k], st.p_spread[k], st.max_div[k]);
}

// A wing-like plate (chord 1 along x, span along y from y = r0 to r0 + span) flapping about
// the z axis through the origin, phi(t) = (Phi/2) cos(w t), pitched about its span axis by
// pitch * sin(w t) (a net vertical force); its root reaches into a fixed sphere of radius
// `sphere` at the origin (the insect's body) when sphere > 0. Closed box. Mean force of the
// plate per cycle.
struct HingeCase {
  double h = 0.25, re = 10, period = 7, stroke_deg = 120, pitch_deg = 45;
  double r0 = 0.1, span = 1.5, sphere = 0.35, far = 2, ratio = 1.3;
  int cycles = 3;
};
CycleStats HingedFlap(const HingeCase& hc) {
  const double h = hc.h, R = hc.r0 + hc.span + 0.5;
  std::array<Axis, 3> axes{Axis::Stretched(-R - hc.far, R + hc.far, -R, R, h, hc.ratio),
                           Axis::Stretched(-R - hc.far, R + hc.far, -R, R, h, hc.ratio),
                           Axis::Stretched(-1 - hc.far, 1 + hc.far, -1, 1, h, hc.ratio)};
  std::array<std::array<BoundaryCondition, 2>, 3> bc;
  Grid grid(PETSC_COMM_WORLD, axes, bc);
  const double w = 2 * M_PI / hc.period, amp = 0.5 * hc.stroke_deg * M_PI / 180,
               beta = hc.pitch_deg * M_PI / 180;
  const double umax = amp * w * (hc.r0 + hc.span) + 0.5 * beta * w;
  SolverOptions o;
  o.re = hc.re;
  o.dt = 0.4 * h / umax;
  o.cfl_max = 2;
  Solver s(grid, o);
  PlateMesh m = RectangularPlate(1, hc.span, 4, 8);
  for (auto& v : m.vertices) v.y() += hc.r0;
  auto motion = std::make_shared<FunctionMotion>([amp, w, beta](double t) {
    RigidState st;
    const double phi = amp * std::cos(w * t), th = beta * std::sin(w * t);
    const Eigen::Matrix3d Rz = Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    st.pose = Rigid3d(Eigen::Quaterniond(Rz * Eigen::AngleAxisd(th, Eigen::Vector3d::UnitY())),
                      Eigen::Vector3d::Zero());
    st.omega = -amp * w * std::sin(w * t) * Eigen::Vector3d::UnitZ() +
               Rz * Eigen::Vector3d(0, beta * w * std::cos(w * t), 0);
    return st;
  });
  s.AddPlate("wing", RigidPlateCallback(m, motion));
  if (hc.sphere > 0)
    s.AddBody(std::make_shared<Body>("body", std::make_shared<Sphere>(hc.sphere),
                                     std::make_shared<FixedMotion>()));
  CycleStats out;
  for (int cyc = 0; cyc < hc.cycles; ++cyc) {
    const size_t first = s.history().size();
    s.Run((cyc + 1) * hc.period);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double tsum = 0;
    for (size_t k = first; k < s.history().size(); ++k) {
      sum += s.history()[k].dt * s.history()[k].forces[0].total;
      tsum += s.history()[k].dt;
    }
    out.mean_force.push_back(sum / tsum);
    out.ke.push_back(s.KineticEnergy());
    out.momentum_z.push_back(0);
    out.max_div.push_back(0);
    out.p_spread.push_back(s.PressureSpread());
  }
  return out;
}

}  // namespace

// A wing-like plate flapping about a hinge inside a fixed sphere, h = c/3, closed box, 3
// cycles (~3 s): the cycle-mean wing force must settle from cycle to cycle. The pressure inside
// the solids must not drift (a drift grew the NS aero run's cycle-mean force by tens of per cent
// per cycle). What remains is the small box's start-up transient, whose kinetic energy still
// rises a few per cent per cycle, and a zero-thickness plate's smaller mean force makes that
// drift a larger share: the bound is 20 % between cycles 2 and 3, and the pressure range may not
// grow by more than 30 % from cycle 1 to 3.
TEST(NsPeriodic, HingedFlappingPlateCycleMeanForceSettles) {
  HingeCase hc;
  hc.h = 1.0 / 3;
  hc.far = 1.5;
  hc.cycles = 3;
  const CycleStats st = HingedFlap(hc);
  Print("hinge", st);
  const Eigen::Vector3d &f2 = st.mean_force[1], &f3 = st.mean_force[2];
  const double change = (f3 - f2).norm() / f3.norm();
  std::printf("cycle 2 -> 3 change of the mean force %.2f %%\n", 100 * change);
  EXPECT_LT(change, 0.20);
  EXPECT_LT(st.p_spread[2], 1.3 * st.p_spread[0]);
  EXPECT_LT(f3.z(), -0.15);  // a real vertical force (pitch-reversing stroke), not ~0
}

}  // namespace wingbeat::ns

namespace wingbeat::ns {

// Clap: two mirror-image plates (normals along x, mirror plane x = 0, which is a u-face of the
// symmetric grid) approach each other at 0.5 U each while rising at 0.3 U, until they overlap
// (gap h/3, inside T_eff = 1.05 h). Their forces must mirror each other every step:
// F_x,left = -F_x,right and F_y, F_z, power equal.
TEST(NsPeriodic, ClappingMirrorPlatesHaveMirroredForces) {
  const double h = ClapBox::kH;
  ClapBox box(0.25 * h);
  Solver& s = box.solver;
  const double x0 = 0.15, speed = 0.5;
  AddApproachingPlates(s, x0, speed, 0.3);
  const double t_end = (x0 - h / 6) / speed;
  s.Run(t_end);
  double fmax = 0, err = 0, err_overlap = 0;
  for (const StepRecord& r : s.history()) fmax = std::max(fmax, r.forces[0].total.norm());
  for (const StepRecord& r : s.history()) {
    const BodyForce &l = r.forces[0], &q = r.forces[1];
    const Eigen::Vector3d mirrored(-q.total.x(), q.total.y(), q.total.z());
    const double e = (l.total - mirrored).norm() / fmax;
    err = std::max(err, e);
    if (2 * (x0 - speed * r.time) < 1.05 * h) err_overlap = std::max(err_overlap, e);
  }
  const BodyForce &l = s.history().back().forces[0], &q = s.history().back().forces[1];
  std::printf("clap: %d steps, last F_left (%.4f %.4f %.4f) F_right (%.4f %.4f %.4f), max "
              "mirror error %.2e of max |F| %.3f (overlapping %.2e)\n",
              s.step(), l.total.x(), l.total.y(), l.total.z(), q.total.x(), q.total.y(),
              q.total.z(), err, fmax, err_overlap);
  EXPECT_LT(err, 1e-6);
}

}  // namespace wingbeat::ns

namespace wingbeat::ns {

// Two plates (normals along x) approach each other at 0.5 U each from a gap of one chord
// down to 0.02 c while rising at 0.3 U. The squeeze force between them must not depend on the
// time step at a fixed grid (h = c/8): the fluid in the gap is forced only normal to the
// plates, so it can be squeezed out (ImmersedBoundary::AddSharpPlateRows); held at the plates'
// tangential velocity, the force would double with each halving of the step.
struct SqueezeMeans {
  double wide = 0, narrow = 0;  // mean F_x of the right plate over gaps of 2-4 h and 1-2 h
};
SqueezeMeans Squeeze(double dt_over_h) {
  const double h = ClapBox::kH;
  ClapBox box(dt_over_h * h);
  Solver& s = box.solver;
  const double x0 = 0.5, speed = 0.5;
  AddApproachingPlates(s, x0, speed, 0.3);
  s.Run((x0 - 0.01) / speed);
  SqueezeMeans r;
  int n_wide = 0, n_narrow = 0;
  for (const StepRecord& rec : s.history()) {
    EXPECT_TRUE(rec.forces[1].total.allFinite());
    const double gap = 2 * (x0 - speed * rec.time);
    if (gap <= 4 * h && gap > 2 * h) r.wide += rec.forces[1].total.x(), ++n_wide;
    if (gap <= 2 * h && gap > h) r.narrow += rec.forces[1].total.x(), ++n_narrow;
  }
  r.wide /= n_wide;
  r.narrow /= n_narrow;
  return r;
}

TEST(NsPeriodic, SqueezeForceOfApproachingPlatesDoesNotDriftWithTheStep) {
  const SqueezeMeans a = Squeeze(0.25), b = Squeeze(0.125);
  std::printf("squeeze F_x, gap 2-4 h: %.3f -> %.3f; gap 1-2 h: %.3f -> %.3f (dt h/4 -> h/8)\n",
              a.wide, b.wide, a.narrow, b.narrow);
  EXPECT_GT(a.wide, 0);  // pushed apart: the gap's fluid resists
  EXPECT_NEAR(b.wide, a.wide, 0.12 * a.wide);
  EXPECT_NEAR(b.narrow, a.narrow, 0.12 * a.narrow);
}

}  // namespace wingbeat::ns

namespace wingbeat::ns {

// Two plates in contact (normals along x, 0.16 h apart, the wings pressed together at the
// clap) rising edgewise at 0.5 U, placed so that the tangential velocity points of the plane
// x = h/2 lie between them: the pair must feel the shear of one plate of the same size (both
// outer faces), here within 20 %. Points between plates in contact are forced as the plates'
// own, not left free as a gap: left free, the next points out lie a cell from the plates
// (beyond the half step that forces a point) and the pair feels no tangential force at all.
TEST(NsPeriodic, PlatesInContactRisingEdgewiseFeelTheShearOfOnePlate) {
  const double h = ClapBox::kH, rise = 0.5;
  auto rising = [rise](Solver& s, const char* name, double x) {
    PlateMesh m = RectangularPlate(1, 1, 6, 6);
    for (auto& v : m.vertices) v = Eigen::Vector3d(x, v.y() - 0.5, v.x() - 0.6);
    s.AddPlate(name, [m, rise](double t, PlateMesh& out) {
      out = m;
      for (size_t v = 0; v < out.vertices.size(); ++v) {
        out.vertices[v].z() += rise * t;
        out.velocities[v] = Eigen::Vector3d(0, 0, rise);
      }
    });
  };
  auto mean_fz = [](const Solver& s, int bodies) {
    double f = 0;
    int n = 0;
    for (const StepRecord& r : s.history())
      if (r.time > 0.2) {
        for (int b = 0; b < bodies; ++b) f += r.forces[size_t(b)].total.z();
        ++n;
      }
    return f / n;
  };
  ClapBox one(0.25 * h), pair(0.25 * h);
  rising(one.solver, "single", 0.5 * h);
  rising(pair.solver, "left", 0.5 * h - 0.01);
  rising(pair.solver, "right", 0.5 * h + 0.01);
  one.solver.Run(0.4);
  pair.solver.Run(0.4);
  const double f1 = mean_fz(one.solver, 1), f2 = mean_fz(pair.solver, 2);
  std::printf("rising edgewise: one plate F_z %.4f, two in contact %.4f (sum)\n", f1, f2);
  EXPECT_LT(f1, 0);  // drag against the rise
  EXPECT_NEAR(f2, f1, 0.2 * std::abs(f1));
}

}  // namespace wingbeat::ns
