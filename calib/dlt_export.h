#pragma once
// DLTdv / easyWand coefficients of a calibrated rig: per camera the 11-coefficient DLT fitted
// (linear least squares, calib/dlt.h) to the full camera model, lens distortion included, over
// the volume all cameras see together, with the fit's residuals so a user knows what the
// 11-parameter projective model loses.
//
// The volume: a cube about the point nearest every camera's optical axis (least squares), of
// half-size half the smallest field any camera has at that point's depth.

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calib/camera.h"
#include "calib/dlt.h"

namespace wingbeat {

struct DltExportCamera {
  std::string name;
  DltCoefficients coefficients{};
  double rms_px = 0, max_px = 0;  // of DLT vs the camera model over the volume's samples
};

struct DltExport {
  Eigen::Vector3d center_W = Eigen::Vector3d::Zero();
  double half_extent_mm = 0;
  std::vector<DltExportCamera> cameras;  // in the rig's order: the file's columns
};

// The point nearest all optical axes (needs two cameras whose axes are not parallel).
Eigen::Vector3d NearestPointToOpticalAxes(const CameraRig& rig);

// Fits every camera. `samples_per_axis` points per axis of the cube (≥ 3).
DltExport ExportDlt(const CameraRig& rig, DltImageOrigin origin, int samples_per_axis = 9);

// Writes the coefficients file (one column per camera) and returns one line per camera with
// its residuals, for the command to print.
std::string WriteDltExport(const DltExport& dlt, const std::filesystem::path& path);

}  // namespace wingbeat
