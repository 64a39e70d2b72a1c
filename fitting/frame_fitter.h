#pragma once
// Fits the body pose and both wings (φ θ ψ d_m, as quaternions + bend) of one frame to the
// silhouettes of all cameras with Ceres, in two stages so wing errors never drag the body:
//
//   body:  E_b = Σ_c Σ_exposed contour pts ρ(SDF_body,c)² + prior
//   wings: E_w = Σ_c [ Σ_exposed outline pts ρ(SDF_wing,c)² + Σ_interior pts ρ(w·max(0, SDF+m))²
//                     + Σ_membrane edge pts ρ(n·(π(membrane pt) − located edge))² ] + priors
//
// The membrane-edge points (with Morphology::membrane) replace an outline point where the
// membrane's edge can be located: through the other wing's membrane where the wing lies over
// it, and, from the second pass on, where it is exposed (the hair brim beyond it is pale, and
// the mask's boundary inside it moves with the blur), the latter not at the clap (tips under
// 0.6 R apart).
//
// "Exposed" is decided at the linearisation point (an outline point behind the body or the
// other wing in that view says nothing about where the boundary is), and re-decided between
// outer passes. ρ is a Huber loss in pixels. With a fore/hindwing boundary in the morphology,
// a third stage fits each wing's fold γ where the wings are near (fold_stage.h); the wing
// stage holds the γ the start carried.

#include <array>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "calib/camera.h"
#include "core/morphology.h"
#include "fitting/cost_functions/wing_view_cost.h"
#include "fitting/fold_stage.h"
#include "fitting/insect_model.h"
#include "fitting/silhouette.h"

