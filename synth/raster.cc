#include "synth/raster.h"

#include <algorithm>
#include <cmath>

namespace wingbeat::synth {

void CoverageRaster::Reset(const cv::Rect& roi) {
  roi_ = roi;
  stride_ = std::max(0, roi.width) + 2;
  acc_.assign(static_cast<size_t>(stride_) * std::max(0, roi.height), 0.0f);
}

void CoverageRaster::AddPolygon(const Eigen::Vector2d* points, int count, float weight) {
  if (count < 3 || roi_.width <= 0 || roi_.height <= 0) return;
  // Accumulator coordinates: pixel i spans [i, i + 1).
  const double ox = 0.5 - roi_.x, oy = 0.5 - roi_.y;
  double area2 = 0;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector2d& p = points[i];
    const Eigen::Vector2d& q = points[(i + 1) % count];
    area2 += p.x() * q.y() - q.x() * p.y();
  }
  if (area2 == 0 || !std::isfinite(area2)) return;
  // With y pointing down, a positive shoelace area accumulates −1 inside: flip to +weight.
  const float dir = area2 > 0 ? -weight : weight;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector2d& p = points[i];
    const Eigen::Vector2d& q = points[(i + 1) % count];
    ClippedLine(p.x() + ox, p.y() + oy, q.x() + ox, q.y() + oy, dir);
  }
}

void CoverageRaster::AddSegment(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                double width_px, float weight, double extend_px) {
  Eigen::Vector2d d = b - a;
  const double len = d.norm();
  if (!(len > 1e-9) || !(width_px > 0)) return;
  d /= len;
  const Eigen::Vector2d n(-d.y() * 0.5 * width_px, d.x() * 0.5 * width_px);
  const Eigen::Vector2d a2 = a - extend_px * d, b2 = b + extend_px * d;
  const Eigen::Vector2d quad[4] = {a2 + n, b2 + n, b2 - n, a2 - n};
  AddPolygon(quad, 4, weight);
}

// Splits a segment at the left and right ROI borders and clamps x into [0, width]: everything
// left of the ROI then lands in column 0 of the accumulator, which is exactly what the prefix
// sum needs; everything right of it in the spill columns, which are discarded.
void CoverageRaster::ClippedLine(double x0, double y0, double x1, double y1, float dir) {
  const double w = roi_.width;
  double ts[4] = {0, 1, 1, 1};
  int n = 1;
  if (x0 != x1) {
    for (double xb : {0.0, w}) {
      const double t = (xb - x0) / (x1 - x0);
      if (t > 0 && t < 1) ts[n++] = t;
    }
  }
  if (n == 3 && ts[2] < ts[1]) std::swap(ts[1], ts[2]);  // ts[0] = 0 is already first
  ts[n] = 1;
  for (int i = 0; i < n; ++i) {
    const double ta = ts[i], tb = ts[i + 1];
    if (tb <= ta) continue;
    const double xa = std::clamp(x0 + ta * (x1 - x0), 0.0, w);
    const double xb = std::clamp(x0 + tb * (x1 - x0), 0.0, w);
    Line(xa, y0 + ta * (y1 - y0), xb, y0 + tb * (y1 - y0), dir);
  }
}

void CoverageRaster::Line(double x0, double y0, double x1, double y1, float dir) {
  if (y0 == y1) return;
  if (y0 > y1) {
    std::swap(x0, x1);
    std::swap(y0, y1);
    dir = -dir;
  }
  const double w = roi_.width;
  const double dxdy = (x1 - x0) / (y1 - y0);
  const int ys = std::max(0, static_cast<int>(std::floor(y0)));
  const int ye = std::min(roi_.height, static_cast<int>(std::ceil(y1)));
  for (int y = ys; y < ye; ++y) {
    const double ya = std::max(static_cast<double>(y), y0);
    const double yb = std::min(static_cast<double>(y + 1), y1);
    const double dy = yb - ya;
    if (dy <= 0) continue;
    const double xa = std::clamp(x0 + (ya - y0) * dxdy, 0.0, w);
    const double xb = std::clamp(x0 + (yb - y0) * dxdy, 0.0, w);
    const double d = dy * dir;
    const double xlo = std::min(xa, xb), xhi = std::max(xa, xb);
    const double x0floor = std::floor(xlo);
    const int x0i = static_cast<int>(x0floor);
    const double x1ceil = std::ceil(xhi);
    const int x1i = static_cast<int>(x1ceil);
    float* row = acc_.data() + static_cast<size_t>(y) * stride_;
    if (x1i <= x0i + 1) {
      const double xmf = 0.5 * (xa + xb) - x0floor;  // mean x inside the one cell
      row[x0i] += static_cast<float>(d - d * xmf);
      row[x0i + 1] += static_cast<float>(d * xmf);
    } else {
      const double s = 1.0 / (xhi - xlo);
      const double x0f = xlo - x0floor;
      const double a0 = 0.5 * s * (1 - x0f) * (1 - x0f);
      const double x1f = xhi - x1ceil + 1;
      const double am = 0.5 * s * x1f * x1f;
      row[x0i] += static_cast<float>(d * a0);
      if (x1i == x0i + 2) {
        row[x0i + 1] += static_cast<float>(d * (1 - a0 - am));
      } else {
        const double a1 = s * (1.5 - x0f);
        row[x0i + 1] += static_cast<float>(d * (a1 - a0));
        for (int xi = x0i + 2; xi < x1i - 1; ++xi) row[xi] += static_cast<float>(d * s);
        const double a2 = a1 + (x1i - x0i - 3) * s;
        row[x1i - 1] += static_cast<float>(d * (1 - a2 - am));
      }
      row[x1i] += static_cast<float>(d * am);
    }
  }
}

void CoverageRaster::Resolve(cv::Mat* out) const {
  out->create(std::max(0, roi_.height), std::max(0, roi_.width), CV_32F);
  for (int y = 0; y < roi_.height; ++y) {
    const float* a = acc_.data() + static_cast<size_t>(y) * stride_;
    float* o = out->ptr<float>(y);
    double sum = 0;  // double: long rows of small deltas must cancel to 0 outside polygons
    for (int x = 0; x < roi_.width; ++x) {
      sum += a[x];
      o[x] = static_cast<float>(sum);
    }
  }
}

}  // namespace wingbeat::synth
