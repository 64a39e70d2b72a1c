#pragma once
// The first frame without a guess: the body from the silhouettes' opaque cores, the wings from a
// coarse search over their orientations, then full fits from the best few combinations.
//
//   body   per view, the darkest region (the body mask, at a threshold relative to the
//          camera's own background and noise, so a grey body counts: silhouette.h; opened to
//          drop legs and antennae): its few largest components, and the largest with the parts
//          within 0.6 body lengths of it (the opening can part head, thorax and abdomen), are
//          candidates, and the one
//          per view whose centroids triangulate best (the region all three views agree on)
//          gives c_v and the long axis a_v from its second moments; X₀ triangulated. The 3-D long axis d projects along a_v in every
//          view: with J_v the projection's Jacobian at X₀ and a_v⊥ the image normal of the
//          axis, n_v·d = 0 for n_v = J_vᵀ a_v⊥, so d is the least singular vector of the stacked
//          n_v (each weighted by the view's elongation 1 − λ₂/λ₁). Head-first and abdomen-first
//          are both tried; roll is zero (hinge line horizontal: an upright flier); the
//          translation puts the model's projected centroid on c_v, then FitBody refines.
//   wings  for each wing alone, every orientation of a grid (span direction by φ and θ in the
//          insect frame at β = 0, pitch ψ all the way round), unbent, scored with the fit's
//          own wing cost (wing_view_cost.h) plus a fixed cost per outline point hidden behind
//          the body (else hiding behind the body would be free) and per interior sample
//          inside the body:
//            S = Σ_c [ Σ_exposed ½ h(SDF)² + Σ_hidden ½ h(e_hidden)² + Σ_interior ½ h(w·max(0, SDF + m))² ]
//          The grid's best are refined by a pattern search over small turns; the best few of
//          those, at least `min_separation_deg` apart, are kept per wing; every pairing
//          of right and left candidates is then fitted in full (FrameFitter::Fit, no prior)
//          and the lowest body + wing cost kept among the fits whose overlap (IoU with the
//          silhouettes) is within `overlap_tolerance` of the best: the cost alone favours a
//          wing tucked behind the body, whose hidden outline points leave it.
//   roll   the body's outline barely shows its roll; the hinges and wings do, but a fit can
//          settle in a wrong minimum (each fit's roll stays near where its start put the
//          body). A chosen fit rolled more than roll_search_deg / 2 from the upright start
//          (on frames whose fit stays near it the cost's differences between rolls are the
//          model's bias, not the roll) is fitted again from its roll mirrored about the upright
//          (−roll) and from every roll_step_deg of roll within ±roll_search_deg of the
//          upright, each with both wings and the body jointly (ResolveRoll); the best is kept, and a
//          frame where a hypothesis more than `roll_distinct_deg` away comes within
//          `roll_ambiguity_margin` of its cost is flagged "ambiguous_roll" (the batch then
//          starts at another frame). A fit rolled past `max_abs_roll_deg` is never kept: the
//          insect upside down with its wings swapped (the hinges trade places) draws nearly
//          the same silhouettes, at a lower cost where more of its outline hides behind the
//          body, but a flier's roll stays well within ±90°.

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "fitting/frame_fitter.h"
#include "fitting/silhouette.h"

