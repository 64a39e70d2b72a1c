#include "synth/synth_recording.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/image_file.h"
#include "core/json_io.h"
#include "core/recording_manifest.h"

namespace wingbeat::synth {
namespace {

nlohmann::json PoseJson(const Rigid3d& p) {
  return {{"rotation_wxyz", ToJsonWxyz(p.rotation)}, {"translation_mm", Vec3ToJson(p.translation)}};
}

nlohmann::json ImagingJson(const ImagingOptions& o) {
  return {{"bit_depth", o.bit_depth},
          {"background_level", o.background_level},
          {"vignetting", o.vignetting},
          {"flicker", o.flicker},
          {"blur_sigma_px", o.blur_sigma_px},
          {"shutter_s", o.shutter_s},
          {"motion_blur_samples", o.motion_blur_samples},
          {"noise_scale", o.noise_scale},
          {"full_well_electrons", o.full_well_electrons},
          {"read_noise_fraction", o.read_noise_fraction},
          {"pixel_gain_std", o.pixel_gain_std},
          {"column_offset_std", o.column_offset_std},
          {"dust_spots", o.dust_spots},
          {"dust_max_darkening", o.dust_max_darkening},
          {"dust_max_radius_px", o.dust_max_radius_px}};
}

}  // namespace

void SynthRecordingOptions::Check() const {
  imaging.Check();
  target.Check();
  target_poses.Check();
  if (frames < 0 || frames > 1000000) throw MakeError("synth: frames must be in [0, 1e6]");
  if (frames == 0 && !(wingbeats > 0 && wingbeats < 10000))
    throw Error("synth: give a positive number of frames or wingbeats");
  if (!(frame_rate_hz > 0)) throw Error("synth: frame rate must be positive");
  if (imaging.shutter_s > 1.0 / frame_rate_hz)
    throw MakeError("synth: shutter ", imaging.shutter_s, " s is longer than the frame interval");
  RigOptions ro{width, height, Eigen::Vector3d::Zero()};
  ro.turn_deg = rig_turn_deg;
  ro.tilt_deg = rig_tilt_deg;
  ro.pixel_size_mm = pixel_size_mm;
  ro.offsets = camera_offsets;
  ro.Check();
  if (!(defocus_px_per_mm >= 0 && defocus_px_per_mm < 100) || !(focus_offset_mm.norm() < 10))
    throw Error("synth: defocus must be in [0, 100) px per mm, the focus offset under 10 mm");
  if (custom_preset) {
    custom_preset->appearance.Check();
    custom_preset->kinematics.Check();
  }
  if (frame_offsets.size() != 3) throw Error("synth: give one frame offset per camera (three)");
  for (int o : frame_offsets)
    if (std::abs(o) > 100000) throw Error("synth: frame offsets out of range");
  if (png_compression < 0 || png_compression > 9) throw Error("synth: PNG compression in [0, 9]");
  if (!(fling_fold_deg >= 0 && fling_fold_deg <= 90))
    throw MakeError("synth: the fling fold must be in [0, 90] deg, got ", fling_fold_deg);
}

int SynthRecordingOptions::NumFrames(double wingbeat_frequency_hz) const {
  if (frames > 0) return frames;
  return std::max(1, static_cast<int>(std::ceil(wingbeats / wingbeat_frequency_hz * frame_rate_hz)));
}

SynthScene MakeSynthScene(const SynthRecordingOptions& options) {
  SynthScene s;
  s.preset = options.custom_preset ? *options.custom_preset : MakePreset(options.preset);
  if (!options.morphology_json.empty()) s.preset.morphology = Morphology::Load(options.morphology_json);
  const bool own_motion = !options.kinematics_json.empty();
  if (own_motion) s.preset.kinematics = KinematicsModel::Load(options.kinematics_json);
  KinematicsModel& k = s.preset.kinematics;
  if (options.start_phase) k.start_phase = *options.start_phase;
  if (options.fling_fold_deg > 0) {
    Morphology& m = s.preset.morphology;
    if (!m.hindwing_boundary) m.hindwing_boundary = DefaultHindwingBoundary(m.wing);
    AddFlingFold(&k, options.fling_fold_deg);
  }
  for (const std::string& part : options.leave_out) {
    InsectAppearance& a = s.preset.appearance;
    if (part == "appendages") a.draw_appendages = false;
    else if (part == "hairs") a.draw_hairs = false;
    else if (part == "vein") a.draw_vein = false;
    else throw MakeError("synth: cannot leave out '", part, "' (appendages, hairs or vein)");
  }
  const Eigen::Vector3d up = k.Up();
  // The reference target faces all three cameras (cameras on +X, +Y, +Z; its z axis points
  // away from them, −(1,1,1)/√3); the cameras aim at its centre, and so does the insect.
  RigOptions ro{options.width, options.height, Eigen::Vector3d::Zero()};
  ro.turn_deg = options.rig_turn_deg;
  ro.tilt_deg = options.rig_tilt_deg;
  ro.pixel_size_mm = options.pixel_size_mm;
  ro.offsets = options.camera_offsets;
  Eigen::Vector3d facing(1, 1, 1);
  bool moved = false;
  for (const CameraOffset& o : options.camera_offsets)
    moved = moved || o.axis_turn_rad.norm() > 0 || o.roll_deg != 0 || o.aim_offset_mm.norm() > 0;
  if (moved) {  // face the cameras' mean direction, so every camera sees the reference pose
    facing.setZero();
    for (const Camera& c : PresetRig(ro).cameras) facing += c.CenterInWorld().normalized();
  }
  s.reference_target_pose = ReferenceTargetPose(-facing.normalized(), up);
  // A board whose colours fix its frame is labelled by them (CONVENTIONS.md §1a), z toward the
  // cameras: that frame is W.
  if (const auto board_from_target = ColourFrameFromTarget(options.target))
    s.reference_target_pose = ReferenceTargetPose(facing.normalized(), up) * *board_from_target;
  s.view_centre_W = s.reference_target_pose * options.target.Centre();
  ro.look_at_W = s.view_centre_W;
  s.rig = PresetRig(ro);

  s.rig.gravity_W = k.gravity_W.normalized();
  s.frames = options.NumFrames(k.frequency_hz);
  if (!own_motion) {
    // Centre the hinge slightly above the view centre: the body, legs and the swept-down wings
    // reach further below the hinges than the wings reach above.
    CentreTrajectory(&k, s.view_centre_W + 0.08 * up, 0.0, (s.frames - 1) / options.frame_rate_hz);
  }
  return s;
}

nlohmann::json FrameTruth(const SynthScene& scene, int frame, double frame_rate_hz) {
  const KinematicsModel& k = scene.preset.kinematics;
  const Morphology& m = scene.preset.morphology;
  const double t = frame / frame_rate_hz;
  const InsectState s = k.Evaluate(t, m);
  const Eigen::Matrix3d r = s.world_from_body.RotationMatrix();
  const BodyAngles<double> a = BodyAnglesFromPose<double>(r, k.Up());
  const double wl = m.wing.WingLength();
  const double wingbeat = std::floor(s.phase);
  nlohmann::json wings;
  for (const WingState& w : s.wings) {
    wings[SideName(w.side)] = {{"phi_deg", RadToDeg(w.phi)},
                               {"theta_deg", RadToDeg(w.theta)},
                               {"psi_deg", RadToDeg(w.psi)},
                               {"dm_over_R", w.d_max_mm / wl},
                               {"gamma_deg", RadToDeg(w.gamma)},
                               {"base_W", Vec3ToJson(w.base_W)},
                               {"tip_W", Vec3ToJson(w.Tip(wl))}};
  }
  return {{"frame", frame},
          {"time_s", t},
          {"wingbeat", static_cast<int>(wingbeat)},
          {"t_over_T", s.phase - wingbeat},
          {"world_from_body", PoseJson(s.world_from_body)},
          {"body_angles_deg",
           {{"yaw", RadToDeg(a.yaw)}, {"body_angle", RadToDeg(a.body_angle)}, {"roll", RadToDeg(a.roll)}}},
          {"head_W", Vec3ToJson(s.world_from_body * m.body.head_b)},
          {"abdomen_tip_W", Vec3ToJson(s.world_from_body * m.body.abdomen_tip_b)},
          {"left_hinge_W", Vec3ToJson(s.world_from_body * m.body.left_hinge_b)},
          {"right_hinge_W", Vec3ToJson(s.world_from_body * m.body.right_hinge_b)},
          {"wings", wings}};
}

namespace {

// What a user measures from the cut-off wing: the planform (hair tips) and, where the hairs
// are drawn, the membrane inside their brim.
void WriteMeasuredMorphology(const SynthScene& scene, const std::filesystem::path& path) {
  Morphology measured = scene.preset.morphology;
  if (scene.preset.appearance.draw_hairs && scene.preset.appearance.draw_wings)
    measured.membrane = MembranePlanform(measured.wing, scene.preset.appearance);
  measured.Save(path);
}

void WriteManifest(const SynthScene& scene, const SynthRecordingOptions& options,
                   const std::filesystem::path& path) {
  RecordingManifest manifest;
  manifest.name = options.name.empty() ? scene.preset.name : options.name;
  for (size_t c = 0; c < scene.rig.cameras.size(); ++c) {
    CameraStreamSpec cs;
    cs.name = scene.rig.cameras[c].name;
    cs.source.type = "image_sequence";
    cs.source.folder = cs.name;
    cs.source.pattern = "frame_%06d.png";
    cs.source.first_number = 0;
    cs.frame_offset = options.frame_offsets[c];
    cs.frame_rate_hz = options.frame_rate_hz;
    cs.shutter_s = options.imaging.shutter_s;
    cs.bit_depth = options.imaging.bit_depth;
    manifest.cameras.push_back(cs);
  }
  manifest.calibration = "calibration.json";  // written later by the calibrate stage
  manifest.gravity_W = scene.rig.gravity_W;
  manifest.morphology = "morphology.json";
  manifest.truth = "truth/truth.json";
  manifest.Save(path);
}

// The calibration-target images, and their truth (each pose and the cameras that see it).
nlohmann::json WriteTargetImages(const SynthScene& scene, const SynthRecordingOptions& options,
                                 const std::filesystem::path& dir, const Progress& progress) {
  const std::vector<Rigid3d> poses =
      MakeTargetPoses(scene.rig, options.target, scene.reference_target_pose, options.target_poses);
  WriteCalibrationImages(dir, scene.rig, options.target, poses, options.target_poses,
                         options.imaging, scene.rig.gravity_W, MixSeed(options.seed, 0xca11b),
                         progress);
  nlohmann::json target_truth = nlohmann::json::array();
  for (size_t i = 0; i < poses.size(); ++i) {
    nlohmann::json seen = nlohmann::json::array();
    for (const Camera& c : scene.rig.cameras)
      if (CameraSeesTarget(c, options.target, poses[i], options.target_poses)) seen.push_back(c.name);
    char name[32];
    std::snprintf(name, sizeof(name), "pose_%02zu.png", i);
    target_truth.push_back({{"image", name}, {"world_from_target", PoseJson(poses[i])}, {"seen_by", seen}});
  }
  return target_truth;
}

// Frames: camera c's frame i shows time (i − offset_c) / fps; both cores render, one frame
// of one camera per job.
void WriteFrames(const SynthScene& scene, const SynthRecordingOptions& options,
                 const std::filesystem::path& dir, const Progress& progress) {
  InsectRenderer renderer(scene.preset.morphology, scene.preset.appearance, options.imaging);
  if (options.defocus_px_per_mm > 0)
    renderer.SetDefocus(scene.view_centre_W + options.focus_offset_mm, options.defocus_px_per_mm);
  const std::vector<int> png = {cv::IMWRITE_PNG_COMPRESSION, options.png_compression};
  const int nc = static_cast<int>(scene.rig.cameras.size());
  const int jobs = scene.frames * nc;
  std::atomic<int> done{0};
  std::atomic<bool> stop{false};
  std::string failure;
#pragma omp parallel for schedule(dynamic)
  for (int job = 0; job < jobs; ++job) {
    if (stop.load()) continue;
    const int i = job / nc, c = job % nc;
    const Camera& cam = scene.rig.cameras[c];
    const double t = (i - options.frame_offsets[c]) / options.frame_rate_hz;
    const cv::Mat img =
        renderer.RenderFrame(cam, scene.preset.kinematics, t, MixSeed(options.seed, 0xf4a3e, i, c));
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%06d.png", i);
    try {
      WriteImageFile(dir / cam.name / name, img, png);
    } catch (const Error& e) {
#pragma omp critical(wingbeat_synth_frame_fail)
      failure = e.what();
      stop = true;
    }
    const int d = ++done;
#pragma omp critical(wingbeat_synth_frame_progress)
    {
      progress.Report(d, jobs, "rendering frames");
      if (progress.StopRequested()) stop = true;
    }
  }
  if (!failure.empty()) throw Error(failure);
  if (stop.load()) throw Error("synth: cancelled");
}

// truth.json: the synchronized frames every camera holds, the motion's §4 plane and its
// amplitude in it (what an analysis reports), the conditions, the target poses.
void WriteTruth(const SynthScene& scene, const SynthRecordingOptions& options,
                const nlohmann::json& target_truth, const std::filesystem::path& path) {
  const KinematicsModel& k = scene.preset.kinematics;
  const Morphology& morph = scene.preset.morphology;
  int k_min = 0, k_max = scene.frames - 1;
  for (int o : options.frame_offsets) {
    k_min = std::max(k_min, -o);
    k_max = std::min(k_max, scene.frames - 1 - o);
  }
  nlohmann::json frames = nlohmann::json::array();
  for (int f = k_min; f <= k_max; ++f) frames.push_back(FrameTruth(scene, f, options.frame_rate_hz));
  const double wl = morph.wing.WingLength();
  const double beta_rule = RegressionStrokePlaneDeg(k, morph);
  const KinematicsModel in_rule_plane = InStrokePlane(k, beta_rule);
  nlohmann::json truth = {
      {"format", "wingbeat-synth-truth"},
      {"version", 1},
      {"conventions", kConventionsVersion},
      {"units", {{"length", "mm"}, {"time", "s"}, {"angles", "deg"}, {"bending", "d_m / R"}}},
      {"preset", scene.preset.name},
      {"description", scene.preset.description},
      {"frame_rate_hz", options.frame_rate_hz},
      {"frames_per_camera", scene.frames},
      {"frame_offsets", options.frame_offsets},
      {"frame_time", "centre of the exposure; synchronized frame k is at k / frame_rate_hz"},
      {"seed", options.seed},
      {"gravity_W", Vec3ToJson(scene.rig.gravity_W)},
      {"cameras_true", "cameras_true.json"},
      {"wing_angles_relative_to", "the preset's stroke plane (stroke_plane_deg)"},
      {"stroke_plane_deg", k.stroke_plane_deg},
      {"stroke_plane_regression_deg", beta_rule},
      {"wingbeat_frequency_hz", k.frequency_hz},
      {"stroke_amplitude_deg",
       {{"right", StrokeAmplitudeDeg(k, Side::kRight)}, {"left", StrokeAmplitudeDeg(k, Side::kLeft)}}},
      {"stroke_amplitude_regression_plane_deg",
       {{"right", StrokeAmplitudeDeg(in_rule_plane, Side::kRight)},
        {"left", StrokeAmplitudeDeg(in_rule_plane, Side::kLeft)}}},
      {"advance_ratio_J", AdvanceRatio(k, wl)},
      {"wing_length_mm", wl},
      {"wing_area_mm2", morph.wing.Area()},
      {"radius_of_gyration_mm", morph.wing.RadiusOfGyration()},
      {"hinge_distance_mm", morph.body.HingeDistance()},
      {"kinematics", k.ToJson()},
      {"appearance", scene.preset.appearance.ToJson()},
      {"imaging", ImagingJson(options.imaging)},
      {"frames", frames}};
  if (!target_truth.is_null()) {
    truth["calibration_target"] = {{"type", TargetTypeName(options.target.type)},
                                   {"rows", options.target.rows},
                                   {"cols", options.target.cols},
                                   {"pitch_mm", options.target.pitch_mm},
                                   {"reference_is_world", true},
                                   {"poses", target_truth}};
  }
  WriteJsonFile(path, truth);
}

}  // namespace

void WriteSynthRecording(const std::filesystem::path& dir, const SynthRecordingOptions& options,
                         const Progress& progress) {
  namespace fs = std::filesystem;
  options.Check();
  const SynthScene scene = MakeSynthScene(options);
  fs::create_directories(dir / "truth");
  for (const Camera& c : scene.rig.cameras) fs::create_directories(dir / c.name);
  WriteMeasuredMorphology(scene, dir / "morphology.json");
  scene.rig.Save(dir / "truth" / "cameras_true.json");
  WriteManifest(scene, options, dir / "recording.json");
  const nlohmann::json target_truth =
      options.calibration_images ? WriteTargetImages(scene, options, dir / "calibration", progress)
                                 : nlohmann::json(nullptr);
  WriteFrames(scene, options, dir, progress);
  WriteTruth(scene, options, target_truth, dir / "truth" / "truth.json");
}

}  // namespace wingbeat::synth
