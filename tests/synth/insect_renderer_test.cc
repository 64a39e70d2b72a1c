#include "synth/insect_renderer.h"

#include <cmath>

#include <gtest/gtest.h>

#include "synth/presets.h"
#include "tests/synth/synth_test_support.h"

namespace wingbeat::synth {
namespace {

using render_test::DownCamera;
ImagingOptions Clean() { return render_test::CleanImaging(); }

InsectAppearance Only(bool body, bool wings) {
  InsectAppearance a;
  a.draw_body = body;
  a.draw_wings = wings;
  a.draw_hairs = false;
  a.draw_vein = false;
  a.draw_appendages = false;
  return a;
}

// One right wing at the world origin (insect frame = W), the left one far out of view.
InsectState WingOnly(double phi, double theta, double psi, double dm) {
  InsectState s;
  s.world_from_body = Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, -50));
  for (int i = 0; i < 2; ++i) {
    WingState& w = s.wings[i];
    w.side = i == 0 ? Side::kRight : Side::kLeft;
    w.phi = DegToRad(phi);
    w.theta = DegToRad(theta);
    w.psi = DegToRad(psi);
    w.d_max_mm = dm;
    w.axes_W = WingAxesInInsect(w.phi, w.theta, w.psi, 0.0, w.side);
    w.base_W = i == 0 ? Eigen::Vector3d(0, -0.3, 0) : Eigen::Vector3d(0, 0, 1000);
  }
  return s;
}

double ProjectedOutlineArea(const Camera& cam, const Morphology& m, const WingState& w) {
  const auto& o = m.wing.outline();
  double a2 = 0;
  for (size_t i = 0; i < o.size(); ++i) {
    const Eigen::Vector2d p = cam.Project(w.SurfacePoint(o[i].x(), o[i].y(), m.wing.WingLength()));
    const auto& q0 = o[(i + 1) % o.size()];
    const Eigen::Vector2d q = cam.Project(w.SurfacePoint(q0.x(), q0.y(), m.wing.WingLength()));
    a2 += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * std::abs(a2);
}

int CountBelow(const cv::Mat& t, double level) {
  int n = 0;
  for (int y = 0; y < t.rows; ++y)
    for (int x = 0; x < t.cols; ++x) n += t.at<float>(y, x) < level;
  return n;
}

TEST(InsectRenderer, EllipsoidCentroidLandsOnTheProjectedCentre) {
  Morphology m = EncarsiaMorphology();
  Ellipsoid e;
  e.center_b = {0.05, -0.02, 0.01};
  e.semi_axes = {0.12, 0.07, 0.05};
  e.body_from_ellipsoid = Eigen::AngleAxisd(0.6, Eigen::Vector3d(0.3, 0.2, 1).normalized());
  m.body.ellipsoids = {e};
  const InsectRenderer r(m, Only(true, false), Clean());
  InsectState s = WingOnly(0, 0, 0, 0);
  s.world_from_body = Rigid3d(Eigen::Matrix3d(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY())),
                              Eigen::Vector3d(0.3, -0.2, 0.1));
  const Camera cam = DownCamera();
  cv::Mat t;
  const cv::Rect roi = r.RenderTransmittance(cam, {s}, &t);
  ASSERT_FALSE(roi.empty());
  double sum = 0, su = 0, sv = 0;
  for (int y = 0; y < t.rows; ++y)
    for (int x = 0; x < t.cols; ++x) {
      const double d = 1.0 - t.at<float>(y, x);
      sum += d;
      su += d * (x + roi.x);
      sv += d * (y + roi.y);
    }
  const Eigen::Vector2d expect = cam.Project(s.world_from_body * e.center_b);
  EXPECT_LT((Eigen::Vector2d(su / sum, sv / sum) - expect).norm(), 0.3);
  // Dark and nearly opaque: the darkest pixel transmits the body's transmittance.
  double tmin;
  cv::minMaxLoc(t, &tmin, nullptr);
  EXPECT_NEAR(tmin, r.appearance().body_transmittance, 1e-3);
}

