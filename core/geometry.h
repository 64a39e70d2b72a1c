#pragma once
// Small rigid-body geometry, templated on the scalar so Ceres jets pass through.
// Naming follows COLMAP: `b_from_a` maps coordinates in frame a to coordinates in frame b.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace wingbeat {

template <typename T>
using Vec2 = Eigen::Matrix<T, 2, 1>;
template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Mat3 = Eigen::Matrix<T, 3, 3>;

constexpr double kPi = 3.14159265358979323846;
constexpr double DegToRad(double deg) { return deg * kPi / 180.0; }
constexpr double RadToDeg(double rad) { return rad * 180.0 / kPi; }

// A rotation followed by a translation: x_b = rotation * x_a + translation.
template <typename T>
struct Rigid3 {
  Eigen::Quaternion<T> rotation = Eigen::Quaternion<T>::Identity();
  Vec3<T> translation = Vec3<T>::Zero();

  Rigid3() = default;
  Rigid3(const Eigen::Quaternion<T>& r, const Vec3<T>& t) : rotation(r), translation(t) {}
  Rigid3(const Mat3<T>& r, const Vec3<T>& t) : rotation(r), translation(t) {}

  Vec3<T> operator*(const Vec3<T>& x) const { return rotation * x + translation; }
  Rigid3 operator*(const Rigid3& other) const {
    return Rigid3(rotation * other.rotation, rotation * other.translation + translation);
  }
  Rigid3 Inverse() const {
    const Eigen::Quaternion<T> inv = rotation.conjugate();
    return Rigid3(inv, -(inv * translation));
  }
  Mat3<T> RotationMatrix() const { return rotation.toRotationMatrix(); }

  template <typename U>
  Rigid3<U> Cast() const {
    return Rigid3<U>(rotation.template cast<U>(), translation.template cast<U>());
  }
};

using Rigid3d = Rigid3<double>;

// Unit vector; the caller guarantees a non-zero input (templated code cannot throw on jets).
template <typename T>
Vec3<T> Unit(const Vec3<T>& v) {
  return v / v.norm();
}

}  // namespace wingbeat
