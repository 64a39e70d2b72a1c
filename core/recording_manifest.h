#pragma once
// The recording manifest (recording.json): what a user writes to describe one synchronized
// three-camera recording. Paths inside are relative to the manifest's folder.
//
// {
//   "format": "wingbeat-recording", "version": 1, "name": "EF1",
//   "cameras": [
//     { "name": "cam1",
//       "source": { "type": "image_sequence", "folder": "cam1", "pattern": "frame_%06d.png",
//                   "first_number": 0 },
//       "frame_offset": 0, "frame_rate_hz": 10000, "shutter_s": 2e-5, "bit_depth": 8 },
//     { "name": "cam2", "source": { "type": "video", "path": "cam2.avi" }, ... },
//     { "name": "cam3", "source": { "type": "mraw", "path": "cam3.mraw",
//                                   "header": "cam3.cihx" }, ... }
//     (or a Phantom camera: "source": { "type": "cine", "path": "cam3.cine" })
//   ],
//   "calibration": "calibration.json",            // wingbeat calibration (or "dlt": "x.csv")
//   "gravity_W": [0, 0, -1],
//   "morphology": "morphology.json",
//   "air_kinematic_viscosity_m2_s": 1.56e-5,
//   "truth": "truth/truth.json"                    // optional: synthetic ground truth
// }
//
// Synchronisation: synchronized frame k is camera c's frame k + frame_offset_c (offsets may be
// negative). frame_rate_hz, shutter_s and bit_depth are optional where the source states them;
// when both state them they must agree.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

namespace wingbeat {

struct FrameSourceSpec {
  std::string type;          // "image_sequence" | "video" | "mraw" | "cine"
  std::string folder;        // image_sequence: folder of images
  std::string pattern;       // image_sequence: printf pattern, e.g. "frame_%06d.png"
  int first_number = 0;      // image_sequence: number in the first file name
  std::string path;          // video / mraw / cine: the file
  std::string header;        // mraw: the .cihx or .cih (default: path with .cihx, then .cih)
};

struct CameraStreamSpec {
  std::string name;
  FrameSourceSpec source;
  int frame_offset = 0;
  std::optional<double> frame_rate_hz;
  std::optional<double> shutter_s;
  std::optional<int> bit_depth;
};

struct RecordingManifest {
  std::filesystem::path manifest_path;  // where it was read from (paths resolve against it)
  std::string name;
  std::vector<CameraStreamSpec> cameras;
  std::string calibration;  // relative path to calibration.json (may be empty)
  std::string dlt;          // relative path to DLT coefficients (alternative to calibration)
  Eigen::Vector3d gravity_W{0, 0, -1};
  std::string morphology;   // relative path (may be empty)
  double air_kinematic_viscosity_m2_s = 1.56e-5;
  std::string truth;        // relative path (may be empty)

  static RecordingManifest FromJson(const nlohmann::json& j, const std::filesystem::path& path);
  nlohmann::json ToJson() const;
  static RecordingManifest Load(const std::filesystem::path& path);
  void Save(const std::filesystem::path& path) const;

  std::filesystem::path Resolve(const std::string& relative) const;
};

}  // namespace wingbeat
