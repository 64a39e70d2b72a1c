#include "synth/kinematics_model.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "synth/presets.h"

namespace wingbeat::synth {
namespace {

TEST(PeriodicCurve, EvaluatesFourierSeriesAndDerivative) {
  const PeriodicCurve c{1.5, {2.0, 0.0, -0.5}, {0.0, 1.0, 0.25}};
  for (double u : {0.0, 0.13, 0.5, 0.77}) {
    const double w = 2 * kPi;
    const double expect = 1.5 + 2 * std::cos(w * u) + std::sin(2 * w * u) - 0.5 * std::cos(3 * w * u) +
                          0.25 * std::sin(3 * w * u);
    EXPECT_NEAR(c(u), expect, 1e-12);
    EXPECT_NEAR(c(u + 1.0), c(u), 1e-12);  // periodic
    EXPECT_NEAR(c(u - 3.0), c(u), 1e-11);
    const double h = 1e-6;
    EXPECT_NEAR(c.Derivative(u), (c(u + h) - c(u - h)) / (2 * h), 1e-5);
  }
}

TEST(PeriodicCurve, ShiftedIsATimeShift) {
  const PeriodicCurve c{0.3, {1.0, 0.4}, {-0.7, 0.2}};
  const PeriodicCurve s = c.Shifted(0.137);
  for (double u : {0.0, 0.2, 0.61, 0.9}) EXPECT_NEAR(s(u), c(u + 0.137), 1e-12);
}

TEST(PeriodicCurve, KeyPointsAreFollowedWithoutLargeOvershoot) {
  const std::vector<Eigen::Vector2d> kp = {{0, 10}, {0.25, 40}, {0.5, 10}, {0.75, -20}};
  const PeriodicCurve c = PeriodicCurve::FromKeyPoints(kp, 10);
  for (const auto& p : kp) EXPECT_NEAR(c(p.x()), p.y(), 1.5);
  double lo = 1e9, hi = -1e9;
  for (int i = 0; i < 1000; ++i) {
    lo = std::min(lo, c(i / 1000.0));
    hi = std::max(hi, c(i / 1000.0));
  }
  EXPECT_LT(hi, 41.0);
  EXPECT_GT(lo, -21.0);
  EXPECT_THROW(PeriodicCurve::FromKeyPoints({{0, 1}}, 4), Error);
}

TEST(PeriodicCurve, JsonAcceptsFourierKeyPointsAndNumbers) {
  const PeriodicCurve c{1.0, {2.0}, {3.0}};
  const PeriodicCurve back = PeriodicCurve::FromJson(c.ToJson(), "test");
  EXPECT_NEAR(back(0.3), c(0.3), 1e-12);
  EXPECT_NEAR(PeriodicCurve::FromJson(nlohmann::json(4.5), "test")(0.7), 4.5, 1e-12);
  const auto kp = nlohmann::json::parse(R"({"keypoints": [[0, 0], [0.5, 10]], "harmonics": 3})");
  EXPECT_NEAR(PeriodicCurve::FromJson(kp, "test")(0.5), 10.0, 1.0);
  EXPECT_THROW(PeriodicCurve::FromJson(nlohmann::json::parse(R"({"nope": 1})"), "test"), Error);
}

TEST(KinematicsModel, JsonRoundTripReproducesTheMotion) {
  const Preset p = MakePreset("encarsia");
  const KinematicsModel back = KinematicsModel::FromJson(p.kinematics.ToJson(), "test");
  for (double t : {0.0, 1.3e-3, 4.7e-3}) {
    const InsectState a = p.kinematics.Evaluate(t, p.morphology);
    const InsectState b = back.Evaluate(t, p.morphology);
    EXPECT_LT((a.world_from_body.translation - b.world_from_body.translation).norm(), 1e-12);
    for (int w = 0; w < 2; ++w) {
      EXPECT_NEAR(a.wings[w].phi, b.wings[w].phi, 1e-12);
      EXPECT_NEAR(a.wings[w].psi, b.wings[w].psi, 1e-12);
      EXPECT_LT((a.wings[w].axes_W.e_c - b.wings[w].axes_W.e_c).norm(), 1e-12);
    }
  }
  nlohmann::json bad = p.kinematics.ToJson();
  bad["wingbeat_frequency_hz"] = -3;
  EXPECT_THROW(KinematicsModel::FromJson(bad, "bad"), Error);
}

// The fling fold (§6b, after Cheng & Sun): flat outside the clap and fling, the peak at the
// fling's start just after the clap (the minimum of φ), back to 0 early in the forth sweep;
// off by default, and only a morphology with a boundary folds.
TEST(KinematicsModel, FlingFoldPeaksAtTheFlingsStartAndIsOptIn) {
  Preset p = MakePreset("encarsia");
  const InsectState before = p.kinematics.Evaluate(1e-3, p.morphology);
  EXPECT_EQ(before.wings[0].gamma, 0.0);
  EXPECT_FALSE(p.kinematics.ToJson()["right"].contains("gamma_deg"));  // the preset is unchanged
  KinematicsModel k = p.kinematics;
  AddFlingFold(&k, 80);
  EXPECT_THROW(AddFlingFold(&k, 120), Error);
  for (Side side : {Side::kRight, Side::kLeft}) {
    const double u_c = PhaseOfMinPhi(k, side);
    const PeriodicCurve& g = k.Wing(side).gamma_deg;
    double peak = -1, u_peak = 0, low = 0, high_outside = 0;
    for (int i = 0; i < 1000; ++i) {
      const double u = i / 1000.0;
      const double v = g(u);
      double d = std::fmod(u - u_c + 1.5, 1.0) - 0.5;  // phase from the clap, in [−0.5, 0.5)
      if (v > peak) {
        peak = v;
        u_peak = d;
      }
      low = std::min(low, v);
      if (d < -0.08 || d > 0.3) high_outside = std::max(high_outside, std::abs(v));
    }
    EXPECT_NEAR(peak, 80, 4) << SideName(side);
    EXPECT_NEAR(u_peak, 0.06, 0.02) << SideName(side);
    EXPECT_GT(low, -2.0) << SideName(side);         // little ringing below 0
    EXPECT_LT(high_outside, 2.0) << SideName(side);  // flat over the rest of the wingbeat
  }
  // Without a boundary nothing folds; with one the hindwing rises at the peak.
  const double t_peak = (PhaseOfMinPhi(k, Side::kRight) + 0.06 - k.start_phase) / k.frequency_hz;
  InsectState s = k.Evaluate(t_peak, p.morphology);
  EXPECT_NEAR(RadToDeg(s.wings[0].gamma), 80, 4);
  EXPECT_FALSE(s.wings[0].fold.has_boundary);
  p.morphology.hindwing_boundary = DefaultHindwingBoundary(p.morphology.wing);
  s = k.Evaluate(t_peak, p.morphology);
  ASSERT_TRUE(s.wings[1].fold.has_boundary);
  const double r = p.morphology.wing.WingLength();
  double lo = 0, hi = 0;
  ASSERT_TRUE(p.morphology.wing.ChordAt(0.6 * r, &lo, &hi));
  for (const WingState& w : s.wings) {
    const Eigen::Vector3d flat = w.base_W + 0.6 * r * w.axes_W.e_r + hi * w.axes_W.e_c;
    const Eigen::Vector3d hind = w.SurfacePoint(0.6 * r, hi, r);
    const double s_dist =
        HindwingDistance<double>(w.fold.a, w.fold.b, 0.6 * r, hi);  // the trailing edge's
    EXPECT_NEAR((hind - w.base_W - 0.6 * r * w.axes_W.e_r -
                 BendingDisplacement(0.6 * r, r, w.d_max_mm) * w.axes_W.e_w)
                    .dot(w.axes_W.e_w),
                s_dist * std::sin(w.gamma), 1e-9);
    EXPECT_GT((hind - flat).norm(), 0.5 * s_dist);
  }
  // The fold goes through the model's JSON.
  const KinematicsModel back = KinematicsModel::FromJson(k.ToJson(), "k");
  EXPECT_NEAR(back.right.gamma_deg(0.3), k.right.gamma_deg(0.3), 1e-12);
}

TEST(KinematicsModel, StateFollowsTheConventions) {
  const Preset p = MakePreset("encarsia");
  const KinematicsModel& k = p.kinematics;
  const double t = 2.1e-3;
  const InsectState s = k.Evaluate(t, p.morphology);
  const Eigen::Vector3d up = k.Up();
  // Body angles round-trip through §2.
  const BodyAngles<double> a = BodyAnglesFromPose<double>(s.world_from_body.RotationMatrix(), up);
  const BodyAngles<double> expect = k.BodyAnglesAt(t);
  EXPECT_NEAR(a.yaw, expect.yaw, 1e-9);
  EXPECT_NEAR(a.body_angle, expect.body_angle, 1e-9);
  EXPECT_NEAR(a.roll, expect.roll, 1e-9);
  // §3: insect frame Z = up, X horizontal along x_b.
  EXPECT_LT((s.world_from_insect.col(2) - up).norm(), 1e-12);
  EXPECT_NEAR(s.world_from_insect.col(0).dot(up), 0, 1e-12);
  EXPECT_GT(s.world_from_insect.col(0).dot(s.world_from_body.RotationMatrix().col(0)), 0.3);
  // Wing bases are the hinge points in W; the angles come back from the axes (§5 inverse).
  const double beta = DegToRad(k.stroke_plane_deg);
  for (const WingState& w : s.wings) {
    const Eigen::Vector3d hinge = w.side == Side::kRight ? p.morphology.body.right_hinge_b
                                                         : p.morphology.body.left_hinge_b;
    EXPECT_LT((w.base_W - s.world_from_body * hinge).norm(), 1e-12);
    const Eigen::Matrix3d ri = s.world_from_insect.transpose();
    const WingAngles<double> back = WingAnglesFromAxesInInsect<double>(
        ri * w.axes_W.e_r, ri * w.axes_W.e_c, beta, w.side);
    EXPECT_NEAR(back.phi, w.phi, 1e-9);
    EXPECT_NEAR(back.theta, w.theta, 1e-9);
    EXPECT_NEAR(UnwrapNear(back.psi, w.psi), w.psi, 1e-9);
    // The tip is the base–tip chord line at R; bending vanishes at the tip (§6).
    const double r = p.morphology.wing.WingLength();
    EXPECT_LT((w.SurfacePoint(r, 0, r) - w.Tip(r)).norm(), 1e-12);
  }
  // The two wings are mirror images in the insect frame (same angles in the preset).
  const Eigen::Matrix3d ri = s.world_from_insect.transpose();
  Eigen::Vector3d er = ri * s.wings[0].axes_W.e_r, el = ri * s.wings[1].axes_W.e_r;
  EXPECT_NEAR(er.y(), -el.y(), 1e-12);
  EXPECT_NEAR(er.x(), el.x(), 1e-12);
}

TEST(KinematicsModel, BodyMovesWithTheGivenVelocity) {
  KinematicsModel k = HoverKinematics();
  k.body.oscillation_mm.setZero();
  k.body.velocity_mm_s = {10, -20, 30};
  k.body.position_mm = {1, 2, 3};
  EXPECT_LT((k.WorldFromBody(0.01).translation - Eigen::Vector3d(1.1, 1.8, 3.3)).norm(), 1e-12);
}

}  // namespace
}  // namespace wingbeat::synth
