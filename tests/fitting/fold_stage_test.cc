// The hindwing fold γ (§6b) fitted per frame (fold_stage.h) on rendered frames of the fling
// with the fold: γ against the truth; and held near 0 where the wings are near but flat.

#include "fitting/fold_stage.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"
#include "fitting/frame_fitter.h"
#include "synth/kinematics_model.h"
#include "tests/fitting/fitting_fixture.h"

namespace wingbeat {
namespace {

// The Encarsia-like wasp with the default fore/hindwing boundary, its fling folding the
// hindwing by up to `fold_deg` (0: no fold).
test::RenderedInsect FoldingInsect(double fold_deg) {
  test::RenderedInsect ins("encarsia");
  ins.preset.morphology.hindwing_boundary =
      synth::DefaultHindwingBoundary(ins.preset.morphology.wing);
  if (fold_deg > 0) synth::AddFlingFold(&ins.preset.kinematics, fold_deg);
  return ins;
}

struct FoldScene {
  explicit FoldScene(double fold_deg)
      : ins(FoldingInsect(fold_deg)), backgrounds(ins.Backgrounds(so)) {}
  std::vector<fitting::Silhouette> Views(const fitting::FrameFitter& fitter, int frame) const {
    const auto images = ins.Render(frame);
    std::vector<fitting::Silhouette> out;
    const fitting::ModelParameters truth = ins.Truth(frame);
    for (int c = 0; c < 3; ++c)
      out.push_back(fitting::MakeSilhouette(images[c], backgrounds[c], so, fitter.RoiFor(truth, c)));
    return out;
  }
  test::RenderedInsect ins;
  fitting::SilhouetteOptions so;
  std::vector<fitting::BackgroundModel> backgrounds;
};

// The truth with each wing turned by `deg` about its span and γ = 0: the start a tracker
// brings to a fling frame.
fitting::ModelParameters FlatStart(const fitting::ModelParameters& truth, double deg) {
  fitting::ModelParameters p = truth;
  for (int w = 0; w < 2; ++w) {
    const Eigen::Matrix3d r = truth.WorldFromWing(w);
    const Eigen::Quaterniond q(Eigen::AngleAxisd(DegToRad(deg), r.col(1)) * r);
    p.wing_rotation[w] = {q.x(), q.y(), q.z(), q.w()};
  }
  p.wing_fold = {0, 0};
  return p;
}

// A fling frame fitted from the start a tracker brings to it: the truth's wings turned 5°
// about their spans, with the γ of the frame before.
struct FoldFit {
  FrameKinematics got, want;
};
FoldFit FitFlingFrame(const FoldScene& scene, const fitting::FrameFitter& fitter, int frame) {
  const auto& ins = scene.ins;
  const fitting::ModelParameters truth = ins.Truth(frame);
  fitting::ModelParameters start = FlatStart(truth, 5);
  start.wing_fold = ins.Truth(frame - 1).wing_fold;
  const fitting::FrameFitResult r = fitter.Fit(scene.Views(fitter, frame), start, &start);
  EXPECT_TRUE(r.flag.empty()) << "frame " << frame << ": " << r.flag;
  FoldFit out;
  r.parameters.ToFrame(ins.Beta(), ins.Up(), &out.got);
  fitting::SetStandardDeviations(r, ins.Beta(), ins.Up(), &out.got);
  truth.ToFrame(ins.Beta(), ins.Up(), &out.want);
  return out;
}

// The fling of the Encarsia-like kinematics with a 75° fold (synth::AddFlingFold), at the
// frames where γ is 29–72°: each wing's γ from the images within 10° of the truth (RMS 6°),
// the prior toward 0 overcome, σ(γ) given; φ and θ within 4°. (Per frame, without the
// neighbours: the batch's temporal refinement narrows this.)
TEST(FoldStage, FitsTheHindwingFoldOfFlingFrames) {
  static const FoldScene scene(75);
  const fitting::FrameFitter fitter(scene.ins.rig, scene.ins.preset.morphology,
                                    fitting::FrameFitterOptions());
  double sum_sq = 0;
  int n = 0;
  for (int frame : {14, 15, 16, 17}) {
    const FoldFit f = FitFlingFrame(scene, fitter, frame);
    for (int w = 0; w < 2; ++w) {
      const WingFrame &got = f.got.wings[w], &want = f.want.wings[w];
      ASSERT_GT(RadToDeg(want.gamma), 25) << "frame " << frame;
      const double err = RadToDeg(got.gamma - want.gamma);
      EXPECT_LT(std::abs(err), 10) << "frame " << frame << " wing " << w;
      EXPECT_GT(got.sd_gamma, 0) << "frame " << frame << " wing " << w;
      EXPECT_LT(RadToDeg(got.sd_gamma), 10) << "frame " << frame << " wing " << w;
      EXPECT_LT(std::abs(RadToDeg(got.phi - want.phi)), 4) << "frame " << frame << " wing " << w;
      EXPECT_LT(std::abs(RadToDeg(got.theta - want.theta)), 4) << "frame " << frame;
      sum_sq += err * err;
      ++n;
    }
  }
  EXPECT_LT(std::sqrt(sum_sq / n), 6);
}

// The same wasp with the boundary but no fold, at the clap (the wing tips 0.05–0.16 R apart,
// where the stage fits γ): no spurious fold, γ < 5° on both wings.
TEST(FoldStage, NoSpuriousFoldAtAFlatClap) {
  static const FoldScene scene(0);
  const fitting::FrameFitter fitter(scene.ins.rig, scene.ins.preset.morphology,
                                    fitting::FrameFitterOptions());
  for (int frame : {10, 11, 12, 13}) {
    ASSERT_TRUE(fitting::FoldObservable(fitter, scene.ins.Truth(frame))) << "frame " << frame;
    const FoldFit f = FitFlingFrame(scene, fitter, frame);
    for (int w = 0; w < 2; ++w)
      EXPECT_LT(std::abs(RadToDeg(f.got.wings[w].gamma)), 5) << "frame " << frame << " wing " << w;
  }
}

// Away from the clap γ is held at 0 whatever the start carried, and has no σ; without a
// boundary in the morphology the stage leaves the fit as the wing stage left it.
TEST(FoldStage, HoldsGammaAtZeroWhereItIsNotObservable) {
  static const FoldScene scene(0);
  const auto& ins = scene.ins;
  const fitting::FrameFitter fitter(ins.rig, ins.preset.morphology, fitting::FrameFitterOptions());
  const int frame = 3;  // the wings spread (tips ≈ 2 R apart)
  const fitting::ModelParameters truth = ins.Truth(frame);
  ASSERT_FALSE(fitting::FoldObservable(fitter, truth));
  fitting::ModelParameters start = truth;
  start.wing_fold = {DegToRad(20), DegToRad(20)};
  const auto views = scene.Views(fitter, frame);
  const fitting::FrameFitResult r = fitter.Fit(views, start, &start);
  EXPECT_EQ(r.parameters.wing_fold[0], 0);
  EXPECT_EQ(r.parameters.wing_fold[1], 0);
  EXPECT_TRUE(std::isnan(r.fold_variance[0]) && std::isnan(r.fold_variance[1]));

  Morphology flat = ins.preset.morphology;
  flat.hindwing_boundary.reset();
  const fitting::FrameFitter no_boundary(ins.rig, flat, fitting::FrameFitterOptions());
  const fitting::ModelParameters clap = ins.Truth(11);
  EXPECT_FALSE(fitting::FoldObservable(no_boundary, clap));
  fitting::ModelParameters carried = clap;
  carried.wing_fold = {DegToRad(30), 0};
  const fitting::FrameFitResult kept = no_boundary.Fit(scene.Views(no_boundary, 11), carried, &carried);
  EXPECT_EQ(kept.parameters.wing_fold[0], DegToRad(30));  // carried, not fitted
  EXPECT_TRUE(std::isnan(kept.fold_variance[0]));
}

TEST(FoldStage, OptionsAreChecked) {
  fitting::FoldStageOptions o;
  EXPECT_NO_THROW(o.Check());
  o.prior_deg = 0;
  EXPECT_THROW(o.Check(), Error);
  o = fitting::FoldStageOptions();
  o.grid_max_deg = 200;
  EXPECT_THROW(o.Check(), Error);
  fitting::FrameFitterOptions f;
  f.fold.passes = 0;
  EXPECT_THROW(f.Check(), Error);
}

}  // namespace
}  // namespace wingbeat
