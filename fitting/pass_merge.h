#pragma once
// The merge of the forward and backward passes. Where they disagree (a wing > 5° apart), the
// candidates (forward, backward, each wing from the other pass, the wings of the neighbouring
// wingbeats, one wing mirrored from the other) are refitted on the same silhouettes (the whole
// dark region); those within the overlap tolerance of the best overlap stay in the running
// (the cost alone prefers a wing lost behind the body). Then one candidate per frame by
// dynamic programming over the sequence, minimising
//   Σ_i cost_i + λ Σ_i Σ_w ∠(R_w,i , R_w,i−1 R_w,i−2ᵀ R_w,i−1)²      (degrees)
// the second term penalising departures from constant angular velocity: a pass that jumps
// between branches pays for it where both explain the images about equally well.

#include <optional>
#include <vector>

#include "core/kinematic_series.h"
#include "fitting/batch_frames.h"
#include "fitting/frame_fitter.h"

namespace wingbeat::fitting {

struct MergeOptions {
  // λ above: the weight on departures from constant angular velocity (per deg² of each wing's
  // turn away from the constant-velocity prediction), against the fit cost.
  double smoothness_weight = 0.3;
  void Check() const;
};

class PassMerge {
 public:
  // `overlap_tolerance`: how far below the best overlap a candidate stays in the running
  // (AutoInitOptions::overlap_tolerance).
  PassMerge(BatchFrames* frames, const FrameFitter* fitter, MergeOptions options,
            double overlap_tolerance, int threads);

  // Merges the backward pass `back` (one entry per frame, TrackBackward) into `series`, the
  // forward pass; returns the frames that changed.
  int Merge(const std::vector<std::optional<ModelParameters>>& back, double period_frames,
            const Eigen::Vector3d& up, KinematicSeries* series);

  struct Candidate {
    ModelParameters parameters;
    double cost = 0;
    int fit = -1;  // index into the frame's refits; −1: the forward fit as it stands
  };

 private:
  // The starts refitted for frame i (empty: none; one: the forward fit alone).
  std::vector<ModelParameters> Starts(const std::vector<FrameKinematics>& frames,
                                      const std::vector<std::optional<ModelParameters>>& back,
                                      int i, int period, double beta,
                                      const Eigen::Vector3d& up) const;
  // The starts refitted on frame k's whole dark region, and those that stay in the running.
  std::vector<Candidate> Refit(int k, const std::vector<ModelParameters>& starts,
                               std::vector<FrameFitResult>* refits);
  // The candidate chosen per frame (by index into candidates[i]).
  std::vector<int> Choose(const std::vector<std::vector<Candidate>>& candidates) const;

  BatchFrames* frames_;
  const FrameFitter* fitter_;
  MergeOptions options_;
  double overlap_tolerance_;
  int threads_;
};

// `p` with wing `to` (0 right, 1 left) replaced by the mirror image of the other wing: the
// same φ, θ, ψ and d_m, which mean the same thing anatomically on both sides (CONVENTIONS §5).
// The body and the other wing stay as they are. (A start for the merge.)
ModelParameters MirroredWing(const ModelParameters& p, int to, double beta,
                             const Eigen::Vector3d& up);

}  // namespace wingbeat::fitting