namespace wingbeat::fitting {

class ImageField;

struct FrameFitterOptions {
  int outline_points = 48;           // outline samples per wing
  int span_stations = 8;             // interior samples: span × chord stations
  int chord_stations = 3;            // ... (chord stations)
  int body_contour_points = 24;      // contour points per ellipsoid and view
  double robust_px = 1.5;            // Huber scale of every image residual (px)
  double interior_weight = 0.7;      // weight of the interior samples' residuals
  double interior_margin_px = 0.5;   // interior samples must lie this far inside the mask
  // A body contour point deeper than this inside another ellipsoid is hidden: the parts move
  // as one, so a point just inside another lies inside the union's mask (0: exact).
  double hidden_margin_px = 0;
  // A wing's outline point deeper than this inside the other wing is hidden: the margin allows
  // for the other wing's own error where the two lie over each other (the clap).
  double wing_hidden_margin_px = 3;
  double outline_min_span = 0;  // outline points nearer the base than this × R are left out
  // A wing's outline point deeper than this inside a body part is hidden: the body is opaque
  // and its outline sharp, so a point inside it is not on the membrane's boundary.
  double body_hidden_margin_px = 0.5;
  // A wing's outline point on the body mask is hidden as well (there the mask's boundary is a
  // leg, an antenna or the body's blur); off in the passes, whose other wing is less certain.
  bool hide_outline_on_body_mask = false;
  // The body's contour fitted to its edge as the darkness shows it (LocateBodyEdge), not to
  // the threshold's boundary, which a blurred edge crosses on different sides of the edge.
  bool body_edge_from_darkness = true;
  // Weight of each hidden outline sample's membrane point fitted to its edge seen through the
  // other membrane (LocateMembraneStep; two membranes are darker than one); 0 leaves them out.
  double membrane_step_weight = 1;
  // From the second outer pass on, each exposed outline sample's membrane point is fitted to
  // the membrane's edge (LocateMembraneEdge) instead of the mask's boundary in the hair brim.
  bool membrane_edges = true;
  // The exposed edges only where the wing tips are at least this × R apart (not at the clap).
  double membrane_edges_min_tip_distance_over_r = 0.6;
  double collision_weight = 20;      // wing inside a body ellipsoid (normalised depth)
  double collision_min_span = 0.35;  // only wing samples beyond this fraction of R collide
  // Priors toward the motion prediction (1 σ), weak: they matter only where the images say
  // little (a wing hidden in one view, the clap).
  double prior_body_rotation_deg = 15;     // the body's rotation
  double prior_body_translation_mm = 0.05; // the body's position
  double prior_wing_rotation_deg = 25;     // each wing's rotation
  double prior_bend_over_r = 0.05;         // each wing's bend d_m / R
  double max_bend_over_r = 0.3;            // bound on |d_m| / R
  // > 0: the body's roll is fitted with the wings (through the hinges they hang from) with
  // this σ toward the body stage's roll, which the outline alone shows poorly; 0: kept.
  double roll_from_wings_deg = 1;
  // ... only where the wing tips are at least this × R apart (at the clap they merge).
  double roll_min_tip_distance_over_r = 1.0;
  // false: stage 1 is skipped and the body pose kept (but for its roll, as above), to refit
  // the wings of a frame whose body is known (WingbeatConsistency).
  bool fit_body = true;
  int max_iterations = 30;           // Ceres iterations per outer pass and stage
  double function_tolerance = 1e-5;  // Ceres stops when the cost changes by less than this
  int outer_passes = 2;              // visibility and located edges re-decided between passes
  int num_threads = 1;               // Ceres threads per fit
  double min_overlap = 0.55;         // mean IoU below this flags the frame
  int roi_margin_px = 25;            // margin of the rois around the projected model
  // Stage 3, the hindwing fold γ (fold_stage.h); runs only with a fore/hindwing boundary.
  FoldStageOptions fold;
  void Check() const;
};

// The model projected into one view: what visibility, overlap and the GUI overlay use.
struct ProjectedModel {
  std::vector<std::vector<cv::Point2f>> body_parts;  // convex outline per ellipsoid
  std::vector<cv::Rect2f> body_part_boxes;           // ... and its bounding box
  std::array<std::vector<cv::Point2f>, 2> wings;     // outline polygon per wing (right, left)
  // The membranes' edges (Morphology::membrane), one point per outline point; empty without.
  std::array<std::vector<cv::Point2f>, 2> membranes;
  std::array<cv::Point2f, 2> wing_bases, wing_tips;
  std::array<std::vector<cv::Point2f>, 2> leading_edges;  // outline points on the LE half
  // The fore/hindwing boundary's two points (§6b) per wing; empty without a boundary.
  std::array<std::vector<cv::Point2f>, 2> hindwing_boundaries;
  cv::Point2f head, abdomen_tip;
  cv::Rect BoundingBox() const;
};

struct FrameFitResult {
  ModelParameters parameters;
  double cost = 0;              // final Ceres cost of the wings (½ Σ ρ)
  double body_cost = 0;         // ... of the body
  // Each wing's share of `cost` (its own terms and priors, half the roll's prior when the wings
  // set the roll): how well each wing is explained on its own. The wings interact only through
  // the visibility decided between passes and, where they set it, the body's roll.
  std::array<double, 2> wing_cost{NAN, NAN};
  int residuals = 0;
  int iterations = 0;
  bool converged = false;
  std::vector<double> overlap;  // IoU model vs wing mask, per view
  std::string flag;             // empty when the frame is good
  // Ceres covariance of the wing parameters at the solution, scaled by the residual variance
  // s² = 2 cost / (residuals − 8): each wing's rotation as a world-frame rotation vector (rad²)
  // and its bending d_m (mm²). NaN when the Jacobian is rank-deficient (a wing nobody sees).
  std::array<Eigen::Matrix3d, 2> wing_rotation_covariance{
      Eigen::Matrix3d::Constant(NAN), Eigen::Matrix3d::Constant(NAN)};
  std::array<double, 2> bend_variance{NAN, NAN};
  // γ's variance (rad²) where the fold stage fitted it (fold_stage.h); NaN where γ is held.
  std::array<double, 2> fold_variance{NAN, NAN};
  // The body pose's covariance from its outline alone (no priors; BodyCovariance in
  // frame_fitter.cc): world-frame rotation vector (rad) then translation (mm). NaN when the
  // outline does not determine it. With --roll-from-wings the roll's row is still the outline's.
  Eigen::Matrix<double, 6, 6> body_covariance = Eigen::Matrix<double, 6, 6>::Constant(NAN);
};

// The fit's IoU averaged over the views (0 when none was computed).
double MeanOverlap(const FrameFitResult& r);

// One-σ uncertainties of the stored angles (φ, θ, ψ relative to `beta`) and d_m, and of the
// body's position and yaw / body angle / roll, from a fit's covariance, by first-order
// propagation through the angle conversion (numeric Jacobian): Σ_angles = J Σ_ω Jᵀ. Leaves NaN
// where the covariance is unknown.
void SetStandardDeviations(const FrameFitResult& fit, double beta, const Eigen::Vector3d& up,
                           FrameKinematics* frame);

// How far each wing outline point moves in the image during the exposure (px), per view and
// wing (right, left), indexed like FrameFitter::samples().outline: the frame's image velocity
// (from its neighbours' fits) times the shutter time. With the edge correction, an exposed
// outline point's residual then allows for the thresholded edge's shift along its normal,
// SmearedCrossingOffset(T, D, σ, |smear · n|) − ThresholdCrossingOffset(T, D, σ) (silhouette.h),
// D the darkness behind it.
struct OutlineSmear {
  std::vector<std::array<std::vector<Eigen::Vector2d>, 2>> per_view;
  SilhouetteOptions silhouette;  // those the views were made with (T, σ, the cap on D)
};

// o_k of one outline point at full-image pixel `px` (the outline's tangent there `tangent`)
// that moves by `displacement` px during the exposure, with D read from `view.edge_darkness`
// (0 without it).
double OutlineSmearOffset(const OutlineSmear& smear, const Silhouette& view, const cv::Point2f& px,
                          const cv::Point2f& tangent, const Eigen::Vector2d& displacement);

// The body's edge near a contour point: along the outward normal through `px` (full-image
// pixels), the steepest fall of the frame's darkness within 4 px, located to a fraction of a
// sample. The steepest fall of a blurred step is the step itself whatever the blur and
// whatever lies outside (background, a membrane); the threshold's crossing is not.
//   kFound   the edge: `sdf` is the body SDF there (the contour cost's r = SDF(π(X)) − sdf),
//            `distance_px` its distance from px along the normal;
//   kFar     no body boundary within reach of px (the model is far off): the plain SDF;
//   kHidden  the body's edge lies against something nearly as dark (a doubled membrane, a
//            leg, a vein: contrast < 0.3, or no crossing of the threshold), where no edge can
//            be seen: the point is left out;
//   kPale    the body's side of the edge is not opaque (darkness ≤ threshold + 0.1): left out,
//            and where most of a view's outline is, the view keeps the threshold's boundary.
struct BodyEdge {
  enum Kind { kFar, kFound, kHidden, kPale } kind = kFar;
  double sdf = 0;
  double distance_px = 0;
  double darkness_inside = NAN, darkness_outside = NAN;  // 2.5 px either side of the edge
};
BodyEdge LocateBodyEdge(const Silhouette& view, const ImageField& body_sdf,
                        const Eigen::Vector2d& px, const Eigen::Vector2d& normal,
                        double body_threshold);

// A membrane's edge located in a frame's darkness (LocateMembraneStep, LocateMembraneEdge).
struct MembraneStep {
  bool found = false;
  double distance_px = 0;      // from px along the normal
  double step = NAN;           // the darkness' step across the edge (D_m − D_h below)
};

// The edge of a wing's membrane lying over another membrane, near `px` (full-image pixels):
// along the outward normal `normal`, the steepest fall of the darkness within 4 px, where the
// darkness falls by at least `min_step` from 2 px inside to 2 px outside (two membranes are
// darker than one). What lies beyond the brim there is the other wing's own detail, so the
// profile is kept short. `found` false: no such step (the point is left out).
MembraneStep LocateMembraneStep(const Silhouette& view, const Eigen::Vector2d& px,
                                const Eigen::Vector2d& normal, double min_step);

// The edge of an exposed wing's membrane near `px` (full-image pixels), looked for along its outward
// normal `normal` within ±4 px, with its brim of hairs `brim_px` wide beyond it (0: none): the
// profile of the darkness across it is fitted by least squares with
//   D(u) = D_0 + D_m (1 − Φ((u − s)/σ)) + D_h (Φ((u − s)/σ) − Φ((u − s − b)/σ)),
// σ the lens' blur (Silhouette::optical_blur_px), over the edge's shift s and the darknesses
// D_0 (what lies beyond: the background, or the other wing's membrane where this one lies over
// it), D_m (the membrane) and D_h (the brim). The brim is only partly dark (D ≈ 0.1–0.25), so
// where a threshold crosses it moves with the blur; the membrane's edge does not. `found`
// false: no edge within reach, or a step D_m − D_h below `min_step` (the point is left out).
MembraneStep LocateMembraneEdge(const Silhouette& view, const Eigen::Vector2d& px,
                                const Eigen::Vector2d& normal, double brim_px, double min_step);

class FrameFitter {
 public:
  FrameFitter(const CameraRig& rig, const Morphology& morphology, FrameFitterOptions options);

