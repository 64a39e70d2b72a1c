// The analysis on the renderer's ground truth: a real synthetic recording's truth/truth.json
// (encarsia preset, 10 kHz, 7.5 wingbeats → 6 complete ones) read with LoadSyntheticTruth and
// analysed; β, n, Φ, J against the preset's own values; smoothing of the preset's motion with
// 1° noise against the model; `wingbeat analyse` / `wingbeat export` end to end: outputs,
// plots (PNG decodes, not blank; SVG), export → import, CFD resampling, DLTdv xypts/xyzpts.

#include <fstream>
#include <random>
#include <sstream>

#include <Eigen/Dense>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "calib/dltdv_points.h"
#include "core/analysis.h"
#include "core/analysis_io.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/truth_io.h"
#include "synth/presets.h"
#include "synth/synth_recording.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

namespace fs = std::filesystem;

class AnalyseTruth : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::ScratchDir("analyse_truth");
    synth::SynthRecordingOptions o;
    o.preset = "encarsia";
    o.wingbeats = 7.5;  // starts at the foremost position: complete wingbeats 1→2 … 6→7
    o.frame_rate_hz = 10000;
    o.width = 224;
    o.height = 160;
    o.imaging.motion_blur_samples = 1;
    o.calibration_images = false;
    synth::WriteSynthRecording(dir_->path() / "rec", o);
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static fs::path Rec() { return dir_->path() / "rec"; }
  static fs::path Truth() { return Rec() / "truth" / "truth.json"; }
  static test::ScratchDir* dir_;
};
test::ScratchDir* AnalyseTruth::dir_ = nullptr;

std::vector<std::string> ReadLines(const fs::path& p) {
  std::ifstream in(p);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}
std::vector<std::string> Cells(const std::string& line) {
  std::stringstream row(line);
  std::vector<std::string> cells;
  for (std::string c; std::getline(row, c, ',');) cells.push_back(c);
  return cells;
}

