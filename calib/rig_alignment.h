#pragma once
// The rigid transform between the worlds of two calibrations of the same cameras: e.g. the
// synthetic renderer's true cameras and a bundle adjustment of its target images, whose world
// is the target's (origin and axes where the board labelling put them). Points known in the
// first world are projected by its cameras, triangulated by the second rig's cameras, and
//   to_from_from = argmin_{R,t} Σ_i |R x_i + t − y_i|²   (Kabsch / Umeyama, no scale: both
// calibrations are metric). Used to start synthetic fits from the truth, and to score them.

#include <filesystem>
#include <vector>

#include "calib/camera.h"
#include "core/geometry.h"
#include "core/kinematic_series.h"
#include "core/morphology.h"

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

// A synthetic recording's true cameras: cameras_true.json beside its truth file.
std::filesystem::path TrueCamerasBeside(const std::filesystem::path& truth_file);

// The truth's world → the calibration's world of a synthetic recording (`wingbeat fit
// --guess-from-truth` and the GUI's "Guess from truth"): the truth's head, abdomen tip and both
// hinges of every 10th frame, projected by the true cameras, triangulated by the calibration,
// aligned by AlignRigWorlds. x_calibration = to_from_from * x_truth.
RigAlignment CalibrationFromTruth(const KinematicSeries& truth, const BodyMorphology& body,
                                  const CameraRig& true_cameras, const CameraRig& calibration);

}  // namespace wingbeat
