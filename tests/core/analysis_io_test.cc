// Exports of an analysis: kinematics.json round trip, CSVs, CFD resampling, DLTdv xyzpts and
// the synthetic-truth reader, on an analytic insect.

#include "core/analysis_io.h"

#include <algorithm>
#include <fstream>
#include <random>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/analysis.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/truth_io.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

constexpr double kFps = 10000, kFreq = 361, kBetaDeg = 24;

double PhiDeg(double u) { return 4 + 72 * std::cos(2 * kPi * u) + 5 * std::sin(4 * kPi * u); }
double ThetaDeg(double u) { return 10 * std::sin(2 * kPi * u); }
double PsiDeg(double u) { return 95 + 50 * std::sin(2 * kPi * u + 0.4); }
double DmOverR(double u) { return 0.05 + 0.03 * std::cos(2 * kPi * u); }
double GammaDeg(double u) { return 20 + 20 * std::cos(2 * kPi * (u - 0.1)); }  // §6b fold

Morphology TestMorphology() {
  nlohmann::json j = {
      {"wing", {{"planform_xi_eta_mm", {{0, -0.02}, {0.6, -0.02}, {0.6, 0.2}, {0, 0.2}}}}},
      {"body",
       {{"head_b", {-0.3, 0, -0.02}},
        {"abdomen_tip_b", {0.45, 0, -0.02}},
        {"left_hinge_b", {0, -0.1, 0}},
        {"right_hinge_b", {0, 0.1, 0}}}}};
  return Morphology::FromJson(j, "test morphology");
}

KinematicSeries MakeSeries(int frames, double noise_deg, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, noise_deg);
  KinematicSeries s;
  s.source = "test";
  s.frame_rate_hz = kFps;
  s.wing_length_mm = 0.6;
  s.beta_ref = DegToRad(10.0);  // not the true plane: the analysis re-expresses
  const Eigen::Matrix3d rot =
      WorldFromBodyRotation<double>({DegToRad(-20.0), DegToRad(45.0), 0.0}, Eigen::Vector3d::UnitZ());
  for (int i = 0; i < frames; ++i) {
    FrameKinematics f;
    f.frame = 100 + i;
    f.time_s = i / kFps;
    f.valid = true;
    f.world_from_body = Rigid3d(Eigen::Quaterniond(rot), Eigen::Vector3d(1, 2, 3 + 0.05 * f.time_s * 1e3));
    const double u = 0.3 + kFreq * f.time_s;
    for (Side side : {Side::kRight, Side::kLeft}) {
      const auto axes = WingAxesInInsect(DegToRad(PhiDeg(u) + noise(rng)),
                                         DegToRad(ThetaDeg(u) + noise(rng)),
                                         DegToRad(PsiDeg(u) + noise(rng)), DegToRad(kBetaDeg), side);
      const auto at_ref = WingAnglesFromAxesInInsect<double>(axes.e_r, axes.e_c, s.beta_ref, side);
      WingFrame& w = f.Wing(side);
      w.valid = true;
      w.phi = at_ref.phi;
      w.theta = at_ref.theta;
      w.psi = at_ref.psi;
      w.d_max_mm = DmOverR(u) * 0.6;
      w.gamma = DegToRad(GammaDeg(u));
    }
    s.frames.push_back(f);
  }
  return s;
}

// φ of the test motion re-expressed in a plane β (deg): the right wing's true axes at kBetaDeg.
double PhiInPlaneDeg(double u, double beta_deg) {
  const auto axes = WingAxesInInsect(DegToRad(PhiDeg(u)), DegToRad(ThetaDeg(u)),
                                     DegToRad(PsiDeg(u)), DegToRad(kBetaDeg), Side::kRight);
  return RadToDeg(
      WingAnglesFromAxesInInsect<double>(axes.e_r, axes.e_c, DegToRad(beta_deg), Side::kRight).phi);
}