TEST_F(AnalyseTruth, RecoversThePresetsStrokePlaneFrequencyAmplitudeAndAdvanceRatio) {
  const nlohmann::json tj = ReadJsonFile(Truth());
  const SyntheticTruthSummary truth = SyntheticTruthSummaryFromJson(tj, Truth().string());
  const KinematicSeries series = LoadSyntheticTruth(Truth());
  EXPECT_EQ(series.source, "truth");
  EXPECT_FALSE(series.recording.empty());
  const Morphology morph = Morphology::Load(Rec() / "morphology.json");
  const AnalysisResult r = Analyse(series, morph, AnalysisOptions());
  ASSERT_EQ(r.wings[0].wingbeats.size(), 6u);
  ASSERT_EQ(r.wings[1].wingbeats.size(), 6u);
  // The preset's own values (synth's functions, as written into truth.json), and the motion
  // re-expressed in its §4 plane, where the analysis reports it.
  const synth::KinematicsModel preset = synth::MakePreset("encarsia").kinematics;
  EXPECT_EQ(truth.stroke_plane_deg, preset.stroke_plane_deg);
  EXPECT_NEAR(truth.amplitude_right_deg, synth::StrokeAmplitudeDeg(preset, Side::kRight), 1e-9);
  const synth::KinematicsModel model =
      synth::InStrokePlane(preset, truth.stroke_plane_regression_deg);
  EXPECT_NEAR(truth.amplitude_right_rule_deg, synth::StrokeAmplitudeDeg(model, Side::kRight),
              1e-9);
  const double beta = RadToDeg(r.beta);
  const double n = r.numbers.frequency_hz;
  std::printf("truth: beta %.4f (preset %.4f, regression %.4f), n %.3f (%.1f), Phi R %.4f L %.4f "
              "(%.4f), J %.5f (%.5f), n sd %.3f Hz\n",
              beta, truth.stroke_plane_deg, truth.stroke_plane_regression_deg, n,
              truth.frequency_hz, r.wings[0].amplitude_deg.mean, r.wings[1].amplitude_deg.mean,
              truth.amplitude_right_deg, r.numbers.advance_ratio, truth.advance_ratio,
              r.frequency_hz.std);
  EXPECT_NEAR(beta, truth.stroke_plane_regression_deg, 0.05);
  EXPECT_NEAR(n / truth.frequency_hz, 1.0, 0.005);
  EXPECT_NEAR(r.wings[0].amplitude_deg.mean, truth.amplitude_right_rule_deg, 0.5);
  EXPECT_NEAR(r.wings[1].amplitude_deg.mean, truth.amplitude_left_rule_deg, 0.5);
  EXPECT_NEAR(r.numbers.amplitude_deg, truth.amplitude_right_rule_deg, 0.5);
  EXPECT_NEAR(r.numbers.advance_ratio, truth.advance_ratio, 0.01);
  EXPECT_NEAR(r.numbers.wing_length_mm, truth.wing_length_mm, 1e-12);
  EXPECT_NEAR(r.hinge_distance_mm, truth.hinge_distance_mm, 1e-12);
  // Mean curves against the model over t/T (the model's wingbeat starts at its φ maximum).
  double e_phi = 0, e_psi = 0;
  const int cp = r.options.curve_points;
  for (int k = 0; k < cp; ++k) {
    const double u = static_cast<double>(k) / (cp - 1);
    e_phi += std::pow(r.wings[0].phi.curve_mean[k] - model.right.phi_deg(u), 2) / cp;
    e_psi += std::pow(r.wings[1].psi.curve_mean[k] - model.left.psi_deg(u), 2) / cp;
  }
  std::printf("mean curves vs model: phi rms %.3f deg, psi rms %.3f deg\n", std::sqrt(e_phi),
              std::sqrt(e_psi));
  EXPECT_LT(std::sqrt(e_phi), 0.5);
  EXPECT_LT(std::sqrt(e_psi), 0.5);
  // Like with like: points from the loaded series and the conventions equal the renderer's.
  const TrackedPoints p = ComputeTrackedPoints(series, morph);
  const auto& frames = tj.at("frames");
  ASSERT_EQ(p.points_W.size(), frames.size());
  double worst = 0;
  for (size_t i = 0; i < frames.size(); i += 7) {
    const auto& f = frames[i];
    const auto v = [&](const nlohmann::json& a) {
      return Eigen::Vector3d(a[0].get<double>(), a[1].get<double>(), a[2].get<double>());
    };
    worst = std::max({worst, (p.points_W[i][kRightWingTip] - v(f["wings"]["right"]["tip_W"])).norm(),
                      (p.points_W[i][kLeftWingTip] - v(f["wings"]["left"]["tip_W"])).norm(),
                      (p.points_W[i][kLeftWingBase] - v(f["left_hinge_W"])).norm(),
                      (p.points_W[i][kHead] - v(f["head_W"])).norm(),
                      (p.points_W[i][kAbdomenTip] - v(f["abdomen_tip_W"])).norm()});
  }
  EXPECT_LT(worst, 1e-9);
}

// The preset's motion sampled straight from the model, angles with σ noise (none if σ = 0).
KinematicSeries NoisyPresetSeries(const synth::Preset& preset, int frames, double sigma,
                                  unsigned seed, double frame_rate_hz = 10000) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0, 1);
  auto noise = [&](std::mt19937& g) { return sigma > 0 ? sigma * normal(g) : 0.0; };
  KinematicSeries s;
  s.source = "truth+noise";
  s.frame_rate_hz = frame_rate_hz;
  s.wing_length_mm = preset.morphology.wing.WingLength();
  s.beta_ref = DegToRad(preset.kinematics.stroke_plane_deg);
  s.gravity_W = preset.kinematics.gravity_W;
  for (int i = 0; i < frames; ++i) {
    const double t = i / s.frame_rate_hz;
    const synth::InsectState st = preset.kinematics.Evaluate(t, preset.morphology);
    FrameKinematics f;
    f.frame = i;
    f.time_s = t;
    f.valid = true;
    f.world_from_body = st.world_from_body;
    for (const auto& ws : st.wings) {
      WingFrame& w = f.Wing(ws.side);
      w.valid = true;
      w.phi = ws.phi + DegToRad(noise(rng));
      w.theta = ws.theta + DegToRad(noise(rng));
      w.psi = ws.psi + DegToRad(noise(rng));
      w.d_max_mm = ws.d_max_mm;
    }
    s.frames.push_back(f);
  }
  return s;
}

