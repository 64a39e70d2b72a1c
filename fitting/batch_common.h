#pragma once
// Small pieces the batch's parts share (fit_batch.h): rotation distances, storing a fit into a
// series frame, and the right wing's φ that wingbeats are counted from.

#include <array>
#include <vector>

#include <Eigen/Geometry>

#include "core/kinematic_series.h"
#include "fitting/frame_fitter.h"
#include "fitting/insect_model.h"

namespace wingbeat::fitting {

// Relative cost margin an alternative fit must win by to replace the one it competes with.
constexpr double kBranchMargin = 0.01;

// A stored quaternion (x, y, z, w) as an Eigen quaternion, normalised.
Eigen::Quaterniond Quat(const std::array<double, 4>& q);

// The angle (rad) of the rotation between a and b.
double RotationAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

// Whether either wing of `a` is more than `deg` from the same wing of `b`.
bool WingsApart(const ModelParameters& a, const ModelParameters& b, double deg);

// A fit into the stored form: angles at β (ψ unwrapped near `psi_ref` when given), the
// covariance's standard deviations, the flag and validity, cost and overlaps.
void StoreFit(const FrameFitResult& r, double beta, const Eigen::Vector3d& up,
              const double* psi_ref, FrameKinematics* f);

// The right wing's φ over the frames (NaN where a frame is not valid): what wingbeats and the
// wingbeat frequency are found from.
void RightWingPhi(const std::vector<FrameKinematics>& frames, std::vector<double>* t,
                  std::vector<double>* phi);

// The mean of a frame's overlaps over its views (0 without any).
double MeanFrameOverlap(const FrameKinematics& f);

}  // namespace wingbeat::fitting
