#pragma once
// Tracking frame after frame: each frame is fitted from several starts (the motion prediction
// of the previous fits, the last fit, the prediction unbent, each wing turned ±30° about its
// span, the wings of one wingbeat ago) and the lowest cost kept; a frame whose wings look lost
// is searched afresh (re-detection). The same steps run forward from the first frame and
// backward from the last.

#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "core/kinematic_series.h"
#include "core/progress.h"
#include "fitting/auto_initialize.h"
#include "fitting/batch_frames.h"
#include "fitting/frame_fitter.h"

namespace wingbeat::fitting {

struct TrackingOptions {
  // Also start from the wings of one wingbeat ago (period from the wingbeats fitted so far).
  bool periodic_start = true;
  // > 0 (fast mode, `--fast`: 1.3): fit the prediction and the last fit first and skip the
  // other starts when one costs ≤ this × the last frame's at an overlap within 0.02; 0: off.
  double confident_cost_ratio = 0;
  // Search the wings afresh (re-detection) where the mean overlap falls more than this below
  // its best of the last 10 valid frames (0: never; `--redetect`).
  double redetect_overlap_drop = 0;
  // A first frame that fits badly from the given guess is fitted from the automatic search.
  bool recover_bad_guess = true;
  // Also track backward from the last fit and merge the passes (PassMerge; `wingbeat fit`
  // unless --one-way or --fast).
  bool bidirectional = false;
  // Forward only: where the first consistency check refits, or the pass flagged, more than
  // this fraction of the frames, run again both ways with every start (0: never).
  double backward_if_inconsistent = 0;
  void Check() const;
};

// What the next frame's prediction and the fast mode start from.
struct TrackState {
  std::vector<ModelParameters> history;  // the last valid fits (≤ 3), newest last
  std::deque<double> recent_overlap;     // mean overlaps of the last valid frames (≤ 10)
  double last_cost = 0, last_iou = 0;    // of the last valid frame's fit
  // The motion prediction from the history; `start` where there is none.
  ModelParameters Predicted(const ModelParameters& start) const;
  // A valid fit joins the history.
  void Accept(const FrameFitResult& fit);
};

class Tracker {
 public:
  Tracker(BatchFrames* frames, const FrameFitter* fitter, TrackingOptions options,
          AutoInitOptions auto_init, int threads);

  // Frame k fitted from every start around `predicted` (`periodic`: the wings one wingbeat
  // away, or nullptr), re-detected where lost (the history then restarts).
  FrameFitResult Step(int k, const ModelParameters& predicted, const ModelParameters* periodic,
                      const Eigen::Vector3d& up, TrackState* state);
  // The first frame's fit from the automatic search where the guess fitted it badly
  // (recover_bad_guess): true when *best was replaced; `note` says what happened either way.
  bool RecoverBadGuess(int k, const Eigen::Vector3d& up, FrameFitResult* best, std::string* note);
  // The frames tracked backward from the last valid one, started from the better of its
  // forward fit and the automatic search there: each frame's valid fit, nullopt elsewhere.
  std::vector<std::optional<ModelParameters>> TrackBackward(
      const std::vector<FrameKinematics>& frames, double beta, double period_frames,
      const Eigen::Vector3d& up, const Progress& progress);

  // Frames where the wings were searched afresh, and where that won.
  int redetections() const { return redetections_; }
  int recoveries() const { return recoveries_; }

 private:
  // One frame from every start, the lowest cost kept; `last_cost`/`last_iou` drive the fast
  // mode.
  FrameFitResult FitFrame(const std::vector<Silhouette>& views, const ModelParameters& predicted,
                          const ModelParameters* last, const ModelParameters* periodic,
                          double last_cost, double last_iou);
  // The re-detection of lost wings: replaces *best and returns true when a fresh search of the
  // wings wins.
  bool Redetect(int k, const ModelParameters& predicted, const Eigen::Vector3d& up,
                const std::deque<double>& recent_overlap, FrameFitResult* best);
  // Where the backward pass starts: the forward fit of frame k or the automatic search there.
  ModelParameters BackwardStart(int k, const ModelParameters& forward, const Eigen::Vector3d& up);

  BatchFrames* frames_;
  const FrameFitter* fitter_;
  TrackingOptions options_;
  AutoInitOptions auto_init_;
  int threads_;
  int redetections_ = 0, recoveries_ = 0;
};

// Constant-velocity prediction from the two latest fits (damped), in parameter space. The
// body's rotation is held (tracker.cc says why).
ModelParameters PredictNext(const ModelParameters& last, const ModelParameters* before_last,
                            double damping = 0.9);

}  // namespace wingbeat::fitting
