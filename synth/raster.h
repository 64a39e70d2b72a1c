#pragma once
// Exact area-coverage polygon rasterizer: signed-area accumulation per scanline and one prefix
// sum per row (the libart / font-rs method). It is anti-aliased by construction, additive
// (polygons that share an edge sum to exactly 1 there, so a triangulated or stripped surface
// shows no seams) and handles any simple or non-convex polygon, sub-pixel thin ones included.

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace wingbeat::synth {

class CoverageRaster {
 public:
  // Clears the accumulator for the image pixels inside `roi`.
  void Reset(const cv::Rect& roi);
  const cv::Rect& roi() const { return roi_; }

  // Adds weight × (fraction of each pixel covered by the polygon). Vertices in image pixel
  // coordinates (pixel centres at integers, as in calib/camera.h); either orientation.
  void AddPolygon(const Eigen::Vector2d* points, int count, float weight);
  void AddPolygon(const std::vector<Eigen::Vector2d>& points, float weight) {
    AddPolygon(points.data(), static_cast<int>(points.size()), weight);
  }
  // A straight stroke from a to b, `width_px` wide (a rectangle), e.g. a hair or a leg segment.
  // `extend_px` lengthens it at both ends (to close joints of a polyline).
  void AddSegment(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double width_px,
                  float weight, double extend_px = 0);

  // The accumulated weighted coverage of every ROI pixel (CV_32F, roi().size()).
  void Resolve(cv::Mat* out) const;

 private:
  void Line(double x0, double y0, double x1, double y1, float dir);
  void ClippedLine(double x0, double y0, double x1, double y1, float dir);

  cv::Rect roi_;
  int stride_ = 0;  // roi width + 2: the accumulator's last columns take the right-hand spill
  std::vector<float> acc_;
};

}  // namespace wingbeat::synth
