#include "synth/synth_recording.h"

#include <cmath>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/json_io.h"
#include "core/morphology.h"
#include "core/recording_manifest.h"
#include "core/truth_io.h"
#include "tests/test_support.h"

namespace wingbeat::synth {
namespace {

SynthRecordingOptions Small() {
  SynthRecordingOptions o;
  o.frames = 5;
  o.width = 448;
  o.height = 352;
  o.target_poses.num_poses = 5;
  o.frame_offsets = {0, 2, -1};
  return o;
}

TEST(SynthRecording, WritesALoadableRecordingWithTruth) {
  test::ScratchDir dir("synth_rec");
  const SynthRecordingOptions o = Small();
  WriteSynthRecording(dir.path(), o);
  const RecordingManifest m = RecordingManifest::Load(dir / "recording.json");
  ASSERT_EQ(m.cameras.size(), 3u);
  EXPECT_EQ(m.calibration, "calibration.json");
  EXPECT_FALSE(std::filesystem::exists(dir / "calibration.json"));  // the calibrate stage's job
  EXPECT_EQ(m.truth, "truth/truth.json");
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(m.cameras[c].frame_offset, o.frame_offsets[c]);
    EXPECT_EQ(*m.cameras[c].bit_depth, 8);
    EXPECT_DOUBLE_EQ(*m.cameras[c].frame_rate_hz, 10000);
    EXPECT_DOUBLE_EQ(*m.cameras[c].shutter_s, 20e-6);
    for (int i = 0; i < o.frames; ++i) {
      char name[32];
      std::snprintf(name, sizeof(name), "frame_%06d.png", i);
      const cv::Mat img = cv::imread((dir.path() / m.cameras[c].source.folder / name).string(),
                                     cv::IMREAD_UNCHANGED);
      ASSERT_FALSE(img.empty()) << name;
      EXPECT_EQ(img.size(), cv::Size(448, 352));
      double lo;
      cv::minMaxLoc(img, &lo, nullptr);
      EXPECT_LT(lo, 60) << "insect in view of " << m.cameras[c].name << " frame " << i;
    }
  }
  const Morphology morph = Morphology::Load(m.Resolve(m.morphology));
  EXPECT_NEAR(morph.wing.WingLength(), 0.61, 1e-6);
  const CameraRig rig = CameraRig::Load(dir / "truth" / "cameras_true.json");
  EXPECT_EQ(rig.cameras.size(), 3u);

  const nlohmann::json t = ReadJsonFile(m.Resolve(m.truth));
  EXPECT_EQ(t.at("conventions"), kConventionsVersion);
  EXPECT_EQ(t.at("units").at("angles"), "deg");
  // Synchronized frames present in every camera: k + offset_c in [0, 5) → k ∈ [1, 2].
  const auto& frames = t.at("frames");
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].at("frame"), 1);
  EXPECT_NEAR(frames[0].at("time_s").get<double>(), 1e-4, 1e-12);
  // The truth agrees with the kinematics description it carries.
  const KinematicsModel k = KinematicsModel::FromJson(t.at("kinematics"), "truth");
  const InsectState s = k.Evaluate(1e-4, morph);
  const auto& right = frames[0].at("wings").at("right");
  EXPECT_NEAR(right.at("phi_deg").get<double>(), RadToDeg(s.wings[0].phi), 1e-9);
  EXPECT_NEAR(right.at("dm_over_R").get<double>(), s.wings[0].d_max_mm / 0.61, 1e-9);
  const Eigen::Vector3d tip = RequireVector3(right, "tip_W", "truth");
  EXPECT_LT((tip - s.wings[0].Tip(0.61)).norm(), 1e-9);
  EXPECT_NEAR(frames[0].at("t_over_T").get<double>(), 361 * 1e-4, 1e-9);
  // The §4 plane of the motion it carries, and the amplitude in that plane.
  EXPECT_NEAR(t.at("stroke_plane_regression_deg").get<double>(),
              RegressionStrokePlaneDeg(k, morph), 1e-9);
  EXPECT_NEAR(t.at("stroke_amplitude_regression_plane_deg").at("right").get<double>(),
              StrokeAmplitudeDeg(InStrokePlane(k, RegressionStrokePlaneDeg(k, morph)),
                                 Side::kRight),
              1e-9);
  // World-frame contract: the reference target pose is W.
  const auto& pose0 = t.at("calibration_target").at("poses")[0];
  EXPECT_LT(RequireVector3(pose0.at("world_from_target"), "translation_mm", "t").norm(), 1e-12);
  EXPECT_EQ(pose0.at("seen_by").size(), 3u);
  EXPECT_TRUE(std::filesystem::exists(dir / "calibration" / "calibration_images.json"));
  EXPECT_TRUE(std::filesystem::exists(dir / "calibration" / "cam3" / "pose_00.png"));
}

