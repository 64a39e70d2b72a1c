#include "fitting/fold_stage.h"

#include <array>
#include <cmath>

#include <ceres/ceres.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "fitting/cost_functions/fold_prior_cost.h"
#include "fitting/cost_functions/folded_wing_view_cost.h"
#include "fitting/cost_functions/image_field.h"
#include "fitting/cost_functions/motion_prior_cost.h"
#include "fitting/frame_fitter.h"
#include "fitting/solve_stage.h"

namespace wingbeat::fitting {
namespace {

constexpr int kDofPerWing = 5;  // the rotation (3), d_m and γ

// Deeper than `margin_px` inside `polygon`: hidden behind that part in this view.
bool HiddenBehind(const std::vector<cv::Point2f>& polygon, const cv::Point2f& px,
                  double margin_px) {
  return polygon.size() >= 3 && cv::pointPolygonTest(polygon, px, true) > margin_px;
}

// Wing w's samples in one view at the projected model `pm`: the outline samples exposed there
// (the wing stage's margins), the membrane's step where the other wing hides the outline
// (`steps`), and every interior sample.
std::vector<WingViewCost::Sample> FoldSamples(const FrameFitter& fitter, const Silhouette& view,
                                              const ProjectedModel& pm, int w, bool steps) {
  const FrameFitterOptions& o = fitter.options();
  const PlanformSamples& planform = fitter.samples();
  const double r = fitter.morphology().wing.WingLength();
  const cv::Rect2f inner(view.roi.x + 1.f, view.roi.y + 1.f, view.roi.width - 2.f,
                         view.roi.height - 2.f);
  std::vector<WingViewCost::Sample> out;
  for (size_t k = 0; k < pm.wings[w].size(); ++k) {
    const cv::Point2f px = pm.wings[w][k];
    const Eigen::Vector2d& s = planform.outline[k];
    if (!inner.contains(px) || s.x() < o.outline_min_span * r) continue;
    const bool behind_wing = HiddenBehind(pm.wings[1 - w], px, o.wing_hidden_margin_px);
    bool hidden = behind_wing;
    for (const auto& part : pm.body_parts)
      hidden = hidden || HiddenBehind(part, px, o.body_hidden_margin_px);
    WingViewCost::Sample step;
    if (behind_wing && steps && fitter.MembraneStepSample(pm, view, w, k, &step)) {
      out.push_back(step);
      continue;
    }
    if (!hidden) out.push_back({s.x(), s.y()});
  }
  for (const auto& s : planform.interior) out.push_back({s.x(), s.y(), true});
  return out;
}

// The stage's problem at `p`, whose wing blocks it optimises (γ held where `free_fold` is
// false), with each wing's residual blocks.
struct FoldProblem {
  FoldProblem() : problem(Options()) {}
  static ceres::Problem::Options Options() {
    ceres::Problem::Options o;
    o.manifold_ownership = ceres::TAKE_OWNERSHIP;
    return o;
  }
  ceres::Problem problem;
  std::array<std::vector<ceres::ResidualBlockId>, 2> blocks;
  int residuals = 0;
};

void AddWingParameters(const FrameFitter& fitter, bool free_fold, int w, ModelParameters* p,
                       ceres::Problem* problem) {
  const double r = fitter.morphology().wing.WingLength();
  const double max_bend = fitter.options().max_bend_over_r * r;
  const double max_fold = DegToRad(fitter.options().fold.max_fold_deg);
  problem->AddParameterBlock(p->wing_rotation[w].data(), 4, new ceres::EigenQuaternionManifold);
  problem->AddParameterBlock(&p->wing_bend[w], 1);
  problem->SetParameterLowerBound(&p->wing_bend[w], 0, -max_bend);
  problem->SetParameterUpperBound(&p->wing_bend[w], 0, max_bend);
  problem->AddParameterBlock(&p->wing_fold[w], 1);
  problem->SetParameterLowerBound(&p->wing_fold[w], 0, 0);
  problem->SetParameterUpperBound(&p->wing_fold[w], 0, max_fold);
  if (!free_fold) problem->SetParameterBlockConstant(&p->wing_fold[w]);
}

void BuildFoldProblem(const FrameFitter& fitter, const std::vector<Silhouette>& views,
                      const std::vector<std::unique_ptr<ImageField>>& wing_fields,
                      const ModelParameters* prior, bool free_fold, ModelParameters* p,
                      FoldProblem* out) {
  const FrameFitterOptions& o = fitter.options();
  const Morphology& m = fitter.morphology();
  const double r = m.wing.WingLength();
  const Rigid3d body = p->WorldFromBody();
  const std::array<Eigen::Vector3d, 2> bases = {body * m.body.right_hinge_b,
                                                body * m.body.left_hinge_b};
  const bool steps = o.membrane_step_weight > 0 && m.HasMembrane();
  ceres::Problem& problem = out->problem;
  for (int w = 0; w < 2; ++w) AddWingParameters(fitter, free_fold, w, p, &problem);
  for (size_t c = 0; c < views.size(); ++c) {
    const ProjectedModel pm = fitter.Project(*p, static_cast<int>(c));
    for (Side side : {Side::kRight, Side::kLeft}) {
      const int w = WingIndex(side);
      WingViewCost view_cost(fitter.rig().cameras[c], *wing_fields[c], bases[w], WingSign(side),
                             r, FoldSamples(fitter, views[c], pm, w, steps), o.interior_weight,
                             o.interior_margin_px, o.robust_px);
      view_cost.fold = m.Fold(0);
      auto* cost = new FoldedWingViewCost(std::move(view_cost));
      const int n = cost->NumResiduals();
      out->blocks[w].push_back(problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<FoldedWingViewCost, ceres::DYNAMIC, 4, 1, 1>(cost, n),
          nullptr, p->wing_rotation[w].data(), &p->wing_bend[w], &p->wing_fold[w]));
      out->residuals += n;
    }
  }
  for (int w = 0; w < 2; ++w) {
    if (free_fold)
      out->blocks[w].push_back(problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<FoldPriorCost, 1, 1>(
              new FoldPriorCost(DegToRad(o.fold.prior_deg))),
          nullptr, &p->wing_fold[w]));
    if (!prior) continue;
    out->blocks[w].push_back(problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<QuaternionPriorCost, 3, 4>(new QuaternionPriorCost(
            prior->wing_rotation[w], DegToRad(o.prior_wing_rotation_deg))),
        nullptr, p->wing_rotation[w].data()));
    out->blocks[w].push_back(problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<VectorPriorCost<1>, 1, 1>(
            new VectorPriorCost<1>(&prior->wing_bend[w], o.prior_bend_over_r * r)),
        nullptr, &p->wing_bend[w]));
  }
}

