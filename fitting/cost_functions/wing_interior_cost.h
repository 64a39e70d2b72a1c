#pragma once
// The wing's area must lie on dark pixels: an interior sample of the planform inside the
// membrane region costs nothing, outside it costs its distance to that region:
//
//   r = w · max(0, SDF_wing,c( π_c( p(ξ, η) ) ) + m)         [px]
//
// with m a small margin. Keeps the wing from sliding along its own outline and pins edge-on
// views (where the outline collapses to a line), without needing a perfect binary mask.

#include <Eigen/Core>

#include "calib/camera.h"
#include "fitting/cost_functions/image_field.h"
#include "fitting/insect_model.h"

namespace wingbeat::fitting {

struct WingInteriorCost {
  WingInteriorCost(const Camera& camera, const ImageField& sdf, const Eigen::Vector3d& base_W,
                   double sign, double xi, double eta, double wing_length, double weight,
                   double margin_px)
      : camera(camera), sdf(sdf), base_W(base_W), sign(sign), xi(xi), eta(eta),
        wing_length(wing_length), weight(weight), margin_px(margin_px) {}

  template <typename T>
  bool operator()(const T* wing_q, const T* bend, T* residual) const {
    const Vec3<T> p = WingPointInWorld(base_W, wing_q, bend, sign, xi, eta, wing_length);
    const Vec2<T> px = ProjectToPixel(camera, p);
    const T s = sdf.At(px.x(), px.y()) + T(margin_px);
    residual[0] = s > T(0) ? T(weight) * s : T(0);
    return true;
  }

  const Camera& camera;
  const ImageField& sdf;
  Eigen::Vector3d base_W;
  double sign, xi, eta, wing_length, weight, margin_px;
};

}  // namespace wingbeat::fitting
