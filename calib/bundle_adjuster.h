#pragma once
// Joint bundle adjustment of a camera rig on a planar target seen in several poses: all
// cameras' intrinsics, all camera poses and all target poses, with a robust loss.
//
// Gauge: the reference target pose is held at identity (world = that target's frame); the
// target's pitch fixes the scale. Unknowns per camera: K (9, some held fixed, see options) and
// cam_from_world; per other pose: world_from_target.

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calib/camera.h"
#include "calib/target.h"
#include "core/geometry.h"

namespace wingbeat {

// One camera's view of one target pose: image points in model order (TargetSpec::ModelPoints).
struct TargetObservation {
  int camera = 0;
  int pose = 0;
  std::vector<Eigen::Vector2d> points;
  std::vector<bool> inlier;  // filled by the adjuster (empty = all inliers)
  bool labels_from_colours = false;  // the detection's labels follow the board's colours (target.h)
};

enum class RobustLoss { kTrivial, kHuber, kCauchy };

struct BundleAdjusterOptions {
  RobustLoss loss = RobustLoss::kHuber;
  double loss_scale_px = 0.5;       // where the robust loss leaves the quadratic (px)
  bool fix_intrinsics = false;      // hold K and distortion at their initial values
  bool fix_distortion = false;      // hold k1 k2 p1 p2 k3 at their initial values
  bool estimate_k2_k3 = false;      // k2, k3 are unobservable in a ~7 mm field: held by default
  // p1, p2: under weak perspective a principal-point shift plus a camera rotation changes the
  // image only by a quadratic term that tangential distortion absorbs exactly, so they are
  // held by default (set true only with wide fields or a principal-point prior).
  bool estimate_tangential = false;
  // Gaussian prior on fx, fy around the nominal focal length, σ in px (<= 0: no prior).
  std::vector<double> focal_prior_nominal_px;  // per camera (empty: no prior)
  double focal_prior_sigma_px = 0;
  // Outliers: after a solve, points whose residual norm exceeds max(threshold_sigma · σ̂,
  // min_threshold_px) are dropped (σ̂ = 1.4826 · median |residual component|), then re-solved.
  int outlier_rounds = 2;
  double outlier_threshold_sigma = 5;
  double outlier_min_threshold_px = 0.5;
  int max_iterations = 100;
  // Ceres threads. More than one sums the Schur complement in a varying order, so the result
  // then differs between runs in its last bits; one repeats a calibration exactly.
  int num_threads = 1;
  bool compute_covariance = true;
};

// The state the adjuster refines in place.
struct RigState {
  std::vector<Camera> cameras;            // intrinsics + cam_from_world
  std::vector<Rigid3d> world_from_target; // per pose
  std::vector<bool> pose_active;          // poses with at least one observation
  int reference_pose = 0;                 // held at identity
};

struct ParameterSigma {
  std::array<double, kNumIntrinsics> intrinsics{};  // 1σ (NaN: unavailable), held ones 0
  Eigen::Vector3d rotation_deg = Eigen::Vector3d::Constant(0);  // of cam_from_world (tangent)
  Eigen::Vector3d translation_mm = Eigen::Vector3d::Constant(0);
};

struct BundleAdjusterSummary {
  double initial_rms_px = 0;   // per-coordinate RMS, all points, before
  double final_rms_px = 0;     // per-coordinate RMS over inliers, after
  int num_residual_points = 0;
  int num_outliers = 0;
  int iterations = 0;
  bool converged = false;
  bool covariance_ok = false;
  std::string covariance_note;
  std::vector<ParameterSigma> sigma;  // per camera (empty if not computed)
  std::string solver_report;
};

BundleAdjusterSummary AdjustBundle(const TargetSpec& target,
                                   std::vector<TargetObservation>& observations,
                                   const BundleAdjusterOptions& options, RigState* state);

}  // namespace wingbeat
