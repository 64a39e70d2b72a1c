#pragma once
// DLTdv-compatible 2-D point file (xypts.csv) of tracked 3-D points seen by a calibrated rig.
// The 3-D points and xyzpts.csv come from core/analysis_io.h (ComputeTrackedPoints,
// WriteDltdvXyzPts); this adds the projection, which needs the cameras.
//
// Layout (DLTdv 5–8): header pt1_cam1_X,pt1_cam1_Y,pt1_cam2_X,pt1_cam2_Y,…,pt2_cam1_X,…; one row
// per frame (row k = TrackedPoints::frame[k]); "NaN" where the point is unknown, behind the
// camera or outside its image. Pixel coordinates in the DLT image-origin convention of
// calib/dlt.h (OpenCvToDltPixel; DLTdv's own by default: 1-based, y up from the bottom row).

#include <filesystem>
#include <vector>

#include <Eigen/Core>

#include "calib/camera.h"
#include "calib/dlt.h"
#include "core/analysis_io.h"

namespace wingbeat {

// Image position (DLT convention) of one world point in one camera; NaN when not visible.
Eigen::Vector2d DltdvImagePoint(const Camera& camera, const Eigen::Vector3d& point_W,
                                DltImageOrigin origin = DltImageOrigin::kDltdv);

void WriteDltdvXyPts(const TrackedPoints& points, const CameraRig& rig,
                     const std::filesystem::path& path,
                     DltImageOrigin origin = DltImageOrigin::kDltdv);

}  // namespace wingbeat
