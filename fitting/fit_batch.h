#pragma once
// Headless fitting of a frame range (or a number of wingbeats) of a recording, frame after
// frame: each frame is fitted from several starts (the motion prediction of the previous fits,
// the last fit, the prediction unbent, each wing turned ±30° about its span) and the lowest
// cost is kept; frames that still fit badly are flagged, never faked. The first frame comes
// from a guess or the automatic search (auto_initialize.h). Optionally the frames are tracked
// backward too and the two passes merged per frame (`bidirectional`), and then refined jointly
// over time (`temporal_sweeps`). Resumable: every `checkpoint_every` frames (counted from the
// range's first) and at the end of the forward pass the results file is written with the
// forward pass's state (the frames and the last fits the prediction uses as computed, the
// wingbeat period, the last costs and overlaps). A rerun with `resume` continues from the last
// checkpoint (frames after it are fitted again), so an interrupted and resumed run gives the
// same results as an uninterrupted one.

#include <array>
#include <deque>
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
#include "fitting/frame_fitter.h"
#include "fitting/silhouette.h"

namespace wingbeat::fitting {

struct FitBatchOptions {
  FrameFitterOptions frame;
  SilhouetteOptions silhouette;
  std::optional<int> first_frame;   // default: the recording's first synchronized frame
  std::optional<int> end_frame;     // exclusive; default: as many as `wingbeats` need
  int wingbeats = 6;                // stop after this many complete wingbeats (≤ 0: all frames)
  double beta_ref_deg = 0;          // stroke plane the stored angles refer to
  int checkpoint_every = 20;
  int threads = 2;
  // The frames read are kept up to this much memory (MiB; 0: each read decodes), the oldest
  // dropped first: the passes, the merge and the refinement read each frame again, and a PNG
  // at 896 × 488 takes 3 ms to decode, a third of the silhouettes'
  // cost. Six wingbeats of three 8-bit cameras at 896 × 488 take ≈ 236 MiB.
  int frame_cache_mb = 1024;
  bool resume = false;
  // What the results depend on (the recording, calibration and morphology with digests of
  // their content, the options that change results), stored in the results file: `resume`
  // refuses a file whose entries differ, naming them. Empty: not stored, not checked.
  std::map<std::string, std::string> inputs;
  // Also start from the wings of one wingbeat ago (period from the wingbeats fitted so far).
  // Sample (180 frames, 416 × 320): φ/ψ RMS 1.10°/3.19° without, 0.95°/2.78° with.
  bool periodic_start = true;
  // The motion prediction's damping of the body's rotation (PredictNext; 0: held).
  double body_rotation_damping = 0;
  // Also refit once from each wing's best start (by that wing's own cost) when they differ.
  // Off: it helps the sample (0.92°/2.71° with the periodic start) and keeps the right wing
  // of a 40°-turned rig through the stroke reversals, but in hovering it picks wings laid
  // over each other (ψ 16.6° vs 1.6° RMS): outline points hidden by the other wing leave
  // the cost, so overlapping wings cost less. Needs a visibility-neutral cost first.
  bool per_wing_choice = false;
  // > 0 (fast mode): fit the prediction and the last fit first and skip the other starts when
  // the better of the two costs ≤ this × the last frame's and its overlap is within 0.02 of
  // the last frame's. 1.3 (`wingbeat fit --fast`): sample 2× faster, φ/ψ 1.14°/3.44° RMS
  // instead of 0.95°/2.78°. 0: every start on every frame.
  double confident_cost_ratio = 0;
  // The automatic first-frame search (auto_initialize.h): used when no guess is given, and
  // when the given guess's first frame fits badly (a far-off guess is recovered, or the run
  // stops saying so) if `recover_bad_guess`.
  AutoInitOptions auto_init;
  // After the forward pass, track the same frames backward (from the last fit) and merge:
  // where the passes disagree the lower cost on common silhouettes wins, per frame and wing.
  // About 2× the time; for sequences where a wing is lost at a stroke reversal. `wingbeat fit`
  // turns it on unless --one-way or --fast.
  bool bidirectional = false;
  // Forward only (bidirectional false): where the first consistency check
  // (wingbeat_consistency_deg) refits, or the pass flagged, more than this fraction of the
  // frames, the forward pass lost wings somewhere, and the run starts again both ways with
  // every start (confident_cost_ratio 0; a note says so); 0: never. `wingbeat fit --fast`
  // sets 0.05: on turned rigs the forward pass alone leaves many frames far off and unflagged.
  double backward_if_inconsistent = 0;
  // The merge's weight on departures from constant angular velocity (per deg² of each wing's
  // turn away from the constant-velocity prediction), against the fit cost.
  double smoothness_weight = 0.3;
  // Re-detect the wings (SearchWingOrientations over the whole dark region, then full fits)
  // in a frame whose mean overlap falls more than this below its best of the last 10 valid
  // frames, in both passes (0: never). Off by default: it re-detects in most frames of a
  // hard sequence (3× slower) and does not help an easy one; it rescues sequences where the
  // tracker loses the wings. `wingbeat fit --redetect 0.05`.
  double redetect_overlap_drop = 0;
  bool recover_bad_guess = true;
  // Consistency with the other wingbeats (FitBatch::ReconcileWingbeats; 0: off). Where the
  // tracker takes a wrong branch for a few frames (both wings turned 60–85° about their spans
  // at the clap of a blurred, turned and tilted rig, unflagged) the other wingbeats at that
  // phase mostly did not, so they show the branch to refit from.
  double wingbeat_consistency_deg = 8;
  double wingbeat_overlap_tolerance = 0.005;
  double ambiguity_cost_ratio = 2;
  // Temporal refinement after the passes: Gauss–Seidel sweeps over the joint problem
  //   E = Σ_i E_i(x_i) + Σ_j ‖Δ³x_j‖² / σ²
  // (E_i frame i's image cost, Δ³ the third difference over consecutive valid frames, σ per
  // quantity below). A frame whose images say little (a wing edge-on in one view and behind
  // the other wing in the next) takes its neighbours' interpolation; a well-seen frame keeps
  // its own fit. 0 sweeps: off.
  // `wingbeat fit` runs up to 30 unless --fast.
  // `temporal_sweeps` is the most it runs. Gauss–Seidel carries a correction only a few frames
  // a sweep where the prior is strong and the images weak (the clap), so it needs many sweeps
  // there and few elsewhere: after the first, a frame is refitted only while it or a frame
  // that shares a Δ³ window with it (within 3) moved by more than `temporal_tolerance_deg`
  // (either wing's rotation) or `temporal_tolerance_bend_over_r` (d_m / R) in the sweep
  // before, and the refinement ends when none did. 0 refits every frame every sweep.
  // Most frames settle within 5 sweeps, the clap's in 20–30.
  int temporal_sweeps = 0;
  double temporal_tolerance_deg = 0.1;
  double temporal_tolerance_bend_over_r = 0.001;
  double temporal_wing_rotation_deg = 2;
  // d_m's scale: the Encarsia-like kinematics' own Δ³ reaches 0.017 R per frame at 10 000 fps
  // (RMS 0.006 R); a tighter σ flattens the bend at the clap, a looser one lets noise through.
  double temporal_bend_over_r = 0.015;
  double temporal_body_rotation_deg = 0.5;
  double temporal_body_translation_mm = 0.002;
  // The body's roll in the refinement's prior: its mean over one wingbeat around the frame
  // instead of the neighbours' third-difference interpolation. A body of nearly round
  // sections shows its roll only through small asymmetries of its outline, so each frame's
  // roll carries an error that the wings' phase sets (legs, wings over the body's edge): a
  // smoothness prior on Δ³ cannot remove an error at the wingbeat frequency, a wingbeat's
  // mean does. What this removes is the body's own roll oscillation within a wingbeat, small
  // where the two wings beat alike (their roll moments cancel); a steady roll over several
  // wingbeats passes.
  // Needs the wingbeat period (found while fitting); off for shorter records.
  bool temporal_roll_over_wingbeat = true;
  // In the refinement, the σ by which the wings may move a frame's roll off that prior
  // (FrameFitterOptions::roll_from_wings_deg in the passes): each frame's wings place the
  // hinges to ±1.6° (rig turned 40°), a wingbeat's mean to a fraction of that. 0: off.
  double temporal_roll_from_wings_deg = 0.5;
  // The refinement starts near the right branch and its prior carries a wing through frames
  // that say little, so it can use the sharper, less forgiving image terms the passes cannot:
  //  - a wing's outline point anywhere inside the other wing is hidden (the passes: deeper
  //    than FrameFitterOptions::wing_hidden_margin_px). A point just inside the other wing
  //    lies inside the union's silhouette and pulled its wing outward at the clap: the left
  //    wing's ψ +4°…7° at t/T 0.45 on the sample;
  //  - the membranes' edges corrected for blur and the darkness behind them
  //    (SilhouetteOptions::edge_correction). In the passes as well it turned wings over on the
  //    heavy sequence once given its true blur (1.3 px: ψ 72° RMS).
  //  - with the edge correction, each outline point also allows for how far its edge moved
  //    during the exposure: the shutter time × its image velocity from the neighbours' fits
  //    (OutlineSmear). The recording must state the shutter; 0 turns this off;
  //  - a wing's outline point within `-temporal_body_hidden_margin_px` px outside a body part
  //    is hidden as well (the passes: only those inside, FrameFitterOptions::
  //    body_hidden_margin_px). The body's blurred edge spreads its dark beyond the ellipsoid's
  //    outline, so near it the mask's boundary is the body's, not the wing's: it pulled d_m
  //    (measured at 0.3 R, where the wing passes the thorax) and, at the clap, the tips lying
  //    against the head. In the passes it costs the wings' ψ and the roll, which the wings'
  //    hinges set there;
  //  - the stalk's outline (ξ < `temporal_outline_min_span` R) is left out. It runs along the
  //    dark leading-edge vein and into the body's shadow: at the truth the mask lies ≈ 1 px
  //    beyond it on the sample and 1.1–1.6 px on the heavy sequence (the tip and most of the
  //    trailing edge: within ±0.4 px), and that pulled d_m. Left out in the passes as well,
  //    a turned rig loses its wings.
  double temporal_wing_hidden_margin_px = 0;
  double temporal_body_hidden_margin_px = -2.5;
  bool temporal_edge_correction = true;
  bool temporal_exposure_smear = true;
  double temporal_outline_min_span = 0.25;
  // A wing's outline point on the body mask is hidden (FrameFitterOptions::
  // hide_outline_on_body_mask): the legs, antennae and the body's blur are darker than any
  // single membrane.
  bool temporal_hide_outline_on_body_mask = true;
  // The exposed membranes' edges are fitted nearer the clap than in the passes (FrameFitter-
  // Options::membrane_edges_min_tip_distance_over_r, 0.6 there), where the prior holds the
  // branch; everywhere (0) they pull the wings at the clap itself.
  double temporal_membrane_edges_min_tip_distance_over_r = 0.3;
  // The refinement keeps each frame's silhouettes from sweep to sweep, up to this much memory
  // in all (MiB; 0: none kept, each refit makes its own). Six wingbeats of the sample take
  // ≈ 300 MiB (at 416 × 320 and at 896 × 488 alike: the rois are the insect's size).
  int temporal_cache_mb = 1024;
  // The merge also starts each frame from its forward fit (else the backward one) with one wing
  // mirrored from the other (MirroredWing), where that is > 5° from every other start.
  bool mirrored_starts = true;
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
  // Whether the last Run went both ways (bidirectional, or backward_if_inconsistent), and the
  // frames the backward pass changed.
  bool ran_backward() const { return ran_backward_; }
  int merged_frames() const { return merged_frames_; }
  // Frames the temporal refinement refitted (temporal_sweeps > 0), and the sweeps it ran.
  int refined_frames() const { return refined_frames_; }
  int refinement_sweeps() const { return refinement_sweeps_; }
  // Camera frames the fitting decoded so far (the frame cache's misses; the background model's
  // own reads aside), and the frames whose silhouettes the last refinement made (its cache's
  // misses).
  long frames_decoded() const { return frames_decoded_; }
  int refinement_silhouettes() const { return refinement_silhouettes_; }
  int recoveries() const { return recoveries_; }
  // Frames whose wings ReconcileWingbeats replaced, and those it flagged "ambiguous".
  int reconciled_frames() const { return reconciled_frames_; }
  int ambiguous_frames() const { return ambiguous_frames_; }

