// Target spec and detection on rendered chessboards.

#include "calib/target.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "tests/calib/render_chessboard.h"
#include "tests/calib/synthetic_rig.h"

namespace wingbeat {
namespace {

TEST(TargetSpec, FromJsonAndModel) {
  const auto t = TargetSpec::FromJson(
      nlohmann::json{{"type", "chessboard"}, {"rows", 6}, {"cols", 8}, {"pitch_mm", 0.25}}, "t");
  EXPECT_EQ(t.NumPoints(), 48);
  const auto m = t.ModelPoints();
  EXPECT_EQ(m[1], Eigen::Vector3d(0.25, 0, 0));   // x along cols
  EXPECT_EQ(m[8], Eigen::Vector3d(0, 0.25, 0));   // y along rows
  EXPECT_EQ(t.Symmetries().size(), 4u);
  EXPECT_THROW(TargetSpec::FromJson(nlohmann::json{{"type", "dots"}, {"rows", 6}, {"cols", 8}, {"pitch_mm", 1}}, "t"),
               Error);
  EXPECT_THROW(TargetSpec::FromJson(nlohmann::json{{"type", "chessboard"}, {"rows", 6}, {"cols", 8}, {"pitch_mm", 0}}, "t"),
               Error);
}

TEST(TargetDetection, RenderedChessboardSubPixelAndOrdered) {
  test::SyntheticRig s = test::MakeSyntheticRig(8, 0.0, 11);
  const auto model = s.target.ModelPoints();
  int views = 0;
  for (const auto& o : s.clean) {
    const Camera& cam = s.cameras[o.camera];
    const cv::Mat img = test::RenderChessboard(cam, s.target, s.world_from_target[o.pose]);
    const auto det = DetectTarget(img, s.target);
    if (!det) continue;  // steep views may be missed; counted below
    ++views;
    // The detection equals the truth up to the board's symmetry; find that element.
    double best = 1e9, best_rms = 0;
    for (const auto& perm : s.target.Symmetries()) {
      double worst = 0, ss = 0;
      for (int i = 0; i < s.target.NumPoints(); ++i) {
        worst = std::max(worst, ((*det)[i] - o.points[perm[i]]).norm());
        ss += ((*det)[i] - o.points[perm[i]]).squaredNorm();
      }
      if (worst < best) best = worst, best_rms = std::sqrt(ss / (2 * s.target.NumPoints()));
    }
    // Tolerances: 0.35 px worst corner, 0.1 px RMS per coordinate (anti-aliased rendering).
    EXPECT_LT(best, 0.35) << "camera " << o.camera << " pose " << o.pose;
    EXPECT_LT(best_rms, 0.1) << "camera " << o.camera << " pose " << o.pose;
    // Ordering rule: target +z away from the camera and origin highest in the image.
    const auto& d = *det;
    const Eigen::Vector2d ex = d[s.target.cols - 1] - d[0], ey = d[s.target.NumPoints() - s.target.cols] - d[0];
    EXPECT_GT(ex.x() * ey.y() - ex.y() * ey.x(), 0);
    const auto again = NormaliseTargetOrder(d, s.target);
    EXPECT_EQ(again[0], d[0]);
  }
  EXPECT_GE(views, static_cast<int>(s.clean.size()) - 2);
}

TEST(TargetDetection, NothingFoundOnBlankOrWrongSpec) {
  test::SyntheticRig s = test::MakeSyntheticRig(1, 0.0, 11);
  const cv::Mat blank(640, 1024, CV_8U, cv::Scalar(200));
  EXPECT_FALSE(DetectTarget(blank, s.target));
  const cv::Mat img = test::RenderChessboard(s.cameras[0], s.target, s.world_from_target[0]);
  ASSERT_TRUE(DetectTarget(img, s.target));
  TargetSpec wrong = s.target;
  wrong.rows = 7;  // more corners than the board has
  wrong.cols = 9;
  EXPECT_FALSE(DetectTarget(img, wrong));
}

}  // namespace
}  // namespace wingbeat
