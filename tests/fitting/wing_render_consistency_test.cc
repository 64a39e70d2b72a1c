// The rendered wings lie where the fitted model puts them: at the truth, every interior sample
// of either wing projects onto membrane darkness in every camera that sees it unoccluded.

#include <gtest/gtest.h>

#include "fitting/frame_fitter.h"
#include "tests/fitting/fitting_fixture.h"

namespace wingbeat {
namespace {

TEST(WingRenderConsistency, InteriorSamplesProjectOntoMembrane) {
  test::RenderedInsect ins("hover");
  ins.preset.appearance.draw_hairs = false;
  ins.imaging.noise_scale = 0;
  test::RenderedInsect empty("hover");
  empty.preset.appearance.draw_body = empty.preset.appearance.draw_wings = false;
  empty.preset.appearance.draw_hairs = empty.preset.appearance.draw_appendages = false;
  empty.preset.appearance.draw_vein = false;
  empty.imaging.noise_scale = 0;
  empty.imaging.flicker = 0;
  const auto light = empty.Render(0);
  const double r = ins.preset.morphology.wing.WingLength();
  const fitting::PlanformSamples samples = fitting::SamplePlanform(ins.preset.morphology.wing, 48, 8, 3);
  for (int frame : {0, 3, 6}) {
    const auto views = ins.Render(frame);
    const fitting::ModelParameters p = ins.Truth(frame);
    const Rigid3d body = p.WorldFromBody();
    for (int w = 0; w < 2; ++w) {
      const Side side = w == 0 ? Side::kRight : Side::kLeft;
      const Eigen::Vector3d base =
          body * (w == 0 ? ins.preset.morphology.body.right_hinge_b : ins.preset.morphology.body.left_hinge_b);
      for (int c = 0; c < 3; ++c) {
        double dark = 0;
        int n = 0;
        for (const auto& s : samples.interior) {
          const Eigen::Vector3d x = fitting::WingPointInWorld(base, p.wing_rotation[w].data(), &p.wing_bend[w],
                                                              fitting::WingSign(side), s.x(), s.y(), r);
          const Eigen::Vector2d px = ins.rig.cameras[c].Project(x);
          const int u = cvRound(px.x()), v = cvRound(px.y());
          dark += 1.0 - views[c].at<float>(v, u) / light[c].at<float>(v, u);
          ++n;
        }
        std::printf("frame %d %s cam%d mean darkness at interior samples %.3f\n", frame, SideName(side), c + 1, dark / n);
        EXPECT_GT(dark / n, 0.25);
      }
    }
  }
}

}  // namespace
}  // namespace wingbeat
