#pragma once
// Per-frame body pose and wing angles of one recording: what the fitter writes (fits.json /
// fits.csv) and what the analysis reads. Synthetic ground truth loads into the same type, so
// every accuracy check compares like with like.
//
// Wing angles are relative to a reference stroke plane β_ref (CONVENTIONS §4–§5; the fitter
// uses a nominal β, the analysis re-expresses them relative to the regressed plane). Radians
// and mm inside; degrees and d_m/R in files.

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "core/conventions.h"
#include "core/geometry.h"

namespace wingbeat {

struct WingFrame {
  bool valid = false;
  double phi = 0, theta = 0, psi = 0;  // rad, relative to the series' β_ref
  double d_max_mm = 0;                 // bending d_m
  double gamma = 0;                    // hindwing fold γ (rad, §6b); 0 where a file lacks it
  // One-σ uncertainties (rad, mm) from the fit's covariance; NaN when unknown.
  double sd_phi = NAN, sd_theta = NAN, sd_psi = NAN, sd_d_max_mm = NAN, sd_gamma = NAN;
};

// One-σ uncertainties of the body pose from the fit's covariance (the outline's evidence
// alone); NaN when unknown. Angles as BodyAnglesFromPose (rad).
struct BodyUncertainty {
  Eigen::Vector3d translation_mm = Eigen::Vector3d::Constant(NAN);
  double yaw = NAN, body_angle = NAN, roll = NAN;
};

struct FrameKinematics {
  int frame = 0;     // synchronized frame index
  double time_s = 0;
  bool valid = false;   // the body pose is trustworthy
  std::string flag;     // why not (e.g. "out_of_view", "not_converged"); empty when fine
  Rigid3d world_from_body;
  BodyUncertainty body_sd;
  WingFrame wings[2];   // [0] right, [1] left
  double cost = NAN;    // final cost of the fit
  std::vector<double> overlap_per_view;  // IoU model vs silhouette, per camera

  WingFrame& Wing(Side s) { return wings[s == Side::kRight ? 0 : 1]; }
  const WingFrame& Wing(Side s) const { return wings[s == Side::kRight ? 0 : 1]; }
};

struct KinematicSeries {
  std::string source;  // "fit" or "truth"
  std::string recording;  // the manifest it came from
  double beta_ref = 0;    // rad
  Eigen::Vector3d gravity_W{0, 0, -1};
  double frame_rate_hz = 0;
  double wing_length_mm = 0;  // R, for d_m/R in files
  std::vector<FrameKinematics> frames;

  Eigen::Vector3d Up() const { return -gravity_W.normalized(); }
  // The wing's axes in its insect frame (§3), from the stored angles at β_ref.
  WingAxes<double> AxesInInsect(size_t i, Side side) const;
  // The insect-frame rotation (§3) of frame i.
  Eigen::Matrix3d WorldFromInsect(size_t i) const;

  nlohmann::json ToJson() const;
  static KinematicSeries FromJson(const nlohmann::json& j, const std::string& origin);
  static KinematicSeries Load(const std::filesystem::path& path);
  void Save(const std::filesystem::path& path) const;
  // One row per frame: body pose and angles, per wing φ θ ψ (deg) d_m/R, flags; γ (deg) and
  // its σ last.
  void SaveCsv(const std::filesystem::path& path) const;
};

}  // namespace wingbeat
