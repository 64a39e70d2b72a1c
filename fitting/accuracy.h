#pragma once
// Accuracy of fitted kinematics against ground truth (a synthetic recording's truth), frame by
// frame on the frames both have, with the wing angles of both compared relative to the truth's
// stroke plane.

#include <array>
#include <string>
#include <vector>

#include "core/kinematic_series.h"

namespace wingbeat::fitting {

// One compared frame's errors (fit − truth): per wing φ, θ, ψ (deg) and d_m / R, and the body's.
struct FrameError {
  int frame = 0;
  double time_s = 0;
  std::array<std::array<double, 4>, 2> wings{};  // right, left: dφ, dθ, dψ, d(d_m)/R
  double position_um = 0, axis_deg = 0, roll_deg = 0;  // roll signed, the others magnitudes
};

struct FitAccuracy {
  int frames_compared = 0;  // valid fitted frames that the truth also has
  int frames_flagged = 0;   // fitted frames marked invalid
  double rms_phi_deg = 0, rms_theta_deg = 0, rms_psi_deg = 0, rms_dm_over_r = 0;
  double max_angle_error_deg = 0;  // worst of φ, θ, ψ over all valid frames and both wings
  int frames_over_10deg = 0;       // valid frames with any angle error > 10°
  double rms_body_position_um = 0;
  double rms_body_angle_deg = 0;   // long-axis direction error
  double rms_body_roll_deg = 0;    // roll about the long axis (barely observable in the outline)
  // The hindwing fold γ (§6b): RMS over the wing-frames whose true γ exceeds 1° (the fold),
  // and the largest fitted |γ| over the others; fold_wing_frames 0 when the truth never folds.
  int fold_wing_frames = 0;
  double rms_gamma_fold_deg = 0, max_gamma_elsewhere_deg = 0;
  std::vector<FrameError> frames;  // every compared frame, in the fit's order
  std::string Table() const;
  // frame,time_s,right_dphi_deg,...,left_ddm_over_R,body_position_um,body_axis_deg,body_roll_deg
  void WriteCsv(const std::string& path) const;
};

FitAccuracy CompareWithTruth(const KinematicSeries& fit, const KinematicSeries& truth);

}  // namespace wingbeat::fitting
