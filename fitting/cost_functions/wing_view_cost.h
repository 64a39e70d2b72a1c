#pragma once
// All samples of one wing in one view as one residual block. An exposed point of the wing's
// outline must lie on the boundary of the dark (membrane) region; the wing's area must lie on
// dark pixels (an interior sample outside costs its distance to that region, which keeps the
// wing from sliding along its own outline and pins edge-on views without needing a perfect
// binary mask). Points hidden behind the body or the other wing in this view are left out by
// the caller (visibility decided at the linearisation point). With the Huber loss folded into
// each residual:
//
//   r_k = h(e_k),   h(e) = e  (|e| ≤ δ),   h(e) = sign(e) √(2δ|e| − δ²)  (|e| > δ)
//   e_k = SDF_wing,c( π_c(p(ξ_k, η_k)) ) + o_k           outline sample (exposed in view c;
//         o_k: where the exposure's smear moves the thresholded edge, 0 without it)
//         (SDF_wing,c: signed distance to the wing-mask boundary of camera c, negative inside)
//   e_k = w · max(0, SDF_wing,c( π_c(p(ξ_k, η_k)) ) + m)  interior sample (m: a small margin)
//   e_k = w_s · n_k · (π_c(p(ξ_k, η_k)) − x_k)              membrane step: a point of the
//         membrane's edge where it lies over the other wing's membrane, to the darkness step
//         x_k located there along the outward normal n_k (frame_fitter.h, LocateMembraneStep)
//   p(ξ, η) = base + ξ e_r + η e_c + d(ξ) e_w             (insect_model.h)
//   base = base_W + δ l_W                                  (with the roll parameter δ)
//
// With a fore/hindwing boundary (`fold`, §6b) the points lie on the folded surface instead,
//   p(ξ, η) = base + ξ' e_r + η' e_c + (ζ' + d(ξ)) e_w,   (ξ', η', ζ') = w'(ξ, η; γ),
// γ held at `fold.gamma` here; folded_wing_view_cost.h makes γ a parameter.
//
// δ turns the body about its long axis through the ellipsoids' centroid (l_W = x_b × (hinge −
// centroid), to first order): the body's outline does not see roll (its ellipsoids are nearly
// bodies of revolution), the hinges and so the wings do. Without δ, base = base_W.
//
// so ½ Σ r_k² equals Σ ½ ρ(e_k²) with ρ = ceres::HuberLoss(δ): the same cost as one block
// per sample with that loss. One block per wing and view computes the wing's axes, the
// camera's rotation and its intrinsics once per evaluation instead of once per sample; with
// a block per sample that repeated set-up was most of a fit's time.

#include <cmath>
#include <vector>

#include <Eigen/Core>

#include "calib/camera.h"
#include "fitting/cost_functions/image_field.h"
#include "fitting/insect_model.h"

namespace wingbeat::fitting {

// h(e) above: the residual whose square is ρ(e²) of ceres::HuberLoss(δ).
template <typename T>
T HuberResidual(const T& e, double delta) {
  using std::sqrt;
  const T a = e < T(0) ? -e : e;
  if (a <= T(delta)) return e;
  const T r = sqrt(T(2 * delta) * a - T(delta * delta));
  return e < T(0) ? -r : r;
}

struct WingViewCost {
  struct Sample {
    double xi = 0, eta = 0;
    bool interior = false;
    double offset_px = 0;  // o_k (outline samples)
    bool step = false;     // a membrane step: x_k, n_k (full-image pixels), its weight w_s
    Eigen::Vector2d target = Eigen::Vector2d::Zero(), normal = Eigen::Vector2d::Zero();
    double step_weight = 1;
  };

  WingViewCost(const Camera& camera, const ImageField& sdf, const Eigen::Vector3d& base_W,
               double sign, double wing_length, std::vector<Sample> samples,
               double interior_weight, double interior_margin_px, double huber_px)
      : camera(camera), sdf(sdf), base_W(base_W), sign(sign), wing_length(wing_length),
        samples(std::move(samples)), interior_weight(interior_weight),
        interior_margin_px(interior_margin_px), huber_px(huber_px),
        cam_from_world_r(camera.cam_from_world.RotationMatrix()),
        cam_from_world_t(camera.cam_from_world.translation) {}

