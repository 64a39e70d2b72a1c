#pragma once
// 11-coefficient DLT cameras (DLTdv / easyWand interop).
//
//   u = (c1 X + c2 Y + c3 Z + c4) / (c9 X + c10 Y + c11 Z + 1)
//   v = (c5 X + c6 Y + c7 Z + c8) / (c9 X + c10 Y + c11 Z + 1)
//
// File layout (DLTdv "*_dltCoefs.csv", easyWand export): comma-separated, 11 rows, one column
// per camera, no header.
//
// Image-origin convention. DLTdv (5–8) and easyWand digitise in MATLAB image coordinates with
// the image flipped to a bottom-left origin: pixel centres are at integers 1..W (x, to the right)
// and 1..H (y, *up*; the bottom row is y = 1). Our pixels (calib/camera.h, OpenCV) have the
// top-left pixel's centre at (0, 0) and v down. Hence, for an image of height H:
//
//   kDltdv (default):      u_dlt = u_cv + 1,   v_dlt = H − v_cv
//   kBottomLeftZeroBased:  u_dlt = u_cv,       v_dlt = H − 1 − v_cv   (0-based, v up)
//   kTopLeft:              u_dlt = u_cv,       v_dlt = v_cv           (OpenCV's own pixels)
//
// (Check of kDltdv: the top-left pixel centre, OpenCV (0, 0), is MATLAB (1, 1) before the flip
// and y = H − 1 + 1 = H after it; the bottom-left centre (0, H−1) becomes (1, 1).)

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calib/camera.h"

namespace wingbeat {

using DltCoefficients = std::array<double, 11>;

enum class DltImageOrigin { kDltdv, kBottomLeftZeroBased, kTopLeft };
DltImageOrigin DltImageOriginFromString(const std::string& name);  // "dltdv", "bottom-left-0", "top-left"
std::string ToString(DltImageOrigin origin);

// Pixel conversions between OpenCV pixels and the DLT file's image coordinates.
Eigen::Vector2d OpenCvToDltPixel(const Eigen::Vector2d& cv_px, int height, DltImageOrigin origin);
Eigen::Vector2d DltToOpenCvPixel(const Eigen::Vector2d& dlt_px, int height, DltImageOrigin origin);

// Projection with the coefficients, in the DLT's own image coordinates.
Eigen::Vector2d DltProject(const DltCoefficients& c, const Eigen::Vector3d& x_world);

// Reads / writes a DLT file: one DltCoefficients per column. Errors name the file, row, column.
std::vector<DltCoefficients> ReadDltFile(const std::filesystem::path& path);
void WriteDltFile(const std::filesystem::path& path, const std::vector<DltCoefficients>& cams);

struct DltFitOptions {
  DltImageOrigin origin = DltImageOrigin::kDltdv;
  // Working volume sampled for the fit: a cube of half-size `half_extent_mm` about `center_W`,
  // `samples_per_axis`³ points. half_extent_mm <= 0: the camera's field at the depth of center_W.
  Eigen::Vector3d center_W = Eigen::Vector3d::Zero();
  double half_extent_mm = 0;
  int samples_per_axis = 7;
};

// Linear least-squares DLT of a calibrated camera (exact for zero distortion; with distortion
// the best 11-parameter projective approximation over the volume). `rms_px` (optional) receives
// the fit's RMS in px.
DltCoefficients FitDlt(const Camera& camera, const DltFitOptions& options = {},
                       double* rms_px = nullptr);
// Linear least-squares DLT from 3-D ↔ image correspondences (image points in DLT coordinates).
DltCoefficients FitDlt(const std::vector<Eigen::Vector3d>& points_W,
                       const std::vector<Eigen::Vector2d>& image_dlt);

// Decomposes DLT coefficients into K (zero skew is imposed), R, t; distortion zero. Throws if
// the coefficients are not a camera (degenerate 3×3 part).
Camera CameraFromDlt(const std::string& name, int width, int height, const DltCoefficients& c,
                     DltImageOrigin origin = DltImageOrigin::kDltdv);

}  // namespace wingbeat
