// 1 vs 2 ranks: run under `mpirun -n 2` (ctest: ns_tests_mpi2), the same sphere start-up on
// PETSC_COMM_WORLD and, on rank 0, on PETSC_COMM_SELF; drag histories agree to ~1e-6.
#include <cmath>

#include <gtest/gtest.h>
#include <petscsys.h>

#include "solver_bridge/ns/field_sampler.h"
#include "solver_bridge/ns/solver.h"
#include "solver_bridge/ns/validation.h"

namespace wingbeat::ns {

TEST(NsMpi, OneAndTwoRanksGiveTheSameForceHistory) {
  PetscOptionsSetValue(nullptr, "-p_ksp_rtol", "1e-11");
  PetscOptionsSetValue(nullptr, "-vel_ksp_rtol", "1e-12");
  int rank = 0, size = 1;
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  const std::vector<double> par = SphereDragHistory(PETSC_COMM_WORLD, 10, 1.0 / 5, 8);
  double worst = 0;
  if (rank == 0) {
    const std::vector<double> ser = SphereDragHistory(PETSC_COMM_SELF, 10, 1.0 / 5, 8);
    ASSERT_EQ(ser.size(), par.size());
    for (size_t k = 0; k < ser.size(); ++k)
      worst = std::max(worst, std::abs(ser[k] - par[k]) / std::abs(ser[k]));
    std::printf("ranks %d: C_D(step 8) %.8f (1 rank) %.8f (%d ranks), max rel diff %.2e\n", size,
                ser.back(), par.back(), size, worst);
    EXPECT_LT(worst, 1e-6);
  }
  PetscOptionsClearValue(nullptr, "-p_ksp_rtol");
  PetscOptionsClearValue(nullptr, "-vel_ksp_rtol");
  MPI_Barrier(PETSC_COMM_WORLD);
}

// A moving plate (plate.h, alpha 45): Fx, Fz and power per step on 1 and 2 ranks.
TEST(NsMpi, PlateForceHistoryIsTheSameOnOneAndTwoRanks) {
  PetscOptionsSetValue(nullptr, "-p_ksp_rtol", "1e-11");
  PetscOptionsSetValue(nullptr, "-vel_ksp_rtol", "1e-12");
  int rank = 0, size = 1;
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  const std::vector<double> par = PlateForceHistory(PETSC_COMM_WORLD, 6);
  if (rank == 0) {
    const std::vector<double> ser = PlateForceHistory(PETSC_COMM_SELF, 6);
    ASSERT_EQ(ser.size(), par.size());
    double worst = 0, scale = 0;
    for (double v : ser) scale = std::max(scale, std::abs(v));
    for (size_t k = 0; k < ser.size(); ++k)
      worst = std::max(worst, std::abs(ser[k] - par[k]) / scale);
    std::printf("plate, ranks %d: Fz(step 6) %.8f (1 rank) %.8f, max rel diff %.2e\n", size,
                ser[ser.size() - 2], par[par.size() - 2], worst);
    EXPECT_LT(worst, 1e-6);
    for (double v : ser) EXPECT_TRUE(std::isfinite(v));
  }
  PetscOptionsClearValue(nullptr, "-p_ksp_rtol");
  PetscOptionsClearValue(nullptr, "-vel_ksp_rtol");
  MPI_Barrier(PETSC_COMM_WORLD);
}

// Grid sequencing's sampler (field_sampler.h) on every rank: a linear velocity and pressure on a
// stretched MAC grid come back exactly (trilinear interpolation of a linear field), each
// component from its own staggered positions (a half-cell slip in any would miss by ~|A| h/2);
// beyond the outermost samples, the nearest. On two ranks each rank samples the whole field.
TEST(NsMpi, FieldSamplerReturnsALinearFieldExactlyOnEveryRank) {
  std::array<Axis, 3> axes = {Axis::Stretched(-4, 5, -1, 1.5, 0.25, 1.3),
                              Axis::Stretched(-3, 3, -0.5, 0.5, 0.2, 1.25),
                              Axis::Stretched(-5, 4, -1, 1, 0.25, 1.2)};
  std::array<std::array<BoundaryCondition, 2>, 3> bc;
  for (auto& a : bc)
    for (auto& b : a) b.velocity = Eigen::Vector3d(0.2, -0.1, 0.3);
  Grid grid(PETSC_COMM_WORLD, axes, bc);
  Eigen::Matrix3d A;
  A << 0.3, -0.2, 0.1, 0.5, 0.05, -0.4, -0.25, 0.15, 0.2;
  const Eigen::Vector3d b(0.2, -0.1, 0.3);
  auto u = [&](const Eigen::Vector3d& x) -> Eigen::Vector3d { return A * x + b; };
  auto p = [](const Eigen::Vector3d& x) { return 1.5 - 0.7 * x.x() + 0.2 * x.y() + 0.9 * x.z(); };
  SolverOptions o;
  o.re = 10;
  Solver solver(grid, o);
  solver.SetStartTime(2.5);
  solver.SetInitialVelocity(u);
  solver.SetPressure(p);
  const FieldSampler sampler(solver);
  EXPECT_DOUBLE_EQ(sampler.time(), 2.5);
  double worst_u = 0, worst_p = 0;
  // Points inside the outermost samples (the boundary faces hold the bc, not the field).
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d x(-2.5 + 5.5 * std::fmod(0.37 * k, 1.0),
                            -2.0 + 4.0 * std::fmod(0.61 * k + 0.1, 1.0),
                            -3.5 + 6.5 * std::fmod(0.83 * k + 0.3, 1.0));
    worst_u = std::max(worst_u, (sampler.Velocity(x) - u(x)).norm());
    worst_p = std::max(worst_p, std::abs(sampler.Pressure(x) - p(x)));
  }
  EXPECT_LT(worst_u, 1e-12);
  EXPECT_LT(worst_p, 1e-12);
  // Beyond the domain: the outermost pressure sample (a cell centre), not an extrapolation.
  const Eigen::Vector3d far(-40, 0.05, 0.05);
  const Eigen::Vector3d x0(grid.axis(0).xc(0), 0.05, 0.05);
  EXPECT_NEAR(sampler.Pressure(far), sampler.Pressure(x0), 1e-12);
  EXPECT_GT(std::abs(sampler.Pressure(far) - p(far)), 1);
  // The start time is for before the first step only.
  solver.Step();
  EXPECT_THROW(solver.SetStartTime(0), Error);
  EXPECT_NEAR(solver.time(), 2.5 + solver.history().back().dt, 1e-12);
}

}  // namespace wingbeat::ns
