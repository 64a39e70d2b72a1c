#include "calib/triangulation.h"

#include <cmath>

#include <Eigen/Dense>
#include <ceres/ceres.h>

#include "calib/cost_functions/point_reprojection_error.h"
#include "core/error.h"

namespace wingbeat {

Eigen::Vector3d TriangulateLinear(const std::vector<PointObservation>& obs) {
  if (obs.size() < 2)
    throw MakeError("triangulation: needs at least 2 cameras, got ", obs.size());
  Eigen::MatrixXd a(2 * obs.size(), 3);
  Eigen::VectorXd b(2 * obs.size());
  for (size_t i = 0; i < obs.size(); ++i) {
    const Camera& cam = *obs[i].camera;
    const Eigen::Vector2d xy = cam.Undistort(obs[i].pixel);
    const Eigen::Matrix3d r = cam.cam_from_world.RotationMatrix();
    const Eigen::Vector3d& t = cam.cam_from_world.translation;
    a.row(2 * i) = xy.x() * r.row(2) - r.row(0);
    a.row(2 * i + 1) = xy.y() * r.row(2) - r.row(1);
    b(2 * i) = t.x() - xy.x() * t.z();
    b(2 * i + 1) = t.y() - xy.y() * t.z();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const auto& s = svd.singularValues();
  if (!(s(2) > 1e-12 * s(0)))
    throw Error("triangulation: the camera rays are parallel (degenerate geometry)");
  return svd.solve(b);
}

double ReprojectionRms(const std::vector<PointObservation>& obs, const Eigen::Vector3d& x) {
  double ss = 0;
  for (const auto& o : obs) ss += (o.camera->Project(x) - o.pixel).squaredNorm();
  return obs.empty() ? 0.0 : std::sqrt(ss / obs.size());
}

TriangulatedPoint TriangulatePoint(const std::vector<PointObservation>& obs, bool refine) {
  TriangulatedPoint out;
  out.point_W = TriangulateLinear(obs);
  out.num_views = static_cast<int>(obs.size());
  if (refine) {
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    for (const auto& o : obs)
      problem.AddResidualBlock(PointReprojectionError::Create(*o.camera, o.pixel), nullptr,
                               out.point_W.data());
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = 20;
    so.function_tolerance = 1e-14;
    so.parameter_tolerance = 1e-14;
    so.gradient_tolerance = 1e-16;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
  }
  out.rms_px = ReprojectionRms(obs, out.point_W);
  return out;
}

}  // namespace wingbeat
