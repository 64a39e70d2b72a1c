// The fitted model's geometry agrees with the renderer's (the ground truth) point for point,
// and converts to and from the stored angles exactly.

#include "fitting/insect_model.h"

#include <gtest/gtest.h>

#include "tests/fitting/fitting_fixture.h"

namespace wingbeat {
namespace {

TEST(InsectModel, WingSurfaceMatchesRendererForBothWings) {
  const test::RenderedInsect ins("encarsia");
  const double r = ins.preset.morphology.wing.WingLength();
  for (int frame : {0, 5, 11, 20}) {
    const synth::InsectState s = ins.preset.kinematics.Evaluate(ins.Time(frame), ins.preset.morphology);
    const fitting::ModelParameters p = ins.Truth(frame);
    for (Side side : {Side::kRight, Side::kLeft}) {
      const int w = fitting::WingIndex(side);
      for (const auto& xe : {Eigen::Vector2d(0.1, 0.02), Eigen::Vector2d(0.3, 0.1),
                             Eigen::Vector2d(0.55, -0.02), Eigen::Vector2d(0.61, 0.0)}) {
        const Eigen::Vector3d model = fitting::WingPointInWorld(
            s.Wing(side).base_W, p.wing_rotation[w].data(), &p.wing_bend[w],
            fitting::WingSign(side), xe.x(), xe.y(), r);
        const Eigen::Vector3d truth = s.Wing(side).SurfacePoint(xe.x(), xe.y(), r);
        EXPECT_LT((model - truth).norm(), 1e-9) << SideName(side) << " frame " << frame;
      }
    }
  }
}

// The folded wing (§6b) of the model is the renderer's, and γ goes through the stored frame.
TEST(InsectModel, FoldedWingSurfaceMatchesRendererAndGammaRoundTrips) {
  test::RenderedInsect ins("encarsia");
  ins.preset.morphology.hindwing_boundary = synth::DefaultHindwingBoundary(ins.preset.morphology.wing);
  synth::AddFlingFold(&ins.preset.kinematics, 80);
  const Morphology& m = ins.preset.morphology;
  const double r = m.wing.WingLength();
  const double u_peak = synth::PhaseOfMinPhi(ins.preset.kinematics, Side::kRight) + 0.06;
  const double t = (u_peak - ins.preset.kinematics.start_phase) / ins.preset.kinematics.frequency_hz;
  const synth::InsectState s = ins.preset.kinematics.Evaluate(t, m);
  ASSERT_GT(RadToDeg(s.wings[0].gamma), 60);
  for (Side side : {Side::kRight, Side::kLeft}) {
    const synth::WingState& ws = s.Wing(side);
    Eigen::Matrix3d rot;
    rot.col(0) = ws.axes_W.e_c;
    rot.col(1) = ws.axes_W.e_r;
    rot.col(2) = rot.col(0).cross(rot.col(1));
    const Eigen::Quaterniond q(rot);
    const double wq[4] = {q.x(), q.y(), q.z(), q.w()};
    for (const auto& xe : {Eigen::Vector2d(0.1, 0.02), Eigen::Vector2d(0.3, 0.2),
                           Eigen::Vector2d(0.5, 0.25), Eigen::Vector2d(0.45, 0.05)}) {
      const Eigen::Vector3d model = fitting::FoldedWingPointInWorld(
          ws.base_W, wq, &ws.d_max_mm, m.Fold(ws.gamma), fitting::WingSign(side), xe.x(), xe.y(),
          r);
      EXPECT_LT((model - ws.SurfacePoint(xe.x(), xe.y(), r)).norm(), 1e-9) << SideName(side);
    }
  }
  FrameKinematics f;
  f.world_from_body = s.world_from_body;
  for (int w = 0; w < 2; ++w) f.wings[w].gamma = s.wings[w].gamma;
  const fitting::ModelParameters p = fitting::ModelParameters::FromFrame(f, 0.3, ins.Up());
  EXPECT_EQ(p.wing_fold[1], s.wings[1].gamma);
  FrameKinematics back;
  p.ToFrame(0.3, ins.Up(), &back);
  EXPECT_EQ(back.wings[1].gamma, s.wings[1].gamma);
}

TEST(InsectModel, ParametersRoundTripThroughStoredAngles) {
  const test::RenderedInsect ins("encarsia");
  for (int frame : {0, 7, 13}) {
    const fitting::ModelParameters p = ins.Truth(frame);
    FrameKinematics f;
    p.ToFrame(0.3, ins.Up(), &f);
    const fitting::ModelParameters q = fitting::ModelParameters::FromFrame(f, 0.3, ins.Up());
    for (int w = 0; w < 2; ++w) {
      const Eigen::Matrix3d a = p.WorldFromWing(w), b = q.WorldFromWing(w);
      EXPECT_LT((a - b).norm(), 1e-9);
      EXPECT_NEAR(p.wing_bend[w], q.wing_bend[w], 1e-12);
    }
    EXPECT_TRUE(p.WorldFromBody().rotation.isApprox(q.WorldFromBody().rotation, 1e-12));
  }
}

}  // namespace
}  // namespace wingbeat
