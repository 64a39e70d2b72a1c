#include "core/kinematic_series.h"

#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat {
namespace {

// NaN is not JSON: write null, read null back as NaN.
nlohmann::json NumberOrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nullptr; }
double NumberOrNan(const nlohmann::json& j, const std::string& key, const std::string& origin) {
  if (!j.contains(key) || j.at(key).is_null()) return NAN;
  return RequireNumber(j, key, origin);
}

// An angle in degrees, NaN when absent. Any finite double is a number, but one beyond a million
// degrees is no angle (in radians it overflows to infinity): an error naming field and frame.
double AngleOrNan(const nlohmann::json& j, const std::string& key, const std::string& origin,
                  int frame) {
  const double deg = NumberOrNan(j, key, origin);
  if (std::isfinite(deg) && std::abs(deg) > 1e6)
    throw MakeError(origin, ": field '", key, "' of frame ", frame, " is not a finite angle (",
                    j.at(key).dump(), ")");
  return DegToRad(deg);
}

}  // namespace

WingAxes<double> KinematicSeries::AxesInInsect(size_t i, Side side) const {
  const WingFrame& w = frames.at(i).Wing(side);
  return WingAxesInInsect(w.phi, w.theta, w.psi, beta_ref, side);
}

Eigen::Matrix3d KinematicSeries::WorldFromInsect(size_t i) const {
  const Eigen::Vector3d x_b = frames.at(i).world_from_body.RotationMatrix().col(0);
  return WorldFromInsectRotation<double>(x_b, Up());
}

nlohmann::json KinematicSeries::ToJson() const {
  nlohmann::json out_frames = nlohmann::json::array();
  for (const auto& f : frames) {
    const BodyAngles<double> a = BodyAnglesFromPose<double>(f.world_from_body.RotationMatrix(), Up());
    nlohmann::json wings;
    for (Side s : {Side::kRight, Side::kLeft}) {
      const WingFrame& w = f.Wing(s);
      wings[SideName(s)] = {
          {"valid", w.valid},
          {"phi_deg", RadToDeg(w.phi)},
          {"theta_deg", RadToDeg(w.theta)},
          {"psi_deg", RadToDeg(w.psi)},
          {"dm_over_R", w.d_max_mm / wing_length_mm},
          {"gamma_deg", RadToDeg(w.gamma)},
          {"sd",
           {{"phi_deg", NumberOrNull(RadToDeg(w.sd_phi))},
            {"theta_deg", NumberOrNull(RadToDeg(w.sd_theta))},
            {"psi_deg", NumberOrNull(RadToDeg(w.sd_psi))},
            {"dm_over_R", NumberOrNull(w.sd_d_max_mm / wing_length_mm)},
            {"gamma_deg", NumberOrNull(RadToDeg(w.sd_gamma))}}}};
    }
    nlohmann::json overlap = nlohmann::json::array();
    for (double v : f.overlap_per_view) overlap.push_back(NumberOrNull(v));
    out_frames.push_back(
        {{"frame", f.frame},
         {"time_s", f.time_s},
         {"valid", f.valid},
         {"flag", f.flag},
         {"body",
          {{"rotation_wxyz", ToJsonWxyz(f.world_from_body.rotation)},
           {"translation_mm", Vec3ToJson(f.world_from_body.translation)},
           {"yaw_deg", RadToDeg(a.yaw)},
           {"body_angle_deg", RadToDeg(a.body_angle)},
           {"roll_deg", RadToDeg(a.roll)},
           {"sd",
            {{"x_mm", NumberOrNull(f.body_sd.translation_mm.x())},
             {"y_mm", NumberOrNull(f.body_sd.translation_mm.y())},
             {"z_mm", NumberOrNull(f.body_sd.translation_mm.z())},
             {"yaw_deg", NumberOrNull(RadToDeg(f.body_sd.yaw))},
             {"body_angle_deg", NumberOrNull(RadToDeg(f.body_sd.body_angle))},
             {"roll_deg", NumberOrNull(RadToDeg(f.body_sd.roll))}}}}},
         {"wings", wings},
         {"cost", NumberOrNull(f.cost)},
         {"overlap_per_view", overlap}});
  }
  return {{"format", "wingbeat-kinematics"},
          {"version", 1},
          {"conventions", kConventionsVersion},
          {"units",
           {{"length", "mm"}, {"time", "s"}, {"angles", "deg"}, {"bending", "d_m / R"}}},
          {"source", source},
          {"recording", recording},
          {"stroke_plane_ref_deg", RadToDeg(beta_ref)},
          {"gravity_W", Vec3ToJson(gravity_W)},
          {"frame_rate_hz", frame_rate_hz},
          {"wing_length_mm", wing_length_mm},
          {"frames", out_frames}};
}