// §4 on the analytic motion: the least-squares line through the tip at the minimum and the
// maximum of X over a wingbeat (a scan, then golden section).
double RuleBetaDeg() {
  auto tip = [](double u) {
    const auto a = WingAxesInInsect(DegToRad(PhiDeg(u)), DegToRad(ThetaDeg(u)), 0.0,
                                    DegToRad(kBetaDeg), Side::kRight);
    return Eigen::Vector2d(a.e_r.x(), a.e_r.z());
  };
  std::vector<Eigen::Vector2d> points;
  for (double sign : {1.0, -1.0}) {
    auto f = [&](double u) { return sign * tip(u).x(); };
    double best = 0;
    for (int i = 0; i < 2000; ++i)
      if (f(i / 2000.0) < f(best)) best = i / 2000.0;
    double a = best - 1e-3, b = best + 1e-3;
    for (int it = 0; it < 60; ++it) {
      const double c = b - 0.618034 * (b - a), d = a + 0.618034 * (b - a);
      if (f(c) < f(d)) b = d; else a = c;
    }
    points.push_back(tip(0.5 * (a + b)));
  }
  const Eigen::Vector2d d = points[1] - points[0];
  return RadToDeg(std::atan(-d.y() / d.x()));
}

// Structural equality; numbers equal to `rel` relative (degree ↔ radian conversions round to the
// last bit).
void ExpectJsonNear(const nlohmann::json& a, const nlohmann::json& b, const std::string& where,
                    double rel, int* mismatches) {
  if (*mismatches > 10) return;
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    if (!(std::abs(x - y) <= rel * std::max({1.0, std::abs(x), std::abs(y)}))) {
      ADD_FAILURE() << where << ": " << x << " vs " << y;
      ++*mismatches;
    }
    return;
  }
  if (a.type() != b.type()) {
    ADD_FAILURE() << where << ": type " << a.type_name() << " vs " << b.type_name();
    ++*mismatches;
    return;
  }
  if (a.is_object()) {
    EXPECT_EQ(a.size(), b.size()) << where;
    for (auto it = a.begin(); it != a.end(); ++it) {
      if (!b.contains(it.key())) {
        ADD_FAILURE() << where << "." << it.key() << " missing";
        ++*mismatches;
        continue;
      }
      ExpectJsonNear(it.value(), b.at(it.key()), where + "." + it.key(), rel, mismatches);
    }
  } else if (a.is_array()) {
    ASSERT_EQ(a.size(), b.size()) << where;
    for (size_t i = 0; i < a.size(); ++i)
      ExpectJsonNear(a[i], b[i], where + "[" + std::to_string(i) + "]", rel, mismatches);
  } else if (a != b) {
    ADD_FAILURE() << where << ": " << a.dump() << " vs " << b.dump();
    ++*mismatches;
  }
}

TEST(AnalysisExport, JsonRoundTripIsLossless) {
  KinematicSeries s = MakeSeries(220, 0.5, 3);
  s.frames[57].valid = false;                          // a flagged frame
  s.frames[80].Wing(Side::kLeft).valid = false;        // one wing missing
  for (SmoothingMethod m : {SmoothingMethod::kFourier, SmoothingMethod::kSpline}) {
    AnalysisOptions opt;
    opt.smoothing = m;
    const AnalysisResult r = Analyse(s, TestMorphology(), opt);
    test::ScratchDir dir("analysis_roundtrip");
    r.Save(dir / "kinematics.json");
    const AnalysisResult back = AnalysisResult::Load(dir / "kinematics.json");
    const nlohmann::json a = r.ToJson(), b = back.ToJson();
    int mismatches = 0;
    ExpectJsonNear(a, b, "kinematics.json", 1e-13, &mismatches);
    EXPECT_EQ(mismatches, 0);
    // A file written from the imported result reads back to the same numbers again: exact.
    back.Save(dir / "again.json");
    EXPECT_EQ(AnalysisResult::Load(dir / "again.json").ToJson().dump(), b.dump());
    // The smooth series evaluate the same.
    for (double t = r.SpanBegin(); t < r.SpanEnd(); t += 3.3e-5) {
      const SmoothValue x = r.Smooth(r.wings[1].psi, t), y = back.Smooth(back.wings[1].psi, t);
      ASSERT_NEAR(x.value, y.value, 1e-9);
      ASSERT_NEAR(x.d2, y.d2, 1e-9 * std::max(1.0, std::abs(x.d2)));
    }
    EXPECT_NEAR(back.beta, r.beta, 1e-15);
    EXPECT_EQ(back.wings[0].wingbeats.size(), r.wings[0].wingbeats.size());
    EXPECT_EQ(back.fits.frames.size(), s.frames.size());
    EXPECT_FALSE(back.fits.frames[57].valid);
    EXPECT_TRUE(std::isnan(back.wings[1].phi.raw[80]));
    EXPECT_EQ(back.morphology.wing.outline().size(), 4u);
    // Units and the conventions version are stated.
    EXPECT_EQ(a["conventions"], kConventionsVersion);
    EXPECT_EQ(a["units"]["angles"], "deg");
    EXPECT_EQ(a["wings"]["right"]["angles"]["phi"]["smooth_at_frames"]["value"].size(), 220u);
  }
}

