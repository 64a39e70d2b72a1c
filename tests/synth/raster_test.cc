#include "synth/raster.h"

#include <cmath>

#include <gtest/gtest.h>

namespace wingbeat::synth {
namespace {

double Sum(const cv::Mat& m) { return cv::sum(m)[0]; }

std::vector<Eigen::Vector2d> Rect(double x0, double y0, double x1, double y1) {
  return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
}

TEST(CoverageRaster, RectangleCoverageIsExact) {
  CoverageRaster r;
  r.Reset(cv::Rect(0, 0, 40, 30));
  r.AddPolygon(Rect(10.3, 5.2, 20.7, 9.9), 1.0f);
  cv::Mat c;
  r.Resolve(&c);
  EXPECT_NEAR(Sum(c), 10.4 * 4.7, 1e-4);
  EXPECT_NEAR(c.at<float>(7, 15), 1.0f, 1e-6);   // inside
  EXPECT_NEAR(c.at<float>(7, 25), 0.0f, 1e-6);   // right of it
  EXPECT_NEAR(c.at<float>(2, 15), 0.0f, 1e-6);   // above
  // Pixel 10 spans [9.5, 10.5): 0.2 of it is covered; pixel 21 spans [20.5, 21.5): 0.2.
  EXPECT_NEAR(c.at<float>(7, 10), 0.2f, 1e-5);
  EXPECT_NEAR(c.at<float>(7, 21), 0.2f, 1e-5);
  EXPECT_NEAR(c.at<float>(5, 15), 0.3f, 1e-5);   // [4.5, 5.5) ∩ [5.2, …)
  EXPECT_NEAR(c.at<float>(5, 10), 0.06f, 1e-5);  // corner: 0.2 × 0.3
}

TEST(CoverageRaster, OrientationDoesNotMatterAndWeightsAdd) {
  CoverageRaster a, b;
  a.Reset(cv::Rect(0, 0, 30, 30));
  b.Reset(cv::Rect(0, 0, 30, 30));
  auto p = Rect(3.3, 4.1, 17.2, 19.9);
  a.AddPolygon(p, 2.5f);
  std::reverse(p.begin(), p.end());
  b.AddPolygon(p, 2.5f);
  cv::Mat ca, cb;
  a.Resolve(&ca);
  b.Resolve(&cb);
  EXPECT_LT(cv::norm(ca, cb, cv::NORM_INF), 1e-5);
  EXPECT_NEAR(Sum(ca), 2.5 * 13.9 * 15.8, 1e-3);
}

TEST(CoverageRaster, SharedEdgesLeaveNoSeams) {
  // A quad split into two triangles along a diagonal sums to the quad everywhere.
  const std::vector<Eigen::Vector2d> quad = {{2.2, 3.7}, {25.6, 5.1}, {23.3, 21.4}, {4.9, 18.8}};
  CoverageRaster whole, split;
  whole.Reset(cv::Rect(0, 0, 30, 25));
  split.Reset(cv::Rect(0, 0, 30, 25));
  whole.AddPolygon(quad, 1.0f);
  split.AddPolygon(std::vector<Eigen::Vector2d>{quad[0], quad[1], quad[2]}, 1.0f);
  split.AddPolygon(std::vector<Eigen::Vector2d>{quad[0], quad[2], quad[3]}, 1.0f);
  cv::Mat cw, cs;
  whole.Resolve(&cw);
  split.Resolve(&cs);
  EXPECT_LT(cv::norm(cw, cs, cv::NORM_INF), 1e-5);
  double maxv, minv;
  cv::minMaxLoc(cs, &minv, &maxv);
  EXPECT_LT(maxv, 1.0 + 1e-5);
  EXPECT_GT(minv, -1e-5);
}

TEST(CoverageRaster, ClipsToTheRegionAndHandlesOffsets) {
  CoverageRaster r;
  r.Reset(cv::Rect(100, 50, 20, 20));  // image pixels 100..119 × 50..69
  r.AddPolygon(Rect(90.0, 60.0, 110.0, 200.0), 1.0f);  // sticks out left and below
  cv::Mat c;
  r.Resolve(&c);
  // Inside the region: x ∈ [99.5, 110], y ∈ [60, 69.5] → 10.5 × 9.5.
  EXPECT_NEAR(Sum(c), 10.5 * 9.5, 1e-3);
  EXPECT_NEAR(c.at<float>(15, 0), 1.0f, 1e-6);
  EXPECT_NEAR(c.at<float>(15, 19), 0.0f, 1e-6);
}

TEST(CoverageRaster, ThinSegmentCoversLengthTimesWidth) {
  CoverageRaster r;
  r.Reset(cv::Rect(0, 0, 64, 64));
  r.AddSegment({10.2, 12.9}, {50.7, 40.3}, 0.2, 1.0f);
  cv::Mat c;
  r.Resolve(&c);
  const double len = std::hypot(50.7 - 10.2, 40.3 - 12.9);
  EXPECT_NEAR(Sum(c), 0.2 * len, 1e-3);
  double maxv;
  cv::minMaxLoc(c, nullptr, &maxv);
  EXPECT_LT(maxv, 0.35);  // sub-pixel wide: never a full pixel
}

}  // namespace
}  // namespace wingbeat::synth
