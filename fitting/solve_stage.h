#pragma once
// The solver settings every stage of FrameFitter::Fit solves its problem with (body, wings,
// the hindwing fold): dense normal Cholesky, the options' iterations, threads and tolerance.

#include <ceres/ceres.h>

#include "fitting/frame_fitter.h"

namespace wingbeat::fitting {

inline ceres::Solver::Summary SolveProblem(ceres::Problem* problem,
                                           const FrameFitterOptions& options) {
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.num_threads = options.num_threads;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.parameter_tolerance = 1e-9;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, problem, &summary);
  return summary;
}

}  // namespace wingbeat::fitting
