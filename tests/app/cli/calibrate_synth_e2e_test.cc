// End to end over synth/target_renderer.h: rendered calibration images (docs/formats.md
// layout, the renderer's blur and sensor noise) -> detection -> calibration, against the truth.

#include <gtest/gtest.h>

#include "calib/calibrate.h"
#include "synth/target_renderer.h"
#include "tests/calib/synthetic_rig.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {


TEST(CalibrateSynthTargets, RendererImagesCalibrateToTruth) {
  test::ScratchDir dir("calib_e2e");
  const test::SyntheticRig truth = test::MakeSyntheticRig(1, 0, 5);
  CameraRig rig;
  rig.cameras = truth.cameras;
  synth::TargetSpec spec;  // 6 x 8 chessboard, 0.25 mm
  synth::TargetPoseOptions po;
  po.num_poses = 15;
  // The cameras sit on the +Z side; the board's z points away from them (OpenCV's convention).
  const Rigid3d ref = synth::ReferenceTargetPose(-Eigen::Vector3d(0.05, 0.02, 1).normalized(),
                                                 Eigen::Vector3d::UnitZ());
  const auto poses = synth::MakeTargetPoses(rig, spec, ref, po);
  synth::ImagingOptions imaging;
  const int n = synth::WriteCalibrationImages(dir.path(), rig, spec, poses, po, imaging,
                                              Eigen::Vector3d(0, 0, -1), 3);
  ASSERT_GT(n, 20);
  const CalibrationOptions opt;
  const CalibrationInput in = DetectCalibrationImages(dir / "calibration_images.json", opt);
  const CalibrationResult r = Calibrate(in, opt);
  std::printf("%s", r.ReportTable().c_str());
  EXPECT_LT(r.adjustment.final_rms_px, 0.25);
  EXPECT_LT(r.pitch_rms_um, 2.0);
  for (int a = 0; a < 3; ++a)
    for (int b = a + 1; b < 3; ++b) {
      const Eigen::Quaterniond est =
          test::ImageFrameRotation(r.rig.cameras[b]) * test::ImageFrameRotation(r.rig.cameras[a]).conjugate();
      const Eigen::Quaterniond tru =
          test::ImageFrameRotation(rig.cameras[b]) * test::ImageFrameRotation(rig.cameras[a]).conjugate();
      const double e = RadToDeg(est.angularDistance(tru));
      std::printf("relative image-frame rotation error %d-%d: %.4f deg\n", a + 1, b + 1, e);
      EXPECT_LT(e, 0.05);
    }
}

}  // namespace
}  // namespace wingbeat