TEST(AnalysePresetNoise, SmoothingRemovesOneDegreeNoiseAndKeepsTheDerivatives) {
  const synth::Preset preset = synth::MakePreset("encarsia");
  const synth::KinematicsModel& m = preset.kinematics;
  // 12 wingbeats at 10 kHz (≈ 28 frames per wingbeat): 333 samples fitted per angle.
  const double sigma = 1.0;
  const KinematicSeries s = NoisyPresetSeries(preset, 380, sigma, 11);
  AnalysisOptions opt;
  opt.wingbeats = 12;
  const AnalysisResult r = Analyse(s, preset.morphology, opt);
  ASSERT_GE(r.wings[0].wingbeats.size(), 12u);
  // Φ per wingbeat comes from each wingbeat's own samples: with 1° noise on every sample the
  // beats spread (σ of a parabola vertex through 7 noisy samples, ≈ 0.5–1°) around the preset's
  // constant Φ, instead of all sharing the smooth template's value.
  const synth::KinematicsModel in_rule_plane =
      synth::InStrokePlane(m, synth::RegressionStrokePlaneDeg(m, preset.morphology));
  EXPECT_NEAR(r.wings[0].amplitude_deg.mean,
              synth::StrokeAmplitudeDeg(in_rule_plane, Side::kRight), 0.5);
  EXPECT_GT(r.wings[0].amplitude_deg.std, 0.2);
  EXPECT_LT(r.wings[0].amplitude_deg.std, 2.0);
  // β from noisy tips at the extremes (θ changes fast there): the noise moves it by ≈ 0.7°.
  EXPECT_NEAR(RadToDeg(r.beta), synth::RegressionStrokePlaneDeg(m, preset.morphology), 1.0);
  std::printf("beta %.4f deg (model %.4f); harmonics phi %d theta %d psi %d\n", RadToDeg(r.beta),
              synth::RegressionStrokePlaneDeg(m, preset.morphology), r.wings[0].phi.fourier.harmonics(),
              r.wings[0].theta.fourier.harmonics(), r.wings[0].psi.fourier.harmonics());
  // The true angles re-expressed at the analysis' β (like with like), and their rates.
  const double beta_model = DegToRad(m.stroke_plane_deg);
  auto true_angles = [&](double t) {
    const double u = m.Phase(t);
    const WingAxes<double> ax =
        WingAxesInInsect(DegToRad(m.right.phi_deg(u)), DegToRad(m.right.theta_deg(u)),
                         DegToRad(m.right.psi_deg(u)), beta_model, Side::kRight);
    const WingAngles<double> w =
        WingAnglesFromAxesInInsect<double>(ax.e_r, ax.e_c, r.beta, Side::kRight);
    return Eigen::Vector3d(RadToDeg(w.phi), RadToDeg(w.theta), RadToDeg(w.psi));
  };
  const AngleSeries* fitted[3] = {&r.wings[0].phi, &r.wings[0].theta, &r.wings[0].psi};
  double pooled_e1 = 0, pooled_ref1 = 0;
  for (int a = 0; a < 3; ++a) {
    double e0 = 0, e1 = 0, ref1 = 0, raw = 0;
    int cnt = 0;
    for (size_t i = 0; i < s.frames.size(); ++i) {
      const double t = s.frames[i].time_s;
      if (t < r.SpanBegin() || t > r.SpanEnd()) continue;
      const SmoothValue v = r.Smooth(*fitted[a], t);
      const double h = 1e-7;
      const double truth = true_angles(t)(a);
      double diff = true_angles(t + h)(a) - true_angles(t - h)(a);
      if (a == 2) diff = RadToDeg(UnwrapNear(DegToRad(diff), 0.0));
      const double d_true = diff / (2 * h);
      const double tr = RadToDeg(UnwrapNear(DegToRad(truth), DegToRad(v.value)));
      e0 += std::pow(v.value - tr, 2);
      raw += std::pow(fitted[a]->raw[i] - tr, 2);
      e1 += std::pow(v.d1 - d_true, 2);
      ref1 += d_true * d_true;
      ++cnt;
    }
    std::printf("%s: raw rms %.3f deg, smooth rms %.3f deg, d/dt rel. rms error %.4f\n",
                fitted[a]->name.c_str(), std::sqrt(raw / cnt), std::sqrt(e0 / cnt),
                std::sqrt(e1 / ref1));
    EXPECT_GT(std::sqrt(raw / cnt), 0.9);  // the noise is there
    EXPECT_LT(std::sqrt(e0 / cnt), 0.4) << fitted[a]->name;
    // The rate error a least-squares fit of these harmonics must have at this noise: the
    // preset's angles are exact K = 10 phase-Fourier series, so the smoother is unbiased at
    // K = 10 and its rate error is pure variance, Var ḟ(t_i) = σ² D_i (AᵀA)⁻¹ D_iᵀ with A the
    // design matrix over the samples' phases u_i and D_i = u̇_i ∂/∂u of the basis at u_i (the
    // Cramér–Rao bound for unbiased estimators under Gaussian noise). The smoother must reach
    // it; no unbiased smoother can beat it.
    const int k_h = fitted[a]->fourier.harmonics();
    std::vector<double> us, udots;
    for (size_t i = 0; i < s.frames.size(); ++i) {
      const double t = s.frames[i].time_s;
      if (t < r.SpanBegin() || t > r.SpanEnd()) continue;
      double udot = 0;
      us.push_back(r.PhaseAt(t, &udot));
      udots.push_back(udot);
    }
    Eigen::MatrixXd design(us.size(), 2 * k_h + 1), d_design(us.size(), 2 * k_h + 1);
    for (size_t i = 0; i < us.size(); ++i) {
      design(i, 0) = 1;
      d_design(i, 0) = 0;
      for (int k = 1; k <= k_h; ++k) {
        const double w = 2 * kPi * k;
        design(i, 2 * k - 1) = std::cos(w * us[i]);
        design(i, 2 * k) = std::sin(w * us[i]);
        d_design(i, 2 * k - 1) = -w * udots[i] * std::sin(w * us[i]);
        d_design(i, 2 * k) = w * udots[i] * std::cos(w * us[i]);
      }
    }
    const Eigen::MatrixXd inv_ata = (design.transpose() * design).inverse();
    const double var_sum = sigma * sigma * (d_design * inv_ata * d_design.transpose()).trace();
    const double bound = std::sqrt(var_sum / ref1);
    std::printf("%s: K %d, d/dt rel. rms error at the least-squares variance %.4f\n",
                fitted[a]->name.c_str(), k_h, bound);
    EXPECT_EQ(k_h, 10) << fitted[a]->name;
    EXPECT_LT(std::sqrt(e1 / ref1), 1.2 * bound) << fitted[a]->name;
    // φ̇ and ψ̇ within 5 %. θ moves least, so the same 1° noise is a larger share of its rate:
    // the bound itself is ≈ 6 % here, and the smoother must stay within 1.2× of it (above).
    if (a != 1) {
      EXPECT_LT(std::sqrt(e1 / ref1), 0.05) << fitted[a]->name;
    }
    pooled_e1 += e1;
    pooled_ref1 += ref1;
  }
  // The angular rates (φ̇, θ̇, ψ̇) together within 5 %.
  std::printf("pooled d/dt rel. rms error %.4f\n", std::sqrt(pooled_e1 / pooled_ref1));
  EXPECT_LT(std::sqrt(pooled_e1 / pooled_ref1), 0.05);
}

