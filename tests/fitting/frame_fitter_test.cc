// Per-frame fitting on rendered frames: the body pose is recovered from a perturbed start;
// a camera that sees nothing and wrongly sized frames are reported, not fitted.

#include "fitting/frame_fitter.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "fitting/cost_functions/image_field.h"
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

// A paler body than the located edges call opaque (transmittance 0.25: darkness 0.75, under
// the body threshold + 0.1): its edges are "hidden", and the body stage falls back to the
// threshold's boundary instead of losing its residuals: nearly the fit with the located edges
// off. (A body this pale is fitted ≈ 19 µm off either way: its blurred darkness barely crosses
// the threshold.)
TEST(FrameFitter, APaleBodyFallsBackToTheThresholdsBoundary) {
  test::RenderedInsect ins("encarsia");
  ins.preset.appearance.body_transmittance = 0.25;
  fitting::SilhouetteOptions so;
  const auto backgrounds = ins.Backgrounds(so);
  fitting::FrameFitterOptions plain_options;
  plain_options.body_edge_from_darkness = false;
  const fitting::FrameFitter located(ins.rig, ins.preset.morphology, fitting::FrameFitterOptions()),
      plain(ins.rig, ins.preset.morphology, plain_options);
  for (int frame : {2, 30}) {
    const fitting::ModelParameters truth = ins.Truth(frame);
    FrameKinematics f;
    truth.ToFrame(ins.Beta(), ins.Up(), &f);
    f.world_from_body.translation += Eigen::Vector3d(0.01, -0.008, 0.005);
    const fitting::ModelParameters start = fitting::ModelParameters::FromFrame(f, ins.Beta(), ins.Up());
    const auto views = ins.Render(frame);
    std::vector<fitting::Silhouette> sil;
    for (int c = 0; c < 3; ++c)
      sil.push_back(fitting::MakeSilhouette(views[c], backgrounds[c], so, located.RoiFor(truth, c)));
    const fitting::FrameFitResult a = located.FitBody(sil, start, nullptr),
                                  b = plain.FitBody(sil, start, nullptr);
    // Nearly all the contour points kept (those beside a dark neighbour are left out).
    EXPECT_GT(a.residuals, 0.8 * b.residuals) << "frame " << frame;
    EXPECT_GT(a.residuals, 100) << "frame " << frame;
    const Eigen::Vector3d ta = a.parameters.WorldFromBody().translation,
                          tb = b.parameters.WorldFromBody().translation;
    // Where a membrane lies over the pale body it is opaque enough for its edge to be located:
    // 4.1–4.4 µm apart (without the fall-back the located fit lost its residuals: 57–87 µm).
    EXPECT_LT((ta - tb).norm(), 0.01) << "frame " << frame;
  }
}

