#pragma once
// One complete synthetic recording on disk: three camera image sequences, calibration-target
// images, morphology.json, the manifest recording.json and the ground truth under truth/.
//
//   dir/recording.json            RecordingManifest (calibration.json is NOT written: the
//                                 calibrate stage writes it from dir/calibration/)
//   dir/morphology.json
//   dir/cam1..3/frame_%06d.png    camera c's frame i shows time (i − frame_offset_c) / fps
//   dir/calibration/…             target images, docs/formats.md layout
//   dir/truth/cameras_true.json   the true rig (CameraRig::Save)
//   dir/truth/truth.json          kinematics description + per-frame truth

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include <optional>

#include "calib/camera.h"
#include "core/progress.h"
#include "synth/imaging.h"
#include "synth/insect_renderer.h"
#include "synth/kinematics_model.h"
#include "synth/presets.h"
#include "synth/target_renderer.h"

namespace wingbeat::synth {

struct SynthRecordingOptions {
  std::string preset = "encarsia";
  std::filesystem::path kinematics_json;  // optional: replaces the preset's kinematics
  std::filesystem::path morphology_json;  // optional: replaces the preset's morphology
  int frames = 0;            // synchronized frames; 0 = enough for `wingbeats`
  double wingbeats = 6.5;
  // Wingbeat phase at t = 0 (0 = the foremost position); a negative value starts the record
  // before a wingbeat so its first one is complete.
  std::optional<double> start_phase;
  double frame_rate_hz = 10000;
  int width = 896;
  int height = 488;
  double rig_turn_deg = 0;   // RigOptions::turn_deg / tilt_deg: other camera angles
  double rig_tilt_deg = 0;
  ImagingOptions imaging;
  std::vector<int> frame_offsets = {0, 0, 0};  // per camera (manifest frame_offset)
  uint64_t seed = 1;
  bool calibration_images = true;
  TargetSpec target;
  TargetPoseOptions target_poses;
  int png_compression = 3;   // 0–9: speed against size
  std::string name;          // recording name (default: the preset's)
  // Leave parts of the insect's appearance out (ablation studies of what the fitting model
  // lacks): "appendages" (legs, antennae), "hairs" (the marginal fringe), "vein".
  std::vector<std::string> leave_out;
  // A drawn condition (synth/random_scenario.h) in place of the preset: its insect, appearance
  // and motion (the motion is centred in the view unless kinematics_json is given).
  std::optional<Preset> custom_preset;
  // The rig: pixel size at the view centre and each camera's offset from its nominal placement
  // (RigOptions). With offsets, the reference target faces the cameras' mean direction.
  double pixel_size_mm = 0.008;
  std::array<CameraOffset, 3> camera_offsets{};
  // Depth defocus (InsectRenderer::SetDefocus) about the view centre moved by focus_offset_mm.
  double defocus_px_per_mm = 0;
  Eigen::Vector3d focus_offset_mm = Eigen::Vector3d::Zero();
  // > 0: the fling folds the hindwing by up to this many degrees (AddFlingFold, §6b); a
  // morphology without a hindwing boundary gets DefaultHindwingBoundary. 0 = no fold.
  double fling_fold_deg = 0;

  void Check() const;
  int NumFrames(double wingbeat_frequency_hz) const;
};

// Everything needed to render: the insect, its motion (centred in the view for the recording's
// duration), the true rig and the calibration target's reference pose.
struct SynthScene {
  Preset preset;
  CameraRig rig;
  Rigid3d reference_target_pose;
  Eigen::Vector3d view_centre_W = Eigen::Vector3d::Zero();
  int frames = 0;
};
SynthScene MakeSynthScene(const SynthRecordingOptions& options);

// Per-frame truth for synchronized frame k at time k / fps (the centre of the exposure).
nlohmann::json FrameTruth(const SynthScene& scene, int frame, double frame_rate_hz);

// Writes the whole recording into `dir` (created; existing files are overwritten).
void WriteSynthRecording(const std::filesystem::path& dir, const SynthRecordingOptions& options,
                         const Progress& progress = Progress());

}  // namespace wingbeat::synth