  int NumResiduals() const { return static_cast<int>(samples.size()); }

  template <typename T>
  bool operator()(const T* wing_q, const T* bend, T* residual) const {
    return Evaluate(wing_q, bend, T(0), residual);
  }
  // With the body's roll δ (rad) as a third parameter block (lever_W set).
  template <typename T>
  bool operator()(const T* wing_q, const T* bend, const T* roll, T* residual) const {
    return Evaluate(wing_q, bend, roll[0], residual);
  }

  template <typename T>
  bool Evaluate(const T* wing_q, const T* bend, const T& roll, T* residual) const {
    return Evaluate(wing_q, bend, roll, T(fold.gamma), residual);
  }
  // With the fold angle γ (rad) given; ignored without a boundary.
  template <typename T>
  bool Evaluate(const T* wing_q, const T* bend, const T& roll, const T& gamma,
                T* residual) const {
    const Mat3<T> r_wing = QuaternionToMatrix(wing_q);
    // The world → camera map applied to the wing's frame once: p_cam = b + ξ a_r + η a_c + d a_w.
    const Mat3<T> axes_cam = cam_from_world_r.cast<T>() * r_wing;
    const Vec3<T> base_cam = (cam_from_world_r * base_W + cam_from_world_t).cast<T>() +
                             roll * (cam_from_world_r * lever_W).cast<T>();
    T intrinsics[kNumIntrinsics];
    for (int k = 0; k < kNumIntrinsics; ++k) intrinsics[k] = T(camera.intrinsics[k]);
    const T length(wing_length);
    HindwingFold<T> folded;
    folded.has_boundary = fold.has_boundary;
    folded.a = fold.a.cast<T>();
    folded.b = fold.b.cast<T>();
    folded.gamma = gamma;
    for (size_t k = 0; k < samples.size(); ++k) {
      const Sample& s = samples[k];
      const T d = BendingDisplacement(T(s.xi), length, bend[0]);
      Vec3<T> p_cam;
      if (fold.has_boundary) {
        const Vec3<T> w = FoldedWingCoordinates(folded, T(s.xi), T(s.eta));
        p_cam = base_cam + w.x() * axes_cam.col(1) + w.y() * axes_cam.col(0) +
                T(sign) * (w.z() + d) * axes_cam.col(2);
      } else {
        p_cam = base_cam + T(s.xi) * axes_cam.col(1) + T(s.eta) * axes_cam.col(0) +
                T(sign) * d * axes_cam.col(2);
      }
      const Vec2<T> px = ProjectCameraPoint(intrinsics, p_cam);
      if (s.step) {
        const T e = T(s.step_weight) * (T(s.normal.x()) * (px.x() - T(s.target.x())) +
                                        T(s.normal.y()) * (px.y() - T(s.target.y())));
        residual[k] = HuberResidual(e, huber_px);
        continue;
      }
      T e = sdf.At(px.x(), px.y()) + T(s.offset_px);
      if (s.interior) {
        e += T(interior_margin_px);
        e = e > T(0) ? T(interior_weight) * e : T(0);
      }
      residual[k] = HuberResidual(e, huber_px);
    }
    return true;
  }

  const Camera& camera;
  const ImageField& sdf;
  Eigen::Vector3d base_W;
  Eigen::Vector3d lever_W = Eigen::Vector3d::Zero();  // ∂base/∂δ (mm per rad)
  HindwingFold<double> fold;  // the §6b fold (Morphology::Fold); None: the flat wing
  double sign, wing_length;
  std::vector<Sample> samples;
  double interior_weight, interior_margin_px, huber_px;
  Eigen::Matrix3d cam_from_world_r;
  Eigen::Vector3d cam_from_world_t;
};

}  // namespace wingbeat::fitting
