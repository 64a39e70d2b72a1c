// The renderer's second image-formation model, sensor defects and depth defocus: each does what
// it states, and is off by default.

#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"
#include "synth/insect_renderer.h"
#include "synth/presets.h"
#include "tests/synth/synth_test_support.h"

namespace wingbeat::synth {
namespace {

using render_test::DownCamera;

ImagingOptions Clean() {
  ImagingOptions o = render_test::CleanImaging();
  o.blur_sigma_px = 0;
  return o;
}

InsectAppearance WingsOnly() {
  InsectAppearance a;
  a.draw_body = false;
  a.draw_vein = false;
  a.draw_appendages = false;
  a.draw_hairs = false;
  return a;
}

// The right wing at the origin turned by ψ about its span (the left one far away).
InsectState Wing(double psi_deg) {
  InsectState s;
  s.world_from_body = Rigid3d(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, -50));
  for (int i = 0; i < 2; ++i) {
    WingState& w = s.wings[i];
    w.side = i == 0 ? Side::kRight : Side::kLeft;
    w.psi = DegToRad(psi_deg);
    w.axes_W = WingAxesInInsect(0.0, 0.0, w.psi, 0.0, w.side);
    w.base_W = i == 0 ? Eigen::Vector3d(0, -0.3, 0) : Eigen::Vector3d(0, 0, 1000);
  }
  return s;
}

// Transmittance at the middle of the blade (ξ = 0.62 R).
double MidBlade(const InsectRenderer& r, const InsectState& s) {
  const Camera cam = DownCamera();
  const Planform& p = r.morphology().wing;
  double lo, hi;
  const double len = p.WingLength();
  EXPECT_TRUE(p.ChordAt(0.62 * len, &lo, &hi));
  const Eigen::Vector2d px = cam.Project(s.wings[0].SurfacePoint(0.62 * len, 0.5 * (lo + hi), len));
  cv::Mat t;
  const cv::Rect roi = r.RenderTransmittance(cam, {s}, &t);
  return t.at<float>(static_cast<int>(std::round(px.y())) - roi.y,
                     static_cast<int>(std::round(px.x())) - roi.x);
}

TEST(ImageFormation, SaturatingAbsorptionFollowsItsLaw) {
  InsectAppearance a = WingsOnly();
  a.formation = ImageFormation::kSaturating;
  a.membrane_transmittance = 0.7;
  a.membrane_max_darkening = 0.6;
  const InsectRenderer r(EncarsiaMorphology(), a, Clean());
  const double k = -std::log(1 - 0.3 / 0.6);
  for (double psi : {0.0, 60.0, 80.0}) {
    const double c = std::cos(DegToRad(psi));
    EXPECT_NEAR(MidBlade(r, Wing(psi)), 1 - 0.6 * (1 - std::exp(-k / c)), 0.01) << psi;
  }
  // The layered model at 80°: 0.7^(1/cos 80°) = 0.13, far darker than the saturating 0.42.
  InsectAppearance b = a;
  b.formation = ImageFormation::kLayered;
  b.membrane_min_transmittance = 0.05;
  const InsectRenderer layered(EncarsiaMorphology(), b, Clean());
  EXPECT_NEAR(MidBlade(layered, Wing(80)), std::pow(0.7, 1 / std::cos(DegToRad(80))), 0.01);
  b.membrane_max_darkening = 0.2;  // unused by the layered model, so not checked
  EXPECT_NO_THROW(b.Check());
  a.membrane_max_darkening = 0.2;  // below the face-on darkening
  EXPECT_THROW(a.Check(), Error);
}

TEST(ImageFormation, HairLinesArePixelWideLinesOfTheirOwnOpacity) {
  InsectAppearance a = WingsOnly();
  a.draw_hairs = true;
  a.formation = ImageFormation::kSaturating;
  const Morphology m = EncarsiaMorphology();
  const Camera cam = DownCamera();
  auto darkness = [&](const InsectAppearance& ap) {
    cv::Mat t;
    InsectRenderer(m, ap, Clean()).RenderTransmittance(cam, {Wing(0)}, &t);
    return cv::sum(1.0 - t)[0];
  };
  InsectAppearance none = a;  // the same membrane (inside the brim), hairs all but clear
  none.hair_line_opacity = 1e-9;
  const double base = darkness(none), lines = darkness(a) - base;
  EXPECT_GT(lines, 100);  // the brim: hundreds of hair pixels
  // Lines are one pixel wide whatever the hairs' diameter (fibres thicken with it) ...
  InsectAppearance thick = a;
  thick.hair_diameter_mm = 0.004;
  EXPECT_NEAR(darkness(thick) - base, lines, 1e-6 * lines);
  InsectAppearance fibres = thick;
  fibres.formation = ImageFormation::kLayered;
  InsectAppearance thin = fibres;
  thin.hair_diameter_mm = 0.001;
  EXPECT_GT(darkness(fibres), darkness(thin) + 20);
  // ... and darken with their opacity.
  InsectAppearance faint = a;
  faint.hair_line_opacity = 0.1;
  EXPECT_LT(darkness(faint) - base, 0.6 * lines);
}

TEST(ImageFormation, SensorDefectsAreFixedPerCameraAndOffByDefault) {
  ImagingOptions o = Clean();
  const Backlight light = MakeBacklight(200, 120, 100, 60, o, 1);
  const cv::Mat none = ComposeFrame(200, 120, light, cv::Mat(), cv::Rect(), o, 3, nullptr, SensorSeed("cam1"));
  EXPECT_EQ(cv::countNonZero(none != static_cast<int>(std::nearbyint(0.8 * 255))), 0);
  o.pixel_gain_std = 0.01;
  o.column_offset_std = 2.0 / 255;
  o.dust_spots = 5;
  o.dust_max_darkening = 0.3;
  cv::Mat s1, s1b, s2;
  ComposeFrame(200, 120, light, cv::Mat(), cv::Rect(), o, 3, &s1, SensorSeed("cam1"));
  ComposeFrame(200, 120, light, cv::Mat(), cv::Rect(), o, 9, &s1b, SensorSeed("cam1"));
  ComposeFrame(200, 120, light, cv::Mat(), cv::Rect(), o, 3, &s2, SensorSeed("cam2"));
  EXPECT_EQ(cv::norm(s1, s1b, cv::NORM_INF), 0.0);  // the same camera: the same pattern
  EXPECT_GT(cv::norm(s1, s2, cv::NORM_INF), 1.0);
  double lo, hi;
  cv::minMaxLoc(s1, &lo, &hi);
  EXPECT_LT(lo, 0.8 * 255 * 0.9);  // a dust shadow
  cv::Scalar mean, sd;
  cv::meanStdDev(s1, mean, sd);
  EXPECT_GT(sd[0], 1.0);
}

TEST(ImageFormation, DefocusGrowsWithDepthFromTheFocus) {
  InsectRenderer r(EncarsiaMorphology(), WingsOnly(), Clean());
  const Camera cam = DownCamera();
  const InsectState s = Wing(0);  // body origin at z = −50: 250 mm from the camera
  EXPECT_EQ(r.BlurSigmaPx(cam, {s}), 0.0);
  r.SetDefocus(Eigen::Vector3d(0, 0, -49), 1.5);  // focused 1 mm nearer
  EXPECT_NEAR(r.BlurSigmaPx(cam, {s}), 1.5, 1e-9);
  EXPECT_THROW(r.SetDefocus(Eigen::Vector3d::Zero(), -1), Error);
}

}  // namespace
}  // namespace wingbeat::synth
