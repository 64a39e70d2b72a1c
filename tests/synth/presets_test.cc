#include "synth/presets.h"

#include <cmath>

#include <gtest/gtest.h>

namespace wingbeat::synth {
namespace {

class PresetTest : public ::testing::TestWithParam<std::string> {};

TEST_P(PresetTest, WingbeatStartsAtMaximumPhiAndIsPeriodic) {
  const Preset p = MakePreset(GetParam());
  const KinematicsModel& k = p.kinematics;
  for (Side side : {Side::kRight, Side::kLeft}) {
    const double u = PhaseOfMaxPhi(k, side);
    EXPECT_LT(std::min(u, 1.0 - u), 1e-6) << SideName(side);
    // Dense check: no sample beats φ(0).
    const PeriodicCurve& phi = k.Wing(side).phi_deg;
    for (int i = 1; i < 2000; ++i) EXPECT_LE(phi(i / 2000.0), phi(0.0) + 1e-9);
  }
  const double period = 1.0 / k.frequency_hz;
  for (double t : {0.0, 0.37e-3, 1.9e-3}) {
    const InsectState a = k.Evaluate(t, p.morphology), b = k.Evaluate(t + 3 * period, p.morphology);
    for (int w = 0; w < 2; ++w) {
      EXPECT_NEAR(a.wings[w].phi, b.wings[w].phi, 1e-9);
      EXPECT_NEAR(a.wings[w].theta, b.wings[w].theta, 1e-9);
      EXPECT_NEAR(a.wings[w].psi, b.wings[w].psi, 1e-9);
      EXPECT_NEAR(a.wings[w].d_max_mm, b.wings[w].d_max_mm, 1e-12);
    }
  }
}

// §4 on the full motion (body included): the tip relative to its base in the insect frame at
// the minima and maxima of X, found by a scan and golden section of Evaluate() over six
// wingbeats, regressed; RegressionStrokePlaneDeg must give the same β.
TEST_P(PresetTest, RegressionIsTheRuleOfTheExtremesOfX) {
  const Preset p = MakePreset(GetParam());
  const KinematicsModel& k = p.kinematics;
  const double r = p.morphology.wing.WingLength(), period = 1.0 / k.frequency_hz;
  auto tip = [&](double t, Side side) {
    const InsectState s = k.Evaluate(t, p.morphology);
    const WingState& w = s.Wing(side);
    const Eigen::Vector3d x = s.world_from_insect.transpose() * (w.Tip(r) - w.base_W);
    return Eigen::Vector2d(x.x(), x.z());
  };
  double sxx = 0, sxz = 0, sx = 0, sz = 0;
  int count = 0;
  for (Side side : {Side::kRight, Side::kLeft})
    for (int beat = 0; beat < 6; ++beat)
      for (double sign : {1.0, -1.0}) {
        auto f = [&](double t) { return sign * tip(t, side).x(); };
        double best = beat * period;
        for (int i = 0; i < 400; ++i) {
          const double t = (beat + i / 400.0) * period;
          if (f(t) < f(best)) best = t;
        }
        double a = best - period / 400, b = best + period / 400;
        for (int it = 0; it < 60; ++it) {
          const double c = b - 0.618034 * (b - a), d = a + 0.618034 * (b - a);
          if (f(c) < f(d)) b = d; else a = c;
        }
        const Eigen::Vector2d q = tip(0.5 * (a + b), side);
        sx += q.x(), sz += q.y(), sxx += q.x() * q.x(), sxz += q.x() * q.y(), ++count;
      }
  const double b = (sxz - sx * sz / count) / (sxx - sx * sx / count);
  EXPECT_NEAR(RegressionStrokePlaneDeg(k, p.morphology), RadToDeg(std::atan(-b)), 1e-4);
  // The presets are designed about their nominal plane; the rowing wing swings up at the front,
  // so §4's plane is steeper than the nominal one, by less than 10°.
  EXPECT_NEAR(RegressionStrokePlaneDeg(k, p.morphology), k.stroke_plane_deg, 10.0);
}

// The motion re-expressed in another plane is the same motion: the same tips and chords in W at
// the same times, its φ maximum at phase 0.
TEST_P(PresetTest, InStrokePlaneIsTheSameMotion) {
  const Preset p = MakePreset(GetParam());
  const KinematicsModel m = InStrokePlane(p.kinematics, p.kinematics.stroke_plane_deg + 6.5);
  EXPECT_LT(std::min(PhaseOfMaxPhi(m, Side::kRight), 1 - PhaseOfMaxPhi(m, Side::kRight)), 1e-6);
  const double r = p.morphology.wing.WingLength();
  for (double t : {0.0, 0.41e-3, 1.37e-3, 2.9e-3}) {
    const InsectState a = p.kinematics.Evaluate(t, p.morphology), b = m.Evaluate(t, p.morphology);
    EXPECT_LT((a.world_from_body.translation - b.world_from_body.translation).norm(), 1e-9);
    for (int w = 0; w < 2; ++w) {
      EXPECT_LT((a.wings[w].Tip(r) - b.wings[w].Tip(r)).norm(), 1e-5 * r) << "t " << t;
      EXPECT_LT((a.wings[w].axes_W.e_c - b.wings[w].axes_W.e_c).norm(), 1e-4) << "t " << t;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(All, PresetTest, ::testing::Values("encarsia", "hover"));

TEST(Presets, EncarsiaMatchesTable1) {
  const Preset p = MakePreset("encarsia");
  const double r = p.morphology.wing.WingLength();
  EXPECT_NEAR(r, 0.61, 1e-9);
  EXPECT_NEAR(p.morphology.wing.Area(), 0.14, 0.002);
  EXPECT_NEAR(p.morphology.wing.RadiusOfGyration() / r, 0.64, 0.015);
  EXPECT_NEAR(p.morphology.body.HingeDistance(), 0.21, 1e-9);
  EXPECT_NEAR(p.kinematics.frequency_hz, 361, 1e-9);
  EXPECT_NEAR(StrokeAmplitudeDeg(p.kinematics, Side::kRight), 144.0, 1e-6);
  EXPECT_NEAR(StrokeAmplitudeDeg(p.kinematics, Side::kLeft), 144.0, 1e-6);
  const double j = AdvanceRatio(p.kinematics, r);
  EXPECT_GE(j, 0.05);
  EXPECT_LE(j, 0.1);
  EXPECT_GT(p.kinematics.body.velocity_mm_s.z(), 0);  // ascending
  // The paddle: narrow stalk near the base, broad blade.
  double lo, hi;
  ASSERT_TRUE(p.morphology.wing.ChordAt(0.1 * r, &lo, &hi));
  const double stalk = hi - lo;
  ASSERT_TRUE(p.morphology.wing.ChordAt(0.62 * r, &lo, &hi));
  EXPECT_GT(hi - lo, 6 * stalk);
}

TEST(Presets, HoverIsNormalHovering) {
  const Preset p = MakePreset("hover");
  const KinematicsModel& k = p.kinematics;
  EXPECT_EQ(k.stroke_plane_deg, 0.0);
  const double amp = StrokeAmplitudeDeg(k, Side::kRight);
  EXPECT_GE(amp, 120);
  EXPECT_LE(amp, 140);
  EXPECT_LT(AdvanceRatio(k, p.morphology.wing.WingLength()), 0.01);
  // Mid-stroke angle of attack 45° in both half-strokes (§5), small deviation.
  const double u_min = PhaseOfMinPhi(k, Side::kRight);
  const double back_mid = 0.5 * u_min, forth_mid = 0.5 * (u_min + 1.0);
  EXPECT_NEAR(180.0 - k.right.psi_deg(back_mid), 45.0, 3.0);
  EXPECT_NEAR(k.right.psi_deg(forth_mid), 45.0, 3.0);
  for (int i = 0; i < 100; ++i) EXPECT_LT(std::abs(k.right.theta_deg(i / 100.0)), 8.0);
}

// Minimum wing-tip distance over a wingbeat (phase, distance).
std::pair<double, double> MinTipDistance(const Preset& p) {
  const double r = p.morphology.wing.WingLength();
  double best = 1e9, bu = 0;
  for (int i = 0; i < 2000; ++i) {
    const double u = i / 2000.0;
    const InsectState s = p.kinematics.Evaluate(u / p.kinematics.frequency_hz, p.morphology);
    const double d = (s.wings[0].Tip(r) - s.wings[1].Tip(r)).norm();
    if (d < best) {
      best = d;
      bu = u;
    }
  }
  return {bu, best};
}

TEST(Presets, EncarsiaClapsDorsallyAtTheEndOfTheBackSweep) {
  const Preset p = MakePreset("encarsia");
  const KinematicsModel& k = p.kinematics;
  const double r = p.morphology.wing.WingLength();
  const auto [u_clap, dist] = MinTipDistance(p);
  EXPECT_LT(dist, 0.1 * r);
  const double u_min = PhaseOfMinPhi(k, Side::kRight);  // end of the back sweep
  EXPECT_GT(u_clap, 0.35);
  EXPECT_LT(std::abs(u_clap - u_min), 0.05);
  const InsectState s = k.Evaluate(u_clap / k.frequency_hz, p.morphology);
  // Surfaces nearly parallel, dorsal sides facing each other, and both wings above the body.
  const Eigen::Vector3d nr = s.wings[0].axes_W.e_w, nl = s.wings[1].axes_W.e_w;
  EXPECT_LT(nr.dot(nl), -std::cos(DegToRad(30)));
  const Eigen::Vector3d z_b = s.world_from_body.RotationMatrix().col(2);
  for (const WingState& w : s.wings) EXPECT_GT(w.axes_W.e_r.dot(z_b), 0.5);
  // The tips rise "to the level of the head" after the clap.
  const InsectState later = k.Evaluate((u_clap + 0.08) / k.frequency_hz, p.morphology);
  const Eigen::Vector3d up = k.Up();
  EXPECT_GT(later.wings[0].Tip(r).dot(up), s.wings[0].Tip(r).dot(up));
}

TEST(Presets, EncarsiaWingsNeverInterpenetrateBadly) {
  const Preset p = MakePreset("encarsia");
  const KinematicsModel& k = p.kinematics;
  const double r = p.morphology.wing.WingLength();
  double min_lateral = 1e9, min_body = 1e9;
  for (int i = 0; i < 500; ++i) {
    const InsectState s = k.Evaluate(i / 500.0 / k.frequency_hz, p.morphology);
    const Eigen::Matrix3d rwb = s.world_from_body.RotationMatrix();
    const Eigen::Vector3d mid = s.world_from_body.translation;
    const Eigen::Vector3d y = s.world_from_insect.col(1);
    for (double xi = 0.05 * r; xi <= r; xi += 0.02 * r) {
      double lo, hi;
      if (!p.morphology.wing.ChordAt(xi, &lo, &hi)) continue;
      for (int e = 0; e <= 4; ++e) {
        const Eigen::Vector3d pt = s.wings[0].SurfacePoint(xi, lo + (hi - lo) * e / 4, r);
        min_lateral = std::min(min_lateral, (pt - mid).dot(y));  // right wing: Y > 0 side
        if (xi < 0.15 * r) continue;  // the stalk starts on the thorax
        for (const Ellipsoid& el : p.morphology.body.ellipsoids) {
          const Eigen::Vector3d q = rwb.transpose() * (pt - s.world_from_body * el.center_b);
          min_body = std::min(min_body, q.cwiseQuotient(el.semi_axes).norm());
        }
      }
    }
  }
  EXPECT_GT(min_lateral, -0.06 * r);  // past the midline by at most 0.06 R (wings pressed together)
  EXPECT_GT(min_body, 1.0);           // never inside the body
}

TEST(Presets, EncarsiaRowsWithTheSurfaceNearlyHorizontal) {
  const Preset p = MakePreset("encarsia");
  const KinematicsModel& k = p.kinematics;
  const double r = p.morphology.wing.WingLength(), r2 = p.morphology.wing.RadiusOfGyration();
  for (double u : {0.1, 0.14, 0.18, 0.22}) {
    const double t = u / k.frequency_hz, dt = 1e-8;
    const InsectState a = k.Evaluate(t, p.morphology), b = k.Evaluate(t + dt, p.morphology);
    const WingState& w = a.wings[0];
    const Eigen::Vector3d v = ((b.wings[0].SurfacePoint(r2, 0, r) - b.wings[0].base_W) -
                               (w.SurfacePoint(r2, 0, r) - w.base_W)) / dt;
    EXPECT_GT(std::abs(w.axes_W.e_w.dot(k.Up())), 0.8) << u;  // surface ~ horizontal
    EXPECT_LT(v.normalized().dot(k.Up()), -0.45) << u;             // moving down (and back)
    EXPECT_GT(RadToDeg(std::asin(std::abs(v.normalized().dot(w.axes_W.e_w)))), 35) << u;  // AoA
    EXPECT_GT(RadToDeg(w.psi), 120) << u;  // ψ > 90°: back-sweep orientation (AoA = 180° − ψ)
  }
  // Bending: large while rowing and in clap-fling, small in the forth sweep.
  EXPECT_GT(k.right.dm_over_r(0.18), 0.1);
  EXPECT_GT(k.right.dm_over_r(0.5), 0.08);
  EXPECT_LT(std::abs(k.right.dm_over_r(0.85)), 0.03);
}

TEST(Presets, HoverHasNoClap) {
  const Preset p = MakePreset("hover");
  EXPECT_GT(MinTipDistance(p).second, 0.5 * p.morphology.wing.WingLength());
}

TEST(Presets, RigIsThreeOrthogonalMacroCameras) {
  RigOptions o;
  o.look_at_W = {0.5, 0.4, 0.3};
  const CameraRig rig = PresetRig(o);
  ASSERT_EQ(rig.cameras.size(), 3u);
  Eigen::Vector3d axes[3];
  for (int i = 0; i < 3; ++i) {
    const Camera& c = rig.cameras[i];
    EXPECT_EQ(c.width, 896);
    EXPECT_EQ(c.height, 488);
    const double d = (c.CenterInWorld() - o.look_at_W).norm();
    EXPECT_GE(d, 150);
    EXPECT_LE(d, 250);
    const double um_per_px = 1000.0 / c.PixelsPerMmAt(o.look_at_W);
    EXPECT_NEAR(um_per_px, 8.0, 0.2);
    // The view centre projects near the principal point, which is off-centre.
    const Eigen::Vector2d px = c.Project(o.look_at_W);
    EXPECT_LT((px - Eigen::Vector2d(c.intrinsics[kCx], c.intrinsics[kCy])).norm(), 0.5);
    EXPECT_GT(std::abs(c.intrinsics[kCx] - 0.5 * (c.width - 1)), 3);
    // Distortion at the corner ≤ 1 px.
    Camera pin = c;
    for (int k = kK1; k < kNumIntrinsics; ++k) pin.intrinsics[k] = 0;
    const Eigen::Vector2d corner = pin.Undistort(Eigen::Vector2d(0, 0));
    const Eigen::Vector2d undist = pin.intrinsics[kFx] * corner + Eigen::Vector2d(c.intrinsics[kCx], c.intrinsics[kCy]);
    const Eigen::Vector2d dist = DistortAndMap(c.intrinsics.data(), corner.x(), corner.y());
    EXPECT_LT((dist - undist).norm(), 1.0);
    EXPECT_GT((dist - undist).norm(), 0.05);  // but present
    axes[i] = c.cam_from_world.rotation.conjugate() * Eigen::Vector3d::UnitZ();
  }
  for (int i = 0; i < 3; ++i)
    for (int j = i + 1; j < 3; ++j) EXPECT_LT(std::abs(axes[i].dot(axes[j])), 0.2);
  EXPECT_LT(axes[2].dot(Eigen::Vector3d::UnitZ()), -0.95);  // cam3 looks down
}

}  // namespace
}  // namespace wingbeat::synth