TEST(InsectRenderer, WingDarkensItsProjectedAreaFaceOnObliqueAndEdgeOn) {
  const Morphology m = EncarsiaMorphology();
  const InsectRenderer r(m, Only(false, true), Clean());
  const Camera cam = DownCamera();
  const double tw = r.appearance().membrane_transmittance;
  double face_area = 0;
  for (double psi : {0.0, 60.0, 90.0}) {
    const InsectState s = WingOnly(0, 0, psi, 0);
    // Half-way between clear and the membrane's own (obliquity-darkened) level.
    const double c = std::max(std::abs(std::cos(DegToRad(psi))), 0.27);
    const double threshold = 1.0 - 0.5 * (1.0 - std::pow(tw, 1.0 / c));
    cv::Mat t;
    r.RenderTransmittance(cam, {s}, &t);
    const double expect = ProjectedOutlineArea(cam, m, s.wings[0]);
    const int dark = CountBelow(t, threshold);
    if (psi == 0.0) {
      face_area = expect;
      EXPECT_GT(expect, 1500);  // ≈ 0.14 mm² at 8 µm/px ≈ 2200 px
      EXPECT_NEAR(dark / expect, 1.0, 0.03);
    } else if (psi == 60.0) {
      EXPECT_NEAR(expect / face_area, 0.5, 0.02);  // foreshortened by cos 60°
      EXPECT_NEAR(dark / expect, 1.0, 0.04);
    } else {
      EXPECT_LT(expect, 0.02 * face_area);  // edge-on: almost nothing
      EXPECT_LT(dark, 0.03 * face_area);
    }
  }
}

TEST(InsectRenderer, BentWingFoldsInProjection) {
  const Morphology m = EncarsiaMorphology();
  const InsectRenderer r(m, Only(false, true), Clean());
  const Camera cam = DownCamera();
  // Edge-on along the chord, a bent wing is seen as a curve, not a line: it darkens more.
  const InsectState flat = WingOnly(0, 0, 90, 0), bent = WingOnly(0, 0, 90, 0.08);
  cv::Mat tf, tb;
  r.RenderTransmittance(cam, {flat}, &tf);
  r.RenderTransmittance(cam, {bent}, &tb);
  EXPECT_GT(cv::sum(1.0 - tb)[0], 1.5 * cv::sum(1.0 - tf)[0]);
}

// The hindwing fold (§6b): seen from above a face-on wing whose hindwing folds dorsally by γ,
// the dark silhouette is the projected folded outline (the forewing as it was, the hindwing
// foreshortened by cos γ, edge-on at 90°), and matches the unfolded wing at γ = 0.
TEST(InsectRenderer, FoldedWingDarkensTheProjectedFoldedOutline) {
  Morphology m = EncarsiaMorphology();
  m.hindwing_boundary = DefaultHindwingBoundary(m.wing);
  const InsectRenderer r(m, Only(false, true), Clean());
  const Camera cam = DownCamera();
  const double tw = r.appearance().membrane_transmittance;
  const double threshold = 1.0 - 0.5 * (1.0 - tw);
  const double wl = m.wing.WingLength();
  const auto outline = OutlineSplitAtHindwingBoundary(m.wing.outline(), *m.hindwing_boundary);
  auto folded_area = [&](const WingState& w) {
    double a2 = 0;
    for (size_t i = 0; i < outline.size(); ++i) {
      const auto& p0 = outline[i];
      const auto& q0 = outline[(i + 1) % outline.size()];
      const Eigen::Vector2d p = cam.Project(w.SurfacePoint(p0.x(), p0.y(), wl));
      const Eigen::Vector2d q = cam.Project(w.SurfacePoint(q0.x(), q0.y(), wl));
      a2 += p.x() * q.y() - q.x() * p.y();
    }
    return 0.5 * std::abs(a2);
  };
  const double flat_area = ProjectedOutlineArea(cam, m, WingOnly(0, 0, 0, 0).wings[0]);
  double previous = 2 * flat_area;
  for (double gamma_deg : {0.0, 45.0, 70.0, 90.0}) {
    InsectState s = WingOnly(0, 0, 0, 0.02);
    s.wings[0].gamma = DegToRad(gamma_deg);
    s.wings[0].fold = m.Fold(s.wings[0].gamma);
    cv::Mat t;
    r.RenderTransmittance(cam, {s}, &t);
    const double expect = folded_area(s.wings[0]);
    const int dark = CountBelow(t, threshold);
    // Steeply folded, the hindwing is dark (seen obliquely) and narrow: its partly covered
    // edge pixels count whole, a few per cent of the area.
    EXPECT_NEAR(dark / expect, 1.0, gamma_deg < 60 ? 0.03 : 0.05) << "gamma " << gamma_deg;
    EXPECT_LT(expect, previous) << "gamma " << gamma_deg;  // folding shrinks the silhouette
    previous = expect;
    if (gamma_deg == 0.0) {
      EXPECT_NEAR(expect / flat_area, 1.0, 0.02);
    }
  }
  EXPECT_LT(previous, 0.9 * flat_area);  // at 90° the hindwing is seen edge-on
}

