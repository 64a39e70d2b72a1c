#include "calib/bundle_adjuster.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include <ceres/ceres.h>

#include "calib/cost_functions/focal_prior.h"
#include "calib/cost_functions/reprojection_error.h"
#include "core/error.h"

namespace wingbeat {
namespace {

ceres::LossFunction* MakeLoss(RobustLoss loss, double scale) {
  switch (loss) {
    case RobustLoss::kTrivial: return nullptr;
    case RobustLoss::kHuber: return new ceres::HuberLoss(scale);
    case RobustLoss::kCauchy: return new ceres::CauchyLoss(scale);
  }
  return nullptr;
}

struct ResidualStats {
  double sum_sq = 0;
  long count = 0;  // points
  double Rms() const { return count ? std::sqrt(sum_sq / (2.0 * count)) : 0.0; }
};

ResidualStats Stats(const TargetSpec& target, const std::vector<TargetObservation>& obs,
                    const RigState& s, bool inliers_only) {
  const auto model = target.ModelPoints();
  ResidualStats st;
  for (const auto& o : obs) {
    const Camera& cam = s.cameras[o.camera];
    const Rigid3d& wt = s.world_from_target[o.pose];
    for (size_t i = 0; i < o.points.size(); ++i) {
      if (inliers_only && !o.inlier.empty() && !o.inlier[i]) continue;
      st.sum_sq += (cam.Project(wt * model[i]) - o.points[i]).squaredNorm();
      ++st.count;
    }
  }
  return st;
}

// Intrinsics indices held constant: all of the distortion, or the terms not estimated.
std::vector<int> HeldIntrinsics(const BundleAdjusterOptions& options) {
  if (options.fix_distortion) return {kK1, kK2, kP1, kP2, kK3};
  std::vector<int> held;
  if (!options.estimate_tangential) held.push_back(kP1), held.push_back(kP2);
  if (!options.estimate_k2_k3) held.push_back(kK2), held.push_back(kK3);
  return held;
}

// One reprojection residual per inlier corner (robust loss); quaternion manifolds; the
// intrinsics held or partly held, with the focal prior; the reference pose fixed. Returns which
// cameras have residuals.
std::vector<bool> BuildProblem(const std::vector<Eigen::Vector3d>& model,
                               const std::vector<TargetObservation>& observations,
                               const BundleAdjusterOptions& options, RigState* s,
                               ceres::Problem* problem) {
  const int num_cams = static_cast<int>(s->cameras.size());
  std::vector<bool> cam_used(num_cams, false);
  for (const auto& o : observations) {
    Camera& cam = s->cameras[o.camera];
    Rigid3d& wt = s->world_from_target[o.pose];
    for (size_t i = 0; i < o.points.size(); ++i) {
      if (!o.inlier[i]) continue;
      problem->AddResidualBlock(ReprojectionError::Create(model[i], o.points[i]),
                                MakeLoss(options.loss, options.loss_scale_px),
                                cam.intrinsics.data(), cam.cam_from_world.rotation.coeffs().data(),
                                cam.cam_from_world.translation.data(), wt.rotation.coeffs().data(),
                                wt.translation.data());
    }
    cam_used[o.camera] = true;
  }
  const std::vector<int> held = HeldIntrinsics(options);
  for (int c = 0; c < num_cams; ++c) {
    if (!cam_used[c]) continue;
    Camera& cam = s->cameras[c];
    problem->SetManifold(cam.cam_from_world.rotation.coeffs().data(),
                         new ceres::EigenQuaternionManifold);
    if (options.fix_intrinsics) {
      problem->SetParameterBlockConstant(cam.intrinsics.data());
      continue;
    }
    if (!held.empty())
      problem->SetManifold(cam.intrinsics.data(), new ceres::SubsetManifold(kNumIntrinsics, held));
    if (options.focal_prior_sigma_px > 0 &&
        c < static_cast<int>(options.focal_prior_nominal_px.size()))
      problem->AddResidualBlock(
          FocalPrior::Create(options.focal_prior_nominal_px[c], options.focal_prior_sigma_px),
          nullptr, cam.intrinsics.data());
  }
  for (size_t p = 0; p < s->world_from_target.size(); ++p) {
    double* q = s->world_from_target[p].rotation.coeffs().data();
    if (!problem->HasParameterBlock(q)) continue;
    problem->SetManifold(q, new ceres::EigenQuaternionManifold);
    if (static_cast<int>(p) == s->reference_pose) {
      problem->SetParameterBlockConstant(q);
      problem->SetParameterBlockConstant(s->world_from_target[p].translation.data());
    }
  }
  return cam_used;
}

void Solve(const BundleAdjusterOptions& options, ceres::Problem* problem,
           BundleAdjusterSummary* summary) {
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = options.max_iterations;
  so.num_threads = options.num_threads;
  so.function_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.gradient_tolerance = 1e-14;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary ss;
  ceres::Solve(so, problem, &ss);
  summary->iterations += static_cast<int>(ss.iterations.size());
  summary->converged = ss.termination_type == ceres::CONVERGENCE;
  summary->solver_report = ss.BriefReport();
  if (ss.termination_type == ceres::FAILURE)
    throw MakeError("bundle adjustment failed: ", ss.message);
}

// Outlier rejection on the inliers' residuals: a corner whose residual exceeds
// max(k σ, minimum) with σ = 1.4826 · median |r| of the coordinates becomes an outlier.
// Returns how many were dropped.
int RejectOutliers(const std::vector<Eigen::Vector3d>& model, const BundleAdjusterOptions& options,
                   const RigState& s, std::vector<TargetObservation>* observations) {
  std::vector<double> comps;
  for (const auto& o : *observations)
    for (size_t i = 0; i < o.points.size(); ++i) {
      if (!o.inlier[i]) continue;
      const Eigen::Vector2d r =
          s.cameras[o.camera].Project(s.world_from_target[o.pose] * model[i]) - o.points[i];
      comps.push_back(std::abs(r.x()));
      comps.push_back(std::abs(r.y()));
    }
  if (comps.empty()) return -1;
  std::nth_element(comps.begin(), comps.begin() + comps.size() / 2, comps.end());
  const double sigma = 1.4826 * comps[comps.size() / 2];
  const double thr = std::max(options.outlier_threshold_sigma * sigma, options.outlier_min_threshold_px);
  int dropped = 0;
  for (auto& o : *observations)
    for (size_t i = 0; i < o.points.size(); ++i) {
      if (!o.inlier[i]) continue;
      const Eigen::Vector2d r =
          s.cameras[o.camera].Project(s.world_from_target[o.pose] * model[i]) - o.points[i];
      if (r.norm() > thr) o.inlier[i] = false, ++dropped;
    }
  return dropped;
}

// σ of every used camera's intrinsics, rotation and translation from the covariance of the
// solution (DENSE_SVD), scaled by the residuals' variance per coordinate (they are in px, not
// unit variance).
void ComputeSigmas(const ResidualStats& fin, const std::vector<bool>& cam_used,
                   const BundleAdjusterOptions& options, const RigState& s,
                   ceres::Problem* problem, BundleAdjusterSummary* summary) {
  const int num_cams = static_cast<int>(s.cameras.size());
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = -1;
  co.min_reciprocal_condition_number = 1e-14;
  co.num_threads = options.num_threads;
  ceres::Covariance cov(co);
  std::vector<std::pair<const double*, const double*>> blocks;
  for (int c = 0; c < num_cams; ++c) {
    if (!cam_used[c]) continue;
    const Camera& cam = s.cameras[c];
    blocks.emplace_back(cam.intrinsics.data(), cam.intrinsics.data());
    blocks.emplace_back(cam.cam_from_world.rotation.coeffs().data(),
                        cam.cam_from_world.rotation.coeffs().data());
    blocks.emplace_back(cam.cam_from_world.translation.data(), cam.cam_from_world.translation.data());
  }
  const long dof = 2 * fin.count - problem->NumParameters();
  const double var = dof > 0 ? fin.sum_sq / dof : fin.Rms() * fin.Rms();
  if (!cov.Compute(blocks, problem)) {
    summary->covariance_note =
        "unavailable: the Jacobian is rank deficient (some parameters are not determined "
        "by these views)";
    return;
  }
  summary->covariance_ok = true;
  summary->sigma.assign(num_cams, {});
  for (int c = 0; c < num_cams; ++c) {
    if (!cam_used[c]) continue;
    const Camera& cam = s.cameras[c];
    double ki[kNumIntrinsics * kNumIntrinsics], qr[9], tt[9];
    cov.GetCovarianceBlock(cam.intrinsics.data(), cam.intrinsics.data(), ki);
    cov.GetCovarianceBlockInTangentSpace(cam.cam_from_world.rotation.coeffs().data(),
                                         cam.cam_from_world.rotation.coeffs().data(), qr);
    cov.GetCovarianceBlock(cam.cam_from_world.translation.data(),
                           cam.cam_from_world.translation.data(), tt);
    auto& sg = summary->sigma[c];
    for (int k = 0; k < kNumIntrinsics; ++k)
      sg.intrinsics[k] = std::sqrt(std::max(0.0, ki[k * kNumIntrinsics + k] * var));
    for (int k = 0; k < 3; ++k) {
      // Ceres' quaternion tangent δ rotates by 2|δ|.
      sg.rotation_deg[k] = RadToDeg(2.0 * std::sqrt(std::max(0.0, qr[4 * k] * var)));
      sg.translation_mm[k] = std::sqrt(std::max(0.0, tt[4 * k] * var));
    }
  }
  summary->covariance_note = "ok (DENSE_SVD, scaled by residual variance)";
}

}  // namespace

// Rounds of adjustment and outlier rejection until no corner is dropped (or the rounds run
// out); then the final statistics and the σ of the cameras.
BundleAdjusterSummary AdjustBundle(const TargetSpec& target,
                                   std::vector<TargetObservation>& observations,
                                   const BundleAdjusterOptions& options, RigState* s) {
  BundleAdjusterSummary summary;
  const auto model = target.ModelPoints();
  for (auto& o : observations)
    if (o.inlier.size() != o.points.size()) o.inlier.assign(o.points.size(), true);
  summary.initial_rms_px = Stats(target, observations, *s, false).Rms();
  s->world_from_target[s->reference_pose] = Rigid3d();
  for (int round = 0; round <= options.outlier_rounds; ++round) {
    ceres::Problem problem;
    const std::vector<bool> cam_used = BuildProblem(model, observations, options, s, &problem);
    Solve(options, &problem, &summary);
    bool final_round = round == options.outlier_rounds;
    if (!final_round) {
      const int dropped = RejectOutliers(model, options, *s, &observations);
      if (dropped > 0) summary.num_outliers += dropped;
      if (dropped == 0) final_round = true;
    }
    if (!final_round) continue;
    const ResidualStats fin = Stats(target, observations, *s, true);
    summary.final_rms_px = fin.Rms();
    summary.num_residual_points = static_cast<int>(fin.count);
    if (options.compute_covariance && !options.fix_intrinsics)
      ComputeSigmas(fin, cam_used, options, *s, &problem, &summary);
    else
      summary.covariance_note = options.fix_intrinsics ? "not computed (intrinsics fixed)"
                                                       : "not computed";
    break;
  }
  return summary;
}

}  // namespace wingbeat
