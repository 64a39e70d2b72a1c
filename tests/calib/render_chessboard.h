#pragma once
// Renders a backlit chessboard (dark squares on bright glass) through a Camera by casting the
// rays of a k×k sub-pixel grid onto the target plane. Used until synth/ has a target renderer.

#include <cmath>

#include <opencv2/core.hpp>

#include "calib/camera.h"
#include "calib/target.h"

namespace wingbeat::test {

inline cv::Mat RenderChessboard(const Camera& cam, const TargetSpec& t, const Rigid3d& world_from_target,
                                int supersample = 3) {
  cv::Mat img(cam.height, cam.width, CV_8U);
  const Rigid3d target_from_cam = (cam.cam_from_world * world_from_target).Inverse();
  const Eigen::Matrix3d r = target_from_cam.RotationMatrix();
  const Eigen::Vector3d o = target_from_cam.translation;
  const double fx = cam.intrinsics[kFx], fy = cam.intrinsics[kFy];
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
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