// A file from the version-1 conventions (β through the maximum-φ positions, no "extremes")
// still reads, keeps its label when written again, and says that its plane is the older one.
TEST(AnalysisExport, ReadsAVersionOneFileAndSaysItsPlaneIsTheOldOne) {
  const AnalysisResult r = Analyse(MakeSeries(200, 0, 1), TestMorphology(), AnalysisOptions());
  EXPECT_FALSE(r.UsesOldStrokePlane());
  EXPECT_TRUE(r.ConventionsNote("k.json").empty());
  nlohmann::json j = r.ToJson();
  j["conventions"] = "wingbeat-conventions-1";
  j["stroke_plane"].erase("extremes");
  j["stroke_plane"]["iterations"] = 3;
  const AnalysisResult old = AnalysisResult::FromJson(j, "old.json");
  EXPECT_TRUE(old.UsesOldStrokePlane());
  EXPECT_NE(old.ConventionsNote("old.json").find("older stroke plane"), std::string::npos);
  EXPECT_NEAR(old.beta, r.beta, 1e-15);
  EXPECT_TRUE(old.stroke_plane.extremes.empty());
  EXPECT_EQ(old.ToJson()["conventions"], "wingbeat-conventions-1");
  j["conventions"] = "wingbeat-conventions-9";
  EXPECT_THROW(AnalysisResult::FromJson(j, "future.json"), Error);
}

TEST(AnalysisExport, ImportRejectsBrokenFilesNamingTheField) {
  const AnalysisResult r = Analyse(MakeSeries(200, 0, 1), TestMorphology(), AnalysisOptions());
  nlohmann::json j = r.ToJson();
  j["wings"]["left"]["angles"]["theta"].erase("spline_in_t");
  try {
    AnalysisResult::FromJson(j, "k.json");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("wings.left.angles.theta"), std::string::npos) << e.what();
  }
  j = r.ToJson();
  j["format"] = "wingbeat-kinematics";
  EXPECT_THROW(AnalysisResult::FromJson(j, "k.json"), Error);
  j = r.ToJson();
  j["time_s"].erase(j["time_s"].begin());
  EXPECT_THROW(AnalysisResult::FromJson(j, "k.json"), Error);
}

std::vector<std::string> ReadLines(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}
size_t Columns(const std::string& line) { return std::count(line.begin(), line.end(), ',') + 1; }

// γ (§6b) goes through the analysis like d_m: raw per frame, the smooth series with its
// derivatives, mean ± s.d. over t/T and the CFD export; a file without it reads as γ = 0.
TEST(AnalysisExport, FoldAngleIsAnalysedExportedAndAbsentMeansZero) {
  const AnalysisResult r = Analyse(MakeSeries(240, 0, 5), TestMorphology(), AnalysisOptions());
  const WingAnalysis& w = r.wings[1];
  for (size_t i = 0; i < r.time_s.size(); ++i)
    ASSERT_NEAR(w.gamma.raw[i], GammaDeg(0.3 + kFreq * r.time_s[i]), 1e-9);
  const double dt = 2e-6;
  const ResampledKinematics k = ResampleSmooth(r, dt, r.SpanBegin(), r.SpanEnd());
  double e = 0, e1 = 0, ref1 = 0;
  for (size_t i = 0; i < k.time_s.size(); i += 7) {
    const double u = 0.3 + kFreq * k.time_s[i];
    const double d1 = -20 * 2 * kPi * kFreq * std::sin(2 * kPi * (u - 0.1));  // deg/s
    e = std::max(e, std::abs(k.wings[1].gamma[i].value - GammaDeg(u)));
    e1 += std::pow(k.wings[1].gamma[i].d1 - d1, 2);
    ref1 += d1 * d1;
  }
  EXPECT_LT(e, 0.05);
  EXPECT_LT(std::sqrt(e1 / ref1), 0.01);
  const auto [lo, hi] = std::minmax_element(w.gamma.curve_mean.begin(), w.gamma.curve_mean.end());
  EXPECT_NEAR(*lo, 0, 0.3);
  EXPECT_NEAR(*hi, 40, 0.3);
  for (double sd : w.gamma.curve_std) EXPECT_LT(sd, 0.3);  // the same every wingbeat
  const nlohmann::json cfd = k.ToJson();
  EXPECT_EQ(cfd["wings"]["left"]["gamma"]["unit"], "deg");
  EXPECT_EQ(cfd["wings"]["left"]["gamma"]["d1"].size(), k.time_s.size());
  EXPECT_EQ(cfd["wings"]["left"]["gamma"]["d2"].size(), k.time_s.size());

  nlohmann::json j = r.ToJson();
  EXPECT_EQ(j["wings"]["right"]["angles"]["gamma"]["unit"], "deg");
  for (const char* side : {"right", "left"}) j["wings"][side]["angles"].erase("gamma");
  const AnalysisResult old = AnalysisResult::FromJson(j, "old.json");
  for (const auto& wa : old.wings) {
    for (double v : wa.gamma.raw) EXPECT_EQ(v, 0.0);
    for (double v : wa.gamma.curve_mean) EXPECT_EQ(v, 0.0);
    const SmoothValue s = old.Smooth(wa.gamma, 0.5 * (old.SpanBegin() + old.SpanEnd()));
    EXPECT_EQ(s.value, 0.0);
    EXPECT_EQ(s.d1, 0.0);
  }
  for (SmoothingMethod m : {SmoothingMethod::kFourier, SmoothingMethod::kSpline}) {
    AnalysisResult o = old;
    o.options.smoothing = m;
    EXPECT_EQ(o.Smooth(o.wings[0].gamma, o.SpanBegin()).value, 0.0);
  }
}

