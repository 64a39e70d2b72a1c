#pragma once
// An exposed point of a body ellipsoid's occluding contour must lie on the boundary of the
// opaque (body) region:
//
//   r = SDF_body,c( π_c( X_k(world_from_body) ) )          [px]
//
// X_k the k-th point of the ellipsoid's contour circle as seen from camera c's centre
// (EllipsoidContourPoint). Legs and antennae are dark but not modelled: a robust loss keeps
// their edges from pulling the body.

#include <Eigen/Core>

#include "calib/camera.h"
#include "core/morphology.h"
#include "fitting/cost_functions/image_field.h"
#include "fitting/insect_model.h"

namespace wingbeat::fitting {

struct BodyContourCost {
  BodyContourCost(const Camera& camera, const ImageField& sdf, const Ellipsoid& ellipsoid,
                  double angle, const Eigen::Vector3d& helper_axis)
      : camera(camera), sdf(sdf), ellipsoid(ellipsoid), center_W(camera.CenterInWorld()),
        angle(angle), helper_axis(helper_axis) {}

  template <typename T>
  bool operator()(const T* body_q, const T* body_t, T* residual) const {
    const Vec3<T> p =
        EllipsoidContourPoint(body_q, body_t, ellipsoid, center_W, angle, helper_axis);
    const Vec2<T> px = ProjectToPixel(camera, p);
    residual[0] = sdf.At(px.x(), px.y());
    return true;
  }

  const Camera& camera;
  const ImageField& sdf;
  const Ellipsoid& ellipsoid;
  Eigen::Vector3d center_W;
  double angle;
  Eigen::Vector3d helper_axis;
};

}  // namespace wingbeat::fitting
