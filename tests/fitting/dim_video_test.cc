// Fitting on dim, noisy video against the renderer's truth: the thresholds follow each camera's
// measured background, noise and insect (silhouette.h), the start finds a grey body (and says
// so clearly when no insect is there), the body roll's hypotheses (auto_initialize.h), and the
// same frames at 8 and 12 bits fit alike.

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/conventions.h"
#include "core/error.h"
#include "core/frame_source.h"
#include "fitting/auto_initialize.h"
#include "tests/fitting/fitting_fixture.h"

namespace wingbeat {
namespace {

double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return RadToDeg(std::acos(std::clamp(0.5 * ((a.transpose() * b).trace() - 1), -1.0, 1.0)));
}

double RollDeg(const fitting::ModelParameters& p, const Eigen::Vector3d& up) {
  return RadToDeg(BodyAnglesFromPose<double>(p.WorldFromBody().RotationMatrix(), up).roll);
}

// Lab-typical dim video: the LED at 0.6 of full scale (153 DN) with strong vignetting, noise
// σ ≈ 5 DN, blur σ 2 px, a grey body (transmittance 0.45: darkness ≈ 0.55, below the fixed
// body threshold 0.7) and pale membranes (darkness 0.25).
test::RenderedInsect DimGreyInsect() {
  test::RenderedInsect ins("encarsia", 416, 320);
  ins.imaging.background_level = 0.6;
  ins.imaging.vignetting = 0.3;
  ins.imaging.noise_scale = 2.8;
  ins.imaging.blur_sigma_px = 2.0;
  ins.preset.appearance.body_transmittance = 0.45;
  ins.preset.appearance.membrane_transmittance = 0.75;
  return ins;
}

struct Views {
  std::vector<fitting::BackgroundModel> backgrounds;
  fitting::SilhouetteOptions so;
  std::vector<fitting::Silhouette> Whole(const std::vector<cv::Mat>& frames, int margin) const {
    std::vector<fitting::Silhouette> out;
    for (size_t c = 0; c < frames.size(); ++c)
      out.push_back(fitting::MakeSilhouette(
          frames[c], backgrounds[c], so, fitting::DarkRegion(frames[c], backgrounds[c], so, margin)));
    return out;
  }
};

// The measured levels and thresholds on the dim recording: the noise (σ ≈ 5 DN of 153, 0.033
// per pixel at the centre, more in the vignetted corners), the core (the grey body, 0.55, and
// where the wings lie over it up to 0.75: measured 0.63–0.67) and the membranes; the body
// threshold drops below the fixed 0.7, the wing threshold below the membranes.
TEST(DimVideo, ThresholdsFollowTheMeasuredLevels) {
  const test::RenderedInsect ins = DimGreyInsect();
  fitting::SilhouetteOptions so;
  const auto backgrounds = ins.Backgrounds(so);
  for (const auto& b : backgrounds) {
    const fitting::DarknessLevels& l = b.levels();
    EXPECT_GT(l.noise, 0.02);
    EXPECT_LT(l.noise, 0.06);
    EXPECT_GT(l.body, 0.5);
    EXPECT_LT(l.body, 0.75);
    ASSERT_TRUE(std::isfinite(l.membrane));
    const fitting::DarknessThresholds t = fitting::EffectiveThresholds(so, l);
    EXPECT_TRUE(t.insect_visible);
    EXPECT_LT(t.body, 0.6);
    EXPECT_GT(t.body, t.wing + 0.09);
    EXPECT_LT(t.wing, 0.2);
    EXPECT_GT(t.wing, 4 * t.smoothed_noise);
  }
  // The fixed thresholds (adaptive off) are the options' own.
  so.adaptive_thresholds = false;
  const fitting::DarknessThresholds fixed = fitting::EffectiveThresholds(so, backgrounds[0].levels());
  EXPECT_EQ(fixed.body, so.body_threshold);
  EXPECT_EQ(fixed.wing, so.wing_threshold);
}

// The start on the dim grey-body recording: with the fixed thresholds no camera shows a body
// (the failure the adaptive thresholds fix); with them the search finds the body within 15 µm
// and 3° of its axis, and each wing within 15° of the truth (the batch's first frame then
// refines it).
TEST(DimVideo, StartFindsAGreyBodyOnDimNoisyVideo) {
  const test::RenderedInsect ins = DimGreyInsect();
  const fitting::FrameFitter fitter(ins.rig, ins.preset.morphology, fitting::FrameFitterOptions());
  const int frame = 0;
  const auto frames = ins.Render(frame);
  Views fixed;
  fixed.so.adaptive_thresholds = false;
  fixed.backgrounds = ins.Backgrounds(fixed.so);
  EXPECT_THROW(fitting::AutoInitialize(fitter, fixed.Whole(frames, 25), ins.Up()), Error);

  Views adaptive;
  adaptive.backgrounds = ins.Backgrounds(adaptive.so);
  const fitting::AutoInitResult r =
      fitting::AutoInitialize(fitter, adaptive.Whole(frames, 25), ins.Up());
  std::printf("%s\n", r.Summary().c_str());
  const fitting::ModelParameters truth = ins.Truth(frame);
  const Rigid3d got = r.fit.parameters.WorldFromBody(), want = truth.WorldFromBody();
  EXPECT_LT((got.translation - want.translation).norm(), 0.015);
  EXPECT_LT(RadToDeg(std::acos(std::min(1.0, got.RotationMatrix().col(0).dot(want.RotationMatrix().col(0))))), 3.0);
  for (int w = 0; w < 2; ++w)
    EXPECT_LT(AngleDeg(r.fit.parameters.WorldFromWing(w), truth.WorldFromWing(w)), 15.0) << "wing " << w;
}

// IoU of a view's body mask with the true body's projection (its ellipsoids' outlines filled).
double BodyMaskIoU(const fitting::FrameFitter& fitter, const fitting::ModelParameters& truth,
                   const fitting::Silhouette& view, int camera) {
  cv::Mat model = cv::Mat::zeros(view.body_mask.size(), CV_8U);
  for (const auto& part : fitter.Project(truth, camera).body_parts) {
    std::vector<cv::Point> pts;
    for (const auto& q : part) pts.emplace_back(cvRound(q.x - view.roi.x), cvRound(q.y - view.roi.y));
    if (pts.size() >= 3) cv::fillConvexPoly(model, pts, cv::Scalar(255));
  }
  const double inter = cv::countNonZero(model & view.body_mask);
  const double uni = cv::countNonZero(model | view.body_mask);
  return uni > 0 ? inter / uni : 0;
}

// Membranes about as dark as a grey body (darkness 0.5 against 0.55): the frame's own body mask
// takes in the wings (and two membranes over each other, darker than the body); the median of
// the frames around it (WithStillBody: the wings sweep through, the body stays) holds the body
// alone, and the start finds it from there within 15 µm and 3° of its axis.
TEST(DimVideo, StillBodyMaskHoldsAGreyBodyWhoseMembranesAreAsDark) {
  test::RenderedInsect ins = DimGreyInsect();
  ins.preset.appearance.membrane_transmittance = 0.5;
  const fitting::FrameFitter fitter(ins.rig, ins.preset.morphology, fitting::FrameFitterOptions());
  Views v;
  v.backgrounds = ins.Backgrounds(v.so);
  const int frame = 14;
  const fitting::ModelParameters truth = ins.Truth(frame);
  std::vector<fitting::Silhouette> views = v.Whole(ins.Render(frame), 25);
  std::vector<std::vector<cv::Mat>> nearby(views.size());
  for (int j = -4; j <= 4; ++j) {
    const auto f = ins.Render(frame + 3 * j);
    for (size_t c = 0; c < views.size(); ++c) nearby[c].push_back(f[c]);
  }
  double own_sum = 0, still_sum = 0;
  for (size_t c = 0; c < views.size(); ++c) {
    const double own = BodyMaskIoU(fitter, truth, views[c], static_cast<int>(c));
    views[c] = fitting::WithStillBody(views[c], nearby[c], v.backgrounds[c], v.so);
    const double still = BodyMaskIoU(fitter, truth, views[c], static_cast<int>(c));
    std::printf("camera %zu: body mask IoU with the true body %.3f (frame's own) %.3f (still)\n", c, own, still);
    EXPECT_GT(still, 0.6) << "camera " << c;
    own_sum += own;
    still_sum += still;
  }
  EXPECT_GT(still_sum, own_sum + 0.15);
  const fitting::AutoInitResult r = fitting::AutoInitialize(fitter, views, ins.Up());
  const Rigid3d got = r.fit.parameters.WorldFromBody(), want = truth.WorldFromBody();
  EXPECT_LT((got.translation - want.translation).norm(), 0.015);
  EXPECT_LT(RadToDeg(std::acos(std::min(1.0, got.RotationMatrix().col(0).dot(want.RotationMatrix().col(0))))), 3.0);
}

// A recording of the background alone (LED, vignetting, noise; no insect): the start fails
// with a message that names the camera and says no insect is visible.
TEST(DimVideo, InsectFreeRecordingFailsClearly) {
  test::RenderedInsect ins = DimGreyInsect();
  ins.preset.appearance.draw_body = false;
  ins.preset.appearance.draw_wings = false;
  ins.preset.appearance.draw_hairs = false;
  ins.preset.appearance.draw_vein = false;
  ins.preset.appearance.draw_appendages = false;
  const fitting::FrameFitter fitter(ins.rig, ins.preset.morphology, fitting::FrameFitterOptions());
  Views v;
  v.backgrounds = ins.Backgrounds(v.so);
  for (const auto& b : v.backgrounds)
    EXPECT_FALSE(fitting::EffectiveThresholds(v.so, b.levels()).insect_visible);
  try {
    fitting::AutoInitialize(fitter, v.Whole(ins.Render(3), 25), ins.Up());
    ADD_FAILURE() << "no error on an insect-free recording";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("camera 'cam1' shows no insect"), std::string::npos) << what;
  }
}

