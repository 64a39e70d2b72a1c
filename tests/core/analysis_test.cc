// The analysis chain on an analytic insect: β, n, Φ, J and the smooth series recovered.

#include "core/analysis.h"

#include <random>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

constexpr double kFps = 10000, kFreq = 361, kBetaDeg = 28;

double PhiDeg(double u) { return 4 + 72 * std::cos(2 * kPi * u) + 5 * std::cos(4 * kPi * u); }
double ThetaDeg(double u) { return 8 * std::sin(4 * kPi * u) * std::sin(2 * kPi * u); }
double PsiDeg(double u) { return 90 + 50 * std::sin(2 * kPi * u + 0.3); }
double DmOverR(double u) { return 0.05 + 0.04 * std::cos(2 * kPi * u); }

Morphology TestMorphology() {
  nlohmann::json j = {
      {"wing", {{"planform_xi_eta_mm", {{0, -0.02}, {0.61, -0.02}, {0.61, 0.21}, {0, 0.21}}}}},
      {"body",
       {{"head_b", {-0.35, 0, 0}},
        {"abdomen_tip_b", {0.45, 0, 0}},
        {"left_hinge_b", {0, -0.105, 0}},
        {"right_hinge_b", {0, 0.105, 0}}}}};
  return Morphology::FromJson(j, "test morphology");
}

// Frames of an insect flying at velocity v, stroke plane at β, stored relative to β_ref = 0
// like the fitter stores them.
KinematicSeries MakeSeries(int frames, double noise_deg, unsigned seed, const Eigen::Vector3d& v) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, noise_deg);
  KinematicSeries s;
  s.source = "test";
  s.frame_rate_hz = kFps;
  s.wing_length_mm = 0.61;
  s.beta_ref = 0;
  const Eigen::Matrix3d body_rot =
      WorldFromBodyRotation<double>({DegToRad(30.0), DegToRad(40.0), 0.0}, Eigen::Vector3d::UnitZ());
  for (int i = 0; i < frames; ++i) {
    FrameKinematics f;
    f.frame = i;
    f.time_s = i / kFps;
    f.valid = true;
    f.world_from_body = Rigid3d(Eigen::Quaterniond(body_rot), v * f.time_s);
    const double u = 0.2 + kFreq * f.time_s;
    for (Side side : {Side::kRight, Side::kLeft}) {
      const auto axes = WingAxesInInsect(DegToRad(PhiDeg(u) + noise(rng)),
                                         DegToRad(ThetaDeg(u) + noise(rng)),
                                         DegToRad(PsiDeg(u) + noise(rng)), DegToRad(kBetaDeg), side);
      const auto at_ref = WingAnglesFromAxesInInsect<double>(axes.e_r, axes.e_c, 0.0, side);
      WingFrame& w = f.Wing(side);
      w.valid = true;
      w.phi = at_ref.phi;
      w.theta = at_ref.theta;
      w.psi = at_ref.psi;
      w.d_max_mm = DmOverR(u) * 0.61;
    }
    s.frames.push_back(f);
  }
  return s;
}