KinematicSeries KinematicSeries::FromJson(const nlohmann::json& j, const std::string& origin) {
  if (j.value("format", std::string()) != "wingbeat-kinematics")
    throw MakeError(origin, ": not a wingbeat kinematics file (field 'format')");
  KinematicSeries s;
  s.source = j.value("source", std::string());
  s.recording = j.value("recording", std::string());
  s.beta_ref = DegToRad(RequireNumber(j, "stroke_plane_ref_deg", origin));
  if (!(std::abs(s.beta_ref) <= M_PI))
    throw MakeError(origin, ": field 'stroke_plane_ref_deg' must be within +-180");
  s.gravity_W = RequireVector3(j, "gravity_W", origin);
  s.frame_rate_hz = RequireNumber(j, "frame_rate_hz", origin);
  if (!(s.frame_rate_hz > 0))
    throw MakeError(origin, ": field 'frame_rate_hz' must be positive, got ", s.frame_rate_hz);
  s.wing_length_mm = RequireNumber(j, "wing_length_mm", origin);
  if (!(s.wing_length_mm > 0)) throw MakeError(origin, ": wing_length_mm must be positive");
  const auto& frames = RequireField(j, "frames", origin);
  if (!frames.is_array()) throw MakeError(origin, ": 'frames' must be an array");
  for (size_t i = 0; i < frames.size(); ++i) {
    const auto& fj = frames[i];
    const std::string fo = origin + ": frames[" + std::to_string(i) + "]";
    FrameKinematics f;
    const double frame = RequireNumber(fj, "frame", fo);
    if (frame != std::floor(frame) || std::abs(frame) > 1e9)
      throw MakeError(fo, ": field 'frame' must be an integer, got ", fj.at("frame").dump());
    f.frame = static_cast<int>(frame);
    // Frames in increasing order, each once: a duplicate or reversed frame would be analysed
    // as a step back in time.
    if (!s.frames.empty() && f.frame <= s.frames.back().frame)
      throw MakeError(fo, ": frame ", f.frame, (f.frame == s.frames.back().frame ? " repeats" : " comes after"),
                      " frame ", s.frames.back().frame, "; frames must be in increasing order, each once");
    f.time_s = RequireNumber(fj, "time_s", fo);
    f.valid = fj.value("valid", false);
    f.flag = fj.value("flag", std::string());
    const auto& body = RequireField(fj, "body", fo);
    f.world_from_body.rotation = RequireQuaternion(body, "rotation_wxyz", fo + ".body");
    f.world_from_body.translation = RequireVector3(body, "translation_mm", fo + ".body");
    if (body.contains("sd")) {
      const auto& sd = body.at("sd");
      const std::string so = fo + ".body.sd";
      f.body_sd.translation_mm = {NumberOrNan(sd, "x_mm", so), NumberOrNan(sd, "y_mm", so),
                                  NumberOrNan(sd, "z_mm", so)};
      f.body_sd.yaw = AngleOrNan(sd, "yaw_deg", so, f.frame);
      f.body_sd.body_angle = AngleOrNan(sd, "body_angle_deg", so, f.frame);
      f.body_sd.roll = AngleOrNan(sd, "roll_deg", so, f.frame);
    }
    const auto& wings = RequireField(fj, "wings", fo);
    for (Side side : {Side::kRight, Side::kLeft}) {
      const auto& wj = RequireField(wings, SideName(side), fo + ".wings");
      const std::string wo = fo + ".wings." + SideName(side);
      WingFrame& w = f.Wing(side);
      w.valid = wj.value("valid", false);
      w.phi = AngleOrNan(wj, "phi_deg", wo, f.frame);
      w.theta = AngleOrNan(wj, "theta_deg", wo, f.frame);
      w.psi = AngleOrNan(wj, "psi_deg", wo, f.frame);
      w.d_max_mm = NumberOrNan(wj, "dm_over_R", wo) * s.wing_length_mm;
      // γ (§6b) is absent from files written before the fold: those wings are flat.
      w.gamma = wj.contains("gamma_deg") ? AngleOrNan(wj, "gamma_deg", wo, f.frame) : 0.0;
      if (w.valid && !(std::isfinite(w.phi) && std::isfinite(w.theta) && std::isfinite(w.psi) &&
                       std::isfinite(w.d_max_mm) && std::isfinite(w.gamma)))
        throw MakeError(wo, ": marked valid but an angle, dm_over_R or gamma_deg is missing");
      if (wj.contains("sd")) {
        const auto& sd = wj.at("sd");
        w.sd_phi = AngleOrNan(sd, "phi_deg", wo + ".sd", f.frame);
        w.sd_theta = AngleOrNan(sd, "theta_deg", wo + ".sd", f.frame);
        w.sd_psi = AngleOrNan(sd, "psi_deg", wo + ".sd", f.frame);
        w.sd_d_max_mm = NumberOrNan(sd, "dm_over_R", wo + ".sd") * s.wing_length_mm;
        w.sd_gamma = AngleOrNan(sd, "gamma_deg", wo + ".sd", f.frame);
      }
    }
    f.cost = NumberOrNan(fj, "cost", fo);
    if (fj.contains("overlap_per_view"))
      for (const auto& v : fj.at("overlap_per_view"))
        f.overlap_per_view.push_back(v.is_number() ? v.get<double>() : NAN);
    s.frames.push_back(f);
  }
  return s;
}