  // Each valid frame whose wings deviate from the same phase of the other wingbeats
  // (WingbeatConsensus) by more than wingbeat_consistency_deg is refitted from that consensus
  // on its whole dark region, beside a refit of its own. The consensus's fit replaces the
  // frame where it costs less and explains as much of the silhouettes (overlap within
  // wingbeat_overlap_tolerance: the cost alone prefers a wing hidden behind the body); with
  // `flag_ambiguous`, a frame where it is a distinct solution costing less than
  // ambiguity_cost_ratio × its own is flagged "ambiguous" (kept, not valid). Run() calls it
  // after the merge (replacing only) and after the temporal refinement (both).
  void ReconcileWingbeats(KinematicSeries* series, double period_frames, const Eigen::Vector3d& up,
                          bool flag_ambiguous, const Progress& progress = {});

  // The silhouettes of synchronized frame k, each around the predicted model's projection.
  std::vector<Silhouette> Silhouettes(int k, const ModelParameters* predicted,
                                      const SilhouetteOptions* options = nullptr);
  // The automatic search's views: Silhouettes(k, nullptr), whose bodies come from the still
  // parts of the frames around k on the cameras tracking takes them from (UseStillBodies).
  std::vector<Silhouette> StartSilhouettes(int k);
  FrameFitter& fitter() { return fitter_; }
  const std::vector<BackgroundModel>& backgrounds() const { return backgrounds_; }

