#pragma once
// The frames, angles and bending formula of docs/conventions.md, as code.
// Every function is templated on the scalar so Ceres jets pass through; angles are radians here
// (degrees only in files and on screen). Section numbers refer to docs/conventions.md.

#include <cmath>

#include "core/geometry.h"

namespace wingbeat {

inline constexpr const char* kConventionsVersion = "wingbeat-conventions-2";
// The previous version: the same frames and angles, but β from the maximum-φ positions.
inline constexpr const char* kConventionsVersion1 = "wingbeat-conventions-1";

enum class Side { kRight, kLeft };
inline const char* SideName(Side side) { return side == Side::kRight ? "right" : "left"; }

// ---------------------------------------------------------------------------------------------
// §2 Body frame B from the two body lines.
// x_b = unit(A - H); y_b = (R_b - L_b) made orthogonal to x_b; z_b = x_b × y_b; origin at the
// hinge-line midpoint.
template <typename T>
Rigid3<T> WorldFromBodyFromLines(const Vec3<T>& head, const Vec3<T>& abdomen_tip,
                                 const Vec3<T>& left_hinge, const Vec3<T>& right_hinge) {
  const Vec3<T> x_b = Unit<T>(abdomen_tip - head);
  const Vec3<T> hinge = right_hinge - left_hinge;
  const Vec3<T> y_b = Unit<T>(hinge - x_b * x_b.dot(hinge));
  const Vec3<T> z_b = x_b.cross(y_b);
  Mat3<T> r;
  r.col(0) = x_b;
  r.col(1) = y_b;
  r.col(2) = z_b;
  return Rigid3<T>(r, T(0.5) * (left_hinge + right_hinge));
}

// Two horizontal world directions (e1, e2, up) forming a right-handed frame, used as the
// reference for yaw. e1 is world X projected onto the horizontal plane (world Y if X is vertical).
template <typename T>
Mat3<T> HorizontalReference(const Vec3<T>& up) {
  Vec3<T> e1 = Vec3<T>::UnitX() - up * up.x();
  if (e1.squaredNorm() < T(1e-12)) e1 = Vec3<T>::UnitY() - up * up.y();
  e1 = Unit<T>(e1);
  Mat3<T> r;
  r.col(0) = e1;
  r.col(1) = up.cross(e1);
  r.col(2) = up;
  return r;
}

template <typename T>
struct BodyAngles {
  T yaw;         // heading of the horizontal projection of -x_b, from e1 toward e2
  T body_angle;  // chi = asin(-x_b · up), head-up positive
  T roll;        // about the long axis, right side down positive
};

template <typename T>
BodyAngles<T> BodyAnglesFromPose(const Mat3<T>& world_from_body, const Vec3<T>& up) {
  using std::asin;
  using std::atan2;
  const Vec3<T> x_b = world_from_body.col(0);
  const Vec3<T> y_b = world_from_body.col(1);
  const Vec3<T> z_b = world_from_body.col(2);
  const Mat3<T> ref = HorizontalReference<T>(up);
  const Vec3<T> forward = -x_b;
  BodyAngles<T> a;
  a.yaw = atan2(forward.dot(ref.col(1)), forward.dot(ref.col(0)));
  T s = -x_b.dot(up);
  if (s > T(1)) s = T(1);
  if (s < T(-1)) s = T(-1);
  a.body_angle = asin(s);
  a.roll = atan2(-y_b.dot(up), z_b.dot(up));
  return a;
}

// Inverse of BodyAnglesFromPose: yaw about up, then body angle (head up) about the lateral axis,
// then roll about the long axis.
template <typename T>
Mat3<T> WorldFromBodyRotation(const BodyAngles<T>& a, const Vec3<T>& up) {
  using std::cos;
  using std::sin;
  const Mat3<T> ref = HorizontalReference<T>(up);
  // Heading (forward = -x_b) in the horizontal plane and the horizontal right-hand direction.
  const Vec3<T> heading = cos(a.yaw) * ref.col(0) + sin(a.yaw) * ref.col(1);
  const Vec3<T> right = heading.cross(up);  // forward × up points to the insect's right
  const Vec3<T> forward = cos(a.body_angle) * heading + sin(a.body_angle) * up;
  const Vec3<T> dorsal0 = right.cross(forward);  // up-ish, perpendicular to forward and right
  const Vec3<T> y_b = cos(a.roll) * right - sin(a.roll) * dorsal0;
  const Vec3<T> z_b = sin(a.roll) * right + cos(a.roll) * dorsal0;
  Mat3<T> r;
  r.col(0) = -forward;
  r.col(1) = y_b;
  r.col(2) = z_b;
  return r;
}

// ---------------------------------------------------------------------------------------------
// §3 Insect frame (X, Y, Z): Z = up, X = horizontal projection of x_b, Y = Z × X.
// Returns world_from_insect's rotation (columns X, Y, Z in world). The origin is the wing base.
template <typename T>
Mat3<T> WorldFromInsectRotation(const Vec3<T>& x_b_world, const Vec3<T>& up) {
  const Vec3<T> x = Unit<T>(x_b_world - up * up.dot(x_b_world));
  Mat3<T> r;
  r.col(0) = x;
  r.col(1) = up.cross(x);
  r.col(2) = up;
  return r;
}

// ---------------------------------------------------------------------------------------------
// §4 Stroke-plane frame S in the insect frame: columns x_s, y_s, z_s.
//   x_s = (cos β, 0, −sin β), y_s = (0, 1, 0), z_s = (sin β, 0, cos β)
template <typename T>
Mat3<T> InsectFromStrokePlane(const T& beta) {
  using std::cos;
  using std::sin;
  Mat3<T> r;
  r << cos(beta), T(0), sin(beta),  //
      T(0), T(1), T(0),             //
      -sin(beta), T(0), cos(beta);
  return r;
}

// ---------------------------------------------------------------------------------------------
// §5 Wing axes of the right wing in S.
template <typename T>
struct WingAxes {
  Vec3<T> e_r;    // span, base -> tip
  Vec3<T> e_phi;  // direction of increasing phi
  Vec3<T> e_n;    // e_r × e_phi
  Vec3<T> e_c;    // chord, leading edge -> trailing edge
  Vec3<T> e_w;    // dorsal wing normal, e_c × e_r
};

template <typename T>
WingAxes<T> RightWingAxesInStrokePlane(const T& phi, const T& theta, const T& psi) {
  using std::cos;
  using std::sin;
  WingAxes<T> a;
  a.e_r << -sin(phi) * cos(theta), cos(phi) * cos(theta), sin(theta);
  a.e_phi << -cos(phi), -sin(phi), T(0);
  a.e_n << sin(theta) * sin(phi), -sin(theta) * cos(phi), cos(theta);
  a.e_c = -cos(psi) * a.e_phi - sin(psi) * a.e_n;
  a.e_w = a.e_c.cross(a.e_r);
  return a;
}

// Wing axes in the insect frame for either side: rotate S into the insect frame; the left wing
// uses its own angles and then has the Y component of every vector negated (§5).
template <typename T>
WingAxes<T> WingAxesInInsect(const T& phi, const T& theta, const T& psi, const T& beta,
                             Side side) {
  const Mat3<T> insect_from_s = InsectFromStrokePlane(beta);
  const WingAxes<T> s = RightWingAxesInStrokePlane(phi, theta, psi);
  WingAxes<T> a{insect_from_s * s.e_r, insect_from_s * s.e_phi, insect_from_s * s.e_n,
                insect_from_s * s.e_c, insect_from_s * s.e_w};
  if (side == Side::kLeft) {
    for (Vec3<T>* v : {&a.e_r, &a.e_phi, &a.e_n, &a.e_c, &a.e_w}) (*v)(1) = -(*v)(1);
  }
  return a;
}

template <typename T>
struct WingAngles {
  T phi;
  T theta;
  T psi;
};

// Inverse of §5: the angles of a right wing from its span and chord directions in S.
// psi comes back in (−π, π]; use UnwrapNear to keep a series continuous.
template <typename T>
WingAngles<T> RightWingAnglesFromAxesInStrokePlane(const Vec3<T>& e_r, const Vec3<T>& e_c) {
  using std::asin;
  using std::atan2;
  T s = e_r.z();
  if (s > T(1)) s = T(1);
  if (s < T(-1)) s = T(-1);
  WingAngles<T> out;
  out.theta = asin(s);
  out.phi = atan2(-e_r.x(), e_r.y());
  const WingAxes<T> a = RightWingAxesInStrokePlane(out.phi, out.theta, T(0));
  // e_c = -cos ψ e_phi - sin ψ e_n
  out.psi = atan2(-e_c.dot(a.e_n), -e_c.dot(a.e_phi));
  return out;
}

// Angles of either wing from its span and chord directions in the insect frame.
template <typename T>
WingAngles<T> WingAnglesFromAxesInInsect(Vec3<T> e_r, Vec3<T> e_c, const T& beta, Side side) {
  if (side == Side::kLeft) {
    e_r(1) = -e_r(1);
    e_c(1) = -e_c(1);
  }
  const Mat3<T> s_from_insect = InsectFromStrokePlane(beta).transpose();
  return RightWingAnglesFromAxesInStrokePlane<T>(s_from_insect * e_r, s_from_insect * e_c);
}

// The branch angle + k·2π closest to `reference` (keeps ψ continuous, §5).
inline double UnwrapNear(double angle, double reference) {
  const double two_pi = 2.0 * kPi;
  return angle + two_pi * std::round((reference - angle) / two_pi);
}

// ---------------------------------------------------------------------------------------------
// §6 Spanwise bending: two quadratics, maximum d_m at 0.3 R, zero at base and tip.
//   d(ξ) = d_m (ξ/0.3R)(2 − ξ/0.3R)          0 ≤ ξ ≤ 0.3R
//   d(ξ) = d_m (1 − ((ξ − 0.3R)/0.7R)²)        0.3R < ξ ≤ R
template <typename T>
T BendingDisplacement(const T& xi, const T& wing_length, const T& d_max) {
  const T knee = T(0.3) * wing_length;
  if (xi <= knee) {
    const T u = xi / knee;
    return d_max * u * (T(2) - u);
  }
  const T v = (xi - knee) / (T(0.7) * wing_length);
  return d_max * (T(1) - v * v);
}

// ---------------------------------------------------------------------------------------------
// §6b The hindwing fold γ. The fore/hindwing boundary runs through a and b in (ξ, η);
// l = unit(b − a), n = the in-plane unit normal of l toward the trailing edge (+η). A point with
// s = (w − a)·n > 0 lies on the hindwing and turns by γ about the boundary toward the dorsal
// side:  w' = a + ((w − a)·l) l + s (cos γ n + sin γ ẑ).
// `has_boundary` false (no boundary in the morphology) or γ = 0 leaves the flat wing of §6.
template <typename T>
struct HindwingFold {
  bool has_boundary = false;
  Vec2<T> a = Vec2<T>::Zero();  // boundary points (ξ, η), mm; a ≠ b, a.x() ≠ b.x()
  Vec2<T> b = Vec2<T>::Zero();
  T gamma = T(0);               // fold angle (rad), > 0 toward the dorsal side