  // One silhouette per camera of the rig, in rig order. `prior` (optional): the motion
  // prediction the weak priors pull toward (usually the same as `initial`).
  FrameFitResult Fit(const std::vector<Silhouette>& views, const ModelParameters& initial,
                     const ModelParameters* prior, const OutlineSmear* smear = nullptr) const;

  // Stage 1 alone: the body pose from its ellipsoids' contours (the wings are left as given).
  FrameFitResult FitBody(const std::vector<Silhouette>& views, const ModelParameters& initial,
                         const ModelParameters* prior) const;

  // Whether stage 2 fits the body's roll with the wings at `p` (roll_from_wings_deg > 0 and
  // the wing tips apart: roll_min_tip_distance_over_r).
  bool RollFromWings(const ModelParameters& p) const;
  // The distance between the wing tips over R.
  double TipDistanceOverR(const ModelParameters& p) const;

  ProjectedModel Project(const ModelParameters& p, int view) const;
  // IoU of the filled model and the silhouette's wing mask inside the silhouette's roi.
  double Overlap(const ProjectedModel& model, const Silhouette& view) const;
  // The region of interest of each view for a predicted model.
  cv::Rect RoiFor(const ModelParameters& p, int view) const;

  // The membrane-step sample (wing_view_cost.h) of outline sample k of wing w hidden in this
  // view behind the other wing: its membrane point, where the other wing's membrane lies all
  // around it and no body is near, fitted to the step located along its outward normal
  // (`target`, `normal`). False where there is no membrane or no step to locate.
  bool MembraneStepSample(const ProjectedModel& pm, const Silhouette& view, int w, size_t k,
                          WingViewCost::Sample* sample) const;