 private:
  void EstimateBackgrounds();
  // Run's passes, merge, consistency and refinement; returns early, setting
  // both_ways_after_all_, where backward_if_inconsistent says the forward pass lost wings.
  KinematicSeries Track(const FrameKinematics& initial, const std::filesystem::path& output,
                        const Progress& progress);
  // Synchronized frame k of every camera scaled to [0, 1] (CV_32F). The cameras are read in
  // parallel (each has its own source), and the frames as read are kept (FitBatchOptions::
  // frame_cache_mb) so that the passes, the merge and the refinement decode each frame once.
  // Throws naming the camera and frame for an empty or unreadable frame. Not thread-safe.
  std::vector<cv::Mat> ReadFrames(int k);
  // Per camera, frames k + 3 j, |j| ≤ kStillHalfWindow, within the recording (a wingbeat's
  // sweep at 10 kHz and some 300 Hz), and `views` with their bodies from those frames' still
  // parts (WithStillBody) on every camera, or only on the cameras EstimateBackgrounds marked.
  std::vector<std::vector<cv::Mat>> NearbyFrames(int k);
  void UseStillBodies(int k, bool every_camera, std::vector<Silhouette>* views);
  // One frame from every start (prediction, last fit, unbent, ±30° pitch turns, the periodic
  // start), the lowest cost kept; `last_cost`/`last_iou` drive the fast mode.
  FrameFitResult FitFrame(const std::vector<Silhouette>& views, const ModelParameters& predicted,
                          const ModelParameters* last, const ModelParameters* periodic,
                          double last_cost, double last_iou);
  // The re-detection of lost wings (redetect_overlap_drop): replaces *best and returns true
  // when a fresh search of the wings wins.
  bool Redetect(int k, const ModelParameters& predicted, const Eigen::Vector3d& up,
                const std::deque<double>& recent_overlap, FrameFitResult* best);
  void TrackBackwardAndMerge(KinematicSeries* series, double period_frames,
                             const Eigen::Vector3d& up, const Progress& progress);
  void RefineTemporally(KinematicSeries* series, double period_frames, const Eigen::Vector3d& up,
                        const Progress& progress);