KinematicSeries KinematicSeries::Load(const std::filesystem::path& path) {
  return FromJson(ReadJsonFile(path), path.string());
}

void KinematicSeries::Save(const std::filesystem::path& path) const {
  WriteJsonFile(path, ToJson());
}

void KinematicSeries::SaveCsv(const std::filesystem::path& path) const {
  std::ostringstream out;
  out.precision(10);
  out << "frame,time_s,valid,flag,x_mm,y_mm,z_mm,yaw_deg,body_angle_deg,roll_deg";
  for (const char* side : {"right", "left"})
    out << "," << side << "_valid," << side << "_phi_deg," << side << "_theta_deg," << side
        << "_psi_deg," << side << "_dm_over_R";
  // One-σ uncertainties after the cost, so the columns before keep their places.
  out << ",cost,sd_x_mm,sd_y_mm,sd_z_mm,sd_yaw_deg,sd_body_angle_deg,sd_roll_deg";
  for (const char* side : {"right", "left"})
    out << "," << side << "_sd_phi_deg," << side << "_sd_theta_deg," << side << "_sd_psi_deg,"
        << side << "_sd_dm_over_R";
  for (const char* side : {"right", "left"})
    out << "," << side << "_gamma_deg," << side << "_sd_gamma_deg";
  out << "\n";
  auto num = [&](double v) {
    if (std::isfinite(v)) out << v; else out << "NaN";
  };
  for (const auto& f : frames) {
    const BodyAngles<double> a = BodyAnglesFromPose<double>(f.world_from_body.RotationMatrix(), Up());
    out << f.frame << "," << f.time_s << "," << (f.valid ? 1 : 0) << "," << f.flag;
    for (int k = 0; k < 3; ++k) out << "," << f.world_from_body.translation(k);
    out << "," << RadToDeg(a.yaw) << "," << RadToDeg(a.body_angle) << "," << RadToDeg(a.roll);
    for (Side s : {Side::kRight, Side::kLeft}) {
      const WingFrame& w = f.Wing(s);
      out << "," << (w.valid ? 1 : 0) << ",";
      num(RadToDeg(w.phi));
      out << ",";
      num(RadToDeg(w.theta));
      out << ",";
      num(RadToDeg(w.psi));
      out << ",";
      num(w.d_max_mm / wing_length_mm);
    }
    out << ",";
    num(f.cost);
    for (int k = 0; k < 3; ++k) {
      out << ",";
      num(f.body_sd.translation_mm[k]);
    }
    for (double a : {f.body_sd.yaw, f.body_sd.body_angle, f.body_sd.roll}) {
      out << ",";
      num(RadToDeg(a));
    }
    for (Side s : {Side::kRight, Side::kLeft}) {
      const WingFrame& w = f.Wing(s);
      for (double a : {w.sd_phi, w.sd_theta, w.sd_psi}) {
        out << ",";
        num(RadToDeg(a));
      }
      out << ",";
      num(w.sd_d_max_mm / wing_length_mm);
    }
    for (Side s : {Side::kRight, Side::kLeft})
      for (double a : {f.Wing(s).gamma, f.Wing(s).sd_gamma}) {
        out << ",";
        num(RadToDeg(a));
      }
    out << "\n";
  }
  WriteTextFileAtomically(path, out.str());
}

}  // namespace wingbeat
