#pragma once
// Calibration-target images: a chessboard or a circle grid on glass, backlit (dark features on
// bright), in poses around the insect volume, written in the layout of docs/formats.md.
//
// World-frame contract: the renderer's world W (Z up, mm) is the calibrated world of
// docs/formats.md. Pose 0 (the reference, seen by every camera) has its target-frame origin at
// W's origin and is a level target rotated only about a horizontal axis, so "the reference pose
// rotated by the smallest rotation that makes gravity −Z" is W itself. For a board whose colours
// fix its frame (ColourFrameFromTarget), that frame, z toward the cameras, takes the place of the
// target frame.
//
// Cameras see a target from the side its z axis points away from (OpenCV's convention: z into
// the scene), so OpenCV's detected corner order maps to the target frame without mirroring.
// The reference pose's z is therefore −(1,1,1)/√3 for cameras on +X, +Y, +Z.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "calib/camera.h"
#include "core/progress.h"
#include "synth/imaging.h"

namespace wingbeat::synth {

enum class TargetType { kChessboard, kCirclesSymmetric, kCirclesAsymmetric };
const char* TargetTypeName(TargetType type);  // the docs/formats.md spelling
TargetType TargetTypeFromName(const std::string& name);

struct TargetSpec {
  TargetType type = TargetType::kChessboard;
  int rows = 6;               // inner corners (chessboard) or circles, along y
  int cols = 8;               // ... along x
  double pitch_mm = 0.25;
  double circle_diameter = 0.5;   // fraction of the pitch
  double dark_transmittance = 0.03;  // chrome on glass
  void Check() const;
  // Feature points in the target frame (z = 0), in OpenCV's order: row by row, x along cols.
  std::vector<Eigen::Vector3d> FeaturePoints() const;
  Eigen::Vector3d Centre() const;  // centre of the feature grid, target frame
  // Corners of the whole printed pattern (chessboard border squares / circle extents).
  std::vector<Eigen::Vector3d> Outline() const;
};

// The reference pose (world_from_target): origin at W's origin; the level target (x, y, z =
// X, Y, Z of W) turned about the horizontal axis ∝ up × z so that its z axis becomes `z_W`.
Rigid3d ReferenceTargetPose(const Eigen::Vector3d& z_W, const Eigen::Vector3d& up_W);

// For a chessboard whose colours fix its frame (exactly one of cols, rows even; CONVENTIONS.md
// §1a): the map from the target frame into the §1a frame of a camera that sees the target from
// the side its z points away from (as every camera here does): origin at the inner corner
// touching the other dark corner square, the axis along that side and z reversed. nullopt for
// other targets.
std::optional<Rigid3d> ColourFrameFromTarget(const TargetSpec& spec);

struct TargetPoseOptions {
  int num_poses = 15;
  double max_view_angle_deg = 65;   // a camera sees a pose within this angle of the normal
  double margin_px = 12;            // the whole pattern must lie this far inside the image
  double min_feature_spacing_px = 16;  // neighbouring corners/circles at least this far apart
  double position_jitter_mm = 0.35; // poses scatter around the view centre
  double tilt_jitter_deg = 12;
  double spin_jitter_deg = 20;      // in-plane rotation
  uint64_t seed = 11;
  void Check() const;
};

// Front-side view within the angle and the whole pattern (plus margin) inside the image.
bool CameraSeesTarget(const Camera& camera, const TargetSpec& spec,
                      const Rigid3d& world_from_target, const TargetPoseOptions& options);

// Pose 0 is the reference (must be seen by all cameras, else Error); the others are seen by at
// least two cameras, aimed in turn at all three and at each pair of cameras.
std::vector<Rigid3d> MakeTargetPoses(const CameraRig& rig, const TargetSpec& spec,
                                     const Rigid3d& reference, const TargetPoseOptions& options);

// One target image (CV_8U / CV_16U); `signal` as in ComposeFrame.
cv::Mat RenderTarget(const Camera& camera, const TargetSpec& spec,
                     const Rigid3d& world_from_target, const ImagingOptions& imaging,
                     uint64_t seed, cv::Mat* signal = nullptr);

// Writes dir/calibration_images.json and dir/<camera>/pose_XX.png for every camera that sees
// each pose. `gravity_W` is written in the reference pose's target frame. Returns the number
// of images written.
int WriteCalibrationImages(const std::filesystem::path& dir, const CameraRig& rig,
                           const TargetSpec& spec, const std::vector<Rigid3d>& poses,
                           const TargetPoseOptions& pose_options, const ImagingOptions& imaging,
                           const Eigen::Vector3d& gravity_W, uint64_t seed,
                           const Progress& progress = Progress());

}  // namespace wingbeat::synth
