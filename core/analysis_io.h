#pragma once
// Exports of an analysis besides kinematics.json (AnalysisResult::ToJson):
//  - spreadsheets: per-frame raw and smooth values (kinematics.csv), mean ± s.d. curves over
//    t/T (curves.csv);
//  - the CFD's input: the smooth series resampled at any Δt with first and second derivatives,
//    and the smooth body motion (CSV or JSON);
//  - tracked 3-D points (wing tips, wing bases, head, abdomen tip) in DLTdv's xyzpts.csv layout.
//    The 2-D xypts.csv needs the calibrated cameras and lives in calib/dltdv_points.h.
// Units as in docs/conventions.md: mm, s, degrees (deg/s, deg/s²), d_m/R.

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "core/analysis.h"

namespace wingbeat {

// Per frame: frame, time, validity, wingbeat phase, body position and angles, and per wing the
// raw angles at β and the smooth φ θ ψ d_m/R γ with first and second time derivatives
// (NaN outside the analysed span and at gaps of the raw values).
void WriteFramesCsv(const AnalysisResult& r, const std::filesystem::path& path);
// Per t/T sample: mean and s.d. over the analysed wingbeats of φ θ ψ (deg), d_m/R and γ (deg)
// per wing.
void WriteCurvesCsv(const AnalysisResult& r, const std::filesystem::path& path);

struct ResampledWing {
  Side side = Side::kRight;
  // value (deg or d_m/R), d1 (per s), d2 (per s²) at each time.
  std::vector<SmoothValue> phi, theta, psi, dm_over_r;
  std::vector<SmoothValue> gamma;  // the hindwing fold γ (deg, §6b)
};

struct ResampledKinematics {
  double beta_deg = 0;
  double dt_s = 0;
  std::string smoothing;            // "fourier" or "spline"
  std::vector<double> time_s;
  std::vector<double> phase;        // wingbeat phase u (k at the start of analysed wingbeat k)
  ResampledWing wings[2];           // [0] right, [1] left
  std::vector<Eigen::Vector3d> body_position_mm, body_velocity_mm_s;  // hinge midpoint in W
  std::vector<double> yaw_deg, body_angle_deg, roll_deg;
  Eigen::Vector3d mean_body_velocity_mm_s = Eigen::Vector3d::Zero();
  // Reference scales of the CFD (CONVENTIONS §7): c̄, U, c̄/U, Re.
  double mean_chord_mm = 0, reference_velocity_m_s = 0, reference_time_s = 0, reynolds = 0;

  nlohmann::json ToJson() const;
  void SaveJson(const std::filesystem::path& path) const;
  void SaveCsv(const std::filesystem::path& path) const;
};

// The smooth series sampled at t0, t0 + dt, … ≤ t1 (inclusive within 1e-9·dt). The range must
// lie inside the analysed span [r.SpanBegin(), r.SpanEnd()]; throws otherwise, or for dt ≤ 0,
// or for more than 10 million samples.
ResampledKinematics ResampleSmooth(const AnalysisResult& r, double dt, double t0, double t1);

// Tracked points in the world frame W (mm), in this column order of the DLTdv files.
enum TrackedPoint {
  kRightWingTip = 0,
  kLeftWingTip,
  kRightWingBase,
  kLeftWingBase,
  kHead,
  kAbdomenTip,
  kNumTrackedPoints
};
const char* TrackedPointName(int point);  // "right_wing_tip", …

struct TrackedPoints {
  std::vector<int> frame;  // synchronized frame of each row: first..last frame of the series
  // Row per frame, column per TrackedPoint; NaN where not known (flagged fit, missing frame).
  std::vector<std::array<Eigen::Vector3d, kNumTrackedPoints>> points_W;
};

// From the per-frame fits and the morphology: wing tip = base + R e_r (bending is zero at the
// tip, §6), bases and body points from the body pose. Rows are every frame number between the
// series' first and last frame, so row k is frame first + k (DLTdv: row k+1 is video frame k+1
// when the series starts at the video's first frame); frames the series lacks are NaN rows.
TrackedPoints ComputeTrackedPoints(const KinematicSeries& series, const Morphology& morphology);

// DLTdv xyzpts.csv: header pt1_X,pt1_Y,pt1_Z,pt2_X,…; one row per frame; "NaN" where missing.
void WriteDltdvXyzPts(const TrackedPoints& points, const std::filesystem::path& path);
// The same number formatting for every CSV here: NaN for non-finite values.
std::string CsvNumber(double v);

}  // namespace wingbeat
