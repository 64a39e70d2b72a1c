#include "calib/dlt_export.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Dense>

#include "core/error.h"

namespace wingbeat {

Eigen::Vector3d NearestPointToOpticalAxes(const CameraRig& rig) {
  // Σ (I − d dᵀ) x = Σ (I − d dᵀ) c over the axes (centre c, unit direction d).
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const Camera& cam : rig.cameras) {
    const Eigen::Vector3d c = cam.CenterInWorld();
    const Eigen::Vector3d d = cam.cam_from_world.Inverse().rotation * Eigen::Vector3d::UnitZ();
    const Eigen::Matrix3d p = Eigen::Matrix3d::Identity() - d * d.transpose();
    a += p;
    b += p * c;
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(a);
  if (rig.cameras.size() < 2 || svd.singularValues()(2) < 1e-6 * svd.singularValues()(0))
    throw MakeError("DLT export: the cameras' optical axes do not cross (need two cameras "
                    "looking from different directions)");
  return a.ldlt().solve(b);
}

namespace {

double HalfField(const Camera& cam, const Eigen::Vector3d& x) {
  return 0.5 * std::min(cam.width, cam.height) * cam.Depth(x) /
         std::max(cam.intrinsics[kFx], cam.intrinsics[kFy]);
}

DltExportCamera FitOne(const Camera& cam, const DltFitOptions& fit) {
  DltExportCamera out;
  out.name = cam.name;
  out.coefficients = FitDlt(cam, fit, &out.rms_px);
  const int n = fit.samples_per_axis;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        const Eigen::Vector3d u(i, j, k);
        const Eigen::Vector3d x =
            fit.center_W + fit.half_extent_mm * (2.0 * u / (n - 1) - Eigen::Vector3d::Ones());
        if (cam.Depth(x) <= 0) continue;
        const Eigen::Vector2d model = OpenCvToDltPixel(cam.Project(x), cam.height, fit.origin);
        out.max_px = std::max(out.max_px, (DltProject(out.coefficients, x) - model).norm());
      }
  if (!std::isfinite(out.rms_px) || !std::isfinite(out.max_px))
    throw MakeError("DLT export: camera '", cam.name, "': the fit is not finite");
  return out;
}

}  // namespace

DltExport ExportDlt(const CameraRig& rig, DltImageOrigin origin, int samples_per_axis) {
  if (samples_per_axis < 3) throw MakeError("DLT export: samples_per_axis must be ≥ 3");
  DltExport out;
  out.center_W = NearestPointToOpticalAxes(rig);
  out.half_extent_mm = 1e300;
  for (const Camera& cam : rig.cameras) {
    if (!(cam.Depth(out.center_W) > 0))
      throw MakeError("DLT export: camera '", cam.name, "' looks away from the common volume");
    out.half_extent_mm = std::min(out.half_extent_mm, HalfField(cam, out.center_W));
  }
  DltFitOptions fit;
  fit.origin = origin;
  fit.center_W = out.center_W;
  fit.half_extent_mm = out.half_extent_mm;
  fit.samples_per_axis = samples_per_axis;
  for (const Camera& cam : rig.cameras) out.cameras.push_back(FitOne(cam, fit));
  return out;
}

std::string WriteDltExport(const DltExport& dlt, const std::filesystem::path& path) {
  std::vector<DltCoefficients> columns;
  for (const auto& c : dlt.cameras) columns.push_back(c.coefficients);
  WriteDltFile(path, columns);
  std::string lines;
  char buf[256];
  std::snprintf(buf, sizeof buf, "DLT coefficients -> %s (fitted over a %.2f mm cube about "
                "(%.3f, %.3f, %.3f) mm)\n", path.string().c_str(), 2 * dlt.half_extent_mm,
                dlt.center_W.x(), dlt.center_W.y(), dlt.center_W.z());
  lines += buf;
  for (const auto& c : dlt.cameras) {
    std::snprintf(buf, sizeof buf, "  %-8s DLT vs camera model: rms %.3f px, max %.3f px\n",
                  c.name.c_str(), c.rms_px, c.max_px);
    lines += buf;
  }
  return lines;
}

}  // namespace wingbeat
