#include "app/gui/calibration_view.h"

#include <cmath>
#include <optional>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "calib/calibrate.h"
#include "calib/camera.h"
#include "calib/target.h"
#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat::gui {

namespace fs = std::filesystem;

fs::path FindCalibrationImages(const fs::path& manifest) {
  const fs::path dir = fs::absolute(manifest).parent_path();
  for (const fs::path& p : {dir / "calibration" / "calibration_images.json", dir / "calibration_images.json"})
    if (fs::exists(p)) return p;
  return {};
}

namespace {

QImage ToQImage(const cv::Mat& img) {
  cv::Mat u8;
  if (img.depth() == CV_16U) {
    double hi = 0;
    cv::minMaxLoc(img, nullptr, &hi);
    img.convertTo(u8, CV_8U, 255.0 / std::max(hi, 1.0));
  } else {
    u8 = img;
  }
  if (u8.channels() == 3) cv::cvtColor(u8, u8, cv::COLOR_BGR2GRAY);
  QImage q(u8.cols, u8.rows, QImage::Format_RGB32);
  for (int y = 0; y < u8.rows; ++y) {
    auto* line = reinterpret_cast<QRgb*>(q.scanLine(y));
    const uchar* s = u8.ptr<uchar>(y);
    for (int x = 0; x < u8.cols; ++x) line[x] = qRgb(s[x], s[x], s[x]);
  }
  return q;
}

// world_from_target of the pose from the calibration report (rotation w x y z, translation
// mm), when the report holds it and the pose was used.
std::optional<Rigid3d> ReportPose(const nlohmann::json& report, int pose) {
  if (!report.contains("poses") || pose >= static_cast<int>(report["poses"].size()))
    return std::nullopt;
  const auto& pj = report["poses"][pose];
  if (!pj.value("used", false) || !pj.contains("world_from_target")) return std::nullopt;
  const auto& q = pj["world_from_target"]["rotation_wxyz"];
  const auto& t = pj["world_from_target"]["translation_mm"];
  return Rigid3d(
      Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>()),
      Eigen::Vector3d(t[0].get<double>(), t[1].get<double>(), t[2].get<double>()));
}

// The report's figures over all poses for the view's camera.
void ReadReportFigures(const nlohmann::json& report, const std::string& camera,
                       CalibrationCameraView* v) {
  if (!report.contains("cameras")) return;
  for (const auto& cj : report["cameras"])
    if (cj.value("name", std::string()) == camera) {
      v->report_rms_px = cj.value("rms_px", NAN);
      v->report_max_px = cj.value("max_px", NAN);
      v->report_points = cj.value("points", 0);
    }
}

// The calibrated model's corners projected through the camera, each detection paired with its
// nearest one (labels may differ by a symmetry of the target, calib/calibrate.h); the sum of
// squared distances.
double CompareWithModel(const Camera& camera, const Rigid3d& world_from_target,
                        const std::vector<Eigen::Vector3d>& model, CalibrationCameraView* v) {
  std::vector<Eigen::Vector2d> proj;
  for (const auto& x : model) proj.push_back(camera.Project(world_from_target * x));
  double s2 = 0, mx = 0;
  for (const auto& p : v->detected) {
    size_t best = 0;
    for (size_t i = 1; i < proj.size(); ++i)
      if ((proj[i] - p).squaredNorm() < (proj[best] - p).squaredNorm()) best = i;
    v->projected.push_back(proj[best]);
    const double r = (proj[best] - p).norm();
    s2 += r * r;
    mx = std::max(mx, r);
  }
  v->rms_px = std::sqrt(s2 / std::max<size_t>(1, v->detected.size()));
  v->max_px = mx;
  return s2;
}

}  // namespace

bool LoadCalibrationView(const fs::path& images_manifest, const fs::path& calibration, int pose,
                         CalibrationViewData* out, QString* error) {
  try {
    const CalibrationInput in = CalibrationInput::LoadManifest(images_manifest);
    if (pose < 0 || pose >= static_cast<int>(in.poses.size()))
      throw MakeError(images_manifest.string(), ": pose ", pose, " out of range (0..",
                      in.poses.size() - 1, ")");
    CalibrationViewData d;
    d.poses = in.poses;
    d.pose = pose;
    CameraRig rig;
    nlohmann::json report;
    const bool have_rig = !calibration.empty() && fs::exists(calibration);
    if (have_rig) rig = CameraRig::Load(calibration);
    const fs::path report_path = calibration.parent_path() / "calibration_report.json";
    const bool have_report = have_rig && fs::exists(report_path);
    if (have_report) report = ReadJsonFile(report_path);
    const std::optional<Rigid3d> world_from_target =
        have_report ? ReportPose(report, pose) : std::nullopt;
    const std::vector<Eigen::Vector3d> model = in.target.ModelPoints();
    double sum2_all = 0;
    int n_all = 0;
    for (const auto& cam : in.cameras) {
      CalibrationCameraView v;
      v.name = QString::fromStdString(cam.name);
      const fs::path file = ResolveRelative(images_manifest, cam.folder + "/" + in.poses[pose]);
      if (!fs::exists(file)) {
        v.status = "no image";
        d.cameras.push_back(v);
        continue;
      }
      const cv::Mat img = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
      if (img.empty()) throw MakeError(file.string(), ": cannot read image");
      v.image = ToQImage(img);
      const auto found = DetectTarget(img, in.target);
      v.status = found ? "detected" : "target not found";
      if (found) v.detected = *found;
      if (have_report) ReadReportFigures(report, cam.name, &v);
      const Camera* c = nullptr;
      for (const auto& rc : rig.cameras)
        if (rc.name == cam.name) c = &rc;
      if (found && world_from_target && c) {
        sum2_all += CompareWithModel(*c, *world_from_target, model, &v);
        n_all += static_cast<int>(v.detected.size());
      }
      d.cameras.push_back(v);
    }
    d.summary = QString("%1: %2").arg(QString::fromStdString(in.poses[pose]),
                                      !have_rig      ? QString("no calibration file: detections only")
                                      : !world_from_target ? QString("pose not in the report: detections only")
                                      : QString("reprojection rms %1 px over %2 corners")
                                            .arg(std::sqrt(sum2_all / std::max(1, n_all)), 0, 'f', 3)
                                            .arg(n_all));
    *out = std::move(d);
    return true;
  } catch (const std::exception& e) {
    if (error) *error = QString("Calibration view:\n\n%1").arg(e.what());
    return false;
  }
}

}  // namespace wingbeat::gui
