// Calibration of the synthetic macro rig against ground truth.

#include "calib/calibrate.h"

#include <cmath>

#include <gtest/gtest.h>

#include "calib/triangulation.h"
#include "core/error.h"
#include "tests/calib/synthetic_rig.h"

namespace wingbeat {
namespace {

using test::MakeSyntheticRig;
using test::SyntheticRig;
using test::UsePosesForCalibration;

// Relative rotation error of two cameras, by default of their image frames (ImageFrameRotation).
double RelativeRotationErrorDeg(const Camera& a, const Camera& b, const Camera& ta,
                                const Camera& tb, bool image_frame = true) {
  auto rot = [&](const Camera& c) {
    return image_frame ? test::ImageFrameRotation(c) : c.cam_from_world.rotation;
  };
  const Eigen::Quaterniond est = rot(b) * rot(a).conjugate();
  const Eigen::Quaterniond tru = rot(tb) * rot(ta).conjugate();
  return RadToDeg(est.angularDistance(tru));
}

// 3-D RMS error (µm) of the held-out poses' corners triangulated from `obs` with `rig`, in the
// world frame (truth world = calibrated world by construction: pose 0, gravity −Z).
double HeldOutErrorUm(const SyntheticRig& s, const CameraRig& rig,
                      const std::vector<TargetObservation>& obs, int first_held_out,
                      double* max_um = nullptr) {
  const auto model = s.target.ModelPoints();
  double ss = 0, mx = 0;
  long n = 0;
  for (size_t p = first_held_out; p < s.world_from_target.size(); ++p)
    for (size_t i = 0; i < model.size(); ++i) {
      std::vector<PointObservation> po;
      for (const auto& o : obs)
        if (o.pose == static_cast<int>(p)) po.push_back({&rig.cameras[o.camera], o.points[i]});
      if (po.size() < 2) continue;
      const double e = 1000 * (TriangulatePoint(po).point_W - s.world_from_target[p] * model[i]).norm();
      ss += e * e;
      mx = std::max(mx, e);
      ++n;
    }
  if (max_um) *max_um = mx;
  return n ? std::sqrt(ss / n) : NAN;
}

TEST(Calibrate, SyntheticRigMatchesTruth) {
  const double noise = 0.15;
  SyntheticRig s = MakeSyntheticRig(26, noise, 7);
  UsePosesForCalibration(s, 20);  // poses 20..25 are held out
  CalibrationOptions opt;
  const CalibrationResult r = Calibrate(s.input, opt);
  std::printf("%s", r.ReportTable().c_str());

  // Reprojection RMS (per coordinate) within 20% of the injected noise.
  EXPECT_NEAR(r.adjustment.final_rms_px, noise, 0.2 * noise);
  EXPECT_EQ(r.adjustment.num_outliers, 0);
  // Relative camera rotations within 0.05°.
  for (int a = 0; a < 3; ++a)
    for (int b = a + 1; b < 3; ++b) {
      const double e = RelativeRotationErrorDeg(r.rig.cameras[a], r.rig.cameras[b], s.cameras[a],
                                                s.cameras[b]);
      std::printf("relative rotation error cam%d-cam%d: %.4f deg (image frames), %.4f deg "
                  "(cam_from_world, entangled with the principal point)\n", a + 1, b + 1, e,
                  RelativeRotationErrorDeg(r.rig.cameras[a], r.rig.cameras[b], s.cameras[a],
                                           s.cameras[b], false));
      EXPECT_LT(e, 0.05);
    }
  // Intrinsics near truth. Under weak perspective f and the working distance trade off, so f
  // follows the nominal value (1% off here) within its prior; the principal point trades off
  // with the camera's rotation. Tolerances: f 1.5%, principal point 100 px.
  for (int c = 0; c < 3; ++c) {
    const auto& k = r.rig.cameras[c].intrinsics;
    const auto& t = s.cameras[c].intrinsics;
    std::printf("cam%d f %.1f (true %.1f) cx %.1f (%.1f) cy %.1f (%.1f) k1 %.3f (%.3f)\n", c + 1,
                k[kFx], t[kFx], k[kCx], t[kCx], k[kCy], t[kCy], k[kK1], t[kK1]);
    EXPECT_NEAR(k[kFx], t[kFx], 0.015 * t[kFx]);
    EXPECT_NEAR(k[kCx], t[kCx], 100);
    EXPECT_NEAR(k[kCy], t[kCy], 100);
  }
  // Held-out target corners: calibration error alone (noise-free observations) <= 1 µm RMS.
  double mx = 0;
  const double clean_um = HeldOutErrorUm(s, r.rig, s.clean, 20, &mx);
  const double noisy_um = HeldOutErrorUm(s, r.rig, s.noisy, 20);
  std::printf("held-out 3-D RMS: %.3f um (noise-free obs, max %.3f), %.3f um (noisy obs)\n",
              clean_um, mx, noisy_um);
  EXPECT_LT(clean_um, 1.0);
  // 3-D pitch check on the calibration poses (noisy corners): a few µm at most.
  EXPECT_LT(r.pitch_rms_um, 3.0);
  EXPECT_TRUE(r.adjustment.covariance_ok) << r.adjustment.covariance_note;
  // World frame = reference target with gravity −Z: the saved rig's gravity.
  EXPECT_EQ(r.rig.gravity_W, Eigen::Vector3d(0, 0, -1));
  EXPECT_EQ(r.reference_pose, 0);
}

// The same input calibrates to the same bits (a fit's resume digest and a user's comparison of
// two runs rely on it).
TEST(Calibrate, RepeatsBitForBit) {
  SyntheticRig s = MakeSyntheticRig(12, 0.15, 3);
  UsePosesForCalibration(s, 12);
  const CalibrationResult a = Calibrate(s.input, CalibrationOptions());
  const CalibrationResult b = Calibrate(s.input, CalibrationOptions());
  ASSERT_EQ(a.rig.cameras.size(), b.rig.cameras.size());
  for (size_t c = 0; c < a.rig.cameras.size(); ++c) {
    const Camera &ca = a.rig.cameras[c], &cb = b.rig.cameras[c];
    for (size_t k = 0; k < ca.intrinsics.size(); ++k)
      EXPECT_EQ(ca.intrinsics[k], cb.intrinsics[k]) << "camera " << c << ", intrinsic " << k;
    EXPECT_EQ(ca.cam_from_world.rotation.coeffs(), cb.cam_from_world.rotation.coeffs());
    EXPECT_EQ(ca.cam_from_world.translation, cb.cam_from_world.translation);
  }
}

TEST(Calibrate, RelabelsViewsRotatedBy180Degrees) {
  // Camera 2 reports every view with the reversed (180°) labelling: calibration must undo it.
  SyntheticRig s = MakeSyntheticRig(16, 0.1, 3);
  UsePosesForCalibration(s, 16);
  for (auto& o : s.input.observations)
    if (o.camera == 1) std::reverse(o.points.begin(), o.points.end());
  const CalibrationResult r = Calibrate(s.input, CalibrationOptions{});
  EXPECT_NEAR(r.adjustment.final_rms_px, 0.1, 0.02);
  EXPECT_LT(RelativeRotationErrorDeg(r.rig.cameras[0], r.rig.cameras[1], s.cameras[0], s.cameras[1]),
            0.05);
}

TEST(Calibrate, GravityInCameraFrameRotatesWorld) {
  SyntheticRig s = MakeSyntheticRig(12, 0.1, 5);
  UsePosesForCalibration(s, 12);
  // Gravity stated in cam2's frame: the truth world's −Z expressed in cam2.
  s.input.gravity_frame = "cam2";
  const Eigen::Vector3d tilted = Eigen::Vector3d(0.2, -0.1, -1).normalized();
  s.input.gravity = s.cameras[1].cam_from_world.rotation * tilted;
  const CalibrationResult r = Calibrate(s.input, CalibrationOptions{});
  // In the calibrated world, gravity must be −Z: map the stated vector back.
  const Eigen::Vector3d g_w = r.rig.cameras[1].cam_from_world.rotation.conjugate() * s.input.gravity;
  EXPECT_LT((g_w - Eigen::Vector3d(0, 0, -1)).norm(), 1e-3);
}

TEST(Calibrate, MissingCameraIsAClearError) {
  SyntheticRig s = MakeSyntheticRig(10, 0.1, 2);
  UsePosesForCalibration(s, 10);
  std::erase_if(s.input.observations, [](const TargetObservation& o) { return o.camera == 2; });
  try {
    Calibrate(s.input, CalibrationOptions{});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("camera 'cam3'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();
  }
}

TEST(Calibrate, DisconnectedPoseGraphNamesTheCamera) {
  SyntheticRig s = MakeSyntheticRig(14, 0.1, 4);
  UsePosesForCalibration(s, 14);
  // cam3 keeps only poses no other camera saw: drop other cameras' views of cam3's poses.
  std::vector<bool> cam3_pose(14, false);
  for (const auto& o : s.input.observations)
    if (o.camera == 2) cam3_pose[o.pose] = true;
  std::erase_if(s.input.observations, [&](const TargetObservation& o) {
    return o.camera != 2 && cam3_pose[o.pose];
  });
  s.input.status.clear();
  try {
    Calibrate(s.input, CalibrationOptions{});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("pose graph"), std::string::npos) << m;
    EXPECT_NE(m.find("'cam3'"), std::string::npos) << m;
    EXPECT_NE(m.find("another camera"), std::string::npos) << m;
  }
}

TEST(Calibrate, OutlierCornersAreDropped) {
  SyntheticRig s = MakeSyntheticRig(14, 0.1, 9);
  UsePosesForCalibration(s, 14);
  s.input.observations[3].points[5] += Eigen::Vector2d(6, -4);
  s.input.observations[7].points[20] += Eigen::Vector2d(-5, 5);
  const CalibrationResult r = Calibrate(s.input, CalibrationOptions{});
  EXPECT_GE(r.adjustment.num_outliers, 2);
  EXPECT_NEAR(r.adjustment.final_rms_px, 0.1, 0.02);
}

TEST(Calibrate, OptionsCheckRejectsBadValues) {
  CalibrationOptions o;
  o.loss_scale_px = 0;
  EXPECT_THROW(o.Check(), Error);
  o = CalibrationOptions{};
  o.focal_prior_sigma_rel = -1;
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace wingbeat
