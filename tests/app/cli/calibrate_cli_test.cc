// wingbeat calibrate / triangulate end to end on rendered chessboard images.

#include <filesystem>
#include <fstream>
#include <memory>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "calib/camera.h"
#include "calib/dlt.h"
#include "calib/dlt_export.h"
#include "core/json_io.h"
#include "tests/calib/render_chessboard.h"
#include "tests/calib/synthetic_rig.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

class CalibrateCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::ScratchDir("calibcli");
    rig_ = new test::SyntheticRig(test::MakeSyntheticRig(12, 0.0, 21));
    const auto& s = *rig_;
    nlohmann::json cams = nlohmann::json::array();
    for (const auto& c : s.input.cameras) {
      std::filesystem::create_directories(dir_->path() / "calibration" / c.folder);
      cams.push_back({{"name", c.name}, {"folder", c.folder}, {"nominal_focal_px", c.nominal_focal_px}});
    }
    for (const auto& o : s.clean)
      if (o.camera == 0 && o.pose > 0 && blank_pose_ < 0) blank_pose_ = o.pose;
    for (const auto& o : s.clean) {
      cv::Mat img = test::RenderChessboard(s.cameras[o.camera], s.target, s.world_from_target[o.pose], 2);
      if (o.camera == 0 && o.pose == blank_pose_) img.setTo(cv::Scalar(200));  // corners not found here
      cv::imwrite((dir_->path() / "calibration" / s.input.cameras[o.camera].folder /
                   s.input.poses[o.pose]).string() + ".png", img);
    }
    nlohmann::json poses = nlohmann::json::array();
    for (const auto& p : s.input.poses) poses.push_back(p + ".png");
    nlohmann::json m = {{"format", "wingbeat-calibration-images"},
                        {"target", s.target.ToJson()},
                        {"cameras", cams},
                        {"poses", poses},
                        {"gravity", {{"frame", "target"}, {"direction", {0, 0, -1}}}}};
    WriteJsonFile(dir_->path() / "calibration" / "calibration_images.json", m);
    m["target"]["rows"] = 7;
    m["target"]["cols"] = 9;
    WriteJsonFile(dir_->path() / "calibration" / "wrong_spec.json", m);
  }
  static void TearDownTestSuite() {
    delete rig_;
    delete dir_;
  }
  static test::ScratchDir* dir_;
  static test::SyntheticRig* rig_;
  static int blank_pose_;
};
int CalibrateCli::blank_pose_ = -1;
test::ScratchDir* CalibrateCli::dir_ = nullptr;
test::SyntheticRig* CalibrateCli::rig_ = nullptr;