TEST(AnalysisExport, CsvFilesHaveOneRowPerFrameAndPerCurveSample) {
  KinematicSeries s = MakeSeries(200, 0, 2);
  s.frames[33].valid = false;
  const AnalysisResult r = Analyse(s, TestMorphology(), AnalysisOptions());
  test::ScratchDir dir("analysis_csv");
  WriteFramesCsv(r, dir / "kinematics.csv");
  WriteCurvesCsv(r, dir / "curves.csv");
  const auto frames = ReadLines(dir / "kinematics.csv");
  ASSERT_EQ(frames.size(), 201u);
  EXPECT_EQ(frames[0].rfind("frame,time_s,valid,phase,x_mm", 0), 0u);
  EXPECT_EQ(Columns(frames[0]), 10u + 2 * 5 * 4);  // φ θ ψ d_m/R γ: raw, smooth, d1, d2
  for (const auto& l : frames) EXPECT_EQ(Columns(l), Columns(frames[0]));
  EXPECT_NE(frames[34].find("NaN"), std::string::npos);  // the flagged frame's raw values
  EXPECT_EQ(frames[34].rfind("133,", 0), 0u);
  const auto curves = ReadLines(dir / "curves.csv");
  ASSERT_EQ(curves.size(), 102u);
  EXPECT_EQ(curves[0].rfind("t_over_T,right_phi_mean_deg,right_phi_sd_deg", 0), 0u);
  EXPECT_EQ(curves[101].rfind("1,", 0), 0u);
}

