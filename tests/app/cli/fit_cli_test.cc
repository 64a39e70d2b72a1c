// wingbeat fit end to end on sample_frames/ (the synthetic E. formosa recording): the first 40
// frames (1.4 wingbeats, through both stroke reversals) from the truth's first pose, scored
// against the renderer's truth; a hovering sequence from the automatic first-frame search; a
// far-off guess recovered; resume continues an interrupted run; bad input is refused.
//
// Tolerances are today's measured accuracy at 416 × 320 px with a margin; on the sample they
// are at issue 4's targets (φ, θ ≤ 1°, ψ ≤ 2°, d_m/R ≤ 0.01 RMS) or tighter.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/json_io.h"
#include "core/kinematic_series.h"
#include "core/truth_io.h"
#include "fitting/accuracy.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

namespace fs = std::filesystem;

std::string SampleArgs() {
  const fs::path s = test::SourceDir() / "sample_frames";
  return (s / "recording.json").string() + " --calibration " +
         (s / "truth" / "cameras_true.json").string() + " --guess-from-truth -q";
}

// Renders a 40-frame sequence from 0.2 T before the foremost position at 416 × 320 (noise
// 0.35), with `extra` synth options (preset, rig), into `folder`.
bool Synthesize(const fs::path& folder, const std::string& extra, int frames = 40) {
  return test::RunCli("synth " + folder.string() + " " + extra + " --frames " +
                      std::to_string(frames) + " --start-phase -0.2 --size 416x320 --noise 0.35"
                      " --no-calibration --png-compression 1 -q")
             .exit_code == 0;
}

// Tolerances on one synthetic sequence's fit (RMS over the valid frames).
struct Tolerances {
  double phi_deg, theta_deg, psi_deg, dm_over_r, body_um = 5.0, axis_deg = 1.0, roll_deg = 180;
};