// ChooseRoll on given outcomes: the lowest cost among the fits explaining the silhouettes
// nearly as well as the best; ambiguous when a roll more than 20° away is within 5 % of it.
TEST(RollHypotheses, ChoiceAndAmbiguity) {
  const fitting::AutoInitOptions o;  // roll_distinct_deg 20, margin 0.05, overlap tolerance 0.03
  bool ambiguous = true;
  // A wrong roll with a poorer overlap never wins on cost alone.
  EXPECT_EQ(fitting::ChooseRoll({{-30, 10, 0.70, true}, {4, 12, 0.76, true}}, o, &ambiguous), 1u);
  EXPECT_FALSE(ambiguous);
  // Mirrored roll, 3 % dearer: ambiguous.
  EXPECT_EQ(fitting::ChooseRoll({{12, 10, 0.75, true}, {-12, 10.3, 0.75, true}}, o, &ambiguous), 0u);
  EXPECT_TRUE(ambiguous);
  // ... 10 % dearer: not.
  EXPECT_EQ(fitting::ChooseRoll({{12, 10, 0.75, true}, {-12, 11, 0.75, true}}, o, &ambiguous), 0u);
  EXPECT_FALSE(ambiguous);
  // Within 20° it is the same minimum, however close the cost.
  EXPECT_EQ(fitting::ChooseRoll({{3, 10.1, 0.75, true}, {-12, 10, 0.75, true}}, o, &ambiguous), 1u);
  EXPECT_FALSE(ambiguous);
  // Upside down (|roll| > 90°) never wins, however cheap.
  EXPECT_EQ(fitting::ChooseRoll({{-160, 5, 0.76, true}, {4, 12, 0.75, true}}, o, &ambiguous), 1u);
  EXPECT_FALSE(ambiguous);
  // Flagged fits do not count; none left: size().
  EXPECT_EQ(fitting::ChooseRoll({{3, 1, 0.9, false}}, o, &ambiguous), 1u);
}

