#pragma once
// A solver's velocity and pressure, gathered onto every rank, sampled anywhere by trilinear
// interpolation on the MAC grid: u_c between the c-faces (face coordinates along axis c, cell
// centres across), p between the cell centres; points beyond the outermost sample points take
// the nearest one. Used to start a run on a finer grid from a coarser one's flow (grid
// sequencing, ns_backend.cc): the finer solver's first projection makes the sampled field
// divergence-free on its own grid. Every rank holds the whole coarse field (32 bytes a cell:
// 10 MB for the fine preset's c̄/5 grid), which keeps the sampling free of communication.

#include <array>
#include <vector>

#include <Eigen/Core>

#include "solver_bridge/ns/solver.h"

namespace wingbeat::ns {

class FieldSampler {
 public:
  explicit FieldSampler(const Solver& solver);  // collective over the solver's communicator

  Eigen::Vector3d Velocity(const Eigen::Vector3d& x) const;
  double Pressure(const Eigen::Vector3d& x) const;
  double time() const { return time_; }

 private:
  // Field f (0..2 velocity, 3 pressure) at x.
  double Sample(int f, const Eigen::Vector3d& x) const;

  std::array<int, 3> n_{};
  // Sample coordinates per field and axis: faces xf(i+1) along the component's own axis, cell
  // centres otherwise.
  std::array<std::array<std::vector<double>, 3>, 4> coord_;
  std::array<std::vector<double>, 4> values_;  // natural order i + n0 (j + n1 k)
  double time_ = 0;
};

}  // namespace wingbeat::ns
