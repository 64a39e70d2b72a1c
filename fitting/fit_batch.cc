#include "fitting/fit_batch.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "core/conventions.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/wingbeats.h"
#include "fitting/batch_common.h"

namespace wingbeat::fitting {
namespace {

// Orders the calibrated cameras like the recording's and checks their image sizes.
CameraRig MatchRigToRecording(const CameraRig& rig, const Recording& rec) {
  CameraRig out;
  out.gravity_W = rig.gravity_W;
  for (int c = 0; c < rec.NumCameras(); ++c) {
    const RecordingCamera& rc = rec.camera(c);
    const Camera* match = nullptr;
    for (const auto& cam : rig.cameras)
      if (cam.name == rc.name) match = &cam;
    if (!match) {
      if (static_cast<int>(rig.cameras.size()) != rec.NumCameras())
        throw MakeError("fit: the calibration has no camera named '", rc.name, "'");
      match = &rig.cameras[c];  // unnamed match: same order
    }
    if (match->width != rc.source.width || match->height != rc.source.height)
      throw MakeError("fit: camera '", rc.name, "' records ", rc.source.width, "×",
                      rc.source.height, " frames but was calibrated at ", match->width, "×",
                      match->height);
    out.cameras.push_back(*match);
  }
  return out;
}

// The options checked against the recording, the searches set to run on the batch's cores.
FitBatchOptions CheckedFor(const Recording& recording, FitBatchOptions options) {
  options.Check();
  options.auto_init.threads = options.threads;
  if (recording.FrameRateHz() <= 0)
    throw MakeError(recording.Manifest().manifest_path.string(),
                    ": no frame rate (set frame_rate_hz per camera): times are needed");
  return options;
}

}  // namespace

void FitBatchOptions::Check() const {
  frame.Check();
  silhouette.Check();
  if (first_frame && end_frame && *end_frame <= *first_frame)
    throw MakeError("fit: the frame range is empty (end ≤ first)");
  if (checkpoint_every < 1) throw MakeError("fit: checkpoint_every must be ≥ 1");
  if (threads < 1) throw MakeError("fit: threads must be ≥ 1");
  frame_access.Check();
  auto_init.Check();
  tracking.Check();
  merge.Check();
  consistency.Check();
  refinement.Check();
}

FrameKinematics LoadInitialGuess(const std::filesystem::path& path, double* beta_ref,
                                 double wing_length_mm) {
  const nlohmann::json j = ReadJsonFile(path);
  if (j.value("format", std::string()) == "wingbeat-kinematics") {
    const KinematicSeries s = KinematicSeries::FromJson(j, path.string());
    if (s.frames.empty()) throw MakeError(path.string(), ": holds no frames");
    *beta_ref = s.beta_ref;
    return s.frames.front();
  }
  // A single frame: wrap it as a one-frame series so the same reader checks every field.
  nlohmann::json wrapped = {{"format", "wingbeat-kinematics"},
                            {"stroke_plane_ref_deg", j.value("stroke_plane_ref_deg", 0.0)},
                            {"gravity_W", {0, 0, -1}},
                            {"frame_rate_hz", 1},
                            {"wing_length_mm", wing_length_mm},
                            {"frames", nlohmann::json::array({j})}};
  wrapped["frames"][0]["frame"] = j.value("frame", 0);
  wrapped["frames"][0]["time_s"] = j.value("time_s", 0.0);
  const KinematicSeries s = KinematicSeries::FromJson(wrapped, path.string());
  *beta_ref = s.beta_ref;
  return s.frames.front();
}

FitBatch::FitBatch(Recording* recording, CameraRig rig, Morphology morphology,
                   FitBatchOptions options)
    : recording_(recording),
      options_(CheckedFor(*recording, std::move(options))),
      fitter_(MatchRigToRecording(rig, *recording), morphology, options_.frame),
      frames_(recording, &fitter_, options_.silhouette, options_.frame_access, options_.threads) {}

FrameKinematics FitBatch::AutoInitialFrame(std::optional<int> k, AutoInitResult* report) {
  const int requested = k.value_or(options_.first_frame.value_or(recording_->SyncBegin()));
  const Eigen::Vector3d up = -recording_->Manifest().gravity_W.normalized();
  const AutoInitOptions& ao = options_.auto_init;
  // Some frames are ambiguous on their own (the clap: both wings over each other). Search
  // on from the requested frame until the fit explains the silhouettes well; the run then
  // starts there.
  AutoInitResult r;
  int frame = requested;
  const int last = k ? requested : std::min(recording_->SyncEnd() - 1, requested + ao.frames_ahead);
  for (;; ++frame) {
    try {
      r = AutoInitialize(fitter_, frames_.StartSilhouettes(frame), up, ao);
      r.frame = frame;
    } catch (const Error& e) {
      if (frame >= last) throw MakeError("fit: frame ", frame, ": ", e.what());
      continue;
    }
    if ((r.fit.flag.empty() && MeanOverlap(r.fit) >= ao.confident_overlap) || frame >= last) break;
  }
  if (report) *report = r;
  if (!r.fit.flag.empty() || MeanOverlap(r.fit) < ao.confident_overlap)
    throw MakeError("fit: the automatic first-frame search found no good fit in frames ", requested,
                    "–", frame, " (best: ", r.fit.flag.empty() ? "" : r.fit.flag + ", ",
                    "mean overlap ", MeanOverlap(r.fit), " < ", ao.confident_overlap,
                    "): give a first-frame guess (--guess, or adjust it in the GUI)");
  if (frame != requested) {
    options_.first_frame = frame;
    notes_.push_back("the automatic search found frame " + std::to_string(requested) +
                     " ambiguous; the fit starts at frame " + std::to_string(frame));
  }
  FrameKinematics f;
  f.frame = frame;
  f.time_s = frame / recording_->FrameRateHz();
  StoreFit(r.fit, DegToRad(options_.beta_ref_deg), up, nullptr, &f);
  return f;
}

KinematicSeries FitBatch::Run(const FrameKinematics& initial, const std::filesystem::path& output,
                              const Progress& progress) {
  both_ways_after_all_ = false;
  second_attempt_ = false;
  // A run interrupted in its second attempt resumes there.
  const bool resume_second = options_.resume && ResultsFile::InSecondAttempt(output);
  KinematicSeries series;
  if (!resume_second) {
    series = Track(initial, output, progress, options_.tracking, options_.resume);
    if (!both_ways_after_all_ || progress.StopRequested()) return series;
  }
  // The quick forward pass lost wings: the whole run again as `wingbeat fit` runs by default,
  // both ways and every start (the frames are cached: it costs the fits alone).
  TrackingOptions both_ways = options_.tracking;
  both_ways.bidirectional = true;
  both_ways.backward_if_inconsistent = 0;
  both_ways.confident_cost_ratio = TrackingOptions().confident_cost_ratio;
  second_attempt_ = true;
  try {
    series = Track(initial, output, progress, both_ways, resume_second);
  } catch (...) {
    second_attempt_ = false;
    throw;
  }
  second_attempt_ = false;
  DropRepeatedNotes();
  return series;
}

// The first attempt's notes on the start come again in the second: once each.
void FitBatch::DropRepeatedNotes() {
  std::vector<std::string> once;
  for (const std::string& note : notes_)
    if (std::find(once.begin(), once.end(), note) == once.end()) once.push_back(note);
  notes_ = std::move(once);
}

KinematicSeries FitBatch::NewSeries() const {
  const RecordingManifest& manifest = recording_->Manifest();
  KinematicSeries series;
  series.source = "fit";
  series.recording = manifest.manifest_path.string();
  series.beta_ref = DegToRad(options_.beta_ref_deg);
  series.gravity_W = manifest.gravity_W;
  series.frame_rate_hz = recording_->FrameRateHz();
  series.wing_length_mm = fitter_.morphology().wing.WingLength();
  return series;
}

ForwardState FitBatch::StartState(const FrameKinematics& initial, int first) const {
  const Eigen::Vector3d up = -recording_->Manifest().gravity_W.normalized();
  ForwardState st;
  st.first = first;
  st.second_attempt = second_attempt_;
  st.start_params = ModelParameters::FromFrame(initial, DegToRad(options_.beta_ref_deg), up);
  st.psi_ref[0] = initial.wings[0].psi;
  st.psi_ref[1] = initial.wings[1].psi;
  return st;
}

KinematicSeries FitBatch::Track(const FrameKinematics& initial, const std::filesystem::path& output,
                                const Progress& progress, const TrackingOptions& tracking,
                                bool resume) {
  const Eigen::Vector3d up = -recording_->Manifest().gravity_W.normalized();
  KinematicSeries series = NewSeries();
  const int first = options_.first_frame.value_or(recording_->SyncBegin());
  const int end = std::min(options_.end_frame.value_or(recording_->SyncEnd()), recording_->SyncEnd());
  if (first < recording_->SyncBegin() || first >= end)
    throw MakeError("fit: first frame ", first, " is outside the synchronized range [",
                    recording_->SyncBegin(), ", ", recording_->SyncEnd(), ")");
  redetections_ = recoveries_ = reconciled_frames_ = ambiguous_frames_ = 0;
  Tracker tracker(&frames_, &fitter_, tracking, options_.auto_init, options_.threads);
  ResultsFile file(output, options_.inputs);
  ForwardState st = StartState(initial, first);
  if (resume && std::filesystem::exists(output)) {
    st = file.Resume(options_.first_frame, &series);
    st.second_attempt = second_attempt_;
    if (st.complete) {
      notes_.push_back(output.string() + " is complete: nothing to resume");
      return series;
    }
  } else {
    file.Start(st);  // nothing fitted yet: a resume starts from the beginning
  }
  const bool forward_done = st.done;
  const bool stopped = !forward_done &&
                       !ForwardPass(&tracker, end, tracking, &file, &st, &series, progress);
  redetections_ = tracker.redetections();
  recoveries_ = tracker.recoveries();
  if (stopped || progress.StopRequested()) {
    if (!forward_done) file.WriteStopped(series);
    return series;
  }
  // From here the file holds the forward pass's checkpoint until the final results.
  st.done = true;
  st.frames = series.frames.size();
  if (!forward_done) file.Checkpoint(series, st);
  ran_backward_ = tracking.bidirectional;
  const bool quick_check = !ran_backward_ && tracking.backward_if_inconsistent > 0 &&
                           options_.consistency.on() && !progress.StopRequested();
  if (quick_check &&
      ForwardLostWings(&series, st.period_frames, up, tracking.backward_if_inconsistent, progress)) {
    both_ways_after_all_ = true;
    return series;
  }
  if (ran_backward_ && !progress.StopRequested())
    BackwardAndMerge(&tracker, &series, st.period_frames, up, progress);
  if (options_.consistency.on() && !quick_check && !progress.StopRequested())
    ReconcileWingbeats(&series, st.period_frames, up, /*flag_ambiguous=*/false, progress);
  if (options_.refinement.sweeps > 0 && !progress.StopRequested())
    Refine(&series, st.period_frames, up, progress);
  if (options_.consistency.on() && !progress.StopRequested())
    ReconcileWingbeats(&series, st.period_frames, up, /*flag_ambiguous=*/true, progress);
  if (progress.StopRequested()) return series;  // the file keeps the forward checkpoint
  st.frames = series.frames.size();
  file.WriteFinal(series, st);
  return series;
}

bool FitBatch::ForwardPass(Tracker* tracker, int end, const TrackingOptions& tracking,
                           ResultsFile* file, ForwardState* st, KinematicSeries* series,
                           const Progress& progress) {
  const int start = series->frames.empty() ? st->first : series->frames.back().frame + 1;
  const long total = end - start;
  for (int k = start; k < end; ++k) {
    if (progress.StopRequested()) return false;
    series->frames.push_back(ForwardFrame(tracker, k, tracking, st, *series));
    // Both ways: the backward pass reports the second half.
    progress.Report(k - start + 1, tracking.bidirectional ? 2 * total - 1 : total, "fitting");
    // Enough wingbeats? Counted every 10 frames (which also keeps the period up to date).
    if ((k - st->first) % 10 == 9 && EnoughWingbeats(*series, &st->period_frames)) break;
    if ((k - st->first + 1) % options_.checkpoint_every == 0) {
      st->frames = series->frames.size();
      file->Checkpoint(*series, *st);
    }
  }
  return true;
}

FrameKinematics FitBatch::ForwardFrame(Tracker* tracker, int k, const TrackingOptions& tracking,
                                       ForwardState* st, const KinematicSeries& series) {
  const Eigen::Vector3d up = -recording_->Manifest().gravity_W.normalized();
  const double beta = series.beta_ref;
  const ModelParameters predicted = st->track.Predicted(st->start_params);
  // The wings one wingbeat ago, where that frame is valid.
  const ModelParameters* periodic = nullptr;
  ModelParameters then;
  if (st->period_frames > 0 && tracking.periodic_start) {
    const int ago = k - static_cast<int>(std::lround(st->period_frames));
    for (auto it = series.frames.rbegin(); it != series.frames.rend(); ++it)
      if (it->frame <= ago) {
        if (it->frame == ago && it->valid) {
          then = ModelParameters::FromFrame(*it, beta, up);
          periodic = &then;
        }
        break;
      }
  }
  FrameFitResult best = tracker->Step(k, predicted, periodic, up, &st->track);
  // A first frame that fits badly from the user's guess: the guess was far off. Start over
  // from the automatic search; if that fails too the frame stays flagged (and the run goes on
  // from the guess, whose later frames will say the same).
  if (k == st->first && st->track.history.empty() && series.frames.empty()) {
    std::string note;
    if (tracker->RecoverBadGuess(k, up, &best, &note)) {
      st->start_params = best.parameters;
      FrameKinematics g;
      best.parameters.ToFrame(beta, up, &g);
      for (int w = 0; w < 2; ++w) st->psi_ref[w] = g.wings[w].psi;
    }
    if (!note.empty()) notes_.push_back(note);
  }
  FrameKinematics f;
  f.frame = k;
  f.time_s = k / recording_->FrameRateHz();
  StoreFit(best, beta, up, st->psi_ref, &f);
  if (f.valid) {
    st->track.Accept(best);
    for (int w = 0; w < 2; ++w) st->psi_ref[w] = f.wings[w].psi;
  }
  return f;
}

bool FitBatch::EnoughWingbeats(const KinematicSeries& series, double* period_frames) const {
  const double fps = recording_->FrameRateHz();
  std::vector<double> t, phi;
  RightWingPhi(series.frames, &t, &phi);
  try {
    const auto beats = SegmentWingbeats(t, phi);
    if (!beats.empty()) {
      double sum = 0;
      for (const auto& b : beats) sum += b.Period();
      *period_frames = sum / beats.size() * fps;
    }
    const int wanted = options_.wingbeats;
    return wanted > 0 && !options_.end_frame && static_cast<int>(beats.size()) >= wanted &&
           series.frames.back().time_s > beats[wanted - 1].t_end + 3.0 / fps;
  } catch (const Error&) {
    return false;  // too few frames yet to find a frequency: keep fitting
  }
}

bool FitBatch::ForwardLostWings(KinematicSeries* series, double period_frames,
                                const Eigen::Vector3d& up, double fraction,
                                const Progress& progress) {
  // Where many frames leave the other wingbeats or are flagged, the pass lost wings somewhere
  // (a turned rig); Run() then starts again both ways.
  ReconcileWingbeats(series, period_frames, up, /*flag_ambiguous=*/false, progress);
  int flagged = 0;
  for (const auto& f : series->frames) flagged += !f.valid;
  const int n = static_cast<int>(series->frames.size());
  if (!(reconciled_frames_ + flagged > fraction * n)) return false;
  notes_.push_back("the quick forward pass left the other wingbeats in " +
                   std::to_string(reconciled_frames_) + " of " + std::to_string(n) +
                   " frames and flagged " + std::to_string(flagged) +
                   ": fitted again both ways, with every start");
  return true;
}

void FitBatch::BackwardAndMerge(Tracker* tracker, KinematicSeries* series, double period_frames,
                                const Eigen::Vector3d& up, const Progress& progress) {
  const std::vector<std::optional<ModelParameters>> back =
      tracker->TrackBackward(series->frames, series->beta_ref, period_frames, up, progress);
  redetections_ = tracker->redetections();
  recoveries_ = tracker->recoveries();
  if (back.empty()) return;  // too few frames, or stopped: the forward series stands
  PassMerge merge(&frames_, &fitter_, options_.merge, options_.auto_init.overlap_tolerance,
                  options_.threads);
  merged_frames_ = merge.Merge(back, period_frames, up, series);
}

void FitBatch::ReconcileWingbeats(KinematicSeries* series, double period_frames,
                                  const Eigen::Vector3d& up, bool flag_ambiguous,
                                  const Progress& progress) {
  WingbeatConsistency consistency(&frames_, &fitter_, options_.consistency, options_.threads);
  consistency.Reconcile(series, period_frames, up, flag_ambiguous, progress);
  reconciled_frames_ += consistency.reconciled();
  ambiguous_frames_ += consistency.ambiguous();
}

void FitBatch::Refine(KinematicSeries* series, double period_frames, const Eigen::Vector3d& up,
                      const Progress& progress) {
  TemporalRefinement refinement(&frames_, &fitter_, recording_, options_.refinement,
                                options_.threads);
  refinement.Run(series, period_frames, up, progress);
  refined_frames_ = refinement.refined_frames();
  refinement_sweeps_ = refinement.sweeps();
  refinement_silhouettes_ = refinement.silhouettes();
}

}  // namespace wingbeat::fitting
