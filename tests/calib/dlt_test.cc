// DLT interop: origin convention, camera -> DLT -> camera, file format errors.

#include "calib/dlt.h"

#include <fstream>

#include <gtest/gtest.h>

#include "calib/rig_loader.h"
#include "core/error.h"
#include "core/recording_manifest.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

Camera Cam() {
  return Camera::Pinhole("cam1", 1024, 640, 24000, 540.5, 300.25,
                         LookAt({150, -80, 60}, {0.2, 0.1, 0}, {0, 0, 1}));
}

TEST(Dlt, OriginConventionDltdv) {
  // OpenCV's top-left pixel centre (0, 0) is DLTdv's (1, H); bottom-left (0, H-1) is (1, 1).
  EXPECT_EQ(OpenCvToDltPixel({0, 0}, 640, DltImageOrigin::kDltdv), Eigen::Vector2d(1, 640));
  EXPECT_EQ(OpenCvToDltPixel({0, 639}, 640, DltImageOrigin::kDltdv), Eigen::Vector2d(1, 1));
  EXPECT_EQ(OpenCvToDltPixel({0, 639}, 640, DltImageOrigin::kBottomLeftZeroBased), Eigen::Vector2d(0, 0));
  EXPECT_EQ(OpenCvToDltPixel({3, 4}, 640, DltImageOrigin::kTopLeft), Eigen::Vector2d(3, 4));
  for (auto o : {DltImageOrigin::kDltdv, DltImageOrigin::kBottomLeftZeroBased, DltImageOrigin::kTopLeft}) {
    const Eigen::Vector2d p(12.25, 500.5);
    EXPECT_LT((DltToOpenCvPixel(OpenCvToDltPixel(p, 640, o), 640, o) - p).norm(), 1e-12);
    EXPECT_EQ(DltImageOriginFromString(ToString(o)), o);
  }
}

TEST(Dlt, CameraToDltToProjectionAgreesTo1e3Px) {
  const Camera cam = Cam();
  DltFitOptions fo;
  fo.center_W = {0.2, 0.1, 0};
  double rms = 1;
  const DltCoefficients c = FitDlt(cam, fo, &rms);
  EXPECT_LT(rms, 1e-3);
  double worst = 0;
  for (double x : {-2.0, 0.0, 2.5})
    for (double y : {-2.0, 1.0, 2.0})
      for (double z : {-1.5, 0.5, 2.0}) {
        const Eigen::Vector3d X(x, y, z);
        const Eigen::Vector2d cv = DltToOpenCvPixel(DltProject(c, X), cam.height, fo.origin);
        worst = std::max(worst, (cv - cam.Project(X)).norm());
      }
  EXPECT_LT(worst, 1e-3);
  // And back to a camera: K, R, t recovered.
  const Camera back = CameraFromDlt("cam1", cam.width, cam.height, c, fo.origin);
  EXPECT_NEAR(back.intrinsics[kFx], cam.intrinsics[kFx], 1e-3 * cam.intrinsics[kFx] * 1e-3);
  EXPECT_NEAR(back.intrinsics[kCx], cam.intrinsics[kCx], 0.05);
  EXPECT_NEAR(back.intrinsics[kCy], cam.intrinsics[kCy], 0.05);
  EXPECT_LT(RadToDeg(back.cam_from_world.rotation.angularDistance(cam.cam_from_world.rotation)), 1e-4);
  EXPECT_LT((back.CenterInWorld() - cam.CenterInWorld()).norm(), 1e-3);
  EXPECT_LT((back.Project({1, 1, 1}) - cam.Project({1, 1, 1})).norm(), 1e-3);
}

TEST(Dlt, FileRoundTripAndErrors) {
  test::ScratchDir dir("dlt");
  const Camera a = Cam();
  Camera b = a;
  b.cam_from_world = LookAt({-60, -150, 90}, {0, 0, 0}, {0, 0, 1});
  const std::vector<DltCoefficients> cams = {FitDlt(a), FitDlt(b)};
  WriteDltFile(dir / "coefs.csv", cams);
  const auto back = ReadDltFile(dir / "coefs.csv");
  ASSERT_EQ(back.size(), 2u);
  for (int k = 0; k < 11; ++k) EXPECT_DOUBLE_EQ(back[1][k], cams[1][k]);

  std::ofstream(dir / "short.csv") << "1,2\n3,4\n";
  try {
    ReadDltFile(dir / "short.csv");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("11 rows"), std::string::npos) << e.what();
  }
  {
    std::ofstream bad(dir / "bad.csv");
    for (int r = 0; r < 11; ++r) bad << (r == 4 ? "1.0,abc" : "1.0,2.0") << "\n";
  }
  try {
    ReadDltFile(dir / "bad.csv");
    FAIL();
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("line 5, column 2"), std::string::npos) << m;
    EXPECT_NE(m.find("not a number"), std::string::npos) << m;
  }
}

TEST(Dlt, LoadRigForRecordingFromDltOrCalibration) {
  test::ScratchDir dir("dltrig");
  const Camera a = Cam();
  WriteDltFile(dir / "coefs.csv", {FitDlt(a)});
  RecordingManifest m;
  m.manifest_path = dir / "recording.json";
  m.cameras.resize(1);
  m.cameras[0].name = "cam1";
  m.dlt = "coefs.csv";
  const CameraRig rig = LoadRigForRecording(m, {{1024, 640}});
  ASSERT_EQ(rig.cameras.size(), 1u);
  EXPECT_LT((rig.cameras[0].Project({0.5, 0.2, -0.3}) - a.Project({0.5, 0.2, -0.3})).norm(), 1e-3);

  CameraRig full;
  full.cameras = {a};
  full.Save(dir / "calibration.json");
  m.dlt.clear();
  m.calibration = "calibration.json";
  EXPECT_EQ(LoadRigForRecording(m).cameras[0].intrinsics, a.intrinsics);
  m.cameras[0].name = "camX";
  EXPECT_THROW(LoadRigForRecording(m), Error);
}

}  // namespace
}  // namespace wingbeat