  static HindwingFold None() { return HindwingFold(); }
};

// The boundary's direction l and its normal n toward the trailing edge (n_η ≥ 0).
template <typename T>
void HindwingBoundaryAxes(const Vec2<T>& a, const Vec2<T>& b, Vec2<T>* l, Vec2<T>* n) {
  *l = (b - a) / (b - a).norm();
  *n = Vec2<T>(-l->y(), l->x());
  if (n->y() < T(0)) *n = -*n;
}

// s = (w − a)·n: the signed distance of (ξ, η) from the boundary, > 0 on the hindwing.
template <typename T>
T HindwingDistance(const Vec2<T>& a, const Vec2<T>& b, const T& xi, const T& eta) {
  Vec2<T> l, n;
  HindwingBoundaryAxes(a, b, &l, &n);
  return (Vec2<T>(xi, eta) - a).dot(n);
}

// w' = (ξ', η', ζ') of §6b: the folded flat-wing coordinates of (ξ, η), ζ' along e_w.
template <typename T>
Vec3<T> FoldedWingCoordinates(const HindwingFold<T>& fold, const T& xi, const T& eta) {
  if (!fold.has_boundary) return Vec3<T>(xi, eta, T(0));
  using std::cos;
  using std::sin;
  Vec2<T> l, n;
  HindwingBoundaryAxes(fold.a, fold.b, &l, &n);
  const Vec2<T> w = Vec2<T>(xi, eta) - fold.a;
  const T s = w.dot(n);
  if (!(s > T(0))) return Vec3<T>(xi, eta, T(0));
  const Vec2<T> in_plane = fold.a + w.dot(l) * l + s * cos(fold.gamma) * n;
  return Vec3<T>(in_plane.x(), in_plane.y(), s * sin(fold.gamma));
}

// point(ξ, η) = base + ξ' e_r + η' e_c + (ζ' + d(ξ)) e_w: the folded, bent surface (§6, §6b),
// in the frame the axes are expressed in. The one surface the fitter, renderer and solver share.
template <typename T>
Vec3<T> WingSurfacePoint(const Vec3<T>& base, const WingAxes<T>& axes, const T& xi, const T& eta,
                         const T& wing_length, const T& d_max, const HindwingFold<T>& fold) {
  const Vec3<T> w = FoldedWingCoordinates(fold, xi, eta);
  return base + w.x() * axes.e_r + w.y() * axes.e_c +
         (w.z() + BendingDisplacement(xi, wing_length, d_max)) * axes.e_w;
}

// point(ξ, η) = base + ξ e_r + η e_c + d(ξ) e_w: the unfolded wing of §6.
template <typename T>
Vec3<T> WingSurfacePoint(const Vec3<T>& base, const WingAxes<T>& axes, const T& xi, const T& eta,
                         const T& wing_length, const T& d_max) {
  return WingSurfacePoint(base, axes, xi, eta, wing_length, d_max, HindwingFold<T>::None());
}

}  // namespace wingbeat