TEST_F(CalibrateCli, CalibratesFromImagesAndRefusesOverwrite) {
  const auto manifest = dir_->path() / "calibration" / "calibration_images.json";
  const auto out = dir_->path() / "calibration.json";
  const auto dlt = dir_->path() / "cams_dltCoefs.csv";
  const auto r = test::RunCli("calibrate '" + manifest.string() + "' -o '" + out.string() +
                              "' --dlt-out '" + dlt.string() + "' -q");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("(reference)"), std::string::npos) << r.output;
  // --dlt-out: the calibrated cameras as DLT coefficients, residuals printed; each camera's
  // coefficients project a point as its calibrated model does, within those residuals.
  EXPECT_NE(r.output.find("DLT vs camera model"), std::string::npos) << r.output;
  {
    const std::vector<DltCoefficients> c = ReadDltFile(dlt);
    const CameraRig calibrated = CameraRig::Load(out);
    ASSERT_EQ(c.size(), calibrated.cameras.size());
    const Eigen::Vector3d x = NearestPointToOpticalAxes(calibrated);
    for (size_t k = 0; k < c.size(); ++k) {
      const Camera& cam = calibrated.cameras[k];
      const Eigen::Vector2d model =
          OpenCvToDltPixel(cam.Project(x), cam.height, DltImageOrigin::kDltdv);
      EXPECT_LT((DltProject(c[k], x) - model).norm(), 0.5) << cam.name;
    }
  }
  // The 9 x 7-square board is symmetric under a half turn: the image rule, said and warned.
  EXPECT_NE(r.output.find("labelled by image rule (board symmetric under a half turn)"),
            std::string::npos) << r.output;
  const CameraRig rig = CameraRig::Load(out);
  ASSERT_EQ(rig.cameras.size(), 3u);
  const nlohmann::json rep = ReadJsonFile(dir_->path() / "calibration_report.json");
  // Detection noise of the rendered images is ~0.04 px: the fit must be at that level.
  EXPECT_LT(rep["final_rms_px"].get<double>(), 0.1) << rep.dump(1);
  EXPECT_LT(rep["pitch_check"]["rms_um"].get<double>(), 1.5);
  EXPECT_EQ(rep["world_frame_rule"], "image rule (board symmetric under a half turn)");
  // The blanked image is reported as not found and skipped.
  const auto& p3 = rep["poses"][blank_pose_];
  ASSERT_EQ(p3["not_found"].size(), 1u) << p3.dump();
  EXPECT_EQ(p3["not_found"][0], "cam1");
  // Relative orientation of the cameras' images vs truth (0.05°).
  const auto& t = rig_->cameras;
  for (int a = 0; a < 3; ++a)
    for (int b = a + 1; b < 3; ++b) {
      const Eigen::Quaterniond est = test::ImageFrameRotation(rig.cameras[b]) * test::ImageFrameRotation(rig.cameras[a]).conjugate();
      const Eigen::Quaterniond tru = test::ImageFrameRotation(t[b]) * test::ImageFrameRotation(t[a]).conjugate();
      EXPECT_LT(RadToDeg(est.angularDistance(tru)), 0.05) << a << "-" << b;
    }
  // Refuses to overwrite without --force.
  const auto again = test::RunCli("calibrate '" + manifest.string() + "' -o '" + out.string() + "' -q");
  EXPECT_NE(again.exit_code, 0);
  EXPECT_NE(again.output.find("--force"), std::string::npos) << again.output;

  // Triangulate DLTdv points with the new calibration.
  const Eigen::Vector3d x(0.5, 0.4, 0.1);
  {
    std::ofstream f(dir_->path() / "xypts.csv");
    f << "pt1_cam1_X,pt1_cam1_Y,pt1_cam2_X,pt1_cam2_Y,pt1_cam3_X,pt1_cam3_Y\n";
    f.precision(12);
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector2d d = OpenCvToDltPixel(t[c].Project(x), t[c].height, DltImageOrigin::kDltdv);
      f << (c ? "," : "") << d.x() << "," << d.y();
    }
    f << "\n";
  }
  const auto xyz = dir_->path() / "xyzpts.csv";
  const auto tr = test::RunCli("triangulate --calibration '" + out.string() + "' --points '" +
                               (dir_->path() / "xypts.csv").string() + "' -o '" + xyz.string() + "'");
  ASSERT_EQ(tr.exit_code, 0) << tr.output;
  std::ifstream in(xyz);
  std::string header, row;
  std::getline(in, header);
  std::getline(in, row);
  EXPECT_EQ(header, "pt1_X,pt1_Y,pt1_Z,pt1_res");
  double X, Y, Z, res;
  char comma;
  std::stringstream ss(row);
  ss >> X >> comma >> Y >> comma >> Z >> comma >> res;
  // The world is the reference target's frame as labelled by the ordering rule (calib/target.h),
  // i.e. the truth's frame up to the board's symmetry: identity, 180° about z, or a mirror
  // pair (seen from behind). The point must match one of them to 2 µm.
  const double w = (rig_->target.cols - 1) * rig_->target.pitch_mm;
  const double h = (rig_->target.rows - 1) * rig_->target.pitch_mm;
  const Eigen::Vector3d got(X, Y, Z);
  double best = 1e9;
  for (const Eigen::Vector3d& cand :
       {x, Eigen::Vector3d(w - x.x(), h - x.y(), x.z()), Eigen::Vector3d(w - x.x(), x.y(), -x.z()),
        Eigen::Vector3d(x.x(), h - x.y(), -x.z())})
    best = std::min(best, (got - cand).norm());
  EXPECT_LT(best, 2e-3) << row;
  // The rule in the anchor camera (cam1): the origin corner is above the opposite corner.
  EXPECT_LE(rig.cameras[0].Project({0, 0, 0}).y(), rig.cameras[0].Project({w, h, 0}).y());
  EXPECT_LT(res, 0.2);
}

TEST_F(CalibrateCli, TargetSpecThatDoesNotMatchIsAClearError) {
  const auto manifest = dir_->path() / "calibration" / "wrong_spec.json";
  const auto r = test::RunCli("calibrate '" + manifest.string() + "' -o '" +
                              (dir_->path() / "wrong.json").string() + "' -q");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("does not match the images"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace wingbeat