// A start whose body roll is mirrored (−20° where the insect rolls +20°) on a clean frame: the
// plain fit stops short (measured 10.6°: each fit's roll stays near its start's); ResolveRoll's
// hypotheses bring it within 5° (measured 22.6°) at a lower cost, and the wings within 8°.
TEST(RollHypotheses, MirroredRollStartRecoversTheTrueRoll) {
  test::RenderedInsect ins("encarsia", 416, 320);
  ins.preset.kinematics.body.roll_deg = 20;
  const fitting::FrameFitter fitter(ins.rig, ins.preset.morphology, fitting::FrameFitterOptions());
  Views v;
  v.backgrounds = ins.Backgrounds(v.so);
  const int frame = 11;
  const auto views = v.Whole(ins.Render(frame), 25);
  const fitting::ModelParameters truth = ins.Truth(frame);
  ASSERT_NEAR(RollDeg(truth, ins.Up()), 20, 0.5);
  // The mirrored start: the body rolled to −20° about its long axis, the wings as they are.
  fitting::ModelParameters start = truth;
  {
    BodyAngles<double> a = BodyAnglesFromPose<double>(truth.WorldFromBody().RotationMatrix(), ins.Up());
    a.roll = -a.roll;
    const Eigen::Quaterniond q(WorldFromBodyRotation<double>(a, ins.Up()));
    start.body_rotation = {q.x(), q.y(), q.z(), q.w()};
  }
  const fitting::FrameFitResult plain = fitter.Fit(views, start, nullptr);
  std::vector<fitting::RollCandidate> tried;
  const fitting::FrameFitResult r =
      fitting::ResolveRoll(fitter, views, plain, ins.Up(), fitting::AutoInitOptions(), &tried);
  std::printf("plain fit roll %.1f deg; hypotheses:", RollDeg(plain.parameters, ins.Up()));
  for (const auto& c : tried) std::printf(" (%.1f deg, cost %.1f, overlap %.3f)", c.roll_deg, c.cost, c.overlap);
  std::printf("\n");
  EXPECT_GE(tried.size(), 3u);
  EXPECT_TRUE(r.flag.empty()) << r.flag;
  EXPECT_NEAR(RollDeg(r.parameters, ins.Up()), 20, 5.0);
  EXPECT_LT(std::abs(RollDeg(r.parameters, ins.Up()) - 20), std::abs(RollDeg(plain.parameters, ins.Up()) - 20));
  EXPECT_LT(r.cost + r.body_cost, plain.cost + plain.body_cost);
  for (int w = 0; w < 2; ++w)
    EXPECT_LT(AngleDeg(r.parameters.WorldFromWing(w), truth.WorldFromWing(w)), 8.0) << "wing " << w;
}