// Each wing's share of the problem's cost at its parameters' current values.
std::array<double, 2> WingCosts(FoldProblem* fp) {
  std::array<double, 2> costs{NAN, NAN};
  for (int w = 0; w < 2; ++w) {
    ceres::Problem::EvaluateOptions eval;
    eval.residual_blocks = fp->blocks[w];
    double cost = 0;
    if (fp->problem.Evaluate(eval, &cost, nullptr, nullptr, nullptr)) costs[w] = cost;
  }
  return costs;
}

struct FoldSolution {
  ModelParameters parameters;
  std::array<double, 2> wing_cost{NAN, NAN};
  int iterations = 0;
  bool converged = false;
  double Cost() const { return wing_cost[0] + wing_cost[1]; }
};

// The stage's passes from `start`: the visibility re-decided between them.
FoldSolution SolveFold(const FrameFitter& fitter, const std::vector<Silhouette>& views,
                       const std::vector<std::unique_ptr<ImageField>>& wing_fields,
                       const ModelParameters* prior, bool free_fold,
                       const ModelParameters& start) {
  const FrameFitterOptions& o = fitter.options();
  FoldSolution s;
  s.parameters = start;
  for (int pass = 0; pass < o.fold.passes; ++pass) {
    FoldProblem fp;
    BuildFoldProblem(fitter, views, wing_fields, prior, free_fold, &s.parameters, &fp);
    const ceres::Solver::Summary summary = SolveProblem(&fp.problem, o);
    s.iterations += static_cast<int>(summary.iterations.size());
    s.converged = summary.termination_type == ceres::CONVERGENCE;
    s.wing_cost = WingCosts(&fp);
    if (summary.termination_type == ceres::FAILURE) break;
  }
  return s;
}