TEST(AnalysisExport, ResampledSeriesMatchesTheSmoothSeriesAndItsDerivatives) {
  const AnalysisResult r = Analyse(MakeSeries(240, 0, 5), TestMorphology(), AnalysisOptions());
  const double dt = 2e-6;
  const ResampledKinematics k = ResampleSmooth(r, dt, r.SpanBegin(), r.SpanEnd());
  const size_t expected = static_cast<size_t>(std::floor((r.SpanEnd() - r.SpanBegin()) / dt + 1e-9)) + 1;
  ASSERT_EQ(k.time_s.size(), expected);
  EXPECT_NEAR(k.beta_deg, RuleBetaDeg(), 0.05);
  // Derivatives agree with finite differences of the values.
  double err1 = 0, ref1 = 0, err2 = 0, ref2 = 0;
  for (size_t i = 1; i + 1 < k.time_s.size(); ++i) {
    for (const auto* v : {&k.wings[0].phi, &k.wings[1].psi}) {
      const double fd1 = ((*v)[i + 1].value - (*v)[i - 1].value) / (2 * dt);
      const double fd2 = ((*v)[i + 1].d1 - (*v)[i - 1].d1) / (2 * dt);
      err1 += std::pow(fd1 - (*v)[i].d1, 2);
      ref1 += std::pow((*v)[i].d1, 2);
      err2 += std::pow(fd2 - (*v)[i].d2, 2);
      ref2 += std::pow((*v)[i].d2, 2);
    }
  }
  EXPECT_LT(std::sqrt(err1 / ref1), 0.01);
  EXPECT_LT(std::sqrt(err2 / ref2), 0.01);
  // Against the analytic truth in the analysis' plane: φ, and dφ/dt = dφ/du · n.
  double e = 0, d = 0, dr = 0;
  for (size_t i = 0; i < k.time_s.size(); i += 10) {
    const double u = 0.3 + kFreq * k.time_s[i], du = 1e-5;
    const double d_true = kFreq * (PhiInPlaneDeg(u + du, k.beta_deg) -
                                   PhiInPlaneDeg(u - du, k.beta_deg)) / (2 * du);
    e += std::pow(k.wings[0].phi[i].value - PhiInPlaneDeg(u, k.beta_deg), 2);
    d += std::pow(k.wings[0].phi[i].d1 - d_true, 2);
    dr += d_true * d_true;
  }
  const double n = std::ceil(k.time_s.size() / 10.0);
  EXPECT_LT(std::sqrt(e / n), 0.1);
  EXPECT_LT(std::sqrt(d / dr), 0.01);
  // Body: 50 mm/s upward.
  EXPECT_NEAR(k.body_velocity_mm_s[k.time_s.size() / 2].z(), 50, 0.5);
  EXPECT_NEAR(k.body_angle_deg[0], 45, 1e-6);
  test::ScratchDir dir("analysis_cfd");
  k.SaveCsv(dir / "cfd.csv");
  k.SaveJson(dir / "cfd.json");
  const auto lines = ReadLines(dir / "cfd.csv");
  EXPECT_EQ(lines.size(), expected + 1);
  EXPECT_EQ(Columns(lines[0]), 2u + 2 * 15 + 9);
  EXPECT_EQ(ReadJsonFile(dir / "cfd.json")["time_s"].size(), expected);
  EXPECT_THROW(ResampleSmooth(r, dt, r.SpanBegin() - 1e-3, r.SpanEnd()), Error);
  EXPECT_THROW(ResampleSmooth(r, 0, r.SpanBegin(), r.SpanEnd()), Error);
}

TEST(AnalysisExport, XyzPtsLayoutAndNanHandling) {
  KinematicSeries s = MakeSeries(30, 0, 1);
  s.frames[4].valid = false;                        // body unknown: the whole row NaN
  s.frames[6].Wing(Side::kLeft).valid = false;      // left tip NaN, the rest known
  s.frames.erase(s.frames.begin() + 10);            // frame 110 missing: a NaN row
  const Morphology m = TestMorphology();
  const TrackedPoints p = ComputeTrackedPoints(s, m);
  ASSERT_EQ(p.frame.size(), 30u);
  EXPECT_EQ(p.frame.front(), 100);
  EXPECT_EQ(p.frame[10], 110);
  for (int k = 0; k < kNumTrackedPoints; ++k) {
    EXPECT_FALSE(p.points_W[4][k].allFinite());
    EXPECT_FALSE(p.points_W[10][k].allFinite());
  }
  EXPECT_FALSE(p.points_W[6][kLeftWingTip].allFinite());
  EXPECT_TRUE(p.points_W[6][kRightWingTip].allFinite());
  // Geometry: tips at R from their bases; bases l_r apart; the head ahead of the abdomen.
  for (size_t i : {0u, 7u, 20u}) {
    EXPECT_NEAR((p.points_W[i][kRightWingTip] - p.points_W[i][kRightWingBase]).norm(), 0.6, 1e-12);
    EXPECT_NEAR((p.points_W[i][kLeftWingTip] - p.points_W[i][kLeftWingBase]).norm(), 0.6, 1e-12);
    EXPECT_NEAR((p.points_W[i][kRightWingBase] - p.points_W[i][kLeftWingBase]).norm(), 0.2, 1e-12);
  }
  // The tips agree with the stored angles seen through the conventions directly.
  const Eigen::Vector3d e_r = s.WorldFromInsect(0) * s.AxesInInsect(0, Side::kRight).e_r;
  EXPECT_LT((p.points_W[0][kRightWingTip] - (s.frames[0].world_from_body * Eigen::Vector3d(0, 0.1, 0) + 0.6 * e_r)).norm(), 1e-12);
  test::ScratchDir dir("analysis_xyz");
  WriteDltdvXyzPts(p, dir / "xyzpts.csv");
  const auto lines = ReadLines(dir / "xyzpts.csv");
  ASSERT_EQ(lines.size(), 31u);
  EXPECT_EQ(lines[0].rfind("pt1_X,pt1_Y,pt1_Z,pt2_X,pt2_Y,pt2_Z,pt3_X", 0), 0u);
  EXPECT_EQ(Columns(lines[0]), 18u);
  EXPECT_EQ(lines[5], "NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN");
  std::stringstream row(lines[7]);
  std::vector<std::string> cells;
  for (std::string c; std::getline(row, c, ',');) cells.push_back(c);
  ASSERT_EQ(cells.size(), 18u);
  EXPECT_NE(cells[0], "NaN");
  EXPECT_EQ(cells[3], "NaN");  // left tip
  EXPECT_NE(cells[6], "NaN");
}

