#pragma once
// The calibration view's data (no widgets): for one target pose of a calibration_images.json
// (docs/formats.md), per camera the image, the detected target corners (calib/target.h
// DetectTarget) and the model corners projected through the calibrated camera
// (Camera::Project(world_from_target · X) with the pose from calibration_report.json), i.e. the
// reprojection residuals, plus the per-camera statistics the report states.

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <QImage>
#include <QString>

namespace wingbeat::gui {

struct CalibrationCameraView {
  QString name;
  QString status;                          // "detected", "target not found", "no image"
  QImage image;
  std::vector<Eigen::Vector2d> detected;   // corners found in the image
  std::vector<Eigen::Vector2d> projected;  // the calibrated model's corner nearest each one
  double rms_px = NAN, max_px = NAN;       // |detected − projected| over this pose
  // From the report: over all poses (per-coordinate RMS, as `wingbeat calibrate` prints it).
  double report_rms_px = NAN, report_max_px = NAN;
  int report_points = 0;
};

struct CalibrationViewData {
  std::vector<std::string> poses;
  int pose = 0;
  std::vector<CalibrationCameraView> cameras;
  QString summary;
};

// calibration_images.json for a recording: <manifest dir>/calibration/calibration_images.json
// or <manifest dir>/calibration_images.json; empty when neither exists.
std::filesystem::path FindCalibrationImages(const std::filesystem::path& manifest);

// `calibration`: the calibration.json the recording uses; its report is
// calibration_report.json beside it (without it only the detections are shown).
bool LoadCalibrationView(const std::filesystem::path& images_manifest,
                         const std::filesystem::path& calibration, int pose,
                         CalibrationViewData* out, QString* error);

}  // namespace wingbeat::gui
