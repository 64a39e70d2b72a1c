#pragma once
// Headless fitting of a frame range (or a number of wingbeats) of a recording, as a pipeline of
// parts, each with its own options:
//   1. frame access (batch_frames.h): decoding, the frame cache, the background models;
//   2. the forward pass (tracker.h) from the first frame, from a guess or the automatic search
//      (auto_initialize.h); frames that fit badly are flagged, never faked;
//   3. optionally the backward pass and the merge of the two (tracker.h, pass_merge.h);
//   4. consistency with the other wingbeats (wingbeat_consistency.h);
//   5. the temporal refinement (temporal_refinement.h);
//   6. consistency again, flagging the ambiguous frames.
// Resumable (results_file.h): every `checkpoint_every` frames (counted from the range's first)
// and at the end of the forward pass the results file is written with the forward pass's state;
// a rerun with `resume` continues from the last checkpoint, and an interrupted and resumed run
// gives the same results as an uninterrupted one.

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "calib/camera.h"
#include "core/kinematic_series.h"
#include "core/morphology.h"
#include "core/progress.h"
#include "core/recording.h"
#include "fitting/auto_initialize.h"
#include "fitting/batch_frames.h"
#include "fitting/frame_fitter.h"
#include "fitting/pass_merge.h"
#include "fitting/results_file.h"
#include "fitting/silhouette.h"
#include "fitting/temporal_refinement.h"
#include "fitting/tracker.h"
#include "fitting/wingbeat_consistency.h"

namespace wingbeat::fitting {

struct FitBatchOptions {
  std::optional<int> first_frame;  // default: the recording's first synchronized frame
  std::optional<int> end_frame;    // exclusive; default: as many as `wingbeats` need
  int wingbeats = 6;               // stop after this many complete wingbeats (≤ 0: all frames)
  double beta_ref_deg = 0;         // stroke plane the stored angles refer to
  int checkpoint_every = 20;       // frames between the forward pass's checkpoints
  int threads = 2;                 // cores for every part
  bool resume = false;             // continue the results file's interrupted run
  // What the results depend on (the recording, calibration and morphology with digests of
  // their content, the options that change results), stored in the results file: `resume`
  // refuses a file whose entries differ, naming them. Empty: not stored, not checked.
  std::map<std::string, std::string> inputs;

  FrameFitterOptions frame;                 // the passes' single-frame fits
  SilhouetteOptions silhouette;             // the silhouettes of every part
  BatchFramesOptions frame_access;          // 1. the frame cache
  AutoInitOptions auto_init;                // the automatic first-frame search, re-detection
  TrackingOptions tracking;                 // 2–3. the passes
  MergeOptions merge;                       // 3. the merge of the passes
  WingbeatConsistencyOptions consistency;   // 4, 6. consistency with the other wingbeats
  TemporalRefinementOptions refinement;     // 5. the temporal refinement
  void Check() const;
};

class FitBatch {
 public:
  FitBatch(Recording* recording, CameraRig rig, Morphology morphology, FitBatchOptions options);

  // `initial`: the pose of the first frame (from a guess file, the GUI, or AutoInitialFrame).
  // Writes `output` (JSON; a CSV beside it at the end). Returns the series.
  KinematicSeries Run(const FrameKinematics& initial, const std::filesystem::path& output,
                      const Progress& progress = {});

