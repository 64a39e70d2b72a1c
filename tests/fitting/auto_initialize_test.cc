// The automatic first-frame search against the renderer's truth: the body core's centroid and
// axis on a drawn blob with a leg; body pose and both wings found from nothing at several
// phases of the wingbeat (a result it trusts is never far wrong); a blind camera is named.

#include "fitting/auto_initialize.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "tests/fitting/fitting_fixture.h"

namespace wingbeat {
namespace {

double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return RadToDeg(std::acos(std::clamp(0.5 * ((a.transpose() * b).trace() - 1), -1.0, 1.0)));
}

// An ellipse (semi-axes 30 × 12 px at 30°) with a 2 px leg 40 px long: the opening drops the
// leg, and the moments give the ellipse's centre, axis and elongation 1 − (12/30)².
TEST(AutoInitialize, BodyBlobIgnoresALegAndFindsTheAxis) {
  fitting::Silhouette s;
  s.roi = cv::Rect(100, 50, 200, 160);
  s.body_mask = cv::Mat::zeros(s.roi.size(), CV_8U);
  const cv::Point2f center(90.f, 80.f);
  cv::ellipse(s.body_mask, cv::RotatedRect(center, cv::Size2f(60, 24), 30), cv::Scalar(255), -1);
  cv::line(s.body_mask, cv::Point(90, 80), cv::Point(90, 135), cv::Scalar(255), 2);
  const fitting::BodyBlob b = fitting::DetectBodyBlob(s, 9, 12);
  EXPECT_NEAR(b.centroid.x(), 190, 0.5);
  EXPECT_NEAR(b.centroid.y(), 130, 0.5);
  const double angle = RadToDeg(std::atan2(b.axis.y(), b.axis.x()));
  EXPECT_LT(std::min(std::abs(angle - 30), std::abs(std::abs(angle - 30) - 180)), 1.5) << angle;
  EXPECT_NEAR(b.elongation, 1 - std::pow(12.0 / 30, 2), 0.03);
  // Without the opening the leg pulls the centroid down by about 0.5 px per 1 % of area.
  const fitting::BodyBlob raw = fitting::DetectBodyBlob(s, 0, 12);
  EXPECT_GT(raw.centroid.y(), b.centroid.y() + 0.5);
}

struct Scene {
  test::RenderedInsect ins{"encarsia", 416, 320};
  fitting::SilhouetteOptions so;
  std::vector<fitting::BackgroundModel> backgrounds;
  Scene() : backgrounds(ins.Backgrounds(so)) {}
  std::vector<fitting::Silhouette> WholeDarkRegion(int frame, int margin) const {
    const auto views = ins.Render(frame);
    std::vector<fitting::Silhouette> sil;
    for (int c = 0; c < 3; ++c)
      sil.push_back(fitting::MakeSilhouette(
          views[c], backgrounds[c], so, fitting::DarkRegion(views[c], backgrounds[c], so, margin)));
    return sil;
  }
};

// Frames through one wingbeat (≈ 27 frames at 10 000 fps). Each trusted result (mean overlap
// ≥ confident_overlap) must be right: body within 10 µm, its long axis within 1.5°, each wing
// within 10° of the truth (the batch's first frame then refines it). Measured: frames 0, 11
// and 22 trusted (overlap 0.72–0.78); 5 (0.53) and 16 (0.65, wings 16–20° off) not, and the
// batch moves on to the next frame there.
TEST(AutoInitialize, FindsBodyAndWingsFromNothingThroughAWingbeat) {
  static Scene scene;
  const auto& ins = scene.ins;
  const fitting::FrameFitter fitter(ins.rig, ins.preset.morphology, fitting::FrameFitterOptions());
  const fitting::AutoInitOptions options;
  int trusted = 0;
  const std::vector<int> frames = {0, 5, 11, 16, 22};
  for (int frame : frames) {
    const fitting::AutoInitResult r =
        fitting::AutoInitialize(fitter, scene.WholeDarkRegion(frame, 25), ins.Up(), options);
    double overlap = 0;
    for (double o : r.fit.overlap) overlap += o / 3;
    if (!r.fit.flag.empty() || overlap < options.confident_overlap) continue;
    ++trusted;
    const fitting::ModelParameters truth = ins.Truth(frame);
    const Rigid3d got = r.fit.parameters.WorldFromBody(), want = truth.WorldFromBody();
    EXPECT_LT((got.translation - want.translation).norm(), 0.010) << "frame " << frame;
    // The whole rotation is mostly the roll, which a frame shows to σ ≈ 1.7–2.2° (fits.json
    // body.sd): measured 0.9°, 1.2°, 3.6° on frames 0, 11, 22 (2.2°, 1.2°, 2.4° with the outline
    // alone, FrameFitterOptions::roll_from_wings_deg 0).
    EXPECT_LT(AngleDeg(got.RotationMatrix(), want.RotationMatrix()), 4.5) << "frame " << frame;
    EXPECT_LT(RadToDeg(std::acos(std::min(1.0, got.RotationMatrix().col(0).dot(want.RotationMatrix().col(0))))), 1.5)
        << "frame " << frame;
    for (int w = 0; w < 2; ++w)
      EXPECT_LT(AngleDeg(r.fit.parameters.WorldFromWing(w), truth.WorldFromWing(w)), 10.0)
          << "frame " << frame << " wing " << w;
    EXPECT_EQ(r.body_hypotheses, 1) << "head and abdomen tell apart from the body alone";
  }
  EXPECT_GE(trusted, 3);
}

// The wing search alone (what the batch's re-detection runs), with the body at the truth: some
// candidate of each wing lies within 25° of the truth, inside the full fit's basin (measured
// 16–18°: the coarse score leaves the wing unbent and stops at 2.5° steps), and the
// candidates are at least min_separation_deg apart.
TEST(AutoInitialize, WingSearchOffersTheTrueOrientation) {
  static Scene scene;
  const auto& ins = scene.ins;
  const fitting::FrameFitter fitter(ins.rig, ins.preset.morphology, fitting::FrameFitterOptions());
  const fitting::AutoInitOptions options;
  for (int frame : {3, 20}) {
    const fitting::ModelParameters truth = ins.Truth(frame);
    long evaluations = 0;
    const auto found = fitting::SearchWingOrientations(fitter, scene.WholeDarkRegion(frame, 25),
                                                       truth, ins.Up(), options, &evaluations);
    EXPECT_GT(evaluations, 2 * 2016);
    for (int w = 0; w < 2; ++w) {
      ASSERT_FALSE(found[w].empty());
      EXPECT_LE(static_cast<int>(found[w].size()), options.candidates_per_wing);
      double nearest = 180;
      for (const auto& r : found[w]) nearest = std::min(nearest, AngleDeg(r, truth.WorldFromWing(w)));
      EXPECT_LT(nearest, 25.0) << "frame " << frame << " wing " << w;
      for (size_t a = 0; a < found[w].size(); ++a)
        for (size_t b = a + 1; b < found[w].size(); ++b)
          EXPECT_GE(AngleDeg(found[w][a], found[w][b]), options.min_separation_deg - 1e-9);
    }
  }
}

TEST(AutoInitialize, NamesACameraThatSeesNothing) {
  static Scene scene;
  const auto& ins = scene.ins;
  const fitting::FrameFitter fitter(ins.rig, ins.preset.morphology, fitting::FrameFitterOptions());
  std::vector<fitting::Silhouette> sil = scene.WholeDarkRegion(3, 25);
  const auto views = ins.Render(3);
  sil[2] = fitting::MakeSilhouette(views[2], scene.backgrounds[2], scene.so, cv::Rect(0, 0, 30, 30));
  try {
    fitting::AutoInitialize(fitter, sil, ins.Up());
    FAIL() << "a blind camera was not reported";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(ins.rig.cameras[2].name), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace wingbeat
