#pragma once
// Consistency with the other wingbeats. Where the tracker takes a wrong branch for a few frames
// (both wings turned 60–85° about their spans at the clap of a blurred, turned and tilted rig,
// unflagged) the other wingbeats at that phase mostly did not, so they show the branch to
// refit from.

#include <vector>

#include "core/kinematic_series.h"
#include "core/progress.h"
#include "fitting/batch_frames.h"
#include "fitting/frame_fitter.h"

namespace wingbeat::fitting {

struct WingbeatConsistencyOptions {
  // A frame whose wings deviate from the other wingbeats' consensus by more than this (deg,
  // WingbeatDeviationDeg) is refitted from it (0: off).
  double max_deviation_deg = 8;
  // The consensus's refit replaces the frame only with an overlap at most this much lower
  // than the frame's own refit (the cost alone prefers a wing hidden behind the body).
  double overlap_tolerance = 0.005;
  // A distinct consensus fit costing less than this × the frame's own makes it "ambiguous".
  double ambiguity_cost_ratio = 2;
  bool on() const { return max_deviation_deg > 0; }
  void Check() const;
};

class WingbeatConsistency {
 public:
  // `fitter`: the passes' fitter, whose options the refits use with the body held.
  WingbeatConsistency(BatchFrames* frames, const FrameFitter* fitter,
                      WingbeatConsistencyOptions options, int threads);

  // Each valid frame whose wings deviate from the same phase of the other wingbeats
  // (WingbeatConsensus) by more than max_deviation_deg is refitted from that consensus on its
  // whole dark region, beside a refit of its own. The consensus's fit replaces the frame where
  // it costs less and explains as much of the silhouettes; with `flag_ambiguous`, a frame
  // where it is a distinct solution costing less than ambiguity_cost_ratio × its own is
  // flagged "ambiguous" (kept, not valid). `period_frames` ≤ 4: found from the series.
  void Reconcile(KinematicSeries* series, double period_frames, const Eigen::Vector3d& up,
                 bool flag_ambiguous, const Progress& progress = {});

  // Frames whose wings Reconcile replaced, and those it flagged, over every call.
  int reconciled() const { return reconciled_; }
  int ambiguous() const { return ambiguous_; }

 private:
  // One frame against its consensus, with `fitter` (the body held).
  void ReconcileFrame(const FrameFitter& fitter, const FrameKinematics& consensus, double beta,
                      const Eigen::Vector3d& up, bool flag_ambiguous, FrameKinematics* f);

  BatchFrames* frames_;
  const FrameFitter* fitter_;
  WingbeatConsistencyOptions options_;
  int threads_;
  int reconciled_ = 0, ambiguous_ = 0;
};

// The wings of frames[i] as the other wingbeats have them at the same phase: each wingbeat's
// phase (up to six each way) found within ±2 frames of the last one's ± period_frames by
// matching both wings' φ over ±4 frames, the angles (and d_m) interpolated there, and the
// median of each over them.
// The body stays frames[i]'s. False where fewer than three other wingbeats are found;
// `wingbeats` (optional) says how many were.
bool WingbeatConsensus(const std::vector<FrameKinematics>& frames, int i, double period_frames,
                       FrameKinematics* consensus, int* wingbeats = nullptr);
// The largest difference of φ, θ or ψ (either wing, degrees) between two frames.
double WingbeatDeviationDeg(const FrameKinematics& f, const FrameKinematics& consensus);

}  // namespace wingbeat::fitting