TEST(InsectRenderer, MembraneTransmittanceIsHonoured) {
  const Morphology m = EncarsiaMorphology();
  InsectAppearance a = Only(false, true);
  a.membrane_transmittance = 0.55;
  const InsectRenderer r(m, a, Clean());
  const Camera cam = DownCamera();
  const InsectState s = WingOnly(0, 0, 0, 0);
  cv::Mat signal;
  const cv::Mat img = r.RenderFrame(cam, {s}, 7, &signal);
  // Mid-blade: ξ = 0.62 R on the chord's middle.
  double lo, hi;
  const double r0 = m.wing.WingLength();
  ASSERT_TRUE(m.wing.ChordAt(0.62 * r0, &lo, &hi));
  const Eigen::Vector2d px = cam.Project(s.wings[0].SurfacePoint(0.62 * r0, 0.5 * (lo + hi), r0));
  const float inside = signal.at<float>(static_cast<int>(std::round(px.y())), static_cast<int>(std::round(px.x())));
  const float background = signal.at<float>(5, 5);
  EXPECT_NEAR(inside / background, 0.55, 0.005);
  EXPECT_NEAR(background, 0.8 * 255, 0.5);
  EXPECT_EQ(img.type(), CV_8U);
}

TEST(InsectRenderer, TwelveBitOutputUsesTheFullRange) {
  const Preset p = MakePreset("encarsia");
  ImagingOptions o;
  o.bit_depth = 12;
  const InsectRenderer r(p.morphology, p.appearance, o);
  KinematicsModel k = p.kinematics;
  k.body.position_mm.setZero();
  k.body.velocity_mm_s.setZero();
  const Camera cam = DownCamera();
  const cv::Mat img = r.RenderFrame(cam, k, 0.0, 3);
  ASSERT_EQ(img.type(), CV_16U);
  double lo, hi;
  cv::minMaxLoc(img, &lo, &hi);
  EXPECT_LE(hi, 4095);
  EXPECT_GT(hi, 0.8 * 4095 * 0.95);
  EXPECT_LT(lo, 0.1 * 4095);  // the dark body
  // Top rows: vignetted by 15 % × r², r² ≈ 0.28 of the half-diagonal².
  const double r2 = (137.5 * 137.5 + 2.5 * 2.5) / (0.25 * (400.0 * 400 + 300 * 300));
  EXPECT_NEAR(cv::mean(img(cv::Rect(152, 0, 100, 20)))[0], 0.8 * 4095 * (1 - 0.15 * r2), 0.01 * 4095);
}

TEST(InsectRenderer, NoiseStatisticsMatchTheModel) {
  const Morphology m = EncarsiaMorphology();
  for (int bits : {8, 12}) {
    ImagingOptions o = Clean();
    o.bit_depth = bits;
    o.noise_scale = 1.0;
    const InsectRenderer r(m, Only(false, false), o);
    const Camera cam = DownCamera();
    cv::Mat signal;
    const cv::Mat img = r.RenderFrame(cam, {WingOnly(0, 0, 0, 0)}, 99, &signal);
    cv::Mat f;
    img.convertTo(f, CV_32F);
    cv::Scalar mean, sd;
    cv::meanStdDev(f - signal, mean, sd);
    const double level = signal.at<float>(150, 200);
    const double expect = std::sqrt(std::pow(o.NoiseStdDn(level), 2) + 1.0 / 12.0);  // + rounding
    EXPECT_NEAR(sd[0] / expect, 1.0, 0.03) << bits;
    EXPECT_NEAR(mean[0], 0.0, 0.05 * expect) << bits;
    // Shot noise: darker pixels are less noisy (signal-dependent).
    EXPECT_LT(o.NoiseStdDn(0.2 * level), 0.6 * o.NoiseStdDn(level));
  }
}