nlohmann::json TinyTruth() {
  nlohmann::json frames = nlohmann::json::array();
  for (int i = 0; i < 3; ++i)
    frames.push_back(
        {{"frame", i},
         {"time_s", i * 1e-4},
         {"world_from_body", {{"rotation_wxyz", {1, 0, 0, 0}}, {"translation_mm", {0, 0, i * 0.01}}}},
         {"wings",
          {{"right", {{"phi_deg", 10.0 * i}, {"theta_deg", 5}, {"psi_deg", 120}, {"dm_over_R", 0.1}}},
           {"left", {{"phi_deg", -3}, {"theta_deg", 1}, {"psi_deg", 200}, {"dm_over_R", -0.02}}}}}});
  return {{"format", "wingbeat-synth-truth"},
          {"version", 1},
          {"conventions", kConventionsVersion},
          {"frame_rate_hz", 10000},
          {"gravity_W", {0, 0, -1}},
          {"stroke_plane_deg", 25},
          {"stroke_plane_regression_deg", 25.001},
          {"wingbeat_frequency_hz", 361},
          {"stroke_amplitude_deg", {{"right", 144}, {"left", 144}}},
          {"advance_ratio_J", 0.055},
          {"wing_length_mm", 0.61},
          {"frames", frames}};
}

TEST(SyntheticTruth, ReadsIntoTheFittersSeries) {
  const nlohmann::json j = TinyTruth();
  EXPECT_TRUE(IsSyntheticTruth(j));
  const KinematicSeries s = SyntheticTruthFromJson(j, "truth.json");
  EXPECT_EQ(s.source, "truth");
  EXPECT_NEAR(s.beta_ref, DegToRad(25.0), 1e-15);
  EXPECT_EQ(s.frame_rate_hz, 10000);
  ASSERT_EQ(s.frames.size(), 3u);
  EXPECT_TRUE(s.frames[2].valid);
  EXPECT_NEAR(s.frames[2].Wing(Side::kRight).phi, DegToRad(20.0), 1e-15);
  EXPECT_NEAR(s.frames[1].Wing(Side::kLeft).psi, DegToRad(200.0), 1e-15);
  EXPECT_NEAR(s.frames[1].Wing(Side::kRight).d_max_mm, 0.061, 1e-15);
  EXPECT_NEAR(s.frames[2].world_from_body.translation.z(), 0.02, 1e-15);
  const SyntheticTruthSummary sum = SyntheticTruthSummaryFromJson(j, "truth.json");
  EXPECT_EQ(sum.stroke_plane_regression_deg, 25.001);
  EXPECT_EQ(sum.advance_ratio, 0.055);
  // Saved as fits.json and read back, it is the same series.
  test::ScratchDir dir("truth_io");
  WriteJsonFile(dir / "truth.json", j);
  s.Save(dir / "fits.json");
  const KinematicSeries a = LoadKinematicsOrTruth(dir / "truth.json");
  const KinematicSeries b = LoadKinematicsOrTruth(dir / "fits.json");
  EXPECT_NEAR(a.frames[2].Wing(Side::kLeft).theta, b.frames[2].Wing(Side::kLeft).theta, 1e-15);
  nlohmann::json bad = j;
  bad["frames"][1]["wings"]["left"].erase("psi_deg");
  try {
    SyntheticTruthFromJson(bad, "truth.json");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frames[1].wings.left"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("psi_deg"), std::string::npos) << e.what();
  }
  bad = j;
  bad["format"] = "something-else";
  WriteJsonFile(dir / "other.json", bad);
  EXPECT_THROW(LoadKinematicsOrTruth(dir / "other.json"), Error);
}

}  // namespace
}  // namespace wingbeat
