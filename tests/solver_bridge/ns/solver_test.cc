// Solver mechanics: checkpoint/restart, step checks, grid stretching, sphere drag (coarse).
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>
#include <petscsys.h>

#include "solver_bridge/ns/solver.h"
#include "solver_bridge/ns/validation.h"
#include "tests/test_support.h"

namespace wingbeat::ns {
namespace {

std::array<std::array<BoundaryCondition, 2>, 3> Periodic() {
  std::array<std::array<BoundaryCondition, 2>, 3> bc;
  for (auto& a : bc)
    for (auto& s : a) s.type = BcType::kPeriodic;
  return bc;
}

std::unique_ptr<Grid> Box(int n) {
  const double L = 2 * M_PI;
  return std::make_unique<Grid>(PETSC_COMM_WORLD,
                                std::array<Axis, 3>{Axis::Uniform(0, L, n, true),
                                                    Axis::Uniform(0, L, n, true),
                                                    Axis::Uniform(0, L, n, true)},
                                Periodic());
}

Eigen::Vector3d Tg3(const Eigen::Vector3d& x) {
  return {std::sin(x[0]) * std::cos(x[1]) * std::cos(x[2]),
          -std::cos(x[0]) * std::sin(x[1]) * std::cos(x[2]), 0};
}

}  // namespace

TEST(NsGrid, StretchedAxisReachesFarFieldSmoothly) {
  const Axis a = Axis::Stretched(-20, 30, -0.75, 1.75, 1.0 / 16, 1.12);
  EXPECT_DOUBLE_EQ(a.lo(), -20);
  EXPECT_DOUBLE_EQ(a.hi(), 30);
  EXPECT_NEAR(a.MinWidth(), 1.0 / 16, 1e-12);
  for (int i = 1; i < a.n(); ++i) {
    const double r = a.dx(i) / a.dx(i - 1);
    EXPECT_LE(r, 1.12 + 1e-9);
    EXPECT_GE(r, 1 / 1.12 - 1e-9);
  }
}

TEST(NsSolver, CheckpointRestartReproducesTheRun) {
  test::ScratchDir dir("ns_ckpt");
  const std::string ck = (dir / "state.bin").string();
  auto g = Box(12);
  SolverOptions o;
  o.re = 50;
  o.dt = 0.1;
  std::vector<double> ref;
  {
    Solver s(*g, o);
    s.SetInitialVelocity(Tg3);
    for (int k = 0; k < 3; ++k) s.Step();
    s.SaveCheckpoint(ck);
    for (int k = 0; k < 3; ++k) s.Step();
    for (int c = 0; c < 3; ++c) {
      double v;
      VecNorm(s.velocity(c), NORM_2, &v);
      ref.push_back(v);
    }
  }
  Solver r(*g, o);
  r.LoadCheckpoint(ck);
  EXPECT_EQ(r.step(), 3);
  for (int k = 0; k < 3; ++k) r.Step();
  for (int c = 0; c < 3; ++c) {
    double v;
    VecNorm(r.velocity(c), NORM_2, &v);
    EXPECT_NEAR(v, ref[c], 1e-9 * (1 + ref[c]));
  }
  EXPECT_THROW(r.LoadCheckpoint((dir / "missing.bin").string()), Error);
}

TEST(NsSolver, CflCheckStopsWithAMessage) {
  auto g = Box(8);
  SolverOptions o;
  o.dt = 5.0;  // CFL ~ 6
  Solver s(*g, o);
  s.SetInitialVelocity(Tg3);
  try {
    s.Step();
    FAIL() << "expected a CFL error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("CFL"), std::string::npos) << e.what();
  }
}

TEST(NsSolver, NanIsReportedAsDivergence) {
  auto g = Box(8);
  SolverOptions o;
  o.dt = 0.1;
  Solver s(*g, o);
  s.SetInitialVelocity([](const Eigen::Vector3d& x) {
    return x[0] < 1 ? Eigen::Vector3d(NAN, 0, 0) : Eigen::Vector3d::Zero();
  });
  try {
    s.Step();
    FAIL() << "expected a divergence error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("diverged"), std::string::npos) << e.what();
  }
}

TEST(NsSolver, AdaptiveStepKeepsCflNearTarget) {
  auto g = Box(16);
  SolverOptions o;
  o.dt = 0.02;
  o.adaptive_dt = true;
  o.cfl_target = 0.5;
  Solver s(*g, o);
  s.SetInitialVelocity(Tg3);
  for (int k = 0; k < 15; ++k) s.Step();
  EXPECT_NEAR(s.history().back().cfl, 0.5, 0.2);
  EXPECT_LT(s.history().back().max_div, 1e-6);
}

}  // namespace wingbeat::ns

namespace wingbeat::ns {

// Coarse sphere (8 cells per D, far field 8 D, t = 6): within 10% of White (1991) at Re = 10;
// the fine study (16 cells per D, far field 20 D) is `wingbeat cfd validate`.
TEST(NsSphere, CoarseDragNearWhiteAtRe10) {
  SphereCase c;
  c.re = 10;
  c.h = 1.0 / 8;
  c.far = 8;
  c.ratio = 1.2;
  c.t_end = 6;
  const SphereResult r = SphereDrag(PETSC_COMM_WORLD, c);
  std::printf("Re 10: C_D %.4f (White %.4f, %+.2f%%), C_D,p %.4f, drift %.2f%%, %ld cells\n", r.cd,
              r.cd_white, 100 * r.rel_error, r.cd_pressure, 100 * r.cd_drift, r.cells);
  EXPECT_LT(std::abs(r.rel_error), 0.10);
  EXPECT_GT(r.cd_pressure, 0.15 * r.cd);
  EXPECT_LT(r.cd_pressure, 0.6 * r.cd);
}

}  // namespace wingbeat::ns
