// 1 vs 2 ranks: run under `mpirun -n 2` (ctest: ns_tests_mpi2), the same sphere start-up on
// PETSC_COMM_WORLD and, on rank 0, on PETSC_COMM_SELF; drag histories agree to ~1e-6.
#include <cmath>

#include <gtest/gtest.h>
#include <petscsys.h>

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

}  // namespace wingbeat::ns
