#pragma once
// An exposed point of a wing's outline must lie on the boundary of the dark (membrane) region:
//
//   r = SDF_wing,c( π_c( base + ξ e_r + η e_c + d(ξ) e_w ) )        [px]
//
// SDF_wing,c is the signed distance to the wing-mask boundary of camera c (negative inside),
// (ξ, η) a sample of the planform outline. Points hidden behind the body or the other wing in
// this view are not added (the caller decides visibility at the linearisation point).

#include <Eigen/Core>

#include "calib/camera.h"
#include "fitting/cost_functions/image_field.h"
#include "fitting/insect_model.h"

namespace wingbeat::fitting {

struct WingOutlineCost {
  WingOutlineCost(const Camera& camera, const ImageField& sdf, const Eigen::Vector3d& base_W,
                  double sign, double xi, double eta, double wing_length)
      : camera(camera), sdf(sdf), base_W(base_W), sign(sign), xi(xi), eta(eta),
        wing_length(wing_length) {}

  template <typename T>
  bool operator()(const T* wing_q, const T* bend, T* residual) const {
    const Vec3<T> p = WingPointInWorld(base_W, wing_q, bend, sign, xi, eta, wing_length);
    const Vec2<T> px = ProjectToPixel(camera, p);
    residual[0] = sdf.At(px.x(), px.y());
    return true;
  }

  const Camera& camera;
  const ImageField& sdf;
  Eigen::Vector3d base_W;
  double sign, xi, eta, wing_length;
};

}  // namespace wingbeat::fitting