TEST_F(AnalyseTruth, CliAnalyseWritesOutputsPlotsAndRefusesToOverwrite) {
  const fs::path out = dir_->path() / "analysis";
  // No --morphology: the truth sits in a recording whose manifest names one.
  test::CommandResult res = test::RunCli("analyse " + Truth().string() + " -o " + out.string());
  ASSERT_EQ(res.exit_code, 0) << res.output;
  EXPECT_NE(res.output.find("Phi (deg)"), std::string::npos) << res.output;
  const SyntheticTruthSummary truth =
      SyntheticTruthSummaryFromJson(ReadJsonFile(Truth()), Truth().string());
  char phi[32];
  std::snprintf(phi, sizeof phi, "%.1f", truth.amplitude_right_rule_deg);
  EXPECT_NE(res.output.find(phi), std::string::npos) << phi << "\n" << res.output;
  for (const char* f : {"kinematics.json", "kinematics.csv", "curves.csv"})
    EXPECT_GT(fs::file_size(out / f), 1000u) << f;
  for (const char* stem : {"angles_right", "angles_left", "bending_right", "bending_left",
                           "fold_right", "fold_left", "stroke_diagram_right",
                           "stroke_diagram_left"}) {
    const fs::path png = out / "plots" / (std::string(stem) + ".png");
    const fs::path svg = out / "plots" / (std::string(stem) + ".svg");
    const cv::Mat img = cv::imread(png.string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(img.empty()) << png;
    EXPECT_EQ(img.cols, 900) << png;
    EXPECT_EQ(img.rows, 560) << png;
    const int dark = cv::countNonZero(img < 80);
    const int non_white = cv::countNonZero(img < 250);
    EXPECT_GT(dark, 3000) << png << ": no curves or text?";
    EXPECT_LT(non_white, img.total() / 2) << png << ": mostly dark?";
    std::ifstream in(svg);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("<svg"), std::string::npos) << svg;
    EXPECT_NE(text.find("<path"), std::string::npos) << svg;
    EXPECT_GT(text.size(), 5000u) << svg;
  }
  res = test::RunCli("analyse " + Truth().string() + " -o " + out.string());
  EXPECT_NE(res.exit_code, 0);
  EXPECT_NE(res.output.find("--force"), std::string::npos) << res.output;
  res = test::RunCli("analyse " + Truth().string() + " -o " + out.string() +
                     " --force --smoothing spline --wingbeats 5 --stroke-plane 25");
  EXPECT_EQ(res.exit_code, 0) << res.output;
  EXPECT_EQ(AnalysisResult::Load(out / "kinematics.json").wings[0].wingbeats.size(), 5u);
  res = test::RunCli("analyse " + Truth().string() + " -o " + out.string() +
                     " --force --smoothing cubic");
  EXPECT_NE(res.exit_code, 0);
  EXPECT_NE(res.output.find("--smoothing"), std::string::npos) << res.output;
}