// The same frames stored at 8 bits and at 12 bits (values × 16): the backgrounds, thresholds
// and fits from the truth agree to 0.5° in every wing and the body (the silhouettes are
// relative to each camera's background, never to absolute DN).
TEST(BitDepth, EightAndTwelveBitFitsAgree) {
  test::RenderedInsect ins = DimGreyInsect();
  const fitting::FrameFitter fitter(ins.rig, ins.preset.morphology, fitting::FrameFitterOptions());
  const synth::InsectRenderer renderer(ins.preset.morphology, ins.preset.appearance, ins.imaging);
  auto render = [&](int frame, int bits) {
    std::vector<cv::Mat> out;
    for (size_t c = 0; c < ins.rig.cameras.size(); ++c) {
      const cv::Mat raw = renderer.RenderFrame(ins.rig.cameras[c], ins.preset.kinematics, ins.Time(frame),
                                               1000003ull * frame + c);
      cv::Mat stored = raw;
      if (bits == 12) raw.convertTo(stored, CV_16U, 16);
      out.push_back(ToUnitFloat(stored, bits));
    }
    return out;
  };
  std::array<Views, 2> v;  // 8, 12 bits
  for (int b = 0; b < 2; ++b) {
    std::vector<std::vector<cv::Mat>> frames(3);
    for (int k = 0; k < 25; ++k) {
      const auto f = render(k * 7, b == 0 ? 8 : 12);
      for (int c = 0; c < 3; ++c) frames[c].push_back(f[c]);
    }
    for (int c = 0; c < 3; ++c) v[b].backgrounds.push_back(fitting::BackgroundModel::Estimate(frames[c], v[b].so));
  }
  for (int c = 0; c < 3; ++c) {
    const auto t8 = fitting::EffectiveThresholds(v[0].so, v[0].backgrounds[c].levels());
    const auto t12 = fitting::EffectiveThresholds(v[1].so, v[1].backgrounds[c].levels());
    EXPECT_NEAR(t8.body, t12.body, 0.01);
    EXPECT_NEAR(t8.wing, t12.wing, 0.01);
  }
  for (int frame : {4, 13, 22}) {
    const fitting::ModelParameters truth = ins.Truth(frame);
    std::array<fitting::FrameFitResult, 2> fit;
    for (int b = 0; b < 2; ++b) {
      const auto views = v[b].Whole(render(frame, b == 0 ? 8 : 12), 25);
      fit[b] = fitter.Fit(views, truth, &truth);
    }
    EXPECT_LT(AngleDeg(fit[0].parameters.WorldFromBody().RotationMatrix(),
                       fit[1].parameters.WorldFromBody().RotationMatrix()), 0.5) << "frame " << frame;
    for (int w = 0; w < 2; ++w)
      EXPECT_LT(AngleDeg(fit[0].parameters.WorldFromWing(w), fit[1].parameters.WorldFromWing(w)), 0.5)
          << "frame " << frame << " wing " << w;
  }
}

}  // namespace
}  // namespace wingbeat
