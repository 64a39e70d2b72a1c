// Resuming a fit continues the same computation: a run stopped after N frames (the stop flag
// the GUI and the CLI set) and resumed from its results file equals an uninterrupted run to
// 1e-9, forward only (the prediction history, the wingbeat period and the costs the fast mode
// compares come from the checkpoint) and both ways with the temporal refinement (which run
// over the whole range from the forward pass's checkpoint). A results file from other inputs
// is refused, naming them.

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "calib/rig_loader.h"
#include "core/error.h"
#include "core/morphology.h"
#include "core/recording.h"
#include "core/truth_io.h"
#include "fitting/fit_batch.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

namespace fs = std::filesystem;

// Fits sample_frames/ from the truth's first pose; stops once `stop_after` frames are reported
// (0: never).
KinematicSeries Fit(fitting::FitBatchOptions options, const fs::path& output, long stop_after) {
  const fs::path dir = test::SourceDir() / "sample_frames";
  Recording recording = Recording::Open(dir / "recording.json");
  const RecordingManifest& m = recording.Manifest();
  const KinematicSeries truth = LoadSyntheticTruth(dir / "truth" / "truth.json");
  const Eigen::Vector3d up = -m.gravity_W.normalized();
  FrameKinematics initial;
  fitting::ModelParameters::FromFrame(truth.frames.front(), truth.beta_ref, up)
      .ToFrame(DegToRad(options.beta_ref_deg), up, &initial);
  options.inputs = {{"recording", "sample"}, {"options", "test"}};
  fitting::FitBatch batch(&recording, CameraRig::Load(dir / "truth" / "cameras_true.json"),
                          Morphology::Load(m.Resolve(m.morphology)), options);
  std::atomic<bool> stop{false};
  const Progress progress(
      [&](long done, long, const std::string& stage) {
        if (stop_after > 0 && stage == "fitting" && done >= stop_after) stop = true;
      },
      &stop);
  return batch.Run(initial, output, progress);
}

void ExpectResumeEqualsStraight(const fitting::FitBatchOptions& base, const std::string& tag,
                                const std::vector<long>& stops) {
  test::ScratchDir dir(tag);
  const KinematicSeries straight = Fit(base, dir / "straight.json", 0);
  for (long stop : stops) {
    SCOPED_TRACE("stopped after " + std::to_string(stop) + " frames");
    const fs::path out = dir / ("stopped" + std::to_string(stop) + ".json");
    const KinematicSeries partial = Fit(base, out, stop);
    EXPECT_LT(partial.frames.size(), straight.frames.size());
    std::ifstream in(out);
    const nlohmann::json state = nlohmann::json::parse(in).at("resume");
    if (stop > 40 && !base.tracking.bidirectional) {
      EXPECT_GT(state.at("period_frames").get<double>(), 20) << "the period is part of the state";
    }
    fitting::FitBatchOptions resume = base;
    resume.resume = true;
    const KinematicSeries resumed = Fit(resume, out, 0);
    EXPECT_LT(test::MaxKinematicsDifference(resumed, straight), 1e-9);
    EXPECT_LT(test::MaxKinematicsDifference(KinematicSeries::Load(out),
                                            KinematicSeries::Load(dir / "straight.json")),
              1e-9);
  }
}

TEST(FitResume, ForwardOnlyResumedEqualsUninterrupted) {
  fitting::FitBatchOptions o;
  o.end_frame = 56;
  o.checkpoint_every = 10;
  o.tracking.confident_cost_ratio = 1.3;  // the fast mode: its cost and overlap of the last frame
  o.tracking.redetect_overlap_drop = 0.05;  // the recent overlaps
  // Stopped after the checkpoint at frame 40, by when the first wingbeat has set the period of
  // the periodic start (frame k - period's wings). Resumed without the period, frames
  // 40-55 differ by up to 0.15 rad.
  ExpectResumeEqualsStraight(o, "fitresume_forward", {42});
}

TEST(FitResume, BothWaysWithRefinementResumedEqualsUninterrupted) {
  fitting::FitBatchOptions o;
  o.end_frame = 14;
  o.checkpoint_every = 4;
  o.tracking.bidirectional = true;
  o.refinement.sweeps = 3;
  ExpectResumeEqualsStraight(o, "fitresume_both", {9});
}

TEST(FitResume, RefusesResultsFromOtherInputsNamingThem) {
  test::ScratchDir dir("fitresume_inputs");
  fitting::FitBatchOptions o;
  o.end_frame = 6;
  Fit(o, dir / "fits.json", 0);
  const fs::path data = test::SourceDir() / "sample_frames";
  Recording recording = Recording::Open(data / "recording.json");
  o.resume = true;
  o.inputs = {{"recording", "another"}, {"options", "test"}};
  fitting::FitBatch batch(&recording, CameraRig::Load(data / "truth" / "cameras_true.json"),
                          Morphology::Load(recording.Manifest().Resolve("morphology.json")), o);
  try {
    batch.Run(FrameKinematics(), dir / "fits.json");
    FAIL() << "resumed another recording's results";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("recording was sample, now another"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace wingbeat
