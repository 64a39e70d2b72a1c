#pragma once
// Temporal refinement after the passes: Gauss–Seidel sweeps over the joint problem
//   E = Σ_i E_i(x_i) + Σ_j ‖Δ³x_j‖² / σ²
// (E_i frame i's image cost, Δ³ the third difference over consecutive valid frames, σ per
// quantity: the refinement's FrameFitterOptions::prior_*). A frame whose images say little (a
// wing edge-on in one view and behind the other wing in the next) takes its neighbours'
// interpolation; a well-seen frame keeps its own fit. Each frame is refitted with its
// conditional prior given the others (mean −Σ_{k≠i} P_ik x_k / P_ii, scale σ / √P_ii).
//
// Gauss–Seidel carries a correction only a few frames a sweep where the prior is strong and the
// images weak (the clap), so it needs many sweeps there and few elsewhere: after the first, a
// frame is refitted only while it or a frame that shares a Δ³ window with it moved by more than
// the tolerances in the sweep before, and the refinement ends when none did.

#include <array>
#include <map>
#include <memory>
#include <vector>

#include "core/kinematic_series.h"
#include "core/progress.h"
#include "core/recording.h"
#include "fitting/batch_frames.h"
#include "fitting/frame_fitter.h"

namespace wingbeat::fitting {

struct TemporalRefinementOptions {
  int sweeps = 0;  // the most sweeps it runs (0: off; `wingbeat fit` runs up to 30)
  // A frame is refitted while it or a frame within 3 turned a wing by more than this (deg) in
  // the sweep before ...
  double tolerance_deg = 0.1;
  double tolerance_bend_over_r = 0.001;  // ... or changed a bend d_m / R by more than this
  // The body's roll in the prior: its mean over one wingbeat around the frame (WingbeatMean),
  // which removes the roll's error at the wingbeat frequency a smoothness prior cannot.
  bool roll_over_wingbeat = true;
  // The membranes' edges corrected for blur and the darkness behind them (SilhouetteOptions::
  // edge_correction) in the refinement, whatever the passes use.
  bool edge_correction = true;
  // With the edge correction, each outline point allows for its edge's smear during the
  // exposure (OutlineSmear, from the neighbours' fits; needs the shutter time).
  bool exposure_smear = true;
  int cache_mb = 1024;  // memory for the silhouettes kept from sweep to sweep (MiB; 0: none)
  // The refits' own single-frame options (RefinementFrameOptions; its prior_* are the σ's).
  FrameFitterOptions frame = RefinementFrameOptions();
  void Check() const;

  // FrameFitterOptions' defaults with the refinement's own:
  //  - the prior σ's: the wings' rotation 2°, the bend 0.015 R (the Encarsia-like kinematics'
  //    own Δ³ reaches 0.017 R per frame at 10 000 fps), the body's rotation 0.5° and
  //    translation 2 µm, and the wings' pull on the roll 0.5°;
  //  - a wing's outline point anywhere inside the other wing is hidden (margin 0): a point
  //    just inside lies inside the union's silhouette and pulls its wing outward at the clap;
  //  - a wing's outline point within 2.5 px outside a body part, or on the body mask, is
  //    hidden: the body's blurred edge spreads its dark beyond its outline;
  //  - the stalk's outline (ξ < 0.25 R) is left out: it runs along the dark leading-edge vein
  //    and into the body's shadow;
  //  - the exposed membranes' edges are fitted nearer the clap (tips ≥ 0.3 R apart).
  static FrameFitterOptions RefinementFrameOptions();
};

class TemporalRefinement {
 public:
  // `passes`: the passes' fitter (its rig, morphology, rois and roll rule); `recording`: the
  // cameras' shutter times.
  TemporalRefinement(BatchFrames* frames, const FrameFitter* passes, const Recording* recording,
                     TemporalRefinementOptions options, int threads);

  // Refines `series` in place (flagged frames and those outside runs of ≥ 4 stay as they are).
  void Run(KinematicSeries* series, double period_frames, const Eigen::Vector3d& up,
           const Progress& progress);

  int refined_frames() const { return refined_frames_; }  // frames that changed
  int sweeps() const { return sweeps_; }                  // sweeps run
  int silhouettes() const { return silhouettes_; }        // frames whose silhouettes it made

 private:
  struct Chunk;
  void Prepare(KinematicSeries* series, double period_frames, const Eigen::Vector3d& up);
  void FindRuns();
  void BuildFitters();
  void RollTrend(double period_frames, const Eigen::Vector3d& up);
  // The frames refitted in the next sweep (those near a frame that still moves).
  std::vector<char> Active() const;
  void Sweep(int sweep, const std::vector<char>& active, const Eigen::Vector3d& up,
             const Progress& progress, bool* stopped);
  void RefineChunk(const std::vector<int>& todo, const Eigen::Vector3d& up);
  void PriorsAndViews(Chunk* chunk, const Eigen::Vector3d& up);
  void MakeMissingViews(Chunk* chunk);
  void FitChunk(Chunk* chunk) const;
  void StoreChunk(const Chunk& chunk, const Eigen::Vector3d& up);
  OutlineSmear ExposureSmear(int i) const;

  BatchFrames* frames_;
  const FrameFitter* passes_;
  const Recording* recording_;
  TemporalRefinementOptions options_;
  int threads_;
  SilhouetteOptions silhouette_;         // the passes' with the refinement's edge correction
  std::vector<double> exposure_frames_;  // shutter × frame rate per camera
  bool smear_on_ = false;

  // One Run's problem.
  std::vector<FrameKinematics>* series_frames_ = nullptr;
  double beta_ = 0;
  int n_ = 0;
  std::vector<int> run_start_, run_length_;              // runs of consecutive valid frames
  std::vector<ModelParameters> x_;                       // the current fits
  std::vector<std::array<double, 7>> rows_;              // P's row of each frame in a run of ≥ 4
  std::map<int, std::unique_ptr<FrameFitter>> fitters_;  // per P_ii
  std::vector<double> roll_trend_;
  std::vector<double> own_overlap_;  // before any refinement
  std::vector<double> moved_deg_, moved_bend_;
  std::vector<char> changed_;
  std::vector<std::vector<Silhouette>> cached_;
  size_t cached_bytes_ = 0;
  int refined_frames_ = 0, sweeps_ = 0, silhouettes_ = 0;
};

// Row i of P = Δ³ᵀΔ³ for a run of n ≥ 4 consecutive samples (Δ³ the third-difference
// operator): P(i, i + d) for d = −3..3 (zero outside the run). The temporal refinement's
// conditional prior of sample i given the others has mean −Σ_{k≠i} P_ik x_k / P_ii and weight
// P_ii; interior rows are (−1, 6, −15, 20, −15, 6, −1).
std::array<double, 7> ThirdDifferenceRow(int i, int n);

// The mean of y (angles, rad) over one wingbeat around each sample: the 2h + 1 samples centred
// on it, the window shifted to stay inside the sample's run [run_start, run_start + run_length)
// at the run's ends, angles unwrapped around y_i. Centred, it keeps a linear trend exactly and
// removes any part periodic over 2h + 1 samples; a local line would extrapolate that periodic
// part at the ends. Samples in runs shorter than the window keep their own value. NaN samples
// are left out of the means (a NaN sample takes its window's mean; NaN where the whole window
// is). (The refinement's roll: roll_over_wingbeat.)
std::vector<double> WingbeatMean(const std::vector<double>& y, const std::vector<int>& run_start,
                                 const std::vector<int>& run_length, int h);

}  // namespace wingbeat::fitting