TEST_F(AnalyseTruth, CliExportRoundTripCsvCfdAndDltdv) {
  const fs::path an = dir_->path() / "an_export";
  ASSERT_EQ(test::RunCli("analyse " + Truth().string() + " -o " + an.string()).exit_code, 0);
  const fs::path k = an / "kinematics.json";
  const fs::path out = dir_->path() / "export";
  // json: export → import → export reproduces the analysis.
  test::CommandResult res = test::RunCli("export " + k.string() + " --format json -o " + (out / "j").string());
  ASSERT_EQ(res.exit_code, 0) << res.output;
  EXPECT_EQ(AnalysisResult::Load(out / "j" / "kinematics.json").ToJson().dump(),
            AnalysisResult::Load(k).ToJson().dump());
  res = test::RunCli("export " + k.string() + " --format json -o " + (out / "j").string());
  EXPECT_NE(res.exit_code, 0) << "overwrote without --force";
  // csv
  res = test::RunCli("export " + k.string() + " --format csv -o " + (out / "c").string());
  ASSERT_EQ(res.exit_code, 0) << res.output;
  const AnalysisResult r = AnalysisResult::Load(k);
  EXPECT_EQ(ReadLines(out / "c" / "kinematics.csv").size(), r.time_s.size() + 1);
  EXPECT_EQ(ReadLines(out / "c" / "curves.csv").size(), 102u);
  // cfd at 10 µs over the analysed span.
  res = test::RunCli("export " + k.string() + " --format cfd --dt 1e-5 -o " + (out / "f").string());
  ASSERT_EQ(res.exit_code, 0) << res.output;
  const auto cfd = ReadLines(out / "f" / "kinematics_cfd.csv");
  EXPECT_EQ(cfd.size(), static_cast<size_t>(std::floor((r.SpanEnd() - r.SpanBegin()) / 1e-5 + 1e-9)) + 2);
  EXPECT_EQ(Cells(cfd[0])[2], "right_phi_deg");
  EXPECT_EQ(ReadJsonFile(out / "f" / "kinematics_cfd.json")["format"], "wingbeat-cfd-kinematics");
  // dltdv with the true cameras.
  res = test::RunCli("export " + k.string() + " --format dltdv -o " + (out / "d").string());
  EXPECT_NE(res.exit_code, 0) << "xypts without cameras";
  EXPECT_NE(res.output.find("--calibration"), std::string::npos) << res.output;
  const fs::path cams = Rec() / "truth" / "cameras_true.json";
  res = test::RunCli("export " + k.string() + " --format dltdv --calibration " + cams.string() +
                     " -o " + (out / "d").string());
  ASSERT_EQ(res.exit_code, 0) << res.output;
  const auto xyz = ReadLines(out / "d" / "xyzpts.csv");
  const auto xy = ReadLines(out / "d" / "xypts.csv");
  ASSERT_EQ(xyz.size(), r.time_s.size() + 1);
  ASSERT_EQ(xy.size(), r.time_s.size() + 1);
  EXPECT_EQ(xyz[0].rfind("pt1_X,pt1_Y,pt1_Z,pt2_X", 0), 0u);
  EXPECT_EQ(xy[0].rfind("pt1_cam1_X,pt1_cam1_Y,pt1_cam2_X,pt1_cam2_Y,pt1_cam3_X,pt1_cam3_Y,pt2_cam1_X", 0), 0u);
  EXPECT_EQ(Cells(xy[0]).size(), 6u * 3 * 2);
  EXPECT_EQ(Cells(xyz[0]).size(), 6u * 3);
  // Each xy cell is the true camera's projection of the truth's point, in DLTdv's image
  // coordinates (calib/dlt.h: u + 1, H − v), or NaN when outside the image.
  const CameraRig rig = CameraRig::Load(cams);
  const nlohmann::json tj = ReadJsonFile(Truth());
  int finite = 0, nan = 0;
  for (size_t row = 0; row < r.time_s.size(); row += 9) {
    const auto cells = Cells(xy[row + 1]);
    const auto& f = tj["frames"][row];
    const nlohmann::json pts[6] = {f["wings"]["right"]["tip_W"], f["wings"]["left"]["tip_W"],
                                   f["right_hinge_W"], f["left_hinge_W"], f["head_W"],
                                   f["abdomen_tip_W"]};
    for (int p = 0; p < 6; ++p)
      for (int c = 0; c < 3; ++c) {
        const Camera& cam = rig.cameras[c];
        const Eigen::Vector3d X(pts[p][0].get<double>(), pts[p][1].get<double>(), pts[p][2].get<double>());
        const Eigen::Vector2d px = cam.Project(X);
        const bool inside = px.x() >= -0.5 && px.y() >= -0.5 && px.x() <= cam.width - 0.5 &&
                            px.y() <= cam.height - 0.5;
        const std::string& cu = cells[(p * 3 + c) * 2];
        const std::string& cv = cells[(p * 3 + c) * 2 + 1];
        if (!inside) {
          EXPECT_EQ(cu, "NaN");
          EXPECT_EQ(cv, "NaN");
          ++nan;
          continue;
        }
        ++finite;
        EXPECT_NEAR(std::stod(cu), px.x() + 1, 1e-6) << "row " << row << " pt" << p + 1 << " cam" << c + 1;
        EXPECT_NEAR(std::stod(cv), cam.height - px.y(), 1e-6) << "row " << row << " pt" << p + 1;
      }
  }
  std::printf("xypts cells checked: %d inside the image, %d NaN (outside)\n", finite, nan);
  EXPECT_GT(finite, 50);
}