TEST(InsectRenderer, MotionBlurWidensMovingEdges) {
  const Morphology m = EncarsiaMorphology();
  ImagingOptions o = Clean();
  o.shutter_s = 20e-6;
  o.motion_blur_samples = 8;
  const InsectRenderer r(m, Only(false, true), o);
  // The exposure's instants span the shutter, centred on the frame time.
  const Preset p = MakePreset("encarsia");
  const auto inst = r.ExposureInstants(p.kinematics, 1e-3);
  ASSERT_EQ(inst.size(), 8u);
  EXPECT_NEAR(inst.front().time_s, 1e-3 - 20e-6 * 7.0 / 16.0, 1e-12);
  EXPECT_NEAR(inst.back().time_s, 1e-3 + 20e-6 * 7.0 / 16.0, 1e-12);
  // A face-on wing sliding 5 px along the span-normal direction during the exposure.
  std::vector<InsectState> moving;
  for (int i = 0; i < 8; ++i) {
    InsectState s = WingOnly(0, 0, 0, 0);
    s.wings[0].base_W.x() += 0.040 * ((i + 0.5) / 8 - 0.5);
    moving.push_back(s);
  }
  const Camera cam = DownCamera();
  auto partial = [&](const std::vector<InsectState>& instants) {
    cv::Mat t;
    r.RenderTransmittance(cam, instants, &t);
    const float full = 1.0f - static_cast<float>(r.appearance().membrane_transmittance);
    int n = 0;
    for (int y = 0; y < t.rows; ++y)
      for (int x = 0; x < t.cols; ++x) {
        const float d = (1.0f - t.at<float>(y, x)) / full;
        n += d > 0.1f && d < 0.9f;
      }
    return n;
  };
  EXPECT_GT(partial(moving), 1.5 * partial({moving[4]}));
}

// Legs and antennae add dark pixels; the hair brim lies inside the planform (the seed's model
// wing is membrane + brim): with hairs the wings cover about the same pixels, but the brim
// is lighter than membrane.
TEST(InsectRenderer, LegsAntennaeAndHairsAddDarkPixels) {
  const Preset p = MakePreset("encarsia");
  KinematicsModel k = p.kinematics;
  k.body.position_mm.setZero();
  k.body.velocity_mm_s.setZero();
  const Camera cam = DownCamera();
  InsectAppearance bare = p.appearance;
  bare.draw_appendages = false;
  bare.draw_hairs = false;
  InsectAppearance legs = bare;
  legs.draw_appendages = true;
  InsectAppearance hairs = bare;
  hairs.draw_hairs = true;
  auto render = [&](const InsectAppearance& a) {
    const InsectRenderer r(p.morphology, a, Clean());
    cv::Mat tr;
    r.RenderTransmittance(cam, r.ExposureInstants(k, 0.0), &tr);
    return tr;
  };
  auto darkness = [&](const cv::Mat& tr) { return cv::sum(1.0 - tr)[0]; };
  auto covered = [&](const cv::Mat& tr) { return cv::countNonZero(tr < 0.97f); };
  const cv::Mat tr_bare = render(bare), tr_legs = render(legs), tr_hairs = render(hairs);
  EXPECT_GT(darkness(tr_legs), 1.05 * darkness(tr_bare));
  EXPECT_GT(covered(tr_legs), covered(tr_bare));
  EXPECT_LT(darkness(tr_hairs), darkness(tr_bare));
  EXPECT_NEAR(covered(tr_hairs), covered(tr_bare), 0.15 * covered(tr_bare));
}

TEST(InsectRenderer, SameSeedSameImage) {
  const Preset p = MakePreset("hover");
  const InsectRenderer r(p.morphology, p.appearance, ImagingOptions());
  KinematicsModel k = p.kinematics;
  k.body.position_mm.setZero();
  const Camera cam = DownCamera();
  const cv::Mat a = r.RenderFrame(cam, k, 1e-4, 5), b = r.RenderFrame(cam, k, 1e-4, 5),
                c = r.RenderFrame(cam, k, 1e-4, 6);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace wingbeat::synth