// FrameFitterOptions::fit_body false (WingbeatConsistency's refits): the body pose is
// kept as given, but for the roll the wings may set about the ellipsoids' centroid, and the
// wings are fitted around it. From the truth's body with the right wing turned 15° about its
// span, the wing comes back; from a body 27 µm off, the body stays where it was given, which
// the full fit (the body stage first) corrects.
TEST(FrameFitter, WingsAloneKeepTheBodyAsGiven) {
  static Scene scene;
  const auto& ins = scene.ins;
  fitting::FrameFitterOptions o;
  o.fit_body = false;
  const fitting::FrameFitter wings_only(ins.rig, ins.preset.morphology, o);
  const fitting::FrameFitter full(ins.rig, ins.preset.morphology, fitting::FrameFitterOptions());
  const int frame = 30;
  const fitting::ModelParameters truth = ins.Truth(frame);
  const auto views = ins.Render(frame);
  std::vector<fitting::Silhouette> sil;
  for (int c = 0; c < 3; ++c)
    sil.push_back(fitting::MakeSilhouette(views[c], scene.backgrounds[c], scene.so,
                                          wings_only.RoiFor(truth, c)));
  const Eigen::Vector3d centroid_b = ins.preset.morphology.body.EllipsoidCentroid();
  auto span_turn_deg = [&](const fitting::ModelParameters& a, const fitting::ModelParameters& b) {
    const Eigen::Matrix3d d = a.WorldFromWing(0).transpose() * b.WorldFromWing(0);
    return RadToDeg(std::acos(std::clamp(0.5 * (d.trace() - 1), -1.0, 1.0)));
  };
  fitting::ModelParameters turned = truth;
  const Eigen::Matrix3d r0 = truth.WorldFromWing(0);
  const Eigen::Quaterniond q(Eigen::AngleAxisd(DegToRad(15), r0.col(1)) * r0);
  turned.wing_rotation[0] = {q.x(), q.y(), q.z(), q.w()};
  const fitting::FrameFitResult back = wings_only.Fit(sil, turned, nullptr);
  ASSERT_TRUE(back.flag.empty()) << back.flag;
  EXPECT_EQ(back.body_cost, 0);  // no body stage
  EXPECT_LT((back.parameters.WorldFromBody() * centroid_b - truth.WorldFromBody() * centroid_b).norm(),
            1e-9);
  EXPECT_LT(span_turn_deg(back.parameters, truth), 2.0);
  EXPECT_GT(span_turn_deg(turned, truth), 14.9);

  fitting::ModelParameters shifted = truth;
  const Eigen::Vector3d shift(0.02, -0.015, 0.01);  // 27 µm
  for (int k = 0; k < 3; ++k) shifted.body_translation[k] += shift[k];
  const Eigen::Vector3d given = shifted.WorldFromBody() * centroid_b;
  const fitting::FrameFitResult kept = wings_only.Fit(sil, shifted, nullptr);
  const fitting::FrameFitResult refitted = full.Fit(sil, shifted, nullptr);
  EXPECT_LT((kept.parameters.WorldFromBody() * centroid_b - given).norm(), 1e-9);
  EXPECT_LT((refitted.parameters.WorldFromBody() * centroid_b -
             truth.WorldFromBody() * centroid_b).norm(), 0.005);
  EXPECT_GT(refitted.body_cost, 0);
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

// The scene's frame 10 as the three cameras see it, each around the truth's projection.
std::vector<fitting::Silhouette> TruthViews(const Scene& scene, const fitting::FrameFitter& fitter,
                                            std::vector<cv::Mat>* images = nullptr) {
  const fitting::ModelParameters truth = scene.ins.Truth(10);
  const auto views = scene.ins.Render(10);
  std::vector<fitting::Silhouette> sil;
  for (int c = 0; c < 3; ++c)
    sil.push_back(fitting::MakeSilhouette(views[c], scene.backgrounds[c], scene.so, fitter.RoiFor(truth, c)));
  if (images) *images = views;
  return sil;
}

TEST(FrameFitter, FlagsABlindCameraAndRejectsWrongSizes) {
  static Scene scene;
  const auto& ins = scene.ins;
  fitting::FrameFitter fitter(ins.rig, ins.preset.morphology, fitting::FrameFitterOptions());
  const fitting::ModelParameters truth = ins.Truth(10);
  std::vector<cv::Mat> views;
  std::vector<fitting::Silhouette> sil = TruthViews(scene, fitter, &views);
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

// A start or prior with a NaN in it (Ceres aborts the process on a non-finite parameter block,
// and a bug in the wingbeat consensus once handed one over): a flagged result, the good views
// untouched by it.
TEST(FrameFitter, FlagsANonFiniteStartInsteadOfAborting) {
  static Scene scene;
  const auto& ins = scene.ins;
  fitting::FrameFitter fitter(ins.rig, ins.preset.morphology, fitting::FrameFitterOptions());
  const fitting::ModelParameters truth = ins.Truth(10);
  const std::vector<fitting::Silhouette> sil = TruthViews(scene, fitter);
  fitting::ModelParameters bad = truth;
  bad.wing_rotation[1][2] = NAN;
  EXPECT_FALSE(bad.AllFinite());
  EXPECT_EQ(fitter.Fit(sil, bad, &truth).flag, "non_finite_start");
  EXPECT_EQ(fitter.Fit(sil, truth, &bad).flag, "non_finite_start");
  EXPECT_EQ(fitter.FitBody(sil, bad, nullptr).flag, "non_finite_start");
  fitting::ModelParameters zero = truth;
  zero.body_rotation = {0, 0, 0, 0};  // not a rotation
  EXPECT_EQ(fitter.Fit(sil, zero, nullptr).flag, "non_finite_start");
  const fitting::FrameFitResult good = fitter.Fit(sil, truth, &truth);
  EXPECT_TRUE(good.flag.empty()) << good.flag;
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

// A body edge against the background and against a membrane, drawn exactly (8× supersampled,
// then blurred σ 1.3 px): the disk (D 0.95, radius 12 px) has a membrane (D 0.4) beside its
// right half. The threshold's boundary (D > 0.7) lies ≈ 0.8 px inside the disk on the left
// and outside it on the right; the located edge is the disk's on both sides, to 0.2 px (each
// point: the profile's 0.25 px samples and the curvature).
TEST(LocateBodyEdge, FindsTheEdgeWhateverLiesBesideItAndLeavesOutADarkNeighbour) {
  const int n = 120, k = 8;
  const double cx = 50.3, cy = 60.6, radius = 12;
  cv::Mat fine(n * k, n * k, CV_32F);
  for (int y = 0; y < n * k; ++y)
    for (int x = 0; x < n * k; ++x) {
      const double u = (x + 0.5) / k - 0.5, v = (y + 0.5) / k - 0.5;  // pixel-centre coordinates
      const bool body = std::hypot(u - cx, v - cy) < radius;
      const bool membrane = u > cx && std::abs(v - cy) < 30;
      // A dark neighbour (a leg, D 0.85) touching the disk's top.
      const bool leg = std::abs(u - cx) < 2 && v < cy - radius + 0.5 && v > cy - radius - 12;
      const double d_body = body ? 0.95 : 0, d_other = leg ? 0.85 : (membrane ? 0.4 : 0);
      fine.at<float>(y, x) = static_cast<float>(1 - (1 - d_body) * (1 - d_other));
    }
  cv::Mat darkness;
  cv::resize(fine, darkness, cv::Size(n, n), 0, 0, cv::INTER_AREA);
  cv::GaussianBlur(darkness, darkness, cv::Size(0, 0), 1.3);
  const cv::Mat frame = 1.0 - darkness;
  fitting::SilhouetteOptions so;
  const auto background =
      fitting::BackgroundModel::Estimate(std::vector<cv::Mat>(3, cv::Mat(n, n, CV_32F, cv::Scalar(1.0))), so);
  const fitting::Silhouette view = fitting::MakeSilhouette(frame, background, so);
  const fitting::ImageField sdf(view.body_sdf, view.roi);
  double plain_left = 0, plain_right = 0, mean_residual = 0;
  int n_left = 0, n_right = 0, n_found = 0;
  for (int i = 0; i < 36; ++i) {
    const double a = 2 * kPi * (i + 0.5) / 36;
    const Eigen::Vector2d normal(std::cos(a), std::sin(a));
    if (normal.y() < -0.9) continue;  // the leg, below
    const Eigen::Vector2d on_edge = Eigen::Vector2d(cx, cy) + radius * normal;
    // Start 1.5 px off the edge, as a linearisation point would be.
    for (double start : {-1.5, 1.5}) {
      const Eigen::Vector2d px = on_edge + start * normal;
      const fitting::BodyEdge edge = fitting::LocateBodyEdge(view, sdf, px, normal, so.body_threshold);
      ASSERT_EQ(edge.kind, fitting::BodyEdge::kFound) << a;
      EXPECT_NEAR(edge.distance_px, -start, 0.2) << a << " " << start;
      // The cost's residual at the true edge, SDF − o.
      const double residual = sdf.At(on_edge.x(), on_edge.y()) - edge.sdf;
      EXPECT_NEAR(residual, 0.0, 0.2) << a << " " << start;
      mean_residual += residual;
      ++n_found;
    }
    if (std::abs(normal.y()) > 0.5) continue;
    (normal.x() < 0 ? plain_left : plain_right) += sdf.At(on_edge.x(), on_edge.y());
    ++(normal.x() < 0 ? n_left : n_right);
  }
  // A blurred convex edge falls steepest σ²/2R ≈ 0.07 px inside it.
  EXPECT_NEAR(mean_residual / n_found, 0.07, 0.07);
  plain_left /= n_left;
  plain_right /= n_right;
  // What the threshold alone gives: the true edge outside its boundary on the background side,
  // inside it beside the membrane.
  EXPECT_GT(plain_left, 0.6);
  EXPECT_LT(plain_right, 0.2);
  EXPECT_GT(plain_left - plain_right, 0.5);
  // Beneath the leg the threshold's boundary runs up the leg: no edge is seen there.
  const Eigen::Vector2d up(0, -1);
  const fitting::BodyEdge hidden = fitting::LocateBodyEdge(
      view, sdf, Eigen::Vector2d(cx, cy - radius), up, so.body_threshold);
  EXPECT_EQ(hidden.kind, fitting::BodyEdge::kHidden);
  // Far from any body: the plain SDF.
  const fitting::BodyEdge far = fitting::LocateBodyEdge(
      view, sdf, Eigen::Vector2d(cx - radius - 9, cy), Eigen::Vector2d(-1, 0), so.body_threshold);
  EXPECT_EQ(far.kind, fitting::BodyEdge::kFar);
}

// On rendered frames, at the true pose: the body's exposed contour points (the fitter's
// visibility, 24 per ellipsoid and view) lie on the located edge, against the background and
// beside a membrane alike, where the threshold's boundary is off by +0.6 px and the other way.
// The renderer's heavy blur (1.3 px) on a rig turned 40°: the threshold's crossing moves with
// the blur, the located edge does not. Points just inside another part are hidden: they lie
// inside the union's mask.
TEST(LocateBodyEdge, TheBodysContourLiesOnTheLocatedEdgeOnRenderedFrames) {
  test::RenderedInsect ins("encarsia", 416, 320);
  ins.imaging.blur_sigma_px = 1.3;
  synth::RigOptions turned;
  turned.width = 416;
  turned.height = 320;
  turned.turn_deg = 40;
  ins.rig = synth::PresetRig(turned);
  fitting::SilhouetteOptions so;
  const auto backgrounds = ins.Backgrounds(so);
  fitting::FrameFitter fitter(ins.rig, ins.preset.morphology, fitting::FrameFitterOptions());
  double located_clear = 0, located_beside = 0, plain_clear = 0, plain_beside = 0, junction = 0;
  int n_clear = 0, n_beside = 0, n_hidden = 0, n_all = 0, n_junction = 0;
  const auto& ellipsoids = ins.preset.morphology.body.ellipsoids;
  for (int frame : {2, 9, 15, 21}) {
    const fitting::ModelParameters p = ins.Truth(frame);
    const auto images = ins.Render(frame);
    for (int c = 0; c < 3; ++c) {
      const Camera& cam = ins.rig.cameras[c];
      const fitting::Silhouette view =
          fitting::MakeSilhouette(images[c], backgrounds[c], so, fitter.RoiFor(p, c));
      const fitting::ImageField sdf(view.body_sdf, view.roi);
      const fitting::ProjectedModel pm = fitter.Project(p, c);
      for (size_t e = 0; e < ellipsoids.size(); ++e) {
        const Eigen::Vector3d helper = p.WorldFromBody().RotationMatrix().col(0);
        const fitting::EllipsoidContour<double> contour(p.body_rotation.data(),
                                                        p.body_translation.data(), ellipsoids[e],
                                                        cam.CenterInWorld(), helper);
        const Eigen::Vector2d centre = cam.Project(p.WorldFromBody() * ellipsoids[e].center_b);
        for (int k = 0; k < 24; ++k) {
          const double a = 2 * kPi * (k + 0.5) / 24;
          const Eigen::Vector2d px = cam.Project(contour.Point(a));
          double depth = -1e9;  // how far inside another part (px)
          for (size_t o = 0; o < pm.body_parts.size(); ++o)
            if (o != e)
              depth = std::max(depth, cv::pointPolygonTest(pm.body_parts[o], cv::Point2f(px.x(), px.y()), true));
          if (depth > 0) {  // hidden (FrameFitterOptions::hidden_margin_px 0)
            if (depth <= 3) {  // ... which a 3 px margin kept
              junction += sdf.At(px.x(), px.y());
              ++n_junction;
            }
            continue;
          }
          const Eigen::Vector2d t = cam.Project(contour.Point(a + 0.01)) - cam.Project(contour.Point(a - 0.01));
          Eigen::Vector2d normal(t.y(), -t.x());
          normal.normalize();
          if (normal.dot(px - centre) < 0) normal = -normal;
          const fitting::BodyEdge edge = fitting::LocateBodyEdge(view, sdf, px, normal, so.body_threshold);
          ++n_all;
          if (edge.kind == fitting::BodyEdge::kHidden || edge.kind == fitting::BodyEdge::kPale) ++n_hidden;
          if (edge.kind != fitting::BodyEdge::kFound) continue;
          const double plain = sdf.At(px.x(), px.y()), located = plain - edge.sdf;
          if (edge.darkness_outside < 0.08) {
            plain_clear += plain;
            located_clear += located;
            ++n_clear;
          } else if (edge.darkness_outside > 0.25) {
            plain_beside += plain;
            located_beside += located;
            ++n_beside;
          }
        }
      }
    }
  }
  ASSERT_GT(n_clear, 200);
  ASSERT_GT(n_beside, 30);
  located_clear /= n_clear;
  located_beside /= n_beside;
  plain_clear /= n_clear;
  plain_beside /= n_beside;
  std::printf("mean residual at the truth (px): background beside %.3f (threshold %.3f, %d points), "
              "membrane beside %.3f (threshold %.3f, %d); %d of %d left out as hidden\n",
              located_clear, plain_clear, n_clear, located_beside, plain_beside, n_beside,
              n_hidden, n_all);
  EXPECT_NEAR(located_clear, 0.0, 0.15);
  EXPECT_NEAR(located_beside, 0.0, 0.3);
  EXPECT_GT(plain_clear, 0.6);             // 0.63 σ inside, σ ≈ 1.3–1.5 px
  EXPECT_GT(plain_clear - plain_beside, 0.5);
  EXPECT_LT(n_hidden, n_all / 5);
  // Contour points just inside another part lie inside the union's mask, not on its edge.
  ASSERT_GT(n_junction, 10);
  std::printf("%d points up to 3 px inside another part: mean SDF %.2f px\n", n_junction,
              junction / n_junction);
  EXPECT_LT(junction / n_junction, -1.0);
}

// A membrane (a disk, D 0.4) lying over another (a half-plane, D 0.4 face-on or 0.7 seen
// obliquely), blurred 1.3 px: the disk's edge inside the other membrane is a step of 0.24 or
// 0.12 in darkness, located within 0.2 px from starts 1.5 px off. Inside the other membrane
// away from the disk's edge there is no step.
TEST(LocateMembraneStep, FindsTheEdgeOfAMembraneLyingOverAnother) {
  const int n = 120, k = 8;
  const double cx = 70.3, cy = 60.6, radius = 20;
  for (double other : {0.4, 0.7}) {
    cv::Mat fine(n * k, n * k, CV_32F);
    for (int y = 0; y < n * k; ++y)
      for (int x = 0; x < n * k; ++x) {
        const double u = (x + 0.5) / k - 0.5, v = (y + 0.5) / k - 0.5;
        const double d_disk = std::hypot(u - cx, v - cy) < radius ? 0.4 : 0;
        const double d_plane = u > 30 ? other : 0;
        fine.at<float>(y, x) = static_cast<float>(1 - (1 - d_disk) * (1 - d_plane));
      }
    cv::Mat darkness;
    cv::resize(fine, darkness, cv::Size(n, n), 0, 0, cv::INTER_AREA);
    cv::GaussianBlur(darkness, darkness, cv::Size(0, 0), 1.3);
    fitting::SilhouetteOptions so;
    const auto background = fitting::BackgroundModel::Estimate(
        std::vector<cv::Mat>(3, cv::Mat(n, n, CV_32F, cv::Scalar(1.0))), so);
    const fitting::Silhouette view = fitting::MakeSilhouette(1.0 - darkness, background, so);
    double worst = 0;
    for (int i = 0; i < 24; ++i) {
      const double a = 2 * kPi * (i + 0.5) / 24;
      const Eigen::Vector2d normal(std::cos(a), std::sin(a));
      const Eigen::Vector2d on_edge = Eigen::Vector2d(cx, cy) + radius * normal;
      for (double start : {-1.5, 1.5}) {
        const fitting::MembraneStep step =
            fitting::LocateMembraneStep(view, on_edge + start * normal, normal, 0.05);
        ASSERT_TRUE(step.found) << other << " " << a << " " << start;
        worst = std::max(worst, std::abs(step.distance_px + start));
        EXPECT_NEAR(step.step, 1 - (1 - other) * 0.6 - other, 0.06) << other << " " << a;
      }
    }
    std::printf("other membrane D %.1f: worst located edge %.3f px off\n", other, worst);
    EXPECT_LT(worst, 0.2) << other;
    // Inside the disk over the plane, and inside the plane alone: uniform, no step.
    EXPECT_FALSE(fitting::LocateMembraneStep(view, Eigen::Vector2d(cx, cy), Eigen::Vector2d(1, 0), 0.05).found);
    EXPECT_FALSE(fitting::LocateMembraneStep(view, Eigen::Vector2d(40, 10), Eigen::Vector2d(0, 1), 0.05).found);
  }
}

// On rendered frames of the E. formosa preset with its hair brim, at the true pose: where a
// wing's outline lies behind the other wing (the clap and fling), its membrane's edge
// (Morphology::membrane) lies on the step the fitter locates (measured: mean −0.22 px), and
// the hair brim's tips (the planform's outline, what the model's outline is) lie 3–9 px
// outside it. Where the wing is exposed, the membrane's edge lies on the edge the profile fit
// locates (−0.19 / +0.01 / +0.14 px at the leading edge, the trailing edge and the tip), where
// the mask's boundary lies −0.11 / +0.34 / +0.55 px off the brim's tips.
TEST(LocateMembraneStep, AHiddenMembranesEdgeLiesOnTheLocatedStepOnRenderedFrames) {
  test::RenderedInsect ins("encarsia", 416, 320);
  Morphology measured = ins.preset.morphology;
  measured.membrane = synth::MembranePlanform(measured.wing, ins.preset.appearance);
  fitting::SilhouetteOptions so;
  const auto backgrounds = ins.Backgrounds(so);
  fitting::FrameFitter fitter(ins.rig, measured, fitting::FrameFitterOptions());
  double sum = 0, sum_abs = 0, tips_sum = 0;
  int found = 0, tried = 0;
  double exposed_sum[3] = {0, 0, 0}, exposed_abs[3] = {0, 0, 0}, plain_sum[3] = {0, 0, 0};
  int exposed_n[3] = {0, 0, 0};
  for (int frame = 10; frame < 24; frame += 2) {
    const fitting::ModelParameters p = ins.Truth(frame);
    const auto images = ins.Render(frame);
    for (int c = 0; c < 3; ++c) {
      const fitting::Silhouette view =
          fitting::MakeSilhouette(images[c], backgrounds[c], so, fitter.RoiFor(p, c));
      const fitting::ProjectedModel pm = fitter.Project(p, c);
      const fitting::ImageField wing_sdf(view.wing_sdf, view.roi);
      for (int w = 0; w < 2; ++w)
        for (size_t k = 0; k < pm.wings[w].size(); ++k) {
          if (cv::pointPolygonTest(pm.wings[1 - w], pm.wings[w][k], true) < 3) {
            fitting::WingViewCost::Sample s;
            if (!fitter.MembraneStepSample(pm, view, w, k, &s)) continue;
            const Eigen::Vector2d at(pm.membranes[w][k].x, pm.membranes[w][k].y);
            const double e = s.normal.dot(at - s.target);
            const Eigen::Vector2d& xi_eta = fitter.samples().outline[k];
            const double r = measured.wing.WingLength();
            const int g = xi_eta.x() > 0.9 * r ? 2 : (xi_eta.y() < 0.02 ? 0 : 1);
            exposed_sum[g] += e;
            exposed_abs[g] += std::abs(e);
            plain_sum[g] += wing_sdf.At(double(pm.wings[w][k].x), double(pm.wings[w][k].y));
            ++exposed_n[g];
            continue;
          }
          ++tried;
          fitting::WingViewCost::Sample s;
          if (!fitter.MembraneStepSample(pm, view, w, k, &s)) continue;
          const Eigen::Vector2d at(pm.membranes[w][k].x, pm.membranes[w][k].y);
          const double e = s.normal.dot(at - s.target);  // the residual at the truth
          sum += e;
          sum_abs += std::abs(e);
          tips_sum += s.normal.dot(Eigen::Vector2d(pm.wings[w][k].x, pm.wings[w][k].y) - at);
          ++found;
        }
    }
  }
  std::printf("%d of %d hidden outline points with a located step; residual at the truth mean "
              "%.3f px, mean |e| %.3f px; hair tips %.2f px outside the membrane's edge\n",
              found, tried, sum / found, sum_abs / found, tips_sum / found);
  // Exposed (clear of the other wing and the body): the membrane's edge located by the
  // profile fit, against the wing mask's SDF at the hair tips (what the outline term fits to
  // zero), on the leading edge, the trailing edge and the tip (beyond 0.9 R).
  const char* names[3] = {"leading edge", "trailing edge", "tip"};
  for (int g = 0; g < 3; ++g) {
    ASSERT_GT(exposed_n[g], 40) << names[g];
    exposed_sum[g] /= exposed_n[g];
    plain_sum[g] /= exposed_n[g];
    std::printf("exposed %s: %d points, membrane edge residual mean %.3f px (|e| %.3f); the "
                "mask's SDF at the hair tips %.3f px\n",
                names[g], exposed_n[g], exposed_sum[g], exposed_abs[g] / exposed_n[g], plain_sum[g]);
    EXPECT_NEAR(exposed_sum[g], 0.0, 0.3) << names[g];
  }
  // The brim is longest at the trailing edge and the tip, and shrinks in the mask there the
  // most: the outline term turned the wing about its span. The membrane's edge does not.
  EXPECT_GT(plain_sum[1] - plain_sum[0], 0.3);
  EXPECT_LT(std::abs(exposed_sum[1] - exposed_sum[0]), plain_sum[1] - plain_sum[0] - 0.15);
  ASSERT_GT(found, 30);
  EXPECT_NEAR(sum / found, 0.0, 0.3);
  EXPECT_LT(sum_abs / found, 0.6);
  EXPECT_GT(tips_sum / found, 2.0);
}

}  // namespace
}  // namespace wingbeat
