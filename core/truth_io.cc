#include "core/truth_io.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat {

bool IsSyntheticTruth(const nlohmann::json& j) {
  return j.is_object() && j.value("format", std::string()) == "wingbeat-synth-truth";
}

SyntheticTruthSummary SyntheticTruthSummaryFromJson(const nlohmann::json& j,
                                                    const std::string& origin) {
  if (!IsSyntheticTruth(j))
    throw MakeError(origin, ": not a synthetic truth file (field 'format' must be "
                            "\"wingbeat-synth-truth\")");
  SyntheticTruthSummary s;
  s.preset = j.value("preset", std::string());
  s.frame_rate_hz = RequireNumber(j, "frame_rate_hz", origin);
  s.stroke_plane_deg = RequireNumber(j, "stroke_plane_deg", origin);
  s.stroke_plane_regression_deg = NumberOr(j, "stroke_plane_regression_deg", s.stroke_plane_deg, origin);
  s.frequency_hz = RequireNumber(j, "wingbeat_frequency_hz", origin);
  const auto& amp = RequireField(j, "stroke_amplitude_deg", origin);
  s.amplitude_right_deg = RequireNumber(amp, "right", origin + ".stroke_amplitude_deg");
  s.amplitude_left_deg = RequireNumber(amp, "left", origin + ".stroke_amplitude_deg");
  s.amplitude_right_rule_deg = s.amplitude_right_deg;
  s.amplitude_left_rule_deg = s.amplitude_left_deg;
  if (j.contains("stroke_amplitude_regression_plane_deg")) {
    const auto& rule = j.at("stroke_amplitude_regression_plane_deg");
    const std::string ro = origin + ".stroke_amplitude_regression_plane_deg";
    s.amplitude_right_rule_deg = RequireNumber(rule, "right", ro);
    s.amplitude_left_rule_deg = RequireNumber(rule, "left", ro);
  }
  s.advance_ratio = RequireNumber(j, "advance_ratio_J", origin);
  s.wing_length_mm = RequireNumber(j, "wing_length_mm", origin);
  s.wing_area_mm2 = NumberOr(j, "wing_area_mm2", NAN, origin);
  s.r2_mm = NumberOr(j, "radius_of_gyration_mm", NAN, origin);
  s.hinge_distance_mm = NumberOr(j, "hinge_distance_mm", NAN, origin);
  return s;
}

namespace {

// An angle in degrees: finite and within a million degrees (beyond, radians overflow).
double RequireAngleDeg(const nlohmann::json& j, const std::string& key, const std::string& origin,
                       int frame) {
  const double deg = RequireNumber(j, key, origin);
  if (std::abs(deg) > 1e6)
    throw MakeError(origin, ": field '", key, "' of frame ", frame, " is not a finite angle (",
                    j.at(key).dump(), ")");
  return deg;
}

}  // namespace

