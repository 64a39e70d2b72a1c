#include "calib/camera.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "core/conventions.h"
#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat {

Camera Camera::Pinhole(std::string name, int width, int height, double focal_px, double cx,
                       double cy, const Rigid3d& cam_from_world) {
  Camera c;
  c.name = std::move(name);
  c.width = width;
  c.height = height;
  c.intrinsics.fill(0);
  c.intrinsics[kFx] = c.intrinsics[kFy] = focal_px;
  c.intrinsics[kCx] = cx;
  c.intrinsics[kCy] = cy;
  c.cam_from_world = cam_from_world;
  return c;
}

Eigen::Vector2d Camera::Project(const Eigen::Vector3d& p_world) const {
  return ProjectCameraPoint(intrinsics.data(), Eigen::Vector3d(cam_from_world * p_world));
}

Eigen::Vector2d Camera::Undistort(const Eigen::Vector2d& pixel) const {
  const double* k = intrinsics.data();
  const Eigen::Vector2d target((pixel.x() - k[kCx]) / k[kFx], (pixel.y() - k[kCy]) / k[kFy]);
  // Gauss–Newton on the distortion with a numeric Jacobian: converges in a few steps for the
  // small distortion of macro lenses.
  Eigen::Vector2d xy = target;
  auto distort = [&](const Eigen::Vector2d& p) {
    const Eigen::Vector2d px = DistortAndMap(k, p.x(), p.y());
    return Eigen::Vector2d((px.x() - k[kCx]) / k[kFx], (px.y() - k[kCy]) / k[kFy]);
  };
  for (int it = 0; it < 20; ++it) {
    const Eigen::Vector2d r = distort(xy) - target;
    if (r.norm() < 1e-15) break;
    const double h = 1e-7;
    Eigen::Matrix2d jac;
    jac.col(0) = (distort(xy + Eigen::Vector2d(h, 0)) - distort(xy)) / h;
    jac.col(1) = (distort(xy + Eigen::Vector2d(0, h)) - distort(xy)) / h;
    xy -= jac.lu().solve(r);
  }
  return xy;
}

void Camera::PixelRay(const Eigen::Vector2d& pixel, Eigen::Vector3d* origin,
                      Eigen::Vector3d* direction) const {
  const Eigen::Vector2d xy = Undistort(pixel);
  const Eigen::Quaterniond world_from_cam = cam_from_world.rotation.conjugate();
  *origin = CenterInWorld();
  *direction = (world_from_cam * Eigen::Vector3d(xy.x(), xy.y(), 1.0)).normalized();
}

double Camera::PixelsPerMmAt(const Eigen::Vector3d& p_world) const {
  return 0.5 * (intrinsics[kFx] + intrinsics[kFy]) / Depth(p_world);
}

nlohmann::json Camera::ToJson() const {
  const auto& k = intrinsics;
  return {{"name", name},
          {"image_size", {width, height}},
          {"model", "pinhole-brown"},
          {"intrinsics",
           {{"fx", k[kFx]}, {"fy", k[kFy]}, {"cx", k[kCx]}, {"cy", k[kCy]}, {"k1", k[kK1]},
            {"k2", k[kK2]}, {"p1", k[kP1]}, {"p2", k[kP2]}, {"k3", k[kK3]}}},
          {"cam_from_world",
           {{"rotation_wxyz", ToJsonWxyz(cam_from_world.rotation)},
            {"translation_mm", Vec3ToJson(cam_from_world.translation)}}}};
}

Camera Camera::FromJson(const nlohmann::json& j, const std::string& origin) {
  Camera c;
  c.name = RequireString(j, "name", origin);
  const std::string co = origin + ": camera '" + c.name + "'";
  const Eigen::VectorXd size = RequireVector(j, "image_size", 2, co);
  c.width = static_cast<int>(size(0));
  c.height = static_cast<int>(size(1));
  if (c.width <= 0 || c.height <= 0) throw MakeError(co, ": image_size must be positive");
  const auto& in = RequireField(j, "intrinsics", co);
  const std::string io = co + ".intrinsics";
  c.intrinsics[kFx] = RequireNumber(in, "fx", io);
  c.intrinsics[kFy] = RequireNumber(in, "fy", io);
  c.intrinsics[kCx] = RequireNumber(in, "cx", io);
  c.intrinsics[kCy] = RequireNumber(in, "cy", io);
  c.intrinsics[kK1] = NumberOr(in, "k1", 0, io);
  c.intrinsics[kK2] = NumberOr(in, "k2", 0, io);
  c.intrinsics[kP1] = NumberOr(in, "p1", 0, io);
  c.intrinsics[kP2] = NumberOr(in, "p2", 0, io);
  c.intrinsics[kK3] = NumberOr(in, "k3", 0, io);
  if (!(c.intrinsics[kFx] > 0) || !(c.intrinsics[kFy] > 0))
    throw MakeError(io, ": focal lengths fx, fy must be positive");
  const auto& pose = RequireField(j, "cam_from_world", co);
  c.cam_from_world.rotation = RequireQuaternion(pose, "rotation_wxyz", co + ".cam_from_world");
  c.cam_from_world.translation = RequireVector3(pose, "translation_mm", co + ".cam_from_world");
  return c;
}

const Camera& CameraRig::ByName(const std::string& name) const {
  for (const auto& c : cameras)
    if (c.name == name) return c;
  throw MakeError("calibration: no camera named '", name, "'");
}

nlohmann::json CameraRig::ToJson() const {
  nlohmann::json cams = nlohmann::json::array();
  for (const auto& c : cameras) cams.push_back(c.ToJson());
  return {{"format", "wingbeat-calibration"},
          {"version", 1},
          {"conventions", kConventionsVersion},
          {"units", {{"length", "mm"}, {"image", "px, origin at the centre of the top-left pixel"}}},
          {"gravity_W", Vec3ToJson(gravity_W)},
          {"cameras", cams}};
}

CameraRig CameraRig::FromJson(const nlohmann::json& j, const std::string& origin) {
  CameraRig rig;
  const auto& cams = RequireField(j, "cameras", origin);
  if (!cams.is_array() || cams.empty())
    throw MakeError(origin, ": 'cameras' must be a non-empty array");
  for (const auto& c : cams) rig.cameras.push_back(Camera::FromJson(c, origin));
  if (j.contains("gravity_W")) rig.gravity_W = RequireVector3(j, "gravity_W", origin).normalized();
  return rig;
}

CameraRig CameraRig::Load(const std::filesystem::path& path) {
  return FromJson(ReadJsonFile(path), path.string());
}

void CameraRig::Save(const std::filesystem::path& path) const { WriteJsonFile(path, ToJson()); }

Rigid3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
               const Eigen::Vector3d& up_hint) {
  const Eigen::Vector3d z = (target - eye).normalized();            // optical axis
  const Eigen::Vector3d x = (-up_hint).cross(z).normalized();       // image u (right)
  const Eigen::Vector3d y = z.cross(x);                             // image v (down)
  Eigen::Matrix3d cam_from_world_r;
  cam_from_world_r.row(0) = x;
  cam_from_world_r.row(1) = y;
  cam_from_world_r.row(2) = z;
  return Rigid3d(Eigen::Quaterniond(cam_from_world_r), -(cam_from_world_r * eye));
}

}  // namespace wingbeat