  // The automatic first-frame search, as a frame at the options' β_ref. On frame k only when
  // given; otherwise from the range's first frame on, up to auto_init.frames_ahead frames
  // further until a fit is trusted (auto_init.confident_overlap), and the range then starts
  // there (a note says so). Throws wingbeat::Error naming the frames when no fit is trusted:
  // then only a guess can start the run.
  FrameKinematics AutoInitialFrame(std::optional<int> k = std::nullopt,
                                   AutoInitResult* report = nullptr);
  // Notes on what the batch did beyond fitting (a far-off guess replaced, a later start).
  const std::vector<std::string>& notes() const { return notes_; }
  // Frames of the last Run where the wings were searched afresh, and where that won.
  int redetections() const { return redetections_; }
  int recoveries() const { return recoveries_; }
  // Whether the last Run went both ways (bidirectional, or backward_if_inconsistent), and the
  // frames the backward pass changed.
  bool ran_backward() const { return ran_backward_; }
  int merged_frames() const { return merged_frames_; }
  // Frames the temporal refinement refitted, and the sweeps it ran.
  int refined_frames() const { return refined_frames_; }
  int refinement_sweeps() const { return refinement_sweeps_; }
  // Camera frames the fitting decoded so far (the frame cache's misses; the background model's
  // own reads aside), and the frames whose silhouettes the last refinement made.
  long frames_decoded() const { return frames_.decoded(); }
  int refinement_silhouettes() const { return refinement_silhouettes_; }
  // Frames whose wings the consistency checks replaced, and those they flagged "ambiguous".
  int reconciled_frames() const { return reconciled_frames_; }
  int ambiguous_frames() const { return ambiguous_frames_; }

  // The consistency check (WingbeatConsistency::Reconcile) on `series`, counted in
  // reconciled_frames() and ambiguous_frames().
  void ReconcileWingbeats(KinematicSeries* series, double period_frames, const Eigen::Vector3d& up,
                          bool flag_ambiguous, const Progress& progress = {});

  FrameFitter& fitter() { return fitter_; }
  const std::vector<BackgroundModel>& backgrounds() const { return frames_.backgrounds(); }

 private:
  // One attempt of Run: the passes, merge, consistency and refinement; returns early, setting
  // both_ways_after_all_, where backward_if_inconsistent says the forward pass lost wings.
  KinematicSeries Track(const FrameKinematics& initial, const std::filesystem::path& output,
                        const Progress& progress, const TrackingOptions& tracking, bool resume);
  KinematicSeries NewSeries() const;
  // The forward state before the first frame, started from `initial`.
  ForwardState StartState(const FrameKinematics& initial, int first) const;
  // The forward pass over [start, end) from *state; false when stopped.
  bool ForwardPass(Tracker* tracker, int end, const TrackingOptions& tracking, ResultsFile* file,
                   ForwardState* state, KinematicSeries* series, const Progress& progress);
  // Frame k of the forward pass, fitted and stored into state and series.
  FrameKinematics ForwardFrame(Tracker* tracker, int k, const TrackingOptions& tracking,
                               ForwardState* state, const KinematicSeries& series);
  // Updates the period from the wingbeats fitted so far; true when there are enough.
  bool EnoughWingbeats(const KinematicSeries& series, double* period_frames) const;
  // Forward only: the first consistency check; true where it says to start again both ways.
  bool ForwardLostWings(KinematicSeries* series, double period_frames, const Eigen::Vector3d& up,
                        double fraction, const Progress& progress);
  void BackwardAndMerge(Tracker* tracker, KinematicSeries* series, double period_frames,
                        const Eigen::Vector3d& up, const Progress& progress);
  void Refine(KinematicSeries* series, double period_frames, const Eigen::Vector3d& up,
              const Progress& progress);
  // Drops the notes repeated by Run's second attempt.
  void DropRepeatedNotes();

  Recording* recording_;
  FitBatchOptions options_;
  FrameFitter fitter_;
  BatchFrames frames_;
  bool ran_backward_ = false, both_ways_after_all_ = false;
  bool second_attempt_ = false;  // Run()'s second Track, both ways after all
  int refinement_silhouettes_ = 0;
  std::vector<std::string> notes_;
  int redetections_ = 0, recoveries_ = 0, merged_frames_ = 0, refined_frames_ = 0,
      refinement_sweeps_ = 0;
  int reconciled_frames_ = 0, ambiguous_frames_ = 0;
};

// Reads an initial guess: a kinematics file's first frame (fits.json / a truth file in the
// same format) or a single frame object {"body": …, "wings": …} as written in fits.json.
FrameKinematics LoadInitialGuess(const std::filesystem::path& path, double* beta_ref,
                                 double wing_length_mm);

}  // namespace wingbeat::fitting