TEST(DltdvXyPts, NanWhereUnknownBehindOrOutside) {
  CameraRig rig;
  rig.cameras.push_back(Camera::Pinhole("cam1", 100, 80, 1000, 49.5, 39.5,
                                        Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 100))));
  TrackedPoints p;
  p.frame = {0, 1};
  std::array<Eigen::Vector3d, kNumTrackedPoints> row;
  row.fill(Eigen::Vector3d::Constant(NAN));
  row[kRightWingTip] = Eigen::Vector3d(0, 0, 0);       // the image centre
  row[kLeftWingTip] = Eigen::Vector3d(0, 0, -200);     // behind the camera
  row[kHead] = Eigen::Vector3d(10, 0, 0);              // 100 px right of centre: outside
  row[kAbdomenTip] = Eigen::Vector3d(0.5, -0.2, 0);    // 5 px right, 2 px up
  p.points_W = {row, row};
  p.points_W[1].fill(Eigen::Vector3d::Constant(NAN));
  test::ScratchDir dir("xypts");
  WriteDltdvXyPts(p, rig, dir / "xypts.csv");
  const auto lines = ReadLines(dir / "xypts.csv");
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0], "pt1_cam1_X,pt1_cam1_Y,pt2_cam1_X,pt2_cam1_Y,pt3_cam1_X,pt3_cam1_Y,"
                      "pt4_cam1_X,pt4_cam1_Y,pt5_cam1_X,pt5_cam1_Y,pt6_cam1_X,pt6_cam1_Y");
  // Centre (49.5, 39.5) → DLTdv (50.5, 40.5); (54.5, 37.5) → (55.5, 42.5).
  EXPECT_EQ(lines[1], "50.5,40.5,NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN,55.5,42.5");
  EXPECT_EQ(lines[2], "NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN,NaN");
  rig.cameras[0].height = 0;
  EXPECT_THROW(WriteDltdvXyPts(p, rig, dir / "bad.csv"), Error);
}

}  // namespace
}  // namespace wingbeat

