#pragma once
// The rigid transform between the worlds of two calibrations of the same cameras: e.g. the
// synthetic renderer's true cameras and a bundle adjustment of its target images, whose world
// is the target's (origin and axes where the board labelling put them). Points known in the
// first world are projected by its cameras, triangulated by the second rig's cameras, and
//   to_from_from = argmin_{R,t} Σ_i |R x_i + t − y_i|²   (Kabsch / Umeyama, no scale: both
// calibrations are metric). Used to start synthetic fits from the truth, and to score them.

#include <vector>

#include "calib/camera.h"
#include "core/geometry.h"

namespace wingbeat {

struct RigAlignment {
  Rigid3d to_from_from;   // x_to = to_from_from * x_from
  double rms_mm = 0;      // residual of the aligned points
  int points = 0;
};

// `points_from`: at least three non-collinear points in the first rig's world that every camera
// of both rigs sees. The rigs must have the same cameras in the same order.
RigAlignment AlignRigWorlds(const CameraRig& from, const CameraRig& to,
                            const std::vector<Eigen::Vector3d>& points_from);

}  // namespace wingbeat
