// Silhouettes against the renderer's truth: the background model recovers the backlight, the
// darkness of body and membrane is what the renderer put there, signed distances are exact.

#include "fitting/silhouette.h"

#include <cmath>
#include <cstdio>
#include <vector>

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

TEST(EdgeCorrection, ThresholdCrossingOffsetIsTheBlurredEdgesCrossing) {
  // D Φ(−x/σ) = T at x = x_T, and x_T = 0 where T is half of D.
  for (double d : {0.25, 0.3, 0.4, 0.6, 0.95})
    for (double sigma : {0.5, 1.0, 1.5}) {
      const double x = fitting::ThresholdCrossingOffset(0.2, d, sigma);
      EXPECT_NEAR(d * 0.5 * std::erfc(x / (sigma * std::sqrt(2.0))), 0.2, 1e-9) << d << " " << sigma;
    }
  EXPECT_NEAR(fitting::ThresholdCrossingOffset(0.2, 0.4, 1.0), 0.0, 1e-9);
  EXPECT_LT(fitting::ThresholdCrossingOffset(0.2, 0.3, 1.0), -0.4);  // pale: looks smaller
}

// An edge moving by L along its normal during the exposure: the recorded coverage is the mean
// over the exposure of the blurred edge. Checked against a brute-force mean over 4000 instants,
// the still edge (L = 0), and the sharp limit (σ → 0: a box, crossing at L (1/2 − T/D)).
TEST(EdgeCorrection, SmearedCrossingOffsetIsTheExposuresMeanCrossing) {
  for (double d : {0.25, 0.3, 0.4, 0.6})
    for (double l : {0.5, 3.0, 7.0}) {
      const double sigma = 1.0;
      const double x = fitting::SmearedCrossingOffset(0.2, d, sigma, l);
      double mean = 0;  // exposure mean of the blurred coverage at x
      const int n = 4000;
      for (int i = 0; i < n; ++i) {
        const double s = -0.5 * l + l * (i + 0.5) / n;  // the edge's position at this instant
        mean += 0.5 * std::erfc((x - s) / (sigma * std::sqrt(2.0))) / n;
      }
      EXPECT_NEAR(d * mean, 0.2, 2e-6) << d << " " << l;
    }
  EXPECT_NEAR(fitting::SmearedCrossingOffset(0.2, 0.3, 1.2, 0.0),
              fitting::ThresholdCrossingOffset(0.2, 0.3, 1.2), 1e-12);
  EXPECT_NEAR(fitting::SmearedCrossingOffset(0.2, 0.4, 1.0, 5.0), 0.0, 1e-9);  // D = 2T
  EXPECT_NEAR(fitting::SmearedCrossingOffset(0.2, 0.3, 1e-3, 6.0), 6.0 * (0.5 - 0.2 / 0.3), 1e-3);
  EXPECT_GT(fitting::SmearedCrossingOffset(0.2, 0.6, 1.0, 6.0),
            fitting::SmearedCrossingOffset(0.2, 0.6, 1.0, 0.0) + 0.5);  // dark: looks wider
}

// A pale disk (a membrane of darkness D, radius 20 px) blurred by the optics (σ 0.8 px): the
// thresholded mask's edge lies inside the disk's (D < 2T); the corrected wing SDF's zero level
// is the true circle to 0.25 px, averaged over 72 directions, and at least twice as close.
TEST(EdgeCorrection, PutsABlurredPaleDisksEdgeWhereItIs) {
  fitting::SilhouetteOptions so;
  std::vector<cv::Mat> empty(5, cv::Mat(121, 121, CV_32F, cv::Scalar(0.8)));
  const fitting::BackgroundModel bg = fitting::BackgroundModel::Estimate(empty, so);
  const double radius = 20, c = 60;
  for (double d : {0.25, 0.3}) {
    cv::Mat disk(121, 121, CV_32F);
    const int sub = 8;  // area coverage by supersampling
    for (int y = 0; y < disk.rows; ++y)
      for (int x = 0; x < disk.cols; ++x) {
        int in = 0;
        for (int i = 0; i < sub; ++i)
          for (int j = 0; j < sub; ++j)
            in += std::hypot(x - 0.5 + (i + 0.5) / sub - c, y - 0.5 + (j + 0.5) / sub - c) < radius;
        disk.at<float>(y, x) = static_cast<float>(in) / (sub * sub);
      }
    cv::GaussianBlur(disk, disk, cv::Size(0, 0), so.optical_blur_px);
    const cv::Mat frame = 0.8 * (1.0 - d * disk);
    auto crossing = [&](bool corrected) {
      fitting::SilhouetteOptions o = so;
      o.edge_correction = corrected;
      const fitting::Silhouette s = fitting::MakeSilhouette(frame, bg, o);
      double sum = 0;
      for (int k = 0; k < 72; ++k) {
        const double a = 2 * M_PI * k / 72;
        double prev = -1, r = radius - 4;
        for (double q = radius - 4; q <= radius + 4; q += 0.05) {
          const cv::Point2f p(static_cast<float>(c + q * std::cos(a)), static_cast<float>(c + q * std::sin(a)));
          cv::Mat v;
          cv::getRectSubPix(s.wing_sdf, cv::Size(1, 1), p, v);
          if (v.at<float>(0, 0) >= 0 && prev < 0) {
            r = q;
            break;
          }
          prev = v.at<float>(0, 0);
        }
        sum += r;
      }
      return sum / 72;
    };
    // Measured: D 0.25: 18.96 → 20.14 px; D 0.3: 19.55 → 20.21 px (silhouette.cc: the
    // darkness behind the edge is taken within 2σ, short of the plateau of its smoothed profile).
    const double plain = crossing(false), corrected = crossing(true);
    std::printf("D %.2f: edge at %.2f px uncorrected, %.2f px corrected (true %.0f)\n", d, plain,
                corrected, radius);
    EXPECT_LT(plain, radius - 0.3) << "D " << d;
    EXPECT_NEAR(corrected, radius, 0.25) << "D " << d << " (uncorrected " << plain << ")";
    EXPECT_LT(std::abs(corrected - radius), 0.5 * std::abs(plain - radius)) << "D " << d;
  }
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
