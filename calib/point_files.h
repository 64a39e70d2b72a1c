#pragma once
// DLTdv point files: xypts.csv (2-D, per camera) in, xyzpts.csv (3-D) out.
//
// xypts.csv: header `pt1_cam1_X,pt1_cam1_Y,pt1_cam2_X,pt1_cam2_Y,…,pt2_cam1_X,…`, one row per
// frame, NaN (or an empty cell) where a point was not digitised in a camera.
// xyzpts.csv (written): header `pt1_X,pt1_Y,pt1_Z,pt1_res,pt2_X,…`: mm in the world frame and
// the DLTdv-style residual (RMS over the cameras of the reprojection distance, px); NaN where
// fewer than two cameras saw the point.

#include <filesystem>
#include <vector>

#include "calib/camera.h"
#include "calib/dlt.h"

namespace wingbeat {

struct XyPoints {
  int num_points = 0;
  int num_cameras = 0;
  // rows[frame][(point · num_cameras + camera) · 2 + {0: X, 1: Y}]
  std::vector<std::vector<double>> rows;
  double At(int frame, int point, int camera, int xy) const {
    return rows[frame][(point * num_cameras + camera) * 2 + xy];
  }
};

XyPoints ReadXyPoints(const std::filesystem::path& path);

struct TriangulatedFrame {
  std::vector<Eigen::Vector3d> points;  // NaN where not triangulated
  std::vector<double> residual_px;
};

// Triangulates every point of every frame. Pixels in the file are in `origin` coordinates
// (calib/dlt.h), converted with each camera's image height; camera k of the file is
// rig.cameras[k].
std::vector<TriangulatedFrame> TriangulateXyPoints(const XyPoints& xy, const CameraRig& rig,
                                                   DltImageOrigin origin);

void WriteXyzPoints(const std::filesystem::path& path, const std::vector<TriangulatedFrame>& frames,
                    int num_points);

}  // namespace wingbeat