// --fling-fold: the recording's morphology gains a hindwing boundary and the truth carries γ
// per wing and frame, as the kinematics it describes; without it γ is 0 in the truth.
TEST(SynthRecording, FlingFoldIsInTheTruthAndTheMorphology) {
  test::ScratchDir dir("synth_fold");
  SynthRecordingOptions o = Small();
  o.calibration_images = false;
  o.frame_offsets = {0, 0, 0};
  o.fling_fold_deg = 75;
  o.frames = 3;
  o.start_phase = 0.5;  // at the fling
  WriteSynthRecording(dir.path(), o);
  const Morphology morph = Morphology::Load(dir / "morphology.json");
  ASSERT_TRUE(morph.hindwing_boundary.has_value());
  const nlohmann::json t = ReadJsonFile(dir / "truth" / "truth.json");
  const KinematicsModel k = KinematicsModel::FromJson(t.at("kinematics"), "truth");
  const auto& frames = t.at("frames");
  ASSERT_EQ(frames.size(), 3u);
  double largest = 0;
  for (const auto& f : frames) {
    const InsectState s = k.Evaluate(f.at("time_s").get<double>(), morph);
    for (int w = 0; w < 2; ++w) {
      const double g = f.at("wings").at(w == 0 ? "right" : "left").at("gamma_deg").get<double>();
      EXPECT_NEAR(g, RadToDeg(s.wings[w].gamma), 1e-9);
      largest = std::max(largest, g);
    }
  }
  EXPECT_GT(largest, 30);  // the fling folds
  const KinematicSeries series = LoadSyntheticTruth(dir / "truth" / "truth.json");
  EXPECT_NEAR(RadToDeg(series.frames[0].Wing(Side::kRight).gamma),
              frames[0]["wings"]["right"]["gamma_deg"].get<double>(), 1e-9);

  o.fling_fold_deg = 95;
  EXPECT_THROW(o.Check(), Error);
}

