// The benchmark's randomized conditions: deterministic per seed, within the stated ranges,
// varied, and dev and test seed sets disjoint.

#include "synth/random_scenario.h"

#include <algorithm>
#include <set>

#include <gtest/gtest.h>

#include "core/error.h"

namespace wingbeat::synth {
namespace {

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return RadToDeg(std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)));
}

TEST(RandomScenario, DeterministicPerSeedAndDifferentAcrossSeeds) {
  const RandomScenario a = DrawScenario(1000), b = DrawScenario(1000), c = DrawScenario(1001);
  EXPECT_EQ(a.values.ToJson(), b.values.ToJson());
  EXPECT_EQ(a.recording.custom_preset->kinematics.ToJson(), b.recording.custom_preset->kinematics.ToJson());
  EXPECT_EQ(a.recording.custom_preset->morphology.ToJson(), b.recording.custom_preset->morphology.ToJson());
  EXPECT_EQ(a.recording.seed, b.recording.seed);
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(a.recording.camera_offsets[i].axis_turn_rad, b.recording.camera_offsets[i].axis_turn_rad);
  EXPECT_NE(a.values.ToJson(), c.values.ToJson());
  EXPECT_NE(a.recording.seed, c.recording.seed);
}

TEST(RandomScenario, DrawsStayWithinTheStatedRanges) {
  const ScenarioRanges& rg = DefaultScenarioRanges();
  std::vector<uint64_t> seeds = BenchmarkSeeds(BenchmarkSet::kTest);
  for (uint64_t s = 1000; s < 1016; ++s) seeds.push_back(s);
  std::set<std::string> kinds, planforms;
  std::set<int> formations, bits;
  for (uint64_t seed : seeds) {
    SCOPED_TRACE(seed);
    const RandomScenario sc = DrawScenario(seed);
    const ScenarioValues& v = sc.values;
    const SynthRecordingOptions& o = sc.recording;
    kinds.insert(v.kinematics);
    planforms.insert(v.planform);
    formations.insert(static_cast<int>(v.formation));
    bits.insert(v.bit_depth);
    EXPECT_TRUE(rg.led_dn.Contains(o.imaging.background_level * 255));
    EXPECT_TRUE(rg.vignetting.Contains(o.imaging.vignetting));
    EXPECT_TRUE(rg.blur_px.Contains(o.imaging.blur_sigma_px));
    EXPECT_TRUE(rg.noise_dn.Contains(v.noise_dn));
    // The noise on the background is the drawn one (8-bit DN; ×16 at 12 bits).
    const double scale = o.imaging.FullScale() / 255.0;
    EXPECT_NEAR(o.imaging.NoiseStdDn(v.led_dn * scale) / scale, v.noise_dn, 1e-9);
    EXPECT_TRUE(rg.dust_spots.Contains(o.imaging.dust_spots));
    EXPECT_TRUE(rg.defocus_px_per_mm.Contains(o.defocus_px_per_mm));
    EXPECT_LE(o.focus_offset_mm.norm(), 0.3 + 1e-12);
    const Preset& p = *o.custom_preset;
    EXPECT_TRUE(rg.membrane_contrast.Contains(1 - p.appearance.membrane_transmittance));
    EXPECT_TRUE(rg.body_transmittance.Contains(p.appearance.body_transmittance));
    EXPECT_TRUE(rg.hair_brim_r.Contains(v.hair_brim_r));
    EXPECT_EQ(p.appearance.draw_hairs, v.hair_brim_r > 0);
    EXPECT_NO_THROW(p.appearance.Check());
    EXPECT_NO_THROW(InsectRenderer(p.morphology, p.appearance, o.imaging));  // the membrane too
    EXPECT_NEAR(p.morphology.wing.WingLength(), v.wing_length_mm, 1e-9);
    EXPECT_TRUE(rg.wing_length_mm.Contains(v.wing_length_mm));
    EXPECT_NEAR(v.wing_length_mm * v.wing_length_mm / p.morphology.wing.Area(), v.aspect_ratio, 0.02);
    const BodyAngles<double> a = p.kinematics.BodyAnglesAt(0);
    EXPECT_TRUE(rg.body_angle_deg.Contains(p.kinematics.body.body_angle_deg));
    EXPECT_TRUE(rg.roll_deg.Contains(RadToDeg(a.roll)));
    EXPECT_TRUE(rg.yaw_rate_deg_s.Contains(p.kinematics.body.yaw_rate_deg_s));
    EXPECT_TRUE(rg.advance_ratio.Contains(AdvanceRatio(p.kinematics, v.wing_length_mm) - 1e-9));
    // Each camera: off its nominal axis by the drawn angle (≤ 15°), rolled and aimed within range.
    const SynthScene scene = MakeSynthScene(o);
    RigOptions nominal{o.width, o.height, scene.view_centre_W};
    nominal.pixel_size_mm = o.pixel_size_mm;
    const CameraRig rig0 = PresetRig(nominal);
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3d aim = scene.view_centre_W + o.camera_offsets[c].aim_offset_mm;
      const double off = AngleDeg(scene.rig.cameras[c].CenterInWorld() - aim,
                                  rig0.cameras[c].CenterInWorld() - scene.view_centre_W);
      EXPECT_NEAR(off, v.camera_off_axis_deg[c], 1e-6);
      EXPECT_TRUE(rg.camera_off_axis_deg.Contains(off + 1e-9));
      EXPECT_TRUE(rg.camera_roll_deg.Contains(o.camera_offsets[c].roll_deg));
      EXPECT_LE(o.camera_offsets[c].aim_offset_mm.norm(), 0.3 + 1e-12);
    }
    EXPECT_NO_THROW(o.Check());
  }
  // Both kinematics, planforms and image-formation models occur, and both bit depths.
  EXPECT_EQ(kinds.size(), 2u);
  EXPECT_EQ(planforms.size(), 2u);
  EXPECT_EQ(formations.size(), 2u);
  EXPECT_EQ(bits.size(), 2u);
}

TEST(RandomScenario, DevAndTestSetsAreDisjoint) {
  const std::vector<uint64_t> dev = BenchmarkSeeds(BenchmarkSet::kDev);
  const std::vector<uint64_t> test = BenchmarkSeeds(BenchmarkSet::kTest);
  EXPECT_GE(test.size(), 16u);
  EXPECT_GE(dev.size(), test.size());
  const std::set<uint64_t> d(dev.begin(), dev.end()), t(test.begin(), test.end());
  EXPECT_EQ(d.size(), dev.size());
  EXPECT_EQ(t.size(), test.size());
  for (uint64_t s : test) EXPECT_EQ(d.count(s), 0u) << s;
  for (uint64_t s : QuickSeeds()) EXPECT_EQ(d.count(s), 1u) << s;  // CI runs dev recordings
  EXPECT_EQ(BenchmarkSetFromName("dev"), BenchmarkSet::kDev);
  EXPECT_EQ(BenchmarkSetFromName("test"), BenchmarkSet::kTest);
  EXPECT_THROW(BenchmarkSetFromName("train"), Error);
}

}  // namespace
}  // namespace wingbeat::synth