  const CameraRig& rig() const { return rig_; }
  const Morphology& morphology() const { return morphology_; }
  const FrameFitterOptions& options() const { return options_; }
  const PlanformSamples& samples() const { return samples_; }

 private:
  // Checks the views against the rig and builds the fields the costs sample; returns the
  // "camera_sees_nothing:…" flag (empty when every camera sees something).
  std::string PrepareFields(const std::vector<Silhouette>& views,
                            std::vector<std::unique_ptr<ImageField>>* body_fields,
                            std::vector<std::unique_ptr<ImageField>>* wing_fields) const;
  // Stage 1: the body pose from its ellipsoids' contours, over the outer passes.
  void BodyStage(const std::vector<Silhouette>& views,
                 const std::vector<std::unique_ptr<ImageField>>& body_fields,
                 const ModelParameters* prior, FrameFitResult* result) const;
  // Stage 2: both wings, the body held but for its roll, over the outer passes.
  void WingStage(const std::vector<Silhouette>& views,
                 const std::vector<std::unique_ptr<ImageField>>& wing_fields,
                 const ModelParameters* prior, const OutlineSmear* smear,
                 FrameFitResult* result) const;
  // One outer pass of each stage: its Ceres problem, built and solved (frame_fitter.cc).
  class BodyPass;
  class WingPass;
  // The overlaps per view, and the flag where their mean is low.
  void ScoreOverlap(const std::vector<Silhouette>& views, FrameFitResult* result) const;

  CameraRig rig_;
  Morphology morphology_;
  FrameFitterOptions options_;
  PlanformSamples samples_;
  std::vector<Eigen::Vector2d> membrane_points_;  // per outline sample (empty: no membrane)
  std::vector<bool> leading_;  // outline samples on the leading-edge half of the chord
};

}  // namespace wingbeat::fitting
