#pragma once
// Pinhole camera with Brown–Conrady distortion (OpenCV's model), templated for Ceres.
//
// Pixel convention: (0, 0) is the centre of the top-left pixel, u to the right, v down
// (OpenCV). A world point X maps to p = cam_from_world · X, then
//   x = p_x / p_z, y = p_y / p_z, r² = x² + y²,
//   x_d = x (1 + k1 r² + k2 r⁴ + k3 r⁶) + 2 p1 x y + p2 (r² + 2x²)
//   y_d = y (1 + k1 r² + k2 r⁴ + k3 r⁶) + p1 (r² + 2y²) + 2 p2 x y
//   u = fx x_d + cx,  v = fy y_d + cy.

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "core/geometry.h"

namespace wingbeat {

// Intrinsics as one Ceres parameter block, in this order.
enum IntrinsicIndex { kFx = 0, kFy, kCx, kCy, kK1, kK2, kP1, kP2, kK3, kNumIntrinsics };

// Distort and map normalized image coordinates (x, y) to pixels.
template <typename T>
Vec2<T> DistortAndMap(const T* intrinsics, const T& x, const T& y) {
  const T r2 = x * x + y * y;
  const T radial =
      T(1) + r2 * (intrinsics[kK1] + r2 * (intrinsics[kK2] + r2 * intrinsics[kK3]));
  const T xd = x * radial + T(2) * intrinsics[kP1] * x * y + intrinsics[kP2] * (r2 + T(2) * x * x);
  const T yd = y * radial + intrinsics[kP1] * (r2 + T(2) * y * y) + T(2) * intrinsics[kP2] * x * y;
  return Vec2<T>(intrinsics[kFx] * xd + intrinsics[kCx], intrinsics[kFy] * yd + intrinsics[kCy]);
}

// Project a point already in camera coordinates.
template <typename T>
Vec2<T> ProjectCameraPoint(const T* intrinsics, const Vec3<T>& p_cam) {
  return DistortAndMap(intrinsics, p_cam.x() / p_cam.z(), p_cam.y() / p_cam.z());
}

struct Camera {
  std::string name;
  int width = 0;
  int height = 0;
  std::array<double, kNumIntrinsics> intrinsics{};  // fx fy cx cy k1 k2 p1 p2 k3
  Rigid3d cam_from_world;

  static Camera Pinhole(std::string name, int width, int height, double focal_px, double cx,
                        double cy, const Rigid3d& cam_from_world);

  Eigen::Vector2d Project(const Eigen::Vector3d& p_world) const;
  // Depth of a world point along the optical axis (positive in front of the camera).
  double Depth(const Eigen::Vector3d& p_world) const {
    return (cam_from_world * p_world).z();
  }
  // Normalized, undistorted coordinates (x, y) of a pixel (iterative inverse of DistortAndMap).
  Eigen::Vector2d Undistort(const Eigen::Vector2d& pixel) const;
  // The ray through a pixel: origin (the projection centre) and unit direction, in world.
  void PixelRay(const Eigen::Vector2d& pixel, Eigen::Vector3d* origin,
                Eigen::Vector3d* direction) const;
  Eigen::Vector3d CenterInWorld() const { return cam_from_world.Inverse().translation; }
  // Pixels per mm at a world point (local image scale).
  double PixelsPerMmAt(const Eigen::Vector3d& p_world) const;

  nlohmann::json ToJson() const;
  static Camera FromJson(const nlohmann::json& j, const std::string& origin);
};

// The cameras of one rig with a shared world frame W (mm).
struct CameraRig {
  std::vector<Camera> cameras;
  Eigen::Vector3d gravity_W{0, 0, -1};

  const Camera& ByName(const std::string& name) const;
  nlohmann::json ToJson() const;
  static CameraRig FromJson(const nlohmann::json& j, const std::string& origin);
  static CameraRig Load(const std::filesystem::path& path);
  void Save(const std::filesystem::path& path) const;
};

// A camera looking from `eye` toward `target` with the image's "up" roughly along `up_hint`.
Rigid3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
               const Eigen::Vector3d& up_hint);

}  // namespace wingbeat
