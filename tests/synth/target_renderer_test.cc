#include "synth/target_renderer.h"

#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "calib/target.h"
#include "core/json_io.h"
#include "synth/presets.h"
#include "tests/test_support.h"

namespace wingbeat::synth {
namespace {

struct TargetScene {
  TargetSpec spec;
  Rigid3d reference;
  CameraRig rig;
  std::vector<Rigid3d> poses;
  TargetPoseOptions options;
};

TargetScene MakeSetup(TargetType type, int width = 896, int height = 488) {
  TargetScene s;
  s.spec.type = type;
  s.reference = ReferenceTargetPose({-1, -1, -1}, {0, 0, 1});
  s.rig = PresetRig({width, height, s.reference * s.spec.Centre()});
  s.poses = MakeTargetPoses(s.rig, s.spec, s.reference, s.options);
  return s;
}

// Max distance between detected points and the projected truth (either detection order).
double MatchError(const std::vector<cv::Point2f>& found, const std::vector<Eigen::Vector2d>& truth) {
  if (found.size() != truth.size()) return 1e9;
  double fwd = 0, rev = 0;
  const size_t n = truth.size();
  for (size_t i = 0; i < n; ++i) {
    fwd = std::max(fwd, (Eigen::Vector2d(found[i].x, found[i].y) - truth[i]).norm());
    rev = std::max(rev, (Eigen::Vector2d(found[i].x, found[i].y) - truth[n - 1 - i]).norm());
  }
  std::printf("  max error %.3f px (%s order)\n", std::min(fwd, rev), fwd <= rev ? "forward" : "reversed");
  return std::min(fwd, rev);
}

TEST(TargetRenderer, ReferencePoseDefinesTheWorldFrame) {
  const TargetScene s = MakeSetup(TargetType::kChessboard);
  const Rigid3d& ref = s.poses[0];
  EXPECT_LT(ref.translation.norm(), 1e-12);  // first corner at W's origin
  const Eigen::Matrix3d r = ref.RotationMatrix();
  EXPECT_LT((r.col(2) + Eigen::Vector3d(1, 1, 1).normalized()).norm(), 1e-12);  // z away from the cameras
  // Rotated from level only about a horizontal axis.
  const Eigen::AngleAxisd aa(r);
  EXPECT_NEAR(aa.axis().z(), 0.0, 1e-9);
  // The calibrated world: the reference rotated by the smallest rotation making gravity −Z.
  const Eigen::Vector3d g_target = r.transpose() * Eigen::Vector3d(0, 0, -1);
  const Eigen::Matrix3d world_from_target =
      Eigen::Quaterniond::FromTwoVectors(g_target, Eigen::Vector3d(0, 0, -1)).toRotationMatrix();
  EXPECT_LT((world_from_target - r).norm(), 1e-9);
  // Seen by all three cameras; every other pose by at least two.
  for (const Camera& c : s.rig.cameras) EXPECT_TRUE(CameraSeesTarget(c, s.spec, ref, s.options));
  ASSERT_EQ(s.poses.size(), 15u);
  for (size_t i = 1; i < s.poses.size(); ++i) {
    int seen = 0;
    for (const Camera& c : s.rig.cameras) seen += CameraSeesTarget(c, s.spec, s.poses[i], s.options);
    EXPECT_GE(seen, 2) << i;
  }
}

TEST(TargetRenderer, ColourBoardReferenceIsItsSection1aFrame) {
  // 11 x 8 squares: the board's colours label it (CONVENTIONS.md §1a, z toward the cameras),
  // and the reference pose puts that frame at W, so the detected labels are W's.
  TargetSpec spec;
  spec.cols = 10;
  spec.rows = 7;
  spec.pitch_mm = 0.30;
  const auto board_from_target = ColourFrameFromTarget(spec);
  ASSERT_TRUE(board_from_target);
  const Rigid3d w_from_board = ReferenceTargetPose({1, 1, 1}, {0, 0, 1});
  const Rigid3d reference = w_from_board * *board_from_target;
  const CameraRig rig = PresetRig({896, 488, reference * spec.Centre()});
  ::wingbeat::TargetSpec calib_spec;
  calib_spec.cols = spec.cols;
  calib_spec.rows = spec.rows;
  calib_spec.pitch_mm = spec.pitch_mm;
  const auto model = calib_spec.ModelPoints();
  for (const Camera& cam : rig.cameras) {
    ASSERT_TRUE(CameraSeesTarget(cam, spec, reference, TargetPoseOptions{})) << cam.name;
    const cv::Mat img = RenderTarget(cam, spec, reference, ImagingOptions{}, 5);
    const auto d = DetectTargetLabelled(img, calib_spec);
    ASSERT_TRUE(d) << cam.name;
    EXPECT_TRUE(d->labels_from_colours) << cam.name;
    double worst = 0;
    for (size_t i = 0; i < model.size(); ++i)
      worst = std::max(worst, (d->points[i] - cam.Project(w_from_board * model[i])).norm());
    EXPECT_LT(worst, 0.2) << cam.name;
  }
  // Boards symmetric under a half turn keep the target frame.
  spec.cols = 8;
  spec.rows = 6;
  EXPECT_FALSE(ColourFrameFromTarget(spec));
}

TEST(TargetRenderer, ChessboardCornersAreFoundAtTheProjectedTruth) {
  const TargetScene s = MakeSetup(TargetType::kChessboard);
  ImagingOptions imaging;  // realistic noise
  const auto pts = s.spec.FeaturePoints();
  int checked = 0;
  for (size_t pi = 0; pi < s.poses.size(); pi += 4) {
    for (const Camera& cam : s.rig.cameras) {
      if (!CameraSeesTarget(cam, s.spec, s.poses[pi], s.options)) continue;
      const cv::Mat img = RenderTarget(cam, s.spec, s.poses[pi], imaging, 17 + pi);
      std::vector<cv::Point2f> corners;
      // NORMALIZE_IMAGE (a default flag) equalizes the histogram of a mostly bright frame and
      // loses a strongly sheared board now and then; adaptive thresholding alone finds all.
      ASSERT_TRUE(cv::findChessboardCorners(img, cv::Size(s.spec.cols, s.spec.rows), corners,
                                            cv::CALIB_CB_ADAPTIVE_THRESH))
          << cam.name << " pose " << pi;
      cv::cornerSubPix(img, corners, cv::Size(5, 5), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-4));
      std::vector<Eigen::Vector2d> truth;
      for (const auto& p : pts) truth.push_back(cam.Project(s.poses[pi] * p));
      EXPECT_LT(MatchError(corners, truth), 0.1) << cam.name << " pose " << pi;
      ++checked;
    }
  }
  EXPECT_GE(checked, 6);
}

TEST(TargetRenderer, CircleGridCentresAreFoundAtTheProjectedTruth) {
  const TargetScene s = MakeSetup(TargetType::kCirclesSymmetric);
  ImagingOptions imaging;
  const auto pts = s.spec.FeaturePoints();
  for (const Camera& cam : s.rig.cameras) {
    const cv::Mat img = RenderTarget(cam, s.spec, s.poses[0], imaging, 5);
    std::vector<cv::Point2f> centres;
    // The default grid finder is fragile under strong shear; clustering finds every view.
    ASSERT_TRUE(cv::findCirclesGrid(img, cv::Size(s.spec.cols, s.spec.rows), centres,
                                    cv::CALIB_CB_SYMMETRIC_GRID | cv::CALIB_CB_CLUSTERING))
        << cam.name;
    std::vector<Eigen::Vector2d> truth;
    for (const auto& p : pts) truth.push_back(cam.Project(s.poses[0] * p));
    EXPECT_LT(MatchError(centres, truth), 0.15) << cam.name;
  }
}

TEST(TargetRenderer, WritesTheDocumentedLayout) {
  const TargetScene s = MakeSetup(TargetType::kChessboard);
  test::ScratchDir dir("synth_targets");
  const auto out = dir.path() / "calibration";
  ImagingOptions imaging;
  const std::vector<Rigid3d> poses(s.poses.begin(), s.poses.begin() + 6);
  const int n = WriteCalibrationImages(out, s.rig, s.spec, poses, s.options, imaging,
                                       {0, 0, -1}, 3);
  const nlohmann::json j = ReadJsonFile(out / "calibration_images.json");
  EXPECT_EQ(j.at("format"), "wingbeat-calibration-images");
  EXPECT_EQ(j.at("target").at("type"), "chessboard");
  EXPECT_EQ(j.at("target").at("rows"), 6);
  EXPECT_EQ(j.at("target").at("cols"), 8);
  EXPECT_EQ(j.at("poses").size(), 6u);
  // Gravity in the first camera's frame (a board's own frame is ambiguous up to its symmetry).
  EXPECT_EQ(j.at("gravity").at("frame"), s.rig.cameras.front().name);
  const Eigen::Vector3d g = RequireVector3(j.at("gravity"), "direction", "test");
  EXPECT_LT((g - s.rig.cameras.front().cam_from_world.rotation * Eigen::Vector3d(0, 0, -1)).norm(),
            1e-9);
  int files = 0;
  for (const Camera& cam : s.rig.cameras) {
    for (size_t i = 0; i < poses.size(); ++i) {
      const auto path = out / cam.name / j.at("poses")[i].get<std::string>();
      const bool seen = CameraSeesTarget(cam, s.spec, poses[i], s.options);
      EXPECT_EQ(std::filesystem::exists(path), seen) << path;
      files += seen;
      if (seen && i == 0) {
        const cv::Mat img = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
        EXPECT_EQ(img.size(), cv::Size(cam.width, cam.height));
      }
    }
  }
  EXPECT_EQ(files, n);
}

}  // namespace
}  // namespace wingbeat::synth
