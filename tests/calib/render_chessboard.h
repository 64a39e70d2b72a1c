#pragma once
// Renders a backlit chessboard (dark squares on bright glass) through a Camera by casting the
// rays of a k×k sub-pixel grid onto the target plane. Used until synth/ has a target renderer.

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>

#include "calib/camera.h"
#include "calib/target.h"

namespace wingbeat::test {

inline cv::Mat RenderChessboard(const Camera& cam, const TargetSpec& t, const Rigid3d& world_from_target,
                                int supersample = 3) {
  cv::Mat img(cam.height, cam.width, CV_8U, cv::Scalar(230));
  const Rigid3d target_from_cam = (cam.cam_from_world * world_from_target).Inverse();
  const Eigen::Matrix3d r = target_from_cam.RotationMatrix();
  const Eigen::Vector3d o = target_from_cam.translation;
  const double fx = cam.intrinsics[kFx], fy = cam.intrinsics[kFy];
  // Only the board's bounding box (its outline's image, 8 px margin) holds dark squares.
  double u0 = cam.width, u1 = 0, v0 = cam.height, v1 = 0;
  for (double x : {-t.pitch_mm, (t.cols + 1) * t.pitch_mm})
    for (double y : {-t.pitch_mm, (t.rows + 1) * t.pitch_mm}) {
      const Eigen::Vector2d px = cam.Project(world_from_target * Eigen::Vector3d(x, y, 0));
      u0 = std::min(u0, px.x()), u1 = std::max(u1, px.x());
      v0 = std::min(v0, px.y()), v1 = std::max(v1, px.y());
    }
  const int ua = std::max(0, static_cast<int>(u0) - 8), ub = std::min(cam.width, static_cast<int>(u1) + 9);
  const int va = std::max(0, static_cast<int>(v0) - 8), vb = std::min(cam.height, static_cast<int>(v1) + 9);
  for (int v = va; v < vb; ++v)
    for (int u = ua; u < ub; ++u) {
      const Eigen::Vector2d xy = cam.intrinsics[kK1] == 0 ? Eigen::Vector2d((u - cam.intrinsics[kCx]) / fx,
                                                                           (v - cam.intrinsics[kCy]) / fy)
                                                          : cam.Undistort(Eigen::Vector2d(u, v));
      double dark = 0;
      for (int a = 0; a < supersample; ++a)
        for (int b = 0; b < supersample; ++b) {
          const double du = (a + 0.5) / supersample - 0.5, dv = (b + 0.5) / supersample - 0.5;
          const Eigen::Vector3d d = r * Eigen::Vector3d(xy.x() + du / fx, xy.y() + dv / fy, 1.0);
          const double s = -o.z() / d.z();
          const Eigen::Vector3d p = o + s * d;
          const int j = static_cast<int>(std::floor(p.x() / t.pitch_mm)) + 1;
          const int i = static_cast<int>(std::floor(p.y() / t.pitch_mm)) + 1;
          if (i >= 0 && i <= t.rows && j >= 0 && j <= t.cols && (i + j) % 2 == 0) dark += 1;
        }
      img.at<unsigned char>(v, u) =
          static_cast<unsigned char>(230 - 200 * dark / (supersample * supersample));
    }
  return img;
}

}  // namespace wingbeat::test