  Recording* recording_;
  FitBatchOptions options_;
  FrameFitter fitter_;
  std::vector<BackgroundModel> backgrounds_;
  // Per camera: the frames' core darkness exceeds the still body's typical darkness
  // (StillBodyDarkness) by more than 1 / kStillBodyRatio, so every body mask comes from the
  // still frames.
  static constexpr int kStillHalfWindow = 4;
  static constexpr double kStillBodyRatio = 0.9;
  std::vector<char> still_body_;
  std::map<std::pair<int, int>, cv::Mat> frame_cache_;  // (camera, frame) → as read
  std::deque<std::pair<int, int>> frame_cache_order_;   // oldest first, for eviction
  size_t frame_cache_bytes_ = 0;
  bool ran_backward_ = false, both_ways_after_all_ = false;
  bool second_attempt_ = false;  // Run()'s second Track, both ways after all
  long frames_decoded_ = 0;
  int refinement_silhouettes_ = 0;
  int bit_depth_check_ = 0;
  std::vector<std::string> notes_;
  int redetections_ = 0, recoveries_ = 0, merged_frames_ = 0, refined_frames_ = 0,
      refinement_sweeps_ = 0;
  int reconciled_frames_ = 0, ambiguous_frames_ = 0;
};

// Reads an initial guess: a kinematics file's first frame (fits.json / a truth file in the
// same format) or a single frame object {"body": …, "wings": …} as written in fits.json.
FrameKinematics LoadInitialGuess(const std::filesystem::path& path, double* beta_ref,
                                 double wing_length_mm);

// Row i of P = Δ³ᵀΔ³ for a run of n ≥ 4 consecutive samples (Δ³ the third-difference
// operator): P(i, i + d) for d = −3..3 (zero outside the run). The temporal refinement's
// conditional prior of sample i given the others has mean −Σ_{k≠i} P_ik x_k / P_ii and weight
// P_ii; interior rows are (−1, 6, −15, 20, −15, 6, −1).
std::array<double, 7> ThirdDifferenceRow(int i, int n);

// `p` with wing `to` (0 right, 1 left) replaced by the mirror image of the other wing: the
// same φ, θ, ψ and d_m, which mean the same thing anatomically on both sides (CONVENTIONS §5).
// The body and the other wing stay as they are. (A start for the merge: mirrored_starts.)
ModelParameters MirroredWing(const ModelParameters& p, int to, double beta,
                             const Eigen::Vector3d& up);

// The mean of y (angles, rad) over one wingbeat around each sample: the 2h + 1 samples centred
// on it, the window shifted to stay inside the sample's run [run_start, run_start + run_length)
// at the run's ends, angles unwrapped around y_i. Centred, it keeps a linear trend exactly and
// removes any part periodic over 2h + 1 samples; a local line would extrapolate that periodic
// part at the ends. Samples in runs shorter than the window keep their own value. NaN samples
// are left out of the means (a NaN sample takes its window's mean; NaN where the whole window
// is). (The refinement's roll: temporal_roll_over_wingbeat.)
std::vector<double> WingbeatMean(const std::vector<double>& y, const std::vector<int>& run_start,
                                 const std::vector<int>& run_length, int h);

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

// Constant-velocity prediction from the two latest fits (damped), in parameter space; the
// body's rotation by its own damping, 0 by default: held (fit_batch.cc says why).
ModelParameters PredictNext(const ModelParameters& last, const ModelParameters* before_last,
                            double damping = 0.9, double body_rotation_damping = 0);

}  // namespace wingbeat::fitting
