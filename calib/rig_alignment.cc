#include "calib/rig_alignment.h"

#include <cmath>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "calib/triangulation.h"
#include "core/error.h"

namespace wingbeat {

RigAlignment AlignRigWorlds(const CameraRig& from, const CameraRig& to,
                            const std::vector<Eigen::Vector3d>& points_from) {
  if (from.cameras.size() != to.cameras.size() || from.cameras.size() < 2)
    throw MakeError("rig alignment: the calibrations have ", from.cameras.size(), " and ",
                    to.cameras.size(), " cameras (need the same cameras, at least two)");
  if (points_from.size() < 3) throw MakeError("rig alignment: needs at least three points");
  std::vector<Eigen::Vector3d> xs, ys;
  for (const Eigen::Vector3d& x : points_from) {
    std::vector<PointObservation> obs;
    for (size_t c = 0; c < from.cameras.size(); ++c) {
      PointObservation o;
      o.camera = &to.cameras[c];
      o.pixel = from.cameras[c].Project(x);
      obs.push_back(o);
    }
    const TriangulatedPoint y = TriangulatePoint(obs);
    if (!y.point_W.allFinite()) continue;
    xs.push_back(x);
    ys.push_back(y.point_W);
  }
  if (xs.size() < 3) throw MakeError("rig alignment: fewer than three points triangulate");
  // Kabsch: centre both sets, R from the SVD of the cross-covariance (det fixed to +1).
  Eigen::Vector3d cx = Eigen::Vector3d::Zero(), cy = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < xs.size(); ++i) {
    cx += xs[i] / xs.size();
    cy += ys[i] / ys.size();
  }
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < xs.size(); ++i) h += (xs[i] - cx) * (ys[i] - cy).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d r = svd.matrixV() * d * svd.matrixU().transpose();
  RigAlignment a;
  a.to_from_from.rotation = Eigen::Quaterniond(r).normalized();
  a.to_from_from.translation = cy - r * cx;
  double se = 0;
  for (size_t i = 0; i < xs.size(); ++i) se += (a.to_from_from * xs[i] - ys[i]).squaredNorm();
  a.points = static_cast<int>(xs.size());
  a.rms_mm = std::sqrt(se / xs.size());
  return a;
}

std::filesystem::path TrueCamerasBeside(const std::filesystem::path& truth_file) {
  return truth_file.parent_path() / "cameras_true.json";
}

RigAlignment CalibrationFromTruth(const KinematicSeries& truth, const BodyMorphology& body,
                                  const CameraRig& true_cameras, const CameraRig& calibration) {
  std::vector<Eigen::Vector3d> points;
  for (size_t i = 0; i < truth.frames.size(); i += 10)
    for (const Eigen::Vector3d& x_b : {body.head_b, body.abdomen_tip_b, body.right_hinge_b, body.left_hinge_b})
      points.push_back(truth.frames[i].world_from_body * x_b);
  return AlignRigWorlds(true_cameras, calibration, points);
}

}  // namespace wingbeat