namespace wingbeat::fitting {

struct AutoInitOptions {
  int phi_steps = 24;               // span azimuth around the insect's Z: 360° / 24 = 15°
  std::vector<double> theta_deg = {-60, -40, -20, 0, 20, 40, 60};
  int psi_steps = 12;               // pitch all the way round: 30°
  int refined_per_wing = 32;        // best grid points refined by a local pattern search
  int candidates_per_wing = 5;      // ... of which the best distinct go to the full fits
  double body_cost_ratio = 1.5;
  double overlap_tolerance = 0.03;
  // FitBatch::AutoInitialFrame: a result with a lower mean overlap is not trusted, and the
  // search moves on to the next frame, up to `frames_ahead` frames on.
  double confident_overlap = 0.68;
  int frames_ahead = 10;
  double hidden_residual_px = 5;    // a hidden outline point scores as if this far off     // a head/abdomen hypothesis this much worse is dropped
  double min_separation_deg = 25;   // between two kept candidates of one wing
  // The opening that removes legs and antennae: this fraction of the thickest body part's
  // projected width.
  double opening_fraction = 0.5;
  int min_body_pixels = 12;         // a smaller opaque core: the camera does not see the body
  int body_candidates = 3;          // components per view tried for the consistent body
  // Roll hypotheses (ResolveRoll; 0 roll_step_deg and no mirror: off).
  bool roll_hypotheses = true;
  double roll_step_deg = 10;
  double roll_search_deg = 40;
  double roll_distinct_deg = 20;  // nearer, two fits are one minimum (a frame shows roll to a few °)
  double roll_ambiguity_margin = 0.05;  // relative to the best hypothesis' cost
  double max_abs_roll_deg = 90;
  int threads = 2;
  void Check() const;
};

// What the body detection found in one view (full-frame pixels).
struct BodyBlob {
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  Eigen::Vector2d axis = Eigen::Vector2d::UnitX();  // unit long axis (sign arbitrary)
  double elongation = 0;  // 1 − λ₂/λ₁: 0 for a round blob
  int pixels = 0;
};

// One roll hypothesis' full fit (ResolveRoll).
struct RollCandidate {
  double roll_deg = 0;   // the fit's body roll (BodyAnglesFromPose)
  double cost = 0;       // wings + body
  double overlap = 0;    // mean IoU
  bool ok = false;       // the fit is not flagged
};

struct AutoInitResult {
  int frame = -1;                   // the synchronized frame searched (set by FitBatch)
  FrameFitResult fit;               // the chosen full fit; fit.flag set when it is poor
  std::vector<BodyBlob> blobs;      // per view
  Eigen::Vector3d body_center_W = Eigen::Vector3d::Zero();  // triangulated X₀
  double body_center_rms_px = 0;    // its reprojection residual
  int body_hypotheses = 0;
  long orientations_scored = 0;
  int full_fits = 0;
  std::vector<RollCandidate> roll_hypotheses;  // ResolveRoll's, the first fit's roll first
  std::string Summary() const;      // one line for the CLI
};

// `views`: one silhouette per camera of the fitter's rig over the whole dark region (e.g.
// BatchFrames::StartSilhouettes(k), whose bodies come from the still parts of the frames around,
// WithStillBody, on the cameras tracking takes them from). Throws wingbeat::Error naming the
// camera when a view has no opaque body or the views do not agree on where it is. The fits use
// the fitter's options, but the body on its threshold's boundary (body_edge_from_darkness off)
// and with contour points up to 3 px inside another ellipsoid (hidden_margin_px 3):
// auto_initialize.cc.
AutoInitResult AutoInitialize(const FrameFitter& fitter, const std::vector<Silhouette>& views,
                              const Eigen::Vector3d& up, const AutoInitOptions& options = {});

// The wings' step above with the body of `p` held: for each wing (right, left) up to
// `candidates_per_wing` orientations (world_from_wing), best first. Also the batch's
// re-detection of a wing it lost. Adds the number of orientations scored to `evaluations`.
std::array<std::vector<Eigen::Matrix3d>, 2> SearchWingOrientations(
    const FrameFitter& fitter, const std::vector<Silhouette>& views, const ModelParameters& p,
    const Eigen::Vector3d& up, const AutoInitOptions& options, long* evaluations = nullptr);

// Per-view body detection (the first step above), exposed for tests and the GUI: the largest
// component, or the `count` largest (largest first, each at least `min_pixels`), after the
// union of the largest with the others whose centroids lie within `merge_radius_px` of its
// own where there are such (0: none).
BodyBlob DetectBodyBlob(const Silhouette& view, double opening_px, int min_pixels);
std::vector<BodyBlob> DetectBodyBlobs(const Silhouette& view, double opening_px, int min_pixels,
                                      int count, double merge_radius_px = 0);

// Which candidate to keep: the lowest cost among those (rolled at most max_abs_roll_deg) whose
// overlap is within `overlap_tolerance` of the best overlap; `ambiguous` when another such candidate with a roll
// more than roll_distinct_deg away costs at most (1 + roll_ambiguity_margin) times as much.
// Returns the index (candidates.size() when none is ok).
size_t ChooseRoll(const std::vector<RollCandidate>& candidates, const AutoInitOptions& options,
                  bool* ambiguous);

// The roll hypotheses above from `fit`: returns the best full fit (`fit` itself unless another
// is cheaper by more than roll_ambiguity_margin), flagged "ambiguous_roll"
// where ChooseRoll finds the roll ambiguous. `hypotheses` (optional) receives every tried
// hypothesis' outcome, the given fit first.
FrameFitResult ResolveRoll(const FrameFitter& fitter, const std::vector<Silhouette>& views,
                           const FrameFitResult& fit, const Eigen::Vector3d& up,
                           const AutoInitOptions& options,
                           std::vector<RollCandidate>* hypotheses = nullptr);

}  // namespace wingbeat::fitting
