#pragma once
// Reprojection error of a 3-D point in one fixed camera (triangulation refinement).

#include <ceres/autodiff_cost_function.h>

#include "calib/camera.h"
#include "core/geometry.h"

namespace wingbeat {

// Parameter block: the world point X (mm). The camera (K, cam_from_world) is constant.
//
//   r = π_K( cam_from_world · X ) − u_observed      [px]
struct PointReprojectionError {
  PointReprojectionError(const Camera& camera, const Eigen::Vector2d& observed)
      : camera_(camera), observed_(observed) {}

  template <typename T>
  bool operator()(const T* point, T* residual) const {
    const Eigen::Map<const Vec3<T>> x(point);
    const Rigid3<T> cw = camera_.cam_from_world.Cast<T>();
    T k[kNumIntrinsics];
    for (int i = 0; i < kNumIntrinsics; ++i) k[i] = T(camera_.intrinsics[i]);
    const Vec2<T> px = ProjectCameraPoint(k, Vec3<T>(cw * Vec3<T>(x)));
    residual[0] = px.x() - T(observed_.x());
    residual[1] = px.y() - T(observed_.y());
    return true;
  }

  static ceres::CostFunction* Create(const Camera& camera, const Eigen::Vector2d& observed) {
    return new ceres::AutoDiffCostFunction<PointReprojectionError, 2, 3>(
        new PointReprojectionError(camera, observed));
  }

 private:
  const Camera& camera_;
  Eigen::Vector2d observed_;
};

}  // namespace wingbeat
