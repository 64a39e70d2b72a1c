#pragma once
// The synthetic renderer's ground truth (truth/truth.json beside a synthetic recording, format
// "wingbeat-synth-truth", written by synth/synth_recording.cc) read into the same
// KinematicSeries the fitter writes, so analyses and accuracy checks compare like with like:
// body pose per frame, wing angles relative to the truth's stroke plane (β_ref = its
// stroke_plane_deg), d_m in mm from d_m/R and the truth's wing length. Every frame is valid.
//
// core cannot depend on synth, so this reads the JSON fields, not the renderer's types.

#include <filesystem>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "core/kinematic_series.h"

namespace wingbeat {

// The derived quantities the renderer states in truth.json (what an analysis should recover).
struct SyntheticTruthSummary {
  std::string preset;
  double frame_rate_hz = 0;
  double stroke_plane_deg = 0;             // the model's β (angles are relative to it)
  double stroke_plane_regression_deg = 0;  // §4 regression on the model (six wingbeats)
  double frequency_hz = 0;                 // n
  double amplitude_right_deg = 0, amplitude_left_deg = 0;  // Φ, in the model's plane
  // Φ in the §4 plane (stroke_plane_regression_deg); the model's where the file predates it.
  double amplitude_right_rule_deg = 0, amplitude_left_rule_deg = 0;
  double advance_ratio = 0;                // J
  double wing_length_mm = 0, wing_area_mm2 = 0, r2_mm = 0, hinge_distance_mm = 0;
};

bool IsSyntheticTruth(const nlohmann::json& j);  // format "wingbeat-synth-truth"
KinematicSeries SyntheticTruthFromJson(const nlohmann::json& j, const std::string& origin);
SyntheticTruthSummary SyntheticTruthSummaryFromJson(const nlohmann::json& j,
                                                    const std::string& origin);
// `recording` of the series is the manifest one folder up (dir/recording.json) when it exists.
KinematicSeries LoadSyntheticTruth(const std::filesystem::path& path);

// fits.json (format "wingbeat-kinematics") or a synthetic truth.json, told apart by 'format'.
KinematicSeries LoadKinematicsOrTruth(const std::filesystem::path& path);

}  // namespace wingbeat
