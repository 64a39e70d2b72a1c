#include "core/recording_manifest.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "core/conventions.h"
#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat {
namespace {

// An optional integer field in [lo, hi]: 1.5 or 1e20 is an error naming the field, not a
// silently truncated or wrapped number.
int IntegerOr(const nlohmann::json& j, const std::string& key, int fallback, long lo, long hi,
              const std::string& origin) {
  if (!j.is_object() || !j.contains(key) || j.at(key).is_null()) return fallback;
  const double v = RequireNumber(j, key, origin);
  if (v != std::floor(v) || v < double(lo) || v > double(hi))
    throw MakeError(origin, ": field '", key, "' must be an integer in [", lo, ", ", hi,
                    "], got ", j.at(key).dump());
  return static_cast<int>(v);
}

}  // namespace
namespace {

std::string StringOr(const nlohmann::json& j, const std::string& key, const std::string& origin) {
  if (!j.contains(key) || j.at(key).is_null()) return {};
  return RequireString(j, key, origin);
}

}  // namespace

RecordingManifest RecordingManifest::FromJson(const nlohmann::json& j,
                                              const std::filesystem::path& path) {
  const std::string origin = path.string();
  RecordingManifest m;
  m.manifest_path = path;
  if (j.contains("format") && j.at("format") != "wingbeat-recording")
    throw MakeError(origin, ": field 'format' is ", j.at("format").dump(),
                    ", expected \"wingbeat-recording\"");
  m.name = j.value("name", path.stem().string());
  const auto& cams = RequireField(j, "cameras", origin);
  if (!cams.is_array() || cams.empty())
    throw MakeError(origin, ": 'cameras' must be a non-empty array");
  for (size_t i = 0; i < cams.size(); ++i) {
    const auto& c = cams[i];
    const std::string co = origin + ": cameras[" + std::to_string(i) + "]";
    CameraStreamSpec s;
    s.name = c.contains("name") ? RequireString(c, "name", co) : "cam" + std::to_string(i + 1);
    const auto& src = RequireField(c, "source", co);
    const std::string so = co + ".source";
    s.source.type = RequireString(src, "type", so);
    if (s.source.type == "image_sequence") {
      s.source.folder = RequireString(src, "folder", so);
      s.source.pattern = RequireString(src, "pattern", so);
      s.source.first_number = IntegerOr(src, "first_number", 0, 0, 1000000000, so);
    } else if (s.source.type == "video") {
      s.source.path = RequireString(src, "path", so);
    } else if (s.source.type == "mraw") {
      s.source.path = RequireString(src, "path", so);
      s.source.header = StringOr(src, "header", so);
    } else if (s.source.type == "cine") {
      s.source.path = RequireString(src, "path", so);
    } else {
      throw MakeError(so, ": unknown source type '", s.source.type,
                      "' (expected image_sequence, video, mraw or cine)");
    }
    s.frame_offset = IntegerOr(c, "frame_offset", 0, -10000000, 10000000, co);
    if (c.contains("frame_rate_hz")) s.frame_rate_hz = RequireNumber(c, "frame_rate_hz", co);
    if (c.contains("shutter_s")) s.shutter_s = RequireNumber(c, "shutter_s", co);
    if (c.contains("bit_depth")) s.bit_depth = IntegerOr(c, "bit_depth", 8, 1, 16, co);
    if (s.frame_rate_hz && !(*s.frame_rate_hz > 0))
      throw MakeError(co, ": frame_rate_hz must be positive");
    if (s.shutter_s && !(*s.shutter_s > 0))
      throw MakeError(co, ": field 'shutter_s' must be positive, got ", *s.shutter_s);
    // The exposure cannot outlast the frame interval.
    if (s.shutter_s && s.frame_rate_hz && *s.shutter_s > 1.0 / *s.frame_rate_hz * (1 + 1e-9))
      throw MakeError(co, ": field 'shutter_s' ", *s.shutter_s,
                      " s is longer than the frame interval 1 / ", *s.frame_rate_hz, " s");
    for (const CameraStreamSpec& other : m.cameras)
      if (other.name == s.name)
        throw MakeError(co, ": camera name '", s.name, "' is used twice");
    m.cameras.push_back(s);
  }
  m.calibration = StringOr(j, "calibration", origin);
  m.dlt = StringOr(j, "dlt", origin);
  if (j.contains("gravity_W")) {
    m.gravity_W = RequireVector3(j, "gravity_W", origin);
    if (m.gravity_W.norm() < 1e-9) throw MakeError(origin, ": gravity_W must be non-zero");
    m.gravity_W.normalize();
  }
  m.morphology = StringOr(j, "morphology", origin);
  m.air_kinematic_viscosity_m2_s =
      NumberOr(j, "air_kinematic_viscosity_m2_s", m.air_kinematic_viscosity_m2_s, origin);
  if (!(m.air_kinematic_viscosity_m2_s > 0))
    throw MakeError(origin, ": air_kinematic_viscosity_m2_s must be positive");
  m.truth = StringOr(j, "truth", origin);
  return m;
}

nlohmann::json RecordingManifest::ToJson() const {
  nlohmann::json cams = nlohmann::json::array();
  for (const auto& c : cameras) {
    nlohmann::json src = {{"type", c.source.type}};
    if (c.source.type == "image_sequence") {
      src["folder"] = c.source.folder;
      src["pattern"] = c.source.pattern;
      src["first_number"] = c.source.first_number;
    } else {
      src["path"] = c.source.path;
      if (!c.source.header.empty()) src["header"] = c.source.header;
    }
    nlohmann::json cj = {{"name", c.name}, {"source", src}, {"frame_offset", c.frame_offset}};
    if (c.frame_rate_hz) cj["frame_rate_hz"] = *c.frame_rate_hz;
    if (c.shutter_s) cj["shutter_s"] = *c.shutter_s;
    if (c.bit_depth) cj["bit_depth"] = *c.bit_depth;
    cams.push_back(cj);
  }
  nlohmann::json j = {{"format", "wingbeat-recording"},
                      {"version", 1},
                      {"conventions", kConventionsVersion},
                      {"name", name},
                      {"cameras", cams},
                      {"gravity_W", Vec3ToJson(gravity_W)},
                      {"air_kinematic_viscosity_m2_s", air_kinematic_viscosity_m2_s}};
  if (!calibration.empty()) j["calibration"] = calibration;
  if (!dlt.empty()) j["dlt"] = dlt;
  if (!morphology.empty()) j["morphology"] = morphology;
  if (!truth.empty()) j["truth"] = truth;
  return j;
}

RecordingManifest RecordingManifest::Load(const std::filesystem::path& path) {
  return FromJson(ReadJsonFile(path), path);
}

void RecordingManifest::Save(const std::filesystem::path& path) const {
  WriteJsonFile(path, ToJson());
}

std::filesystem::path RecordingManifest::Resolve(const std::string& relative) const {
  return ResolveRelative(manifest_path, relative);
}

}  // namespace wingbeat
