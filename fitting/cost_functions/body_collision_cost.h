#pragma once
// A wing cannot pass through the body. For a wing sample p and a body ellipsoid with centre c,
// axes A (columns in W) and semi-axes s, the normalised radius is ρ = |diag(1/s) Aᵀ (p − c)|
// (ρ < 1 inside), and
//
//   r = w · max(0, 1 − ρ)
//
// This rules out the degenerate fits where a wing hides inside the body's silhouette, where
// neither its outline nor its interior would cost anything.

#include <Eigen/Core>

#include "core/morphology.h"
#include "fitting/insect_model.h"

namespace wingbeat::fitting {

struct BodyCollisionCost {
  BodyCollisionCost(const Rigid3d& world_from_body, const Ellipsoid& e,
                    const Eigen::Vector3d& base_W, double sign, double xi, double eta,
                    double wing_length, double weight)
      : ellipsoid_from_world(
            (world_from_body.RotationMatrix() * e.body_from_ellipsoid.toRotationMatrix())
                .transpose()),
        center_W(world_from_body * e.center_b), inv_semi_axes(e.semi_axes.cwiseInverse()),
        base_W(base_W), sign(sign), xi(xi), eta(eta), wing_length(wing_length),
        weight(weight) {}

  template <typename T>
  bool operator()(const T* wing_q, const T* bend, T* residual) const {
    const Vec3<T> p = WingPointInWorld(base_W, wing_q, bend, sign, xi, eta, wing_length);
    const Vec3<T> local = ellipsoid_from_world.cast<T>() * (p - center_W.cast<T>());
    const Vec3<T> unit = local.cwiseProduct(inv_semi_axes.cast<T>());
    const T rho2 = unit.squaredNorm();
    if (rho2 >= T(1)) {
      residual[0] = T(0);
      return true;
    }
    using std::sqrt;
    residual[0] = T(weight) * (T(1) - sqrt(rho2 + T(1e-12)));
    return true;
  }

  Eigen::Matrix3d ellipsoid_from_world;
  Eigen::Vector3d center_W, inv_semi_axes, base_W;
  double sign, xi, eta, wing_length, weight;
};

}  // namespace wingbeat::fitting
