#pragma once
// The whole calibration job: target detection in every image of a calibration_images.json
// (docs/formats.md), initialisation under weak perspective, joint bundle adjustment, world frame
// and gravity, and a report.
//
// Initialisation. cv::calibrateCamera is ill-conditioned at f ≈ 20 000 px (f and the working
// distance trade off), so: K starts at the manifest's nominal_focal_px with the principal point
// at the image centre and no distortion; each view's target pose comes from planar PnP (IPPE,
// both of its solutions kept, for every relabelling in the target's symmetry group); each pair
// of cameras gets a relative pose by consensus over their shared poses (the hypothesis agreeing
// with most poses); a BFS over the pose graph from the first camera chains them; then each
// pose's target pose and its labels in every camera are chosen to agree with the rig; then
// bundle adjustment (calib/bundle_adjuster.h).
//
// Labels (see calib/target.h): a pose's target frame is the one its anchor camera (the first
// camera in manifest order that saw it) gives, by the board's colours (CONVENTIONS.md §1a:
// origin at a dark corner square, z toward the anchor camera) where they fix the labels, by the
// image rule otherwise; every other camera's view of the pose is relabelled by the symmetry
// element that agrees with the rig (a warning where that contradicts the colours it read).
//
// World frame: the reference pose's target frame (default: the first pose seen by all cameras;
// otherwise the first pose seen by the most cameras), then rotated about its origin by the
// smallest rotation that makes the stated gravity −Z. The saved rig has gravity_W = (0, 0, −1).
// The report states which rule labelled that frame (calib/board_frame.h: WorldFrameRule), and
// warns where it is the image rule.

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "calib/bundle_adjuster.h"
#include "calib/camera.h"
#include "calib/target.h"
#include "core/progress.h"

namespace wingbeat {

enum class ViewStatus { kMissing, kNotFound, kDetected };

struct CalibrationInput {
  std::string origin;  // the manifest (for messages)
  TargetSpec target;
  struct CameraInfo {
    std::string name;
    std::string folder;
    int width = 0, height = 0;
    double nominal_focal_px = 0;
  };
  std::vector<CameraInfo> cameras;
  std::vector<std::string> poses;
  // Gravity: in the reference target frame ("target") or in a named camera's frame.
  std::string gravity_frame = "target";
  Eigen::Vector3d gravity{0, 0, -1};
  std::vector<TargetObservation> observations;  // detected views, points in model order
  std::vector<std::vector<ViewStatus>> status;  // [camera][pose]; empty = derive from observations

  // Reads the manifest (not the images). Errors name the file and field.
  static CalibrationInput LoadManifest(const std::filesystem::path& path);
};

struct CalibrationOptions {
  int reference_pose = -1;           // index into poses; -1: first pose seen by all cameras
  bool fix_distortion = false;       // hold all distortion at zero
  bool fix_intrinsics = false;       // hold K at the nominal values (diagnostics)
  bool estimate_k2_k3 = false;
  bool estimate_tangential = false;  // see BundleAdjusterOptions
  double focal_prior_sigma_rel = 0.02;  // σ of the focal prior / nominal f (<= 0: no prior)
  RobustLoss loss = RobustLoss::kHuber;
  double loss_scale_px = 0.5;
  int outlier_rounds = 2;
  double outlier_threshold_sigma = 5;
  bool compute_covariance = true;
  int num_threads = 1;  // the adjustment's Ceres threads (BundleAdjusterOptions::num_threads)
  DetectionOptions detection;
  void Check() const;  // throws wingbeat::Error on a bad value
};

struct CameraReport {
  std::string name;
  int views = 0;                 // poses used
  int points = 0, outliers = 0;
  double rms_px = 0, max_px = 0; // per-coordinate RMS / max residual norm, inliers
  ParameterSigma sigma;
  bool sigma_ok = false;
};
struct PoseReport {
  std::string name;
  std::vector<std::string> seen_by;     // cameras that detected it
  std::vector<std::string> not_found;   // image present, target not found
  std::vector<std::string> missing;     // no image
  bool used = false;                    // in the adjustment
  double rms_px = 0, max_px = 0;
  // Target check: corners triangulated from the calibrated cameras (>= 2 views), neighbour
  // distance − pitch (µm).
  int pitch_pairs = 0;
  double pitch_rms_um = 0, pitch_max_um = 0;
};

struct CalibrationResult {
  CameraRig rig;                          // world = reference target, gravity −Z
  std::vector<Rigid3d> world_from_target; // per pose (identity where unused)
  int reference_pose = 0;
  std::string world_frame_rule;  // which rule labelled the reference target (board_frame.h)
  // Views whose board colours were read, of all detected views; none where the target's colours
  // cannot fix its labels (board_colours_apply false).
  bool board_colours_apply = false;
  int colour_views = 0, detected_views = 0;
  Eigen::Quaterniond world_from_reference_target = Eigen::Quaterniond::Identity();
  std::vector<CameraReport> cameras;
  std::vector<PoseReport> poses;
  BundleAdjusterSummary adjustment;
  double pitch_rms_um = 0, pitch_max_um = 0;  // over all poses
  std::vector<std::string> warnings;
  std::vector<TargetObservation> observations;  // as adjusted (relabelled, inlier masks)

  nlohmann::json ReportJson() const;
  std::string ReportTable() const;
};

// Detects the target in every image the manifest names (progress stage "detecting").
CalibrationInput DetectCalibrationImages(const std::filesystem::path& manifest_path,
                                         const CalibrationOptions& options,
                                         const Progress& progress = {});

// Initialisation + bundle adjustment + report on detected (or synthetic) observations.
CalibrationResult Calibrate(const CalibrationInput& input, const CalibrationOptions& options,
                            const Progress& progress = {});

// Initial rig from observations only (exposed for tests): cameras in the reference target
// frame (before gravity), target poses, and observations relabelled consistently.
RigState InitializeRig(const CalibrationInput& input, int reference_pose,
                       std::vector<TargetObservation>* observations,
                       std::vector<std::string>* warnings);

}  // namespace wingbeat