TEST(Analysis, RecoversStrokePlaneFrequencyAmplitudeAndAdvanceRatio) {
  const Eigen::Vector3d v(-20, 0, 60);  // mm/s: slow ascent
  KinematicSeries s = MakeSeries(200, 0.3, 7, v);
  s.frames[90].valid = false;  // a flagged frame is a gap
  const Morphology m = TestMorphology();
  AnalysisOptions opt;
  const AnalysisResult r = Analyse(s, m, opt);
  EXPECT_NEAR(RadToDeg(r.beta), kBetaDeg, 0.5);
  ASSERT_EQ(r.wings[0].wingbeats.size(), 6u);
  EXPECT_NEAR(r.numbers.frequency_hz / kFreq, 1.0, 0.005);
  // Φ of PhiDeg: max 4 + 72 + 5 = 81 at u = 0, min 4 − 72 + 5 = −63 at u = 0.5 → 144°.
  EXPECT_NEAR(r.numbers.amplitude_deg, 144.0, 0.5);
  const double j_true = v.norm() * 1e-3 / (2 * DegToRad(144.0) * kFreq * 0.61e-3);
  EXPECT_NEAR(r.numbers.advance_ratio, j_true, 0.01);
  EXPECT_NEAR(r.body.body_angle.mean, 40.0, 1e-6);
  // Smooth φ at β against the truth, with its derivative.
  double err = 0, derr = 0, dref = 0;
  int cnt = 0;
  for (double t = r.wings[0].wingbeats.front().t_start; t < r.wings[0].wingbeats.back().t_end;
       t += 1e-5) {
    const double u = 0.2 + kFreq * t;
    const SmoothValue sv = r.Smooth(r.wings[0].phi, t);
    const double d_true = -2 * kPi * kFreq * (72 * std::sin(2 * kPi * u) + 10 * std::sin(4 * kPi * u));
    err += std::pow(sv.value - PhiDeg(u), 2);
    derr += std::pow(sv.d1 - d_true, 2);
    dref += d_true * d_true;
    ++cnt;
  }
  EXPECT_LT(std::sqrt(err / cnt), 0.4);
  EXPECT_LT(std::sqrt(derr / dref), 0.05);
  // Mean curve over t/T starts at the foremost position.
  EXPECT_NEAR(r.wings[0].phi.curve_mean.front(), 81.0, 1.0);
  EXPECT_NEAR(r.wings[1].psi.curve_mean[50], PsiDeg(0.5), 1.0);
  EXPECT_NEAR(r.wings[1].dm_over_r.curve_mean[0], DmOverR(0), 1e-3);
}

TEST(Analysis, JsonHoldsSummaryAndRoundTripOfSeries) {
  const KinematicSeries s = MakeSeries(200, 0.0, 1, Eigen::Vector3d(0, 0, 30));
  test::ScratchDir dir("analysis_json");
  s.Save(dir / "fits.json");
  const KinematicSeries back = KinematicSeries::Load(dir / "fits.json");
  ASSERT_EQ(back.frames.size(), s.frames.size());
  for (size_t i = 0; i < s.frames.size(); ++i) {
    EXPECT_NEAR(back.frames[i].Wing(Side::kLeft).psi, s.frames[i].Wing(Side::kLeft).psi, 1e-12);
    EXPECT_NEAR(back.frames[i].Wing(Side::kRight).d_max_mm,
                s.frames[i].Wing(Side::kRight).d_max_mm, 1e-12);
    EXPECT_TRUE(back.frames[i].world_from_body.rotation.isApprox(s.frames[i].world_from_body.rotation, 1e-12));
  }
  const AnalysisResult r = Analyse(back, TestMorphology(), AnalysisOptions());
  const nlohmann::json j = r.ToJson();
  EXPECT_EQ(j["summary"]["wingbeats_per_wing"], 6);
  EXPECT_NEAR(j["summary"]["Re"].get<double>(), r.numbers.reynolds, 1e-12);
  EXPECT_NE(r.SummaryTable().find("Re"), std::string::npos);
  s.SaveCsv(dir / "fits.csv");
  EXPECT_TRUE(std::filesystem::file_size(dir / "fits.csv") > 1000);
}

TEST(Analysis, TooShortOrEmptyRecordsFailClearly) {
  KinematicSeries s = MakeSeries(40, 0.0, 1, Eigen::Vector3d::Zero());  // 1.4 wingbeats
  EXPECT_THROW(Analyse(s, TestMorphology(), AnalysisOptions()), Error);
  for (auto& f : s.frames) f.valid = false;
  EXPECT_THROW(Analyse(s, TestMorphology(), AnalysisOptions()), Error);
}

}  // namespace
}  // namespace wingbeat