// Fits `recording` (its true cameras; `start` picks the first pose: the truth's, a guess
// file, or "" for the automatic search) and checks the accuracy. Returns the CLI's output.
std::string FitAndCheck(const fs::path& recording, const std::string& extra, const fs::path& out,
                        int min_compared, const Tolerances& tol,
                        const std::string& start = "--guess-from-truth") {
  const fs::path truth_dir = recording.parent_path() / "truth";
  const test::CommandResult res =
      test::RunCli("fit " + recording.string() + " --calibration " +
                   (truth_dir / "cameras_true.json").string() + " " + start + " -q " + extra +
                   " -o " + out.string());
  EXPECT_EQ(res.exit_code, 0) << res.output;
  if (res.exit_code != 0) return res.output;
  EXPECT_TRUE(fs::exists(out.parent_path() / "fits.csv"));
  const KinematicSeries fit = KinematicSeries::Load(out);
  // Each valid frame carries one-σ uncertainties from the Ceres covariance: finite, positive,
  // and small for a wing seen in three views. (They are the noise part only: the errors
  // against the truth are a few σ, the model's own bias.)
  int with_sd = 0, valid = 0;
  for (const auto& f : fit.frames) {
    if (!f.valid) continue;
    ++valid;
    const WingFrame& w = f.wings[0];
    if (std::isfinite(w.sd_phi) && std::isfinite(w.sd_theta) && std::isfinite(w.sd_psi) &&
        std::isfinite(w.sd_d_max_mm)) {
      ++with_sd;
      EXPECT_GT(w.sd_phi, 0);
      EXPECT_LT(RadToDeg(w.sd_psi), 5.0) << "frame " << f.frame;
    }
  }
  EXPECT_GE(with_sd, 0.9 * valid);
  // The body's, from its outline alone: the long axis is well seen, the roll about it barely
  // (the ellipsoids' cross-sections are nearly round). Sample: median σ 0.30° body angle,
  // 1.7° roll, 2.5 µm position against an RMS position error of 2.1 µm.
  std::vector<double> sd_roll, sd_angle, sd_position_um;
  for (const auto& f : fit.frames) {
    const BodyUncertainty& b = f.body_sd;
    if (!f.valid || !std::isfinite(b.roll) || !std::isfinite(b.body_angle) ||
        !b.translation_mm.allFinite())
      continue;
    sd_roll.push_back(b.roll);
    sd_angle.push_back(b.body_angle);
    sd_position_um.push_back(1000 * b.translation_mm.norm());
  }
  EXPECT_GE(sd_roll.size(), 0.9 * valid);
  auto median = [](std::vector<double> v) -> double {
    if (v.empty()) return NAN;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  const double roll_sd = median(sd_roll), angle_sd = median(sd_angle),
               position_sd_um = median(sd_position_um);
  std::printf("body one-sigma (median): position %.2f um, body angle %.2f deg, roll %.2f deg\n",
              position_sd_um, RadToDeg(angle_sd), RadToDeg(roll_sd));
  EXPECT_GT(roll_sd, 2 * angle_sd);
  const fitting::FitAccuracy a =
      fitting::CompareWithTruth(fit, LoadSyntheticTruth(truth_dir / "truth.json"));
  std::printf("%s\n", a.Table().c_str());
  // The position's σ is the size of its error: neither an order too small nor too large.
  EXPECT_GT(a.rms_body_position_um, 0.25 * position_sd_um);
  EXPECT_LT(a.rms_body_position_um, 4 * position_sd_um);
  EXPECT_GE(a.frames_compared, min_compared);  // the rest flagged
  EXPECT_LT(a.rms_phi_deg, tol.phi_deg);
  EXPECT_LT(a.rms_theta_deg, tol.theta_deg);
  EXPECT_LT(a.rms_psi_deg, tol.psi_deg);
  EXPECT_LT(a.rms_dm_over_r, tol.dm_over_r);
  EXPECT_LT(a.rms_body_position_um, tol.body_um);
  EXPECT_LT(a.rms_body_angle_deg, tol.axis_deg);
  EXPECT_LT(a.rms_body_roll_deg, tol.roll_deg);
  return res.output;
}

// With the temporal refinement (the default, 4 sweeps; the roll averaged over a wingbeat; its
// membrane edges corrected for blur) and without it (--temporal 0); without the refinement's edge
// correction (--edge-correction off) and with the correction in the passes as well (all).
// Each must meet issue 4's targets on these 40 frames (the tolerances below); the refinement
// and its edge correction act on the outline's mask residuals.
TEST(FitCli, TracksTheSampleRecordingAgainstTheTruth) {
  test::ScratchDir dir("fitcli");
  const fs::path rec = test::SourceDir() / "sample_frames" / "recording.json";
  const fs::path out = dir.path() / "fits.json";
  const std::string refined =
      FitAndCheck(rec, "--end 40", out, 36, {1.0, 0.6, 2.0, 0.010, 1.5, 0.5, 1.0});
  EXPECT_NE(refined.find("temporal refinement"), std::string::npos) << refined;
  EXPECT_EQ(KinematicSeries::Load(out).frames.size(), 40u);
  const KinematicSeries truth =
      LoadSyntheticTruth(test::SourceDir() / "sample_frames" / "truth" / "truth.json");
  auto fit_to = [&](const std::string& tag, const std::string& args, const Tolerances& tol) {
    const fs::path path = dir.path() / tag / "fits.json";
    fs::create_directories(path.parent_path());
    FitAndCheck(rec, "--end 40 " + args, path, 36, tol);
    return fitting::CompareWithTruth(KinematicSeries::Load(path), truth);
  };
  const fitting::FitAccuracy with = fitting::CompareWithTruth(KinematicSeries::Load(out), truth);
  const fitting::FitAccuracy without = fit_to("plain", "--temporal 0", {1.3, 1.0, 3.0, 0.025});
  EXPECT_LT(with.rms_psi_deg, without.rms_psi_deg - 0.2);
  EXPECT_LT(with.rms_dm_over_r, without.rms_dm_over_r - 0.002);
  EXPECT_LT(with.rms_phi_deg, without.rms_phi_deg);
  EXPECT_LT(with.rms_theta_deg, without.rms_theta_deg);
  EXPECT_LT(with.rms_body_roll_deg, without.rms_body_roll_deg - 1.0);
  const fitting::FitAccuracy uncorrected =
      fit_to("uncorrected", "--edge-correction off", {1.1, 0.8, 2.5, 0.015});
  EXPECT_LT(with.rms_psi_deg, uncorrected.rms_psi_deg - 0.2);
  EXPECT_LT(with.rms_dm_over_r, uncorrected.rms_dm_over_r);
  fit_to("everywhere", "--edge-correction all", {0.8, 0.8, 2.0, 0.012});
}

// --errors writes the per-frame errors behind the accuracy table: one row per compared frame,
// whose RMS is the table's.
TEST(FitCli, WritesPerFrameErrorsAgainstTheTruth) {
  test::ScratchDir dir("fiterrors");
  const fs::path out = dir.path() / "fits.json", errors = dir.path() / "errors.csv";
  const test::CommandResult res = test::RunCli("fit " + SampleArgs() + " --end 6 --one-way -o " +
                                               out.string() + " --errors " + errors.string());
  ASSERT_EQ(res.exit_code, 0) << res.output;
  std::ifstream in(errors);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line.rfind("frame,time_s,right_dphi_deg,right_dtheta_deg,right_dpsi_deg,right_ddm_over_R,", 0), 0u) << line;
  const fitting::FitAccuracy a = fitting::CompareWithTruth(
      KinematicSeries::Load(out),
      LoadSyntheticTruth(test::SourceDir() / "sample_frames" / "truth" / "truth.json"));
  double sum_psi = 0;
  int rows = 0;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::vector<double> v;
    for (std::string cell; std::getline(ss, cell, ',');) v.push_back(std::stod(cell));
    ASSERT_EQ(v.size(), 13u) << line;
    EXPECT_EQ(static_cast<int>(v[0]), rows);
    sum_psi += v[4] * v[4] + v[8] * v[8];
    ++rows;
  }
  EXPECT_EQ(rows, 6);
  EXPECT_NEAR(std::sqrt(sum_psi / (2 * rows)), a.rms_psi_deg, 2e-3);
  // An existing errors file is the user's: refused without --force, naming it.
  const test::CommandResult again = test::RunCli("fit " + SampleArgs() + " --end 2 --one-way -o " +
                                                 (dir.path() / "other.json").string() +
                                                 " --errors " + errors.string());
  EXPECT_NE(again.exit_code, 0);
  EXPECT_NE(again.output.find("errors.csv"), std::string::npos) << again.output;
}

