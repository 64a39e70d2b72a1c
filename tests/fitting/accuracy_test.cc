// The accuracy report against a known perturbation of a series: a body rolled by 5° about
// its long axis shows as 5° of roll and no long-axis error, a shifted body as its distance.

#include "fitting/accuracy.h"

#include <cmath>

#include <gtest/gtest.h>

namespace wingbeat {
namespace {

KinematicSeries OneFrame(const Eigen::Matrix3d& world_from_body, const Eigen::Vector3d& t) {
  KinematicSeries s;
  s.frame_rate_hz = 10000;
  s.wing_length_mm = 0.6;
  FrameKinematics f;
  f.valid = true;
  f.world_from_body = Rigid3d(Eigen::Quaterniond(world_from_body), t);
  for (auto& w : f.wings) {
    w.valid = true;
    w.phi = DegToRad(30);
    w.psi = DegToRad(80);
  }
  s.frames.push_back(f);
  return s;
}

TEST(FitAccuracy, ReportsRollAboutTheLongAxisApartFromItsDirection) {
  const Eigen::Matrix3d body =
      (Eigen::AngleAxisd(DegToRad(30), Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(DegToRad(-50), Eigen::Vector3d::UnitY())).toRotationMatrix();
  const KinematicSeries truth = OneFrame(body, Eigen::Vector3d(0.1, -0.2, 0.3));
  const Eigen::Matrix3d rolled = body * Eigen::AngleAxisd(DegToRad(5), Eigen::Vector3d::UnitX());
  const KinematicSeries fit = OneFrame(rolled, Eigen::Vector3d(0.1, -0.2, 0.303));
  const fitting::FitAccuracy a = fitting::CompareWithTruth(fit, truth);
  EXPECT_EQ(a.frames_compared, 1);
  EXPECT_NEAR(a.rms_body_roll_deg, 5.0, 1e-9);
  EXPECT_NEAR(a.rms_body_angle_deg, 0.0, 1e-6);
  EXPECT_NEAR(a.rms_body_position_um, 3.0, 1e-9);
}

// The fold's score: the RMS of γ's error over the wing-frames where the truth folds (> 1°), the
// largest fitted |γ| over the others, and a line in the table only when the truth folds.
TEST(FitAccuracy, ScoresTheHindwingFoldOnTheFoldedFramesAndSpuriousFoldsElsewhere) {
  const Eigen::Matrix3d body = Eigen::Matrix3d::Identity();
  KinematicSeries truth = OneFrame(body, Eigen::Vector3d::Zero());
  KinematicSeries fit = truth;
  const fitting::FitAccuracy flat = fitting::CompareWithTruth(fit, truth);
  EXPECT_EQ(flat.fold_wing_frames, 0);
  EXPECT_EQ(flat.Table().find("hindwing fold"), std::string::npos);
  truth.frames.push_back(truth.frames[0]);
  truth.frames[1].frame = 1;
  truth.frames[1].wings[0].gamma = DegToRad(60);  // right wing folded in frame 1
  fit.frames.push_back(truth.frames[1]);
  fit.frames[1].wings[0].gamma = DegToRad(57);    // 3° short
  fit.frames[0].wings[1].gamma = DegToRad(4);     // a spurious fold where the truth is flat
  const fitting::FitAccuracy a = fitting::CompareWithTruth(fit, truth);
  EXPECT_EQ(a.fold_wing_frames, 1);
  EXPECT_NEAR(a.rms_gamma_fold_deg, 3.0, 1e-9);
  EXPECT_NEAR(a.max_gamma_elsewhere_deg, 4.0, 1e-9);
  EXPECT_NE(a.Table().find("hindwing fold gamma: RMS 3.00 deg over 1 folded wing-frames"),
            std::string::npos) << a.Table();
}

}  // namespace
}  // namespace wingbeat
