#pragma once
// The model fitted to each frame: the body (ellipsoids + two body lines, a rigid pose) and two
// bending flat-plate wings with the real planform (CONVENTIONS §2, §5, §6), and its geometry
// templated on the scalar so Ceres jets pass through.
//
// Ceres parameter blocks (14 degrees of freedom):
//   body_rotation[4]   world_from_body quaternion, Eigen storage (x, y, z, w)
//   body_translation[3] world_from_body translation (mm): the hinge midpoint
//   wing_rotation[w][4] world_from_wing quaternion; the wing frame's columns are
//                       (e_c, e_r, e_c × e_r), and e_w = ±(e_c × e_r) (+ right, − left: the left
//                       wing is a mirror image, §5)
//   wing_bend[w][1]     d_m (mm), the bending at 0.3 R (§6)
// Rotations are quaternions (no gimbal lock at any φ, θ, ψ); the Euler angles are computed from
// them after the fit, relative to any stroke plane.

#include <array>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/conventions.h"
#include "core/kinematic_series.h"
#include "core/morphology.h"

namespace wingbeat::fitting {

struct ModelParameters {
  std::array<double, 4> body_rotation{0, 0, 0, 1};
  std::array<double, 3> body_translation{0, 0, 0};
  std::array<std::array<double, 4>, 2> wing_rotation{{{0, 0, 0, 1}, {0, 0, 0, 1}}};
  std::array<double, 2> wing_bend{0, 0};
  // The hindwing fold γ (rad, §6b) per wing, carried from and to the frame; fitted by the fold
  // stage (fold_stage.h) where the wings are near, held elsewhere.
  std::array<double, 2> wing_fold{0, 0};

  Rigid3d WorldFromBody() const;
  Eigen::Matrix3d WorldFromWing(int w) const;
  // Every number finite, the quaternions not zero.
  bool AllFinite() const;
  // From / to the stored form (angles relative to a stroke plane β, gravity `up`).
  static ModelParameters FromFrame(const FrameKinematics& frame, double beta,
                                   const Eigen::Vector3d& up);
  void ToFrame(double beta, const Eigen::Vector3d& up, FrameKinematics* frame,
               const double* psi_reference = nullptr) const;
};

inline int WingIndex(Side s) { return s == Side::kRight ? 0 : 1; }
inline double WingSign(Side s) { return s == Side::kRight ? 1.0 : -1.0; }

// Quaternion in Eigen storage order (x, y, z, w) → rotation matrix.
template <typename T>
Mat3<T> QuaternionToMatrix(const T* q) {
  return Eigen::Quaternion<T>(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix();
}

// A point (ξ, η) of the bent wing in world coordinates (§6):
//   p = base + ξ e_r + η e_c + d(ξ) e_w
// with the wing base (world_from_body · hinge_b) given: the wings are fitted with the body held
// at its own fit, so wing errors can never drag the body.
template <typename T>
Vec3<T> WingPointInWorld(const Eigen::Vector3d& base_W, const T* wing_q, const T* bend,
                         double sign, double xi, double eta, double wing_length) {
  const Mat3<T> r_wing = QuaternionToMatrix(wing_q);
  const T d = BendingDisplacement(T(xi), T(wing_length), bend[0]);
  return base_W.cast<T>() + T(xi) * r_wing.col(1) + T(eta) * r_wing.col(0) +
         T(sign) * d * r_wing.col(2);
}

// The same point of the folded, bent wing (§6b): the wing frame's columns are (e_c, e_r,
// sign · e_w), and WingSurfacePoint places the point on those axes.
template <typename T>
Vec3<T> FoldedWingPointInWorld(const Eigen::Vector3d& base_W, const T* wing_q, const T* bend,
                               const HindwingFold<T>& fold, double sign, double xi, double eta,
                               double wing_length) {
  const Mat3<T> r_wing = QuaternionToMatrix(wing_q);
  WingAxes<T> axes;
  axes.e_c = r_wing.col(0);
  axes.e_r = r_wing.col(1);
  axes.e_w = T(sign) * r_wing.col(2);
  return WingSurfacePoint<T>(base_W.cast<T>(), axes, T(xi), T(eta), T(wing_length), bend[0],
                             fold);
}

// The occluding contour of a body ellipsoid seen from a camera centre (world). In the
// ellipsoid's unit-sphere coordinates the camera is at o; the contour is the circle of
// tangency { p : p·o = 1, |p| = 1 }: centre o/|o|², radius √(1 − 1/|o|²). `helper_axis` (a
// unit axis of the sphere frame far from o) fixes the circle's basis; Point(angle) picks a
// point. Set up once per ellipsoid and view, so a batch of contour points shares it.
template <typename T>
struct EllipsoidContour {
  EllipsoidContour(const T* body_q, const T* body_t, const Ellipsoid& e,
                   const Eigen::Vector3d& camera_center_W, const Eigen::Vector3d& helper_axis)
      : semi_axes(e.semi_axes) {
    const Mat3<T> r_body = QuaternionToMatrix(body_q);
    axes = r_body * e.body_from_ellipsoid.toRotationMatrix().cast<T>();
    center = r_body * e.center_b.cast<T>() + Vec3<T>(body_t[0], body_t[1], body_t[2]);
    Vec3<T> o = axes.transpose() * (camera_center_W.cast<T>() - center);
    for (int k = 0; k < 3; ++k) o(k) /= T(e.semi_axes(k));
    const T o2 = o.squaredNorm();
    c0 = o / o2;
    using std::sqrt;
    radius = sqrt(T(1) - T(1) / o2);
    u = Unit<T>(o.cross(helper_axis.cast<T>()));
    v = Unit<T>(o.cross(u));
  }
  Vec3<T> Point(double angle) const {
    const Vec3<T> p = c0 + radius * (T(std::cos(angle)) * u + T(std::sin(angle)) * v);
    Vec3<T> scaled;
    for (int k = 0; k < 3; ++k) scaled(k) = p(k) * T(semi_axes(k));
    return center + axes * scaled;
  }
  Eigen::Vector3d semi_axes;
  Mat3<T> axes;
  Vec3<T> center, c0, u, v;
  T radius;
};

template <typename T>
Vec3<T> EllipsoidContourPoint(const T* body_q, const T* body_t, const Ellipsoid& e,
                              const Eigen::Vector3d& camera_center_W, double angle,
                              const Eigen::Vector3d& helper_axis) {
  return EllipsoidContour<T>(body_q, body_t, e, camera_center_W, helper_axis).Point(angle);
}

// Samples of the planform: the outline at even arc length, and interior points on a grid.
struct PlanformSamples {
  std::vector<Eigen::Vector2d> outline;   // (ξ, η)
  std::vector<Eigen::Vector2d> interior;  // (ξ, η)
};
PlanformSamples SamplePlanform(const Planform& planform, int outline_points, int span_stations,
                               int chord_stations);

// For each outline sample, the nearest point of the membrane's outline (Morphology::membrane):
// where that sample's part of the membrane ends inside the brim of hairs.
std::vector<Eigen::Vector2d> MembraneEdgePoints(const Planform& membrane,
                                                const std::vector<Eigen::Vector2d>& outline);

}  // namespace wingbeat::fitting
