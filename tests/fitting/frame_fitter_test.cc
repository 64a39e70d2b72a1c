// Per-frame fitting on rendered frames: the body pose is recovered from a perturbed start;
// a camera that sees nothing and wrongly sized frames are reported, not fitted.

#include "fitting/frame_fitter.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "tests/fitting/fitting_fixture.h"

namespace wingbeat {
namespace {

struct Scene {
  test::RenderedInsect ins{"encarsia"};
  fitting::SilhouetteOptions so;
  std::vector<fitting::BackgroundModel> backgrounds;
  Scene() : backgrounds(ins.Backgrounds(so)) {}
};

TEST(FrameFitter, RecoversBodyPoseFromPerturbedStart) {
  static Scene scene;
  const auto& ins = scene.ins;
  fitting::FrameFitter fitter(ins.rig, ins.preset.morphology, fitting::FrameFitterOptions());
  for (int frame : {2, 30, 60}) {
    const fitting::ModelParameters truth = ins.Truth(frame);
    FrameKinematics f;
    truth.ToFrame(ins.Beta(), ins.Up(), &f);
    f.world_from_body.translation += Eigen::Vector3d(0.02, -0.015, 0.01);  // 27 µm off
    f.world_from_body.rotation =
        Eigen::AngleAxisd(DegToRad(4.0), Eigen::Vector3d(0.3, 1, -0.2).normalized()) *
        f.world_from_body.rotation;
    const fitting::ModelParameters start = fitting::ModelParameters::FromFrame(f, ins.Beta(), ins.Up());
    const auto views = ins.Render(frame);
    std::vector<fitting::Silhouette> sil;
    for (int c = 0; c < 3; ++c)
      sil.push_back(fitting::MakeSilhouette(views[c], scene.backgrounds[c], scene.so, fitter.RoiFor(truth, c)));
    const fitting::FrameFitResult r = fitter.Fit(sil, start, nullptr);
    const Rigid3d got = r.parameters.WorldFromBody(), want = truth.WorldFromBody();
    EXPECT_LT((got.translation - want.translation).norm(), 0.005) << "frame " << frame;  // 5 µm
    // The long axis (and so the body angle and heading) from the ellipsoid outlines. Roll about
    // the long axis is not observable from bodies of revolution: the hinge line (the wings)
    // fixes it, which this body-only check does not test.
    const Eigen::Vector3d axis_got = got.RotationMatrix().col(0), axis_want = want.RotationMatrix().col(0);
    EXPECT_LT(RadToDeg(std::acos(std::min(1.0, axis_got.dot(axis_want)))), 1.0) << "frame " << frame;
    EXPECT_EQ(r.overlap.size(), 3u);
  }
}

// The per-wing costs the batch's per-wing choice compares: every wing term belongs to one wing,
// so they add up to the total; a wing turned away from its silhouette raises its own cost far
// more than the other's.
TEST(FrameFitter, SplitsTheWingCostPerWing) {
  static Scene scene;
  const auto& ins = scene.ins;
  fitting::FrameFitterOptions o;
  o.max_iterations = 1;  // (nearly) the costs of these exact poses
  o.outer_passes = 1;
  fitting::FrameFitter fitter(ins.rig, ins.preset.morphology, o);
  const int frame = 30;
  const fitting::ModelParameters truth = ins.Truth(frame);
  const auto views = ins.Render(frame);
  std::vector<fitting::Silhouette> sil;
  for (int c = 0; c < 3; ++c)
    sil.push_back(fitting::MakeSilhouette(views[c], scene.backgrounds[c], scene.so, fitter.RoiFor(truth, c)));
  const fitting::FrameFitResult at_truth = fitter.Fit(sil, truth, &truth);
  ASSERT_TRUE(std::isfinite(at_truth.wing_cost[0]) && std::isfinite(at_truth.wing_cost[1]));
  EXPECT_GT(at_truth.wing_cost[0], 0);
  EXPECT_GT(at_truth.wing_cost[1], 0);
  EXPECT_NEAR(at_truth.wing_cost[0] + at_truth.wing_cost[1], at_truth.cost, 1e-9 * at_truth.cost);
  fitting::ModelParameters turned = truth;  // the right wing turned 40° about the vertical
  const Eigen::Quaterniond q0(turned.wing_rotation[0][3], turned.wing_rotation[0][0],
                              turned.wing_rotation[0][1], turned.wing_rotation[0][2]);
  const Eigen::Quaterniond q = Eigen::AngleAxisd(DegToRad(40), ins.Up()) * q0;
  turned.wing_rotation[0] = {q.x(), q.y(), q.z(), q.w()};
  const fitting::FrameFitResult off = fitter.Fit(sil, turned, &truth);
  EXPECT_GT(off.wing_cost[0], 3 * at_truth.wing_cost[0]);
  EXPECT_LT(std::abs(off.wing_cost[1] - at_truth.wing_cost[1]), 0.5 * at_truth.wing_cost[1]);
}

TEST(FrameFitter, FlagsABlindCameraAndRejectsWrongSizes) {
  static Scene scene;
  const auto& ins = scene.ins;
  fitting::FrameFitter fitter(ins.rig, ins.preset.morphology, fitting::FrameFitterOptions());
  const fitting::ModelParameters truth = ins.Truth(10);
  const auto views = ins.Render(10);
  std::vector<fitting::Silhouette> sil;
  for (int c = 0; c < 3; ++c)
    sil.push_back(fitting::MakeSilhouette(views[c], scene.backgrounds[c], scene.so, fitter.RoiFor(truth, c)));
  // Camera 2 looks at an empty region of its frame.
  sil[1] = fitting::MakeSilhouette(views[1], scene.backgrounds[1], scene.so, cv::Rect(0, 0, 40, 40));
  const fitting::FrameFitResult r = fitter.Fit(sil, truth, &truth);
  EXPECT_EQ(r.flag, "camera_sees_nothing:" + ins.rig.cameras[1].name);
  // A frame of another size than calibrated.
  fitting::SilhouetteOptions so;
  const cv::Mat small(100, 120, CV_32F, cv::Scalar(0.8));
  const fitting::BackgroundModel bg =
      fitting::BackgroundModel::Estimate(std::vector<cv::Mat>(3, small), so);
  sil[0] = fitting::MakeSilhouette(small, bg, so);
  EXPECT_THROW(fitter.Fit(sil, truth, &truth), Error);
}

// A 40 µs exposure smears the fast wing's edges by up to ≈ 7 px here. At the truth, the offsets
// that allow for the smear (OutlineSmearOffset, from the neighbouring frames' motion) bring the
// edge-corrected SDF at the exposed outline points whose edges moved > 2 px closer to zero.
TEST(FrameFitter, SmearOffsetsExplainTheExposuresShiftOfMovingEdges) {
  test::RenderedInsect ins("encarsia");
  ins.imaging.shutter_s = 40e-6;
  fitting::SilhouetteOptions so;
  so.edge_correction = true;
  const auto backgrounds = ins.Backgrounds(so);
  fitting::FrameFitter fitter(ins.rig, ins.preset.morphology, fitting::FrameFitterOptions());
  fitting::OutlineSmear smear;
  smear.silhouette = so;
  const double exposure_frames = ins.imaging.shutter_s * ins.fps;
  double plain = 0, offset = 0, largest = 0;
  int n = 0;
  for (int frame : {3, 8, 14, 22, 26}) {
    const fitting::ModelParameters p = ins.Truth(frame), a = ins.Truth(frame - 1),
                                   b = ins.Truth(frame + 1);
    const auto images = ins.Render(frame);
    for (int c = 0; c < 3; ++c) {
      const fitting::Silhouette view =
          fitting::MakeSilhouette(images[c], backgrounds[c], so, fitter.RoiFor(p, c));
      const fitting::ProjectedModel pm = fitter.Project(p, c), pa = fitter.Project(a, c),
                                    pb = fitter.Project(b, c);
      for (int w = 0; w < 2; ++w) {
        const auto& poly = pm.wings[w];
        const size_t m = poly.size();
        for (size_t k = 0; k < m; ++k) {
          const cv::Point2f px = poly[k];
          bool hidden = cv::pointPolygonTest(pm.wings[1 - w], px, true) > 0;
          for (const auto& part : pm.body_parts) hidden |= cv::pointPolygonTest(part, px, true) > 0;
          if (hidden) continue;
          const cv::Point2f tangent = poly[(k + 1) % m] - poly[(k + m - 1) % m];
          const cv::Point2f moved = (pb.wings[w][k] - pa.wings[w][k]) * (0.5 * exposure_frames);
          const double along_normal =
              std::abs(moved.x * tangent.y - moved.y * tangent.x) / std::hypot(tangent.x, tangent.y);
          if (along_normal < 2) continue;
          largest = std::max(largest, along_normal);
          cv::Mat v;
          cv::getRectSubPix(view.wing_sdf, cv::Size(1, 1), px - cv::Point2f(view.roi.tl()), v);
          const double sdf = v.at<float>(0, 0);
          const double o = fitting::OutlineSmearOffset(smear, view, px, tangent,
                                                       Eigen::Vector2d(moved.x, moved.y));
          plain += sdf * sdf;
          offset += (sdf + o) * (sdf + o);
          ++n;
        }
      }
    }
  }
  ASSERT_GT(n, 50);
  plain = std::sqrt(plain / n);
  offset = std::sqrt(offset / n);
  std::printf("%d points, smear up to %.1f px: rms %.3f px -> %.3f px with the offsets\n", n,
              largest, plain, offset);
  EXPECT_GT(largest, 5.0);
  EXPECT_LT(offset, 0.95 * plain);
}

}  // namespace
}  // namespace wingbeat