// The wing blocks' covariance at the solution, as FrameFitter's for the wing stage (a
// world-frame rotation vector, Σ_ω = 4 Σ_δ; d_m; γ), scaled by s² = 2 cost / (N − dof).
void FoldCovariance(FoldProblem* fp, bool free_fold, ModelParameters* p, FrameFitResult* result) {
  const int dof = 2 * (free_fold ? kDofPerWing : kDofPerWing - 1);
  if (fp->residuals <= dof) return;
  double cost = 0;
  if (!fp->problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr))
    return;
  ceres::Covariance::Options options;
  options.algorithm_type = ceres::DENSE_SVD;
  ceres::Covariance covariance(options);
  std::vector<std::pair<const double*, const double*>> blocks;
  for (int w = 0; w < 2; ++w) {
    blocks.emplace_back(p->wing_rotation[w].data(), p->wing_rotation[w].data());
    blocks.emplace_back(&p->wing_bend[w], &p->wing_bend[w]);
    if (free_fold) blocks.emplace_back(&p->wing_fold[w], &p->wing_fold[w]);
  }
  if (!covariance.Compute(blocks, &fp->problem)) return;
  const double s2 = 2 * cost / (fp->residuals - dof);
  for (int w = 0; w < 2; ++w) {
    double c[9], b = NAN, g = NAN;
    if (!covariance.GetCovarianceBlockInTangentSpace(p->wing_rotation[w].data(),
                                                     p->wing_rotation[w].data(), c) ||
        !covariance.GetCovarianceBlock(&p->wing_bend[w], &p->wing_bend[w], &b) ||
        (free_fold && !covariance.GetCovarianceBlock(&p->wing_fold[w], &p->wing_fold[w], &g)))
      continue;
    result->wing_rotation_covariance[w] = 4 * s2 * Eigen::Map<Eigen::Matrix3d>(c);
    result->bend_variance[w] = s2 * b;
    result->fold_variance[w] = s2 * g;
  }
}

// Each wing's γ on the grid 0, Δ, 2Δ, … ≤ `grid_max_deg` where the stage's cost of that wing
// is least, with the other parameters of `q`: the wings' costs interact only through the
// visibility, so one evaluation per γ serves both.
std::array<double, 2> GridFold(const FrameFitter& fitter, const std::vector<Silhouette>& views,
                               const std::vector<std::unique_ptr<ImageField>>& wing_fields,
                               const ModelParameters* prior, ModelParameters q) {
  const FoldStageOptions& o = fitter.options().fold;
  std::array<double, 2> best{0, 0}, least{INFINITY, INFINITY};
  for (double g = 0; g <= o.grid_max_deg + 1e-9; g += o.grid_step_deg) {
    q.wing_fold = {DegToRad(g), DegToRad(g)};
    FoldProblem fp;
    BuildFoldProblem(fitter, views, wing_fields, prior, true, &q, &fp);
    const std::array<double, 2> cost = WingCosts(&fp);
    for (int w = 0; w < 2; ++w)
      if (cost[w] < least[w]) {
        least[w] = cost[w];
        best[w] = q.wing_fold[w];
      }
  }
  return best;
}