TEST(SynthRecording, CameraFramesFollowTheirOffsets) {
  // Camera c's frame i shows time (i − offset_c)/fps: with offsets (0, 2) cam2's frame 2 and
  // cam1's frame 0 are the same instant, so the same truth.
  SynthRecordingOptions o = Small();
  o.imaging.noise_scale = 0;
  o.imaging.flicker = 0;
  o.calibration_images = false;
  const SynthScene scene = MakeSynthScene(o);
  const InsectRenderer r(scene.preset.morphology, scene.preset.appearance, o.imaging);
  cv::Mat a, b;
  r.RenderTransmittance(scene.rig.cameras[0], r.ExposureInstants(scene.preset.kinematics, 0.0), &a);
  test::ScratchDir dir("synth_offsets");
  WriteSynthRecording(dir.path(), o);
  const cv::Mat cam1_0 = cv::imread((dir / "cam1/frame_000000.png").string(), cv::IMREAD_UNCHANGED);
  const cv::Mat cam1_2 = cv::imread((dir / "cam1/frame_000002.png").string(), cv::IMREAD_UNCHANGED);
  const cv::Mat cam2_2 = cv::imread((dir / "cam2/frame_000002.png").string(), cv::IMREAD_UNCHANGED);
  const cv::Mat cam2_0 = cv::imread((dir / "cam2/frame_000000.png").string(), cv::IMREAD_UNCHANGED);
  // Noise-free and deterministic: re-render cam2 at time 0 and compare with its frame 2.
  const cv::Mat again = r.RenderFrame(scene.rig.cameras[1], scene.preset.kinematics, 0.0, 0);
  EXPECT_EQ(cv::norm(again, cam2_2, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(again, cam2_0, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(cam1_0, cam1_2, cv::NORM_INF), 0.0);
}

TEST(SynthRecording, LeftOutPartsAreNotDrawn) {
  // Without legs and antennae the frame is lighter (they are dark and nearly opaque), and
  // nowhere darker.
  SynthRecordingOptions o = Small();
  o.imaging.noise_scale = 0;
  o.imaging.flicker = 0;
  const SynthScene full = MakeSynthScene(o);
  o.leave_out = {"appendages", "hairs"};
  const SynthScene bare = MakeSynthScene(o);
  EXPECT_FALSE(bare.preset.appearance.draw_appendages);
  EXPECT_FALSE(bare.preset.appearance.draw_hairs);
  EXPECT_TRUE(bare.preset.appearance.draw_vein);
  // Each on the image (the renderer returns the insect's ROI only).
  cv::Mat a, b;
  for (const SynthScene* s : {&full, &bare}) {
    const InsectRenderer r(s->preset.morphology, s->preset.appearance, o.imaging);
    cv::Mat roi;
    const cv::Rect box = r.RenderTransmittance(
        s->rig.cameras[0], r.ExposureInstants(s->preset.kinematics, 0.0), &roi);
    cv::Mat image(o.height, o.width, roi.type(), cv::Scalar(1.0));
    roi.copyTo(image(box));
    (s == &full ? a : b) = image;
  }
  cv::Mat lighter = b - a, darker = a - b;  // saturating
  EXPECT_GT(cv::sum(lighter)[0], 20.0);
  EXPECT_LT(cv::sum(darker)[0], 1e-6);
  o.leave_out = {"wings"};
  EXPECT_THROW(MakeSynthScene(o), Error);
}

TEST(SynthRecording, TwelveBitFramesAre16BitPngs) {
  test::ScratchDir dir("synth_12");
  SynthRecordingOptions o = Small();
  o.frames = 2;
  o.imaging.bit_depth = 12;
  o.calibration_images = false;
  o.preset = "hover";
  WriteSynthRecording(dir.path(), o);
  const cv::Mat img = cv::imread((dir / "cam3/frame_000001.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(img.type(), CV_16U);
  double hi;
  cv::minMaxLoc(img, nullptr, &hi);
  EXPECT_LE(hi, 4095);
  EXPECT_GT(hi, 3000);
  EXPECT_EQ(*RecordingManifest::Load(dir / "recording.json").cameras[0].bit_depth, 12);
}

TEST(SynthRecording, OptionsAreChecked) {
  SynthRecordingOptions o;
  o.frame_offsets = {0, 1};
  EXPECT_THROW(o.Check(), Error);
  o = SynthRecordingOptions();
  o.imaging.shutter_s = 2e-4;  // longer than 1/fps
  EXPECT_THROW(o.Check(), Error);
  o = SynthRecordingOptions();
  o.preset = "dragonfly";
  EXPECT_THROW(MakeSynthScene(o), Error);
  EXPECT_EQ(SynthRecordingOptions().NumFrames(361), 181);  // 6.5 wingbeats at 10 kHz
}

}  // namespace
}  // namespace wingbeat::synth
