// Taylor-Green vortex: second-order convergence in space and time (dt ~ h).
#include <gtest/gtest.h>
#include <petscsys.h>

#include "solver_bridge/ns/validation.h"

namespace wingbeat::ns {

TEST(NsTaylorGreen, SecondOrderUniform) {
  const ConvergenceResult c = TaylorGreenConvergence(PETSC_COMM_WORLD, 16, 10, 1.0, 0.4, false);
  for (const auto& r : c.runs) std::printf("n %d dt %.4f L2 %.3e Linf %.3e\n", r.n, r.dt, r.l2, r.linf);
  EXPECT_GT(c.l2_order[1], 1.85);
  EXPECT_GT(c.linf_order[1], 1.8);
}

TEST(NsTaylorGreen, SecondOrderStretched) {
  const ConvergenceResult c = TaylorGreenConvergence(PETSC_COMM_WORLD, 16, 10, 1.0, 0.4, true);
  for (const auto& r : c.runs) std::printf("n %d dt %.4f L2 %.3e Linf %.3e\n", r.n, r.dt, r.l2, r.linf);
  EXPECT_GT(c.l2_order[1], 1.8);
}

}  // namespace wingbeat::ns