// The stage's starts where γ is fitted: the wing stage's solution `p` as it is (the carried
// γ), and the wings of `p` and of the motion prediction (the flat wing stage can turn a folded
// wing about its span instead) each with its γ from the grid (GridFold).
std::vector<ModelParameters> FoldStarts(const FrameFitter& fitter,
                                        const std::vector<Silhouette>& views,
                                        const std::vector<std::unique_ptr<ImageField>>& wing_fields,
                                        const ModelParameters* prior, const ModelParameters& p) {
  std::vector<ModelParameters> starts = {p};
  std::vector<ModelParameters> wings = {p};
  if (prior) {
    ModelParameters q = p;
    q.wing_rotation = prior->wing_rotation;
    q.wing_bend = prior->wing_bend;
    wings.push_back(q);
  }
  for (ModelParameters q : wings) {
    q.wing_fold = GridFold(fitter, views, wing_fields, prior, q);
    bool is_new = true;
    for (const ModelParameters& s : starts)
      is_new = is_new && !(s.wing_rotation == q.wing_rotation && s.wing_fold == q.wing_fold);
    if (is_new) starts.push_back(q);
  }
  return starts;
}

}  // namespace

void FoldStageOptions::Check() const {
  if (!(max_tip_distance_over_r >= 0 && max_tip_distance_over_r <= 3))
    throw MakeError("fit options: fold.max_tip_distance_over_r in [0, 3], got ",
                    max_tip_distance_over_r);
  if (!(prior_deg > 0)) throw MakeError("fit options: fold.prior_deg must be positive");
  if (!(max_fold_deg > 0 && max_fold_deg <= 180))
    throw MakeError("fit options: fold.max_fold_deg in (0, 180], got ", max_fold_deg);
  if (!(grid_step_deg > 0 && grid_max_deg >= 0 && grid_max_deg <= max_fold_deg))
    throw MakeError("fit options: fold.grid_step_deg > 0 and 0 ≤ fold.grid_max_deg ≤ max_fold_deg");
  if (passes < 1) throw MakeError("fit options: fold.passes ≥ 1");
}

bool FoldObservable(const FrameFitter& fitter, const ModelParameters& p) {
  const double max_tips = fitter.options().fold.max_tip_distance_over_r;
  return fitter.morphology().hindwing_boundary && max_tips > 0 &&
         fitter.TipDistanceOverR(p) < max_tips;
}

void FitHindwingFold(const FrameFitter& fitter, const std::vector<Silhouette>& views,
                     const std::vector<std::unique_ptr<ImageField>>& wing_fields,
                     const ModelParameters* prior, FrameFitResult* result) {
  if (!fitter.morphology().hindwing_boundary) return;
  ModelParameters& p = result->parameters;
  const bool free_fold = FoldObservable(fitter, p);
  if (!free_fold && p.wing_fold[0] == 0 && p.wing_fold[1] == 0) return;
  // The cost the wing stage left, on this stage's terms: what the stage gains is measured
  // against it.
  std::array<double, 2> before;
  {
    ModelParameters left = p;
    FoldProblem fp;
    BuildFoldProblem(fitter, views, wing_fields, prior, free_fold, &left, &fp);
    before = WingCosts(&fp);
  }
  ModelParameters start = p;
  if (!free_fold) start.wing_fold = {0, 0};
  const std::vector<ModelParameters> starts =
      free_fold ? FoldStarts(fitter, views, wing_fields, prior, p) : std::vector<ModelParameters>{start};
  FoldSolution best;
  for (const ModelParameters& s : starts) {
    FoldSolution got = SolveFold(fitter, views, wing_fields, prior, free_fold, s);
    result->iterations += got.iterations;
    if (!std::isfinite(best.Cost()) || got.Cost() < best.Cost()) best = got;
  }
  if (!std::isfinite(best.Cost()) || !best.parameters.AllFinite()) return;
  p = best.parameters;
  result->converged = best.converged;
  for (int w = 0; w < 2; ++w) {
    const double gain = before[w] - best.wing_cost[w];
    if (!std::isfinite(gain)) continue;
    result->wing_cost[w] -= gain;
    result->cost -= gain;
  }
  result->fold_variance = {NAN, NAN};
  FoldProblem fp;
  BuildFoldProblem(fitter, views, wing_fields, prior, free_fold, &p, &fp);
  FoldCovariance(&fp, free_fold, &p, result);
}

}  // namespace wingbeat::fitting
