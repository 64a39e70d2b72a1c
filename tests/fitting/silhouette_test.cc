// Silhouettes against the renderer's truth: the background model recovers the backlight, the
// darkness of body and membrane is what the renderer put there, signed distances are exact.

#include "fitting/silhouette.h"

#include "core/error.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "tests/fitting/fitting_fixture.h"

namespace wingbeat {
namespace {

TEST(SignedDistance, DiskMatchesAnalyticDistance) {
  cv::Mat mask = cv::Mat::zeros(101, 101, CV_8U);
  cv::circle(mask, {50, 50}, 20, cv::Scalar(255), cv::FILLED);
  const cv::Mat sdf = fitting::SignedDistance(mask, 100);
  for (const auto& [u, v] : std::vector<std::pair<int, int>>{{50, 50}, {80, 50}, {50, 95}, {60, 62}}) {
    const double r = std::hypot(u - 50.0, v - 50.0);
    EXPECT_NEAR(sdf.at<float>(v, u), r - 20.5, 1.0) << u << "," << v;  // to pixel quantization
  }
  EXPECT_LT(sdf.at<float>(50, 50), 0);
  const cv::Mat clamped = fitting::SignedDistance(mask, 10);
  EXPECT_FLOAT_EQ(clamped.at<float>(0, 0), 10.0f);
}

TEST(Silhouette, BackgroundAndDarknessMatchRendererTruth) {
  test::RenderedInsect ins("encarsia", 448, 320);
  fitting::SilhouetteOptions so;
  std::vector<cv::Mat> frames;
  for (int k = 0; k < 25; ++k) frames.push_back(ins.Render(k * 7)[0]);
  const fitting::BackgroundModel bg = fitting::BackgroundModel::Estimate(frames, so);
  // The true backlight: the same camera with nothing in view and no noise.
  test::RenderedInsect empty("encarsia", 448, 320);
  empty.preset.appearance.draw_body = empty.preset.appearance.draw_wings = false;
  empty.preset.appearance.draw_hairs = empty.preset.appearance.draw_appendages = false;
  empty.preset.appearance.draw_vein = false;
  empty.imaging.noise_scale = 0;
  empty.imaging.flicker = 0;
  const cv::Mat light = empty.Render(0)[0];
  cv::Mat rel;
  cv::absdiff(bg.image(), light, rel);
  cv::divide(rel, light, rel);
  const double bad = cv::countNonZero(rel > 0.02);
  EXPECT_LT(bad / rel.total(), 0.01);  // ≤ 1 % of pixels off by more than 2 %

  // Darkness: the opaque body ≈ 1 − 0.05, background ≈ 0.
  const fitting::ModelParameters truth = ins.Truth(40);
  const cv::Mat frame = ins.Render(40)[0];
  const fitting::Silhouette s = fitting::MakeSilhouette(frame, bg, so);
  const Eigen::Vector2d body_px =
      ins.rig.cameras[0].Project(truth.WorldFromBody() * ins.preset.morphology.body.ellipsoids[0].center_b);
  const float body_dark = s.darkness.at<float>(cvRound(body_px.y()), cvRound(body_px.x()));
  EXPECT_GT(body_dark, 0.85f);
  EXPECT_LT(cv::mean(s.darkness(cv::Rect(0, 0, 40, 40)))[0], 0.02);
  EXPECT_GT(s.dark_pixels, 500);
  EXPECT_TRUE(s.body_mask.at<uint8_t>(cvRound(body_px.y()), cvRound(body_px.x())));
  EXPECT_NEAR(s.light_gain, 1.0, 0.02);
}

// Where something dark never moves (a pixel the insect never leaves), the background comes from
// the smooth backlight fitted around it: a degree-4 vignetting must be recovered under a blob.
TEST(Silhouette, BackgroundUnderAStillBlobFollowsTheVignetting) {
  const int w = 160, h = 120;
  cv::Mat light(h, w, CV_32F);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const double x = 2.0 * u / (w - 1) - 1, y = 2.0 * v / (h - 1) - 1;
      light.at<float>(v, u) = static_cast<float>(0.9 - 0.25 * x * x - 0.15 * y * y * y * y +
                                                 0.05 * x * y + 0.03 * x);
    }
  std::vector<cv::Mat> frames;
  for (int k = 0; k < 5; ++k) {
    cv::Mat f = light.clone();
    cv::circle(f, {110, 40}, 15, cv::Scalar(0.05), cv::FILLED);  // still: in every frame
    cv::circle(f, {20 + 25 * k, 90}, 8, cv::Scalar(0.1), cv::FILLED);  // moving
    frames.push_back(f);
  }
  const fitting::BackgroundModel bg = fitting::BackgroundModel::Estimate(frames, fitting::SilhouetteOptions{});
  for (const auto& [u, v] : std::vector<std::pair<int, int>>{{110, 40}, {100, 35}, {120, 48}, {70, 90}}) {
    const float truth = light.at<float>(v, u);
    EXPECT_NEAR(bg.image().at<float>(v, u), truth, 0.005 * truth) << u << "," << v;
  }
}

TEST(Silhouette, RejectsMismatchedFrames) {
  fitting::SilhouetteOptions so;
  std::vector<cv::Mat> frames(3, cv::Mat(20, 30, CV_32F, cv::Scalar(0.8)));
  const fitting::BackgroundModel bg = fitting::BackgroundModel::Estimate(frames, so);
  EXPECT_THROW(fitting::MakeSilhouette(cv::Mat(21, 30, CV_32F, cv::Scalar(0.8)), bg, so), Error);
  frames.pop_back();
  frames.pop_back();
  EXPECT_THROW(fitting::BackgroundModel::Estimate(frames, so), Error);
  so.wing_threshold = 0.9;
  EXPECT_THROW(so.Check(), Error);
}

}  // namespace
}  // namespace wingbeat
