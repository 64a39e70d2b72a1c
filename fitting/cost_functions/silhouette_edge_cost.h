#pragma once
// Every observed edge of the membrane region must be explained by a wing: an edge pixel x of
// camera c (away from the body and legs) costs its distance to the nearest projected segment
// (a, b) of a wing's outline, associated at the linearisation point:
//
//   r = w · ( (π(b) − π(a)) × (x − π(a)) ) / |π(b) − π(a)|          [px]
//
// Without it a wing could hide on top of the other wing or the body, where its own outline is
// unexposed and its interior is dark anyway; with it the whole silhouette must be accounted for.

#include <Eigen/Core>

#include "calib/camera.h"
#include "fitting/cost_functions/image_field.h"
#include "fitting/insect_model.h"

namespace wingbeat::fitting {

struct SilhouetteEdgeCost {
  SilhouetteEdgeCost(const Camera& camera, const Eigen::Vector2d& edge_px,
                     const Eigen::Vector3d& base_W, double sign, const Eigen::Vector2d& a,
                     const Eigen::Vector2d& b, double wing_length, double weight)
      : camera(camera), edge_px(edge_px), base_W(base_W), sign(sign), a(a), b(b),
        wing_length(wing_length), weight(weight) {}

  template <typename T>
  bool operator()(const T* wing_q, const T* bend, T* residual) const {
    const Vec2<T> pa = ProjectToPixel(
        camera, WingPointInWorld(base_W, wing_q, bend, sign, a.x(), a.y(), wing_length));
    const Vec2<T> pb = ProjectToPixel(
        camera, WingPointInWorld(base_W, wing_q, bend, sign, b.x(), b.y(), wing_length));
    const Vec2<T> d = pb - pa;
    const Vec2<T> e = edge_px.cast<T>() - pa;
    using std::sqrt;
    const T len = sqrt(d.squaredNorm() + T(1e-12));
    residual[0] = T(weight) * (d.x() * e.y() - d.y() * e.x()) / len;
    return true;
  }

  const Camera& camera;
  Eigen::Vector2d edge_px;
  Eigen::Vector3d base_W;
  double sign;
  Eigen::Vector2d a, b;  // the segment's ends in (ξ, η)
  double wing_length, weight;
};

}  // namespace wingbeat::fitting
