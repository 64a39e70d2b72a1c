#pragma once
// A per-pixel field (signed distance, darkness) of one camera over a region of interest, and
// the projection of a world point into it, for use inside Ceres cost functors.
// Sampling is ceres::BiCubicInterpolator over ceres::Grid2D: C¹ in the pixel position, so the
// jets carry the image gradient. Outside the region the grid clamps to its border values.

#include <memory>
#include <vector>

#include <ceres/cubic_interpolation.h>
#include <opencv2/core.hpp>

#include "calib/camera.h"

namespace wingbeat::fitting {

class ImageField {
 public:
  // `field` CV_32F over `roi` of the full image (roi.x, roi.y its offset).
  ImageField(const cv::Mat& field, const cv::Rect& roi)
      : roi_(roi),
        data_(field.begin<float>(), field.end<float>()),
        grid_(data_.data(), 0, field.rows, 0, field.cols),
        interpolator_(grid_) {}
  ImageField(const ImageField&) = delete;
  ImageField& operator=(const ImageField&) = delete;

  // Value at full-image pixel (u, v).
  template <typename T>
  T At(const T& u, const T& v) const {
    T value;
    interpolator_.Evaluate(v - T(roi_.y), u - T(roi_.x), &value);
    return value;
  }
  const cv::Rect& roi() const { return roi_; }

 private:
  cv::Rect roi_;
  std::vector<double> data_;
  ceres::Grid2D<double, 1> grid_;
  ceres::BiCubicInterpolator<ceres::Grid2D<double, 1>> interpolator_;
};

// u = π(p): the camera model of calib/camera.h with its parameters held constant.
template <typename T>
Vec2<T> ProjectToPixel(const Camera& camera, const Vec3<T>& p_world) {
  T intrinsics[kNumIntrinsics];
  for (int k = 0; k < kNumIntrinsics; ++k) intrinsics[k] = T(camera.intrinsics[k]);
  const Vec3<T> p_cam = camera.cam_from_world.rotation.cast<T>() * p_world +
                        camera.cam_from_world.translation.cast<T>();
  return ProjectCameraPoint(intrinsics, p_cam);
}

}  // namespace wingbeat::fitting
