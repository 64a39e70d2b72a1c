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
