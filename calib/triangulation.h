#pragma once
// Triangulation of one point seen by two or more calibrated cameras.

#include <vector>

#include <Eigen/Core>

#include "calib/camera.h"

namespace wingbeat {

struct PointObservation {
  const Camera* camera = nullptr;
  Eigen::Vector2d pixel;  // OpenCV pixels (distorted, as measured)
};

// Linear (DLT-style) triangulation on undistorted normalised coordinates: for each camera
// (x r3 − r1)·X = t1 − x t3 and (y r3 − r2)·X = t2 − y t3, solved in least squares.
// Needs >= 2 observations; throws wingbeat::Error otherwise or when the rays are parallel.
Eigen::Vector3d TriangulateLinear(const std::vector<PointObservation>& obs);

struct TriangulatedPoint {
  Eigen::Vector3d point_W = Eigen::Vector3d::Zero();
  // DLTdv-style residual: RMS over the cameras of the reprojection distance (px),
  // sqrt( Σ_c |π_c(X) − u_c|² / n ).
  double rms_px = 0;
  int num_views = 0;
};

// Linear initialisation, then Gauss–Newton (Ceres, trivial loss) on the reprojection error.
TriangulatedPoint TriangulatePoint(const std::vector<PointObservation>& obs, bool refine = true);

// The residual defined above, for a given point.
double ReprojectionRms(const std::vector<PointObservation>& obs, const Eigen::Vector3d& x);

}  // namespace wingbeat