// The same recording gives the same results, byte for byte, from run to run and on one
// thread or two: 60 frames (two wingbeats, so the merge's candidates from the neighbouring
// wingbeat and the refinement's wingbeat mean take part). A dangling reference into the merge's
// start list once made the periodic candidates read freed memory: runs then differed.
TEST(FitCli, ResultsDoNotDependOnTheRunOrTheThreadCount) {
  test::ScratchDir dir("fitrepeat");
  const fs::path rec = test::SourceDir() / "sample_frames" / "recording.json";
  auto fit = [&](const std::string& name, int threads) {
    const fs::path out = dir.path() / name;
    // The true cameras: a fresh checkout has no sample_frames/calibration.json (the demo makes it).
    const test::CommandResult res = test::RunCli(
        "fit " + rec.string() + " --calibration " +
        (rec.parent_path() / "truth" / "cameras_true.json").string() + " --end 60 -q --threads " +
        std::to_string(threads) + " -o " + out.string());
    EXPECT_EQ(res.exit_code, 0) << res.output;
    std::ifstream in(out, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  const std::string a = fit("a.json", 2), b = fit("b.json", 2), c = fit("c.json", 1);
  ASSERT_FALSE(a.empty());
  EXPECT_TRUE(a == b) << "two runs on 2 threads differ";
  EXPECT_TRUE(a == c) << "1 thread and 2 threads differ";
}

// The sample's frames stored as 12-bit values (× 16) in 16-bit PNGs: `wingbeat fit` from the
// automatic start gives every frame's wings and body within 0.5° of the 8-bit fit, and the same
// frames valid (the silhouettes are relative to each camera's background, never to DN).
TEST(FitCli, EightAndTwelveBitCopiesOfTheSameFramesFitAlike) {
  test::ScratchDir dir("fitbits");
  const fs::path sample = test::SourceDir() / "sample_frames";
  nlohmann::json eight = ReadJsonFile(sample / "recording.json");
  eight["morphology"] = (sample / "morphology.json").string();
  eight.erase("truth");
  eight.erase("calibration");
  nlohmann::json twelve = eight;
  for (size_t c = 0; c < eight["cameras"].size(); ++c) {
    const std::string folder = eight["cameras"][c]["source"]["folder"];
    eight["cameras"][c]["source"]["folder"] = (sample / folder).string();
    twelve["cameras"][c]["source"]["folder"] = (dir.path() / folder).string();
    twelve["cameras"][c]["bit_depth"] = 12;
    fs::create_directories(dir.path() / folder);
    for (const auto& entry : fs::directory_iterator(sample / folder)) {
      const cv::Mat v8 = cv::imread(entry.path().string(), cv::IMREAD_UNCHANGED);
      ASSERT_EQ(v8.type(), CV_8UC1) << entry.path();
      cv::Mat v12;
      v8.convertTo(v12, CV_16U, 16);
      ASSERT_TRUE(cv::imwrite((dir.path() / folder / entry.path().filename()).string(), v12,
                              {cv::IMWRITE_PNG_COMPRESSION, 1}));
    }
  }
  WriteJsonFile(dir.path() / "eight.json", eight);
  WriteJsonFile(dir.path() / "twelve.json", twelve);
  auto fit = [&](const std::string& name) {
    const fs::path out = dir.path() / name / "fits.json";
    const test::CommandResult res = test::RunCli(
        "fit " + (dir.path() / (name + ".json")).string() + " --calibration " +
        (sample / "truth" / "cameras_true.json").string() + " --end 30 -q -o " + out.string());
    EXPECT_EQ(res.exit_code, 0) << res.output;
    return KinematicSeries::Load(out);
  };
  const KinematicSeries a = fit("eight"), b = fit("twelve");
  ASSERT_EQ(a.frames.size(), b.frames.size());
  ASSERT_GE(a.frames.size(), 30u);
  auto apart_deg = [](double x, double y) { return std::abs(RadToDeg(std::remainder(x - y, 2 * kPi))); };
  for (size_t i = 0; i < a.frames.size(); ++i) {
    const FrameKinematics &fa = a.frames[i], &fb = b.frames[i];
    EXPECT_EQ(fa.valid, fb.valid) << "frame " << fa.frame;
    const Eigen::Matrix3d ra = fa.world_from_body.RotationMatrix(), rb = fb.world_from_body.RotationMatrix();
    EXPECT_LT(RadToDeg(std::acos(std::clamp(0.5 * ((ra.transpose() * rb).trace() - 1), -1.0, 1.0))), 0.5)
        << "frame " << fa.frame << ": body";
    for (int w = 0; w < 2; ++w) {
      const WingFrame &wa = fa.wings[w], &wb = fb.wings[w];
      EXPECT_LT(apart_deg(wa.phi, wb.phi), 0.5) << "frame " << fa.frame << " wing " << w << " phi";
      EXPECT_LT(apart_deg(wa.theta, wb.theta), 0.5) << "frame " << fa.frame << " wing " << w << " theta";
      EXPECT_LT(apart_deg(wa.psi, wb.psi), 0.5) << "frame " << fa.frame << " wing " << w << " psi";
    }
  }
}

// Fast mode (--fast: forward only, the other starts only where the prediction and the last fit
// fail, then the temporal refinement) on the same 40 frames: issue 4's targets. Its forward
// pass keeps the sample's wings, so it does not fit again both ways.
TEST(FitCli, FastModeTracksTheSampleRecording) {
  test::ScratchDir dir("fitfast");
  const std::string log =
      FitAndCheck(test::SourceDir() / "sample_frames" / "recording.json", "--end 40 --fast",
                  dir.path() / "fits.json", 36, {1.0, 1.0, 2.0, 0.01});
  EXPECT_EQ(log.find("fitted again both ways"), std::string::npos) << log;
  EXPECT_EQ(log.find("backward pass"), std::string::npos) << log;
}

// --fast's forward pass, with its fewer starts, loses the wings of a rig turned 40° (as the
// forward pass alone does: BothWaysKeepsAWingTheForwardPassLosesOnATurnedRig), and the frames
// it loses mostly fit their wrong branch well enough not to be flagged. It sees that in the
// consistency check: many frames leave the other wingbeats. It then fits again as the default
// does, and must then keep every frame within 10°, where forward only (--one-way, which never
// falls back) loses dozens.
TEST(FitCli, FastModeFitsAgainBothWaysWhereItsForwardPassLosesWings) {
  test::ScratchDir dir("fitfastturned");
  const fs::path rec = dir.path() / "turned";
  ASSERT_TRUE(Synthesize(rec, "--rig-turn 40", 120));
  const KinematicSeries truth = LoadSyntheticTruth(rec / "truth" / "truth.json");
  auto run = [&](const std::string& tag, const std::string& mode, std::string* log) {
    const fs::path out = dir.path() / tag / "fits.json";
    const test::CommandResult res = test::RunCli(
        "fit " + (rec / "recording.json").string() + " --calibration " +
        (rec / "truth" / "cameras_true.json").string() + " --guess-from-truth --wingbeats 0 -q " +
        mode + " -o " + out.string());
    EXPECT_EQ(res.exit_code, 0) << res.output;
    *log = res.output;
    return fitting::CompareWithTruth(KinematicSeries::Load(out), truth);
  };
  std::string fast_log, forward_log;
  const fitting::FitAccuracy fast = run("fast", "--fast", &fast_log);
  const fitting::FitAccuracy forward = run("forward", "--fast --one-way", &forward_log);
  std::printf("%s\n%s\n", fast.Table().c_str(), forward.Table().c_str());
  EXPECT_NE(fast_log.find("fitted again both ways"), std::string::npos) << fast_log;
  EXPECT_NE(fast_log.find("backward pass"), std::string::npos) << fast_log;
  EXPECT_EQ(forward_log.find("fitted again both ways"), std::string::npos) << forward_log;
  EXPECT_EQ(fast.frames_over_10deg, 0);
  EXPECT_LT(fast.rms_psi_deg, 2.0);
  EXPECT_LT(fast.rms_dm_over_r, 0.012);
  EXPECT_GT(forward.frames_over_10deg, 20);
}

// A second sequence: normal hovering (horizontal stroke plane), rendered here, 40 frames from
// 0.2 T before the foremost position, started by the automatic first-frame search (no guess).
// It must meet all of issue 4's targets, the body's roll included.
TEST(FitCli, TracksANormalHoveringSequenceWithoutAGuess) {
  test::ScratchDir dir("fithover");
  const fs::path rec = dir.path() / "hover";
  ASSERT_TRUE(Synthesize(rec, "--preset hover"));
  const std::string out =
      FitAndCheck(rec / "recording.json", "", dir.path() / "fits.json", 36,
                  {1.0, 1.0, 2.0, 0.01, 5.0, 1.0, 1.0}, "");
  EXPECT_NE(out.find("automatic first frame"), std::string::npos) << out;
}

// A first-frame guess far off (wings turned by 80–100°, body 87 µm away) is noticed by its
// poor overlap and replaced by the automatic search; the run then tracks as from the truth.
TEST(FitCli, RecoversFromAFarOffGuess) {
  test::ScratchDir dir("fitbadguess");
  const fs::path truth_start = dir.path() / "truth_start.json";
  ASSERT_EQ(test::RunCli("fit " + SampleArgs() + " --end 1 -o " + truth_start.string()).exit_code, 0);
  KinematicSeries guess = KinematicSeries::Load(truth_start);
  FrameKinematics& f = guess.frames.at(0);
  f.wings[0].phi += DegToRad(100);
  f.wings[1].phi -= DegToRad(80);
  f.wings[1].psi += DegToRad(60);
  f.world_from_body.translation += Eigen::Vector3d(0.05, 0.05, 0.05);
  const fs::path guess_file = dir.path() / "guess.json";
  guess.Save(guess_file);
  const fs::path rec = test::SourceDir() / "sample_frames" / "recording.json";
  const std::string out = FitAndCheck(rec, "--end 20", dir.path() / "fits.json", 18,
                                      {1.5, 1.5, 3.5, 0.03}, "--guess " + guess_file.string());
  EXPECT_NE(out.find("using the automatic search instead"), std::string::npos) << out;
}

// Other camera angles: with the rig turned 40° the forward pass alone (--one-way) loses the
// left wing at the rear stroke reversal; the backward pass from the last frame (started by the
// automatic search) keeps it, and the merge (candidates within 0.03 of the best overlap, one
// per frame by dynamic programming on cost + smoothness) takes each frame's better pass, or
// the same phase one wingbeat away where both passes went wrong, or each pass's fit with the
// lost wing mirrored from the other. Three wingbeats (84 frames), so that the neighbouring
// wingbeats exist. A lost wing is 30° and more off: the bounds say the wing is kept. Still
// short of issue 4's ψ target here.
TEST(FitCli, BothWaysKeepsAWingTheForwardPassLosesOnATurnedRig) {
  test::ScratchDir dir("fitturned");
  const fs::path rec = dir.path() / "turned";
  ASSERT_TRUE(Synthesize(rec, "--rig-turn 40", 84));
  const fs::path out = dir.path() / "fits.json";
  const std::string log = FitAndCheck(rec / "recording.json", "--wingbeats 0", out, 80,
                                      {1.5, 1.0, 3.5, 0.02});
  EXPECT_NE(log.find("backward pass"), std::string::npos) << log;
  const fitting::FitAccuracy a = fitting::CompareWithTruth(
      KinematicSeries::Load(out), LoadSyntheticTruth(rec / "truth" / "truth.json"));
  EXPECT_LE(a.frames_over_10deg, 3);
  EXPECT_LT(a.max_angle_error_deg, 15);
}

// The body's roll on a rig turned 40°, rendered without noise, blur or hairs: from the
// ellipsoids' outline alone (--roll-from-wings off) and with the wings' hinges (all, σ 10°).
// Both must meet issue 4's body targets: the outline is fitted to the located edges, not the
// threshold's boundary, and ignores contour points just inside the other ellipsoids
// (frame_fitter.h).
TEST(FitCli, TheOutlineAndTheWingsBothFindTheRollOnAHairlessTurnedRig) {
  test::ScratchDir dir("fitroll");
  const fs::path rec = dir.path() / "bare";
  ASSERT_EQ(test::RunCli("synth " + rec.string() +
                         " --rig-turn 40 --frames 56 --start-phase -0.2 --size 416x320 --noise 0"
                         " --blur 0.3 --shutter-us 2 --leave-out appendages,hairs,vein"
                         " --no-calibration --png-compression 1 -q")
                .exit_code,
            0);
  for (const std::string mode : {"off", "all --roll-from-wings-sigma 10"}) {
    const fs::path out = dir.path() / mode.substr(0, 3) / "fits.json";
    FitAndCheck(rec / "recording.json", "--wingbeats 0 --roll-from-wings " + mode, out, 56,
                {0.8, 0.6, 2.0, 0.01, 1.2, 0.5, 1.0});
  }
}

// --body-edges: the body's outline fitted to its located edges (the default) or to the body
// mask's boundary (threshold). The sample's first 20 frames, forward only, without the
// refinement, from the truth: the mask's boundary lies ≈ 0.7 px inside the body against the
// background and outside it beside a membrane, so the located edges must place the body and its
// roll better.
TEST(FitCli, BodyEdgesLocatedFitTheBodyBetterThanTheThreshold) {
  test::ScratchDir dir("fitbodyedges");
  const fs::path rec = test::SourceDir() / "sample_frames" / "recording.json";
  const KinematicSeries truth =
      LoadSyntheticTruth(test::SourceDir() / "sample_frames" / "truth" / "truth.json");
  auto fit = [&](const std::string& mode) {
    const fs::path out = dir.path() / mode / "fits.json";
    FitAndCheck(rec, "--end 20 --one-way --temporal 0 --body-edges " + mode, out, 19,
                {2.5, 1.5, 6.0, 0.04});
    return fitting::CompareWithTruth(KinematicSeries::Load(out), truth);
  };
  const fitting::FitAccuracy located = fit("located"), threshold = fit("threshold");
  EXPECT_LT(located.rms_body_position_um, 0.6 * threshold.rms_body_position_um);
  EXPECT_LT(located.rms_body_roll_deg, threshold.rms_body_roll_deg - 1.0);
  EXPECT_LT(located.rms_body_angle_deg, threshold.rms_body_angle_deg);
  EXPECT_NE(test::RunCli("fit " + rec.string() + " --body-edges sharp").exit_code, 0);
}

// --membrane-steps: the membrane's edges (wing.membrane_xi_eta_mm, which synth writes for the
// hair brim it draws) fitted where they can be located, or only the wing mask's boundary
// (off). Two wingbeats of the blurred, turned rig (blur 1.3 px, 40 µs): the brim, pale and
// longest at the trailing edge, shrinks in the mask with the blur, which turns the wings about
// their span in the rowing unless the membrane's edges are fitted.
// A morphology without a membrane fits exactly as off.
TEST(FitCli, MembraneEdgesTurnTheWingsLessThanTheMasksBoundary) {
  test::ScratchDir dir("fitmembrane");
  const fs::path rec = dir.path() / "rec";
  ASSERT_TRUE(Synthesize(rec, "--blur 1.3 --shutter-us 40 --rig-turn 40 --rig-tilt 12 --seed 1", 56));
  const KinematicSeries truth = LoadSyntheticTruth(rec / "truth" / "truth.json");
  const nlohmann::json truth_json = ReadJsonFile(rec / "truth" / "truth.json");
  auto rowing_psi = [&](const fitting::FitAccuracy& acc) {
    double sum = 0;
    int n = 0;
    for (const auto& e : acc.frames) {
      const double t = std::fmod(truth_json.at("frames").at(e.frame).at("t_over_T").get<double>(), 1.0);
      if (t >= 0.12) continue;
      sum += e.wings[0][2] + e.wings[1][2];
      n += 2;
    }
    EXPECT_GT(n, 8);
    return sum / std::max(n, 1);
  };
  auto run = [&](const std::string& tag, const std::string& mode) {
    const fs::path out = dir.path() / tag / "fits.json";
    const test::CommandResult res = test::RunCli(
        "fit " + (rec / "recording.json").string() + " --calibration " +
        (rec / "truth" / "cameras_true.json").string() + " -q --membrane-steps " + mode +
        " -o " + out.string());
    EXPECT_EQ(res.exit_code, 0) << res.output;
    return fitting::CompareWithTruth(KinematicSeries::Load(out), truth);
  };
  const fs::path on_path = dir.path() / "on" / "fits.json";
  FitAndCheck(rec / "recording.json", "--membrane-steps on", on_path, 50,
              {1.0, 1.0, 2.6, 0.02, 1.5, 0.5, 1.0}, "");
  const fitting::FitAccuracy on = fitting::CompareWithTruth(KinematicSeries::Load(on_path), truth);
  const fitting::FitAccuracy off = run("off", "off");
  const double rowing_on = rowing_psi(on), rowing_off = rowing_psi(off);
  std::printf("mean ψ error over t/T < 0.12: on %.2f°, off %.2f°\n", rowing_on, rowing_off);
  EXPECT_LT(std::abs(rowing_on), 3.0);
  EXPECT_LT(rowing_off, rowing_on - 0.6);
  // Without the membrane in the morphology there is nothing to fit: off's result exactly.
  nlohmann::json morphology = ReadJsonFile(rec / "morphology.json");
  ASSERT_TRUE(morphology["wing"].contains("membrane_xi_eta_mm"));
  morphology["wing"].erase("membrane_xi_eta_mm");
  WriteJsonFile(rec / "morphology.json", morphology);
  const fitting::FitAccuracy bare = run("bare", "on");
  EXPECT_EQ(bare.rms_psi_deg, off.rms_psi_deg);
  EXPECT_EQ(bare.rms_dm_over_r, off.rms_dm_over_r);
}

// Re-detection (--redetect) forced on almost every frame of a sequence that tracks well: the
// fresh searches compete with the tracked fit and must not pull it off a branch (12 frames of
// the sample; the refits on the whole dark region may cost ψ some precision, within the
// bounds below).
TEST(FitCli, RedetectionDoesNotDisturbAGoodTrack) {
  test::ScratchDir dir("fitredetect");
  const std::string out =
      FitAndCheck(test::SourceDir() / "sample_frames" / "recording.json",
                  "--end 12 --one-way --redetect 0.0001", dir.path() / "fits.json", 11,
                  {1.5, 1.5, 4.0, 0.035});
  EXPECT_NE(out.find("searched afresh"), std::string::npos) << out;
}

// A resume continues an interrupted run with the same inputs (fault_injection_test.cc kills
// and resumes; fit_resume_test.cc stops and resumes in the library): a complete run has nothing
// to resume, and a resume with other options is refused naming them.
TEST(FitCli, ResumeContinuesOnlyTheSameRunAndRefusesToOverwrite) {
  test::ScratchDir dir("fitresume");
  const fs::path out = dir.path() / "not_made_yet" / "fits.json";  // fit makes the folder
  ASSERT_EQ(test::RunCli("fit " + SampleArgs() + " --temporal 0 --end 4 -o " + out.string()).exit_code, 0);
  const KinematicSeries first = KinematicSeries::Load(out);
  // Without --force or --resume the results file is the user's: refused.
  const test::CommandResult again = test::RunCli("fit " + SampleArgs() + " --end 6 -o " + out.string());
  EXPECT_NE(again.exit_code, 0);
  EXPECT_NE(again.output.find(out.filename().string()), std::string::npos) << again.output;
  const test::CommandResult other =
      test::RunCli("fit " + SampleArgs() + " --temporal 0 --end 6 --resume -o " + out.string());
  EXPECT_NE(other.exit_code, 0);
  EXPECT_NE(other.output.find("--end was 4, now 6"), std::string::npos) << other.output;
  const test::CommandResult resumed =
      test::RunCli("fit " + SampleArgs() + " --temporal 0 --end 4 --resume -o " + out.string());
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("is complete: nothing to resume"), std::string::npos) << resumed.output;
  const KinematicSeries both = KinematicSeries::Load(out);
  ASSERT_EQ(both.frames.size(), first.frames.size());
  for (size_t i = 0; i < first.frames.size(); ++i) {
    EXPECT_EQ(both.frames[i].frame, first.frames[i].frame);
    EXPECT_EQ(both.frames[i].wings[0].phi, first.frames[i].wings[0].phi);
  }
}

// Issue 4's bad input on a recording of its own: no calibration yet (the manifest names
// calibration.json, which does not exist), a camera that sees nothing in one frame (a blank
// frame: that frame is flagged, the others fitted), and a frame file that cannot be read (an
// error naming the camera, the frame and the file).
TEST(FitCli, NamesAMissingCalibrationFlagsABlankFrameAndNamesAnUnreadableOne) {
  test::ScratchDir dir("fitbadinput");
  const fs::path rec = dir.path() / "rec";
  ASSERT_TRUE(Synthesize(rec, "", 12));
  const std::string fit = "fit " + (rec / "recording.json").string();
  const test::CommandResult no_calibration =
      test::RunCli(fit + " -q -o " + (dir.path() / "a" / "fits.json").string());
  EXPECT_NE(no_calibration.exit_code, 0);
  EXPECT_NE(no_calibration.output.find("calibration.json does not exist"), std::string::npos)
      << no_calibration.output;
  EXPECT_NE(no_calibration.output.find("--calibration"), std::string::npos) << no_calibration.output;

  const std::string with_cameras = fit + " --calibration " +
                                   (rec / "truth" / "cameras_true.json").string() +
                                   " --guess-from-truth --wingbeats 0 -q";
  // Camera 2's frame 6 shows the backlight alone.
  const fs::path blank_path = rec / "cam2" / "frame_000006.png";
  const cv::Mat frame = cv::imread(blank_path.string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(frame.empty());
  cv::Mat blank(frame.size(), frame.type(), cv::Scalar::all(cv::mean(frame)[0] + 10));
  ASSERT_TRUE(cv::imwrite(blank_path.string(), blank));
  const fs::path out = dir.path() / "b" / "fits.json";
  const test::CommandResult blank_run = test::RunCli(with_cameras + " -o " + out.string());
  ASSERT_EQ(blank_run.exit_code, 0) << blank_run.output;
  const KinematicSeries fits = KinematicSeries::Load(out);
  ASSERT_EQ(fits.frames.size(), 12u);
  for (const auto& f : fits.frames) {
    if (f.frame == 6) {
      EXPECT_FALSE(f.valid);
      EXPECT_NE(f.flag.find("cam2"), std::string::npos) << f.flag;
    } else {
      EXPECT_TRUE(f.valid) << "frame " << f.frame << ": " << f.flag;
    }
  }
  // Camera 1's frame 9 is an empty file.
  { std::ofstream truncate(rec / "cam1" / "frame_000009.png", std::ios::trunc); }
  const fs::path out_c = dir.path() / "c" / "fits.json";
  const test::CommandResult unreadable = test::RunCli(with_cameras + " -o " + out_c.string());
  EXPECT_NE(unreadable.exit_code, 0);
  for (const char* part : {"camera 'cam1'", "frame 9", "frame_000009.png"})
    EXPECT_NE(unreadable.output.find(part), std::string::npos) << part << "\n" << unreadable.output;
}

TEST(FitCli, RejectsAMissingGuessFileAndAMissingRecording) {
  test::ScratchDir dir("fitbad");
  // (The true cameras: a fresh checkout has no calibration.json until the demo writes it.)
  const fs::path sample = test::SourceDir() / "sample_frames";
  const test::CommandResult no_guess = test::RunCli(
      "fit " + (sample / "recording.json").string() + " --calibration " +
      (sample / "truth" / "cameras_true.json").string() + " --end 2 -q -o " +
      (dir.path() / "f.json").string() + " --guess " + (dir.path() / "no_such_guess.json").string());
  EXPECT_NE(no_guess.exit_code, 0);
  EXPECT_NE(no_guess.output.find("no_such_guess.json"), std::string::npos) << no_guess.output;
  const test::CommandResult missing = test::RunCli("fit " + (dir.path() / "nope.json").string());
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_NE(missing.output.find("nope.json"), std::string::npos) << missing.output;
}

}  // namespace
}  // namespace wingbeat