namespace wingbeat {
namespace {

// §4 on exact kinematics: the analysis' β (sampled frames, refined on the smooth series) equals
// the rule applied to the analytic motion, at 10 and 5 kHz, for both presets.
TEST(StrokePlaneRule, ExtremesOfXOnExactPresetKinematicsAtTwoFrameRates) {
  for (const char* name : {"encarsia", "hover"}) {
    const synth::Preset preset = synth::MakePreset(name);
    const double reference = synth::RegressionStrokePlaneDeg(preset.kinematics, preset.morphology);
    for (double rate : {10000.0, 5000.0}) {
      const int frames = static_cast<int>(6.8 * rate / preset.kinematics.frequency_hz);
      const KinematicSeries s = NoisyPresetSeries(preset, frames, 0.0, 1, rate);
      const AnalysisResult r = Analyse(s, preset.morphology, AnalysisOptions());
      EXPECT_NEAR(RadToDeg(r.beta), reference, 0.05) << name << " at " << rate << " Hz";
      EXPECT_EQ(r.stroke_plane.tip_points_xz.size(), r.stroke_plane.extremes.size());
      EXPECT_GE(r.stroke_plane.extremes.size(), 2u * 2 * 5) << name << " at " << rate << " Hz";
    }
  }
}

// The tip point is R e_r, so a longer model wing (a brim of marginal hairs in the planform)
// scales every point and leaves β unchanged.
TEST(StrokePlaneRule, BetaDoesNotDependOnTheWingLength) {
  const synth::Preset preset = synth::MakePreset("encarsia");
  const KinematicSeries s = NoisyPresetSeries(preset, 190, 0.5, 3);
  Morphology longer = preset.morphology;
  std::vector<Eigen::Vector2d> outline = longer.wing.outline();
  for (Eigen::Vector2d& p : outline) p.x() *= 1.15;
  longer.wing = Planform(outline);
  const AnalysisResult a = Analyse(s, preset.morphology, AnalysisOptions());
  const AnalysisResult b = Analyse(s, longer, AnalysisOptions());
  EXPECT_GT(longer.wing.WingLength(), 1.1 * preset.morphology.wing.WingLength());
  EXPECT_NEAR(RadToDeg(a.beta), RadToDeg(b.beta), 1e-6);
}

}  // namespace
}  // namespace wingbeat
