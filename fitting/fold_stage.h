#pragma once
// Stage 3 of FrameFitter::Fit: each wing's hindwing fold γ (§6b), fitted with the wings where
// the fold shows, on a morphology with a fore/hindwing boundary:
//
//   E_f = Σ_c Σ_w [ Σ_exposed outline pts ρ(SDF_wing,c)² + Σ_interior pts ρ(w·max(0, SDF+m))²
//                   + Σ_membrane steps ρ(n·(π(membrane pt) − located step))² ]   (folded surface)
//         + Σ_w h(γ_w / σ_γ)²                                    (fold_prior_cost.h)
//         + the motion priors on each wing's rotation and d_m    (as in the wing stage)
//
// over both wings' rotations, d_m and γ, the body held (its roll included). The fold shows
// where the wings lie close together around the dorsal stroke reversal (the clap and the
// fling): there the hindwings stay together while the forewings open, and the hindwing's
// outline and area leave the forewing's plane. Elsewhere the wing is seen alone and a fold
// would only trade against its rotation about the span, so γ is held at 0 there.
//
// With the wings near (the wing tips nearer than `max_tip_distance_over_r` R after the wing
// stage) the stage fits from the wing stage's solution (the γ carried from the start), and
// from the wing stage's and the motion prediction's wings each with the γ of a coarse grid
// where that wing's cost is least, and keeps the lowest cost. Elsewhere a γ the start carried is
// set to 0 and the wings refitted flat; a start with γ = 0 there is left as the wing stage left
// it. σ(γ) is the Ceres covariance at the solution scaled by the residual variance, as for the
// other angles (FrameFitResult::fold_variance).

#include <memory>
#include <vector>

#include "fitting/insect_model.h"
#include "fitting/silhouette.h"

namespace wingbeat::fitting {

class FrameFitter;
class ImageField;
struct FrameFitResult;

// The stage's options; FrameFitterOptions::fold.
struct FoldStageOptions {
  // γ is fitted where the wing tips lie nearer each other than this (fraction of R) after the
  // wing stage; 0: never (γ held at 0 throughout).
  double max_tip_distance_over_r = 1.1;
  double prior_deg = 20;       // σ_γ of the prior toward 0
  double max_fold_deg = 120;   // |γ| is bounded by this
  // The grid of γ (deg) each start's γ is chosen on (0, step, 2 step, … ≤ max).
  double grid_step_deg = 10;
  double grid_max_deg = 90;
  int passes = 2;              // the visibility is re-decided between passes
  void Check() const;
};

// Whether the fold stage fits γ at `p` (a boundary in the morphology, the wings near).
bool FoldObservable(const FrameFitter& fitter, const ModelParameters& p);

// Runs the stage on `result` (its parameters the wing stage's solution): see above. `wing_fields`
// per view as FrameFitter::Fit makes them; `prior` the motion prediction or null. The result's
// costs are lowered by what the stage gained, its wing covariances replaced by the stage's
// where it fitted. Without a boundary it does nothing.
void FitHindwingFold(const FrameFitter& fitter, const std::vector<Silhouette>& views,
                     const std::vector<std::unique_ptr<ImageField>>& wing_fields,
                     const ModelParameters* prior, FrameFitResult* result);

}  // namespace wingbeat::fitting
