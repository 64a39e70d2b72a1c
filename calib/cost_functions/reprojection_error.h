#pragma once
// Reprojection error of one target point in the joint (rig) bundle adjustment.

#include <ceres/autodiff_cost_function.h>

#include "calib/camera.h"
#include "core/geometry.h"

namespace wingbeat {

// Parameter blocks: intrinsics K (9: fx fy cx cy k1 k2 p1 p2 k3), cam_from_world (rotation q_cw
// as an Eigen quaternion x y z w, translation t_cw), world_from_target (q_wt, t_wt).
//
//   r = π_K( R(q_cw) · ( R(q_wt) · X_target + t_wt ) + t_cw ) − u_observed      [px]
//
// with π_K the pinhole + Brown projection of calib/camera.h and X_target the model point.
struct ReprojectionError {
  ReprojectionError(const Eigen::Vector3d& point_target, const Eigen::Vector2d& observed)
      : point_target_(point_target), observed_(observed) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* q_cw, const T* t_cw, const T* q_wt,
                  const T* t_wt, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> r_cw(q_cw), r_wt(q_wt);
    const Eigen::Map<const Vec3<T>> tc(t_cw), tw(t_wt);
    const Vec3<T> p_world = r_wt * point_target_.cast<T>() + tw;
    const Vec3<T> p_cam = r_cw * p_world + tc;
    const Vec2<T> px = ProjectCameraPoint(intrinsics, p_cam);
    residual[0] = px.x() - T(observed_.x());
    residual[1] = px.y() - T(observed_.y());
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& point_target,
                                     const Eigen::Vector2d& observed) {
    return new ceres::AutoDiffCostFunction<ReprojectionError, 2, kNumIntrinsics, 4, 3, 4, 3>(
        new ReprojectionError(point_target, observed));
  }

 private:
  Eigen::Vector3d point_target_;
  Eigen::Vector2d observed_;
};

}  // namespace wingbeat