KinematicSeries SyntheticTruthFromJson(const nlohmann::json& j, const std::string& origin) {
  if (!IsSyntheticTruth(j))
    throw MakeError(origin, ": not a synthetic truth file (field 'format' must be "
                            "\"wingbeat-synth-truth\")");
  // Truth angles are relative to their stated stroke_plane_deg, so both versions read alike.
  if (j.contains("conventions") && j.at("conventions") != kConventionsVersion &&
      j.at("conventions") != kConventionsVersion1)
    throw MakeError(origin, ": field 'conventions' is ", j.at("conventions").dump(),
                    ", this build uses \"", kConventionsVersion, "\"");
  KinematicSeries s;
  s.source = "truth";
  s.beta_ref = DegToRad(RequireNumber(j, "stroke_plane_deg", origin));
  s.gravity_W = j.contains("gravity_W") ? RequireVector3(j, "gravity_W", origin)
                                        : Eigen::Vector3d(0, 0, -1);
  if (!(s.gravity_W.norm() > 0)) throw MakeError(origin, ": field 'gravity_W' is zero");
  s.frame_rate_hz = RequireNumber(j, "frame_rate_hz", origin);
  if (!(s.frame_rate_hz > 0))
    throw MakeError(origin, ": field 'frame_rate_hz' must be positive, got ", s.frame_rate_hz);
  s.wing_length_mm = RequireNumber(j, "wing_length_mm", origin);
  if (!(s.wing_length_mm > 0)) throw MakeError(origin, ": wing_length_mm must be positive");
  const auto& frames = RequireField(j, "frames", origin);
  if (!frames.is_array() || frames.empty())
    throw MakeError(origin, ": 'frames' must be a non-empty array");
  for (size_t i = 0; i < frames.size(); ++i) {
    const auto& fj = frames[i];
    const std::string fo = origin + ": frames[" + std::to_string(i) + "]";
    FrameKinematics f;
    const double frame = RequireNumber(fj, "frame", fo);
    if (frame != std::floor(frame)) throw MakeError(fo, ": 'frame' must be an integer");
    f.frame = static_cast<int>(frame);
    if (i > 0 && f.frame <= s.frames.back().frame)
      throw MakeError(fo, ": frame ", f.frame,
                      f.frame == s.frames.back().frame ? " repeats" : " comes after", " frame ",
                      s.frames.back().frame, "; frames must be in increasing order, each once");
    f.time_s = RequireNumber(fj, "time_s", fo);
    if (i > 0 && !(f.time_s > s.frames.back().time_s))
      throw MakeError(fo, ": time_s must increase from frame to frame");
    f.valid = true;
    const auto& pose = RequireField(fj, "world_from_body", fo);
    f.world_from_body.rotation = RequireQuaternion(pose, "rotation_wxyz", fo + ".world_from_body");
    f.world_from_body.translation = RequireVector3(pose, "translation_mm", fo + ".world_from_body");
    f.body_sd.translation_mm.setZero();  // exact
    f.body_sd.yaw = f.body_sd.body_angle = f.body_sd.roll = 0;
    const auto& wings = RequireField(fj, "wings", fo);
    for (Side side : {Side::kRight, Side::kLeft}) {
      const std::string wo = fo + ".wings." + SideName(side);
      const auto& wj = RequireField(wings, SideName(side), fo + ".wings");
      WingFrame& w = f.Wing(side);
      w.valid = true;
      w.phi = DegToRad(RequireAngleDeg(wj, "phi_deg", wo, f.frame));
      w.theta = DegToRad(RequireAngleDeg(wj, "theta_deg", wo, f.frame));
      w.psi = DegToRad(RequireAngleDeg(wj, "psi_deg", wo, f.frame));
      w.d_max_mm = RequireNumber(wj, "dm_over_R", wo) * s.wing_length_mm;
      // γ (§6b): a truth written before the fold has flat wings.
      w.gamma = wj.contains("gamma_deg") ? DegToRad(RequireAngleDeg(wj, "gamma_deg", wo, f.frame))
                                         : 0.0;
      w.sd_phi = w.sd_theta = w.sd_psi = w.sd_d_max_mm = w.sd_gamma = 0;  // exact
    }
    s.frames.push_back(f);
  }
  return s;
}

KinematicSeries LoadSyntheticTruth(const std::filesystem::path& path) {
  KinematicSeries s = SyntheticTruthFromJson(ReadJsonFile(path), path.string());
  const std::filesystem::path manifest = path.parent_path().parent_path() / "recording.json";
  std::error_code ec;
  if (std::filesystem::exists(manifest, ec)) s.recording = manifest.lexically_normal().string();
  return s;
}

KinematicSeries LoadKinematicsOrTruth(const std::filesystem::path& path) {
  const nlohmann::json j = ReadJsonFile(path);
  if (IsSyntheticTruth(j)) return LoadSyntheticTruth(path);
  const std::string format = j.is_object() ? j.value("format", std::string()) : std::string();
  if (format == "wingbeat-kinematics") return KinematicSeries::FromJson(j, path.string());
  throw MakeError(path.string(), ": field 'format' is \"", format,
                  "\"; expected \"wingbeat-kinematics\" (fits.json) or \"wingbeat-synth-truth\" "
                  "(a synthetic truth.json)");
}

}  // namespace wingbeat
