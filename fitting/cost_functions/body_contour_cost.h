#pragma once
// Exposed points of a body ellipsoid's occluding contour must lie on the edge of the opaque
// (body) region; one block per ellipsoid and view, the Huber loss folded into each residual
// (as in wing_view_cost.h):
//
//   r_k = h( SDF_body,c( π_c( X_k(world_from_body) ) ) − o_k )      [px]
//
// X_k the point at angle a_k of the ellipsoid's contour circle as seen from camera c's centre
// (EllipsoidContour, set up once per evaluation); o_k the SDF's value on the edge the darkness
// shows near the point (LocateBodyEdge, fixed for the solve; 0: the threshold's boundary).
// Legs and antennae are dark but not modelled: the robust loss keeps their edges from pulling
// the body.

#include <vector>

#include <Eigen/Core>

#include "calib/camera.h"
#include "core/morphology.h"
#include "fitting/cost_functions/image_field.h"
#include "fitting/cost_functions/wing_view_cost.h"
#include "fitting/insect_model.h"

namespace wingbeat::fitting {

struct BodyContourCost {
  BodyContourCost(const Camera& camera, const ImageField& sdf, const Ellipsoid& ellipsoid,
                  std::vector<double> angles, const Eigen::Vector3d& helper_axis, double huber_px,
                  std::vector<double> offsets = {})
      : camera(camera), sdf(sdf), ellipsoid(ellipsoid), center_W(camera.CenterInWorld()),
        angles(std::move(angles)), offsets(std::move(offsets)), helper_axis(helper_axis),
        huber_px(huber_px),
        cam_from_world_r(camera.cam_from_world.RotationMatrix()),
        cam_from_world_t(camera.cam_from_world.translation) {}

  int NumResiduals() const { return static_cast<int>(angles.size()); }

  template <typename T>
  bool operator()(const T* body_q, const T* body_t, T* residual) const {
    const EllipsoidContour<T> contour(body_q, body_t, ellipsoid, center_W, helper_axis);
    T intrinsics[kNumIntrinsics];
    for (int k = 0; k < kNumIntrinsics; ++k) intrinsics[k] = T(camera.intrinsics[k]);
    const Mat3<T> r = cam_from_world_r.cast<T>();
    const Vec3<T> t = cam_from_world_t.cast<T>();
    for (size_t k = 0; k < angles.size(); ++k) {
      const Vec2<T> px = ProjectCameraPoint(intrinsics, Vec3<T>(r * contour.Point(angles[k]) + t));
      const double o = offsets.empty() ? 0.0 : offsets[k];
      residual[k] = HuberResidual(sdf.At(px.x(), px.y()) - T(o), huber_px);
    }
    return true;
  }

  const Camera& camera;
  const ImageField& sdf;
  const Ellipsoid& ellipsoid;
  Eigen::Vector3d center_W;
  std::vector<double> angles;
  std::vector<double> offsets;  // o_k (px), one per angle; empty: all 0
  Eigen::Vector3d helper_axis;
  double huber_px;
  Eigen::Matrix3d cam_from_world_r;
  Eigen::Vector3d cam_from_world_t;
};

}  // namespace wingbeat::fitting
