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

}  // namespace

BundleAdjusterSummary AdjustBundle(const TargetSpec& target,
                                   std::vector<TargetObservation>& observations,
                                   const BundleAdjusterOptions& options, RigState* s) {
  BundleAdjusterSummary summary;
  const auto model = target.ModelPoints();
  const int num_cams = static_cast<int>(s->cameras.size());
  for (auto& o : observations)
    if (o.inlier.size() != o.points.size()) o.inlier.assign(o.points.size(), true);
  summary.initial_rms_px = Stats(target, observations, *s, false).Rms();
  s->world_from_target[s->reference_pose] = Rigid3d();

  std::vector<int> held;  // intrinsics indices held constant
  if (options.fix_distortion) {
    held = {kK1, kK2, kP1, kP2, kK3};
  } else {
    if (!options.estimate_tangential) held.push_back(kP1), held.push_back(kP2);
    if (!options.estimate_k2_k3) held.push_back(kK2), held.push_back(kK3);
  }

  for (int round = 0; round <= options.outlier_rounds; ++round) {
    ceres::Problem problem;
    std::vector<bool> cam_used(num_cams, false);
    for (auto& o : observations) {
      Camera& cam = s->cameras[o.camera];
      Rigid3d& wt = s->world_from_target[o.pose];
      for (size_t i = 0; i < o.points.size(); ++i) {
        if (!o.inlier[i]) continue;
        problem.AddResidualBlock(ReprojectionError::Create(model[i], o.points[i]),
                                 MakeLoss(options.loss, options.loss_scale_px),
                                 cam.intrinsics.data(), cam.cam_from_world.rotation.coeffs().data(),
                                 cam.cam_from_world.translation.data(), wt.rotation.coeffs().data(),
                                 wt.translation.data());
      }
      cam_used[o.camera] = true;
    }
    for (int c = 0; c < num_cams; ++c) {
      if (!cam_used[c]) continue;
      Camera& cam = s->cameras[c];
      problem.SetManifold(cam.cam_from_world.rotation.coeffs().data(),
                          new ceres::EigenQuaternionManifold);
      if (options.fix_intrinsics) {
        problem.SetParameterBlockConstant(cam.intrinsics.data());
      } else {
        if (!held.empty())
          problem.SetManifold(cam.intrinsics.data(), new ceres::SubsetManifold(kNumIntrinsics, held));
        if (options.focal_prior_sigma_px > 0 &&
            c < static_cast<int>(options.focal_prior_nominal_px.size()))
          problem.AddResidualBlock(
              FocalPrior::Create(options.focal_prior_nominal_px[c], options.focal_prior_sigma_px),
              nullptr, cam.intrinsics.data());
      }
    }
    for (size_t p = 0; p < s->world_from_target.size(); ++p) {
      double* q = s->world_from_target[p].rotation.coeffs().data();
      if (!problem.HasParameterBlock(q)) continue;
      problem.SetManifold(q, new ceres::EigenQuaternionManifold);
      if (static_cast<int>(p) == s->reference_pose) {
        problem.SetParameterBlockConstant(q);
        problem.SetParameterBlockConstant(s->world_from_target[p].translation.data());
      }
    }
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_SCHUR;
    so.max_num_iterations = options.max_iterations;
    so.num_threads = options.num_threads;
    so.function_tolerance = 1e-12;
    so.parameter_tolerance = 1e-12;
    so.gradient_tolerance = 1e-14;
    so.logging_type = ceres::SILENT;
    ceres::Solver::Summary ss;
    ceres::Solve(so, &problem, &ss);
    summary.iterations += static_cast<int>(ss.iterations.size());
    summary.converged = ss.termination_type == ceres::CONVERGENCE;
    summary.solver_report = ss.BriefReport();
    if (ss.termination_type == ceres::FAILURE)
      throw MakeError("bundle adjustment failed: ", ss.message);

    // Outlier rejection on the inliers' residuals.
    std::vector<double> comps;
    for (const auto& o : observations)
      for (size_t i = 0; i < o.points.size(); ++i) {
        if (!o.inlier[i]) continue;
        const Eigen::Vector2d r = s->cameras[o.camera].Project(s->world_from_target[o.pose] *
                                                                model[i]) - o.points[i];
        comps.push_back(std::abs(r.x()));
        comps.push_back(std::abs(r.y()));
      }
    bool final_round = round == options.outlier_rounds;
    if (!final_round && !comps.empty()) {
      std::nth_element(comps.begin(), comps.begin() + comps.size() / 2, comps.end());
      const double sigma = 1.4826 * comps[comps.size() / 2];
      const double thr =
          std::max(options.outlier_threshold_sigma * sigma, options.outlier_min_threshold_px);
      int dropped = 0;
      for (auto& o : observations)
        for (size_t i = 0; i < o.points.size(); ++i) {
          if (!o.inlier[i]) continue;
          const Eigen::Vector2d r = s->cameras[o.camera].Project(s->world_from_target[o.pose] *
                                                                  model[i]) - o.points[i];
          if (r.norm() > thr) o.inlier[i] = false, ++dropped;
        }
      summary.num_outliers += dropped;
      if (dropped == 0) final_round = true;
    }
    if (!final_round) continue;

    const ResidualStats fin = Stats(target, observations, *s, true);
    summary.final_rms_px = fin.Rms();
    summary.num_residual_points = static_cast<int>(fin.count);

    if (options.compute_covariance && !options.fix_intrinsics) {
      ceres::Covariance::Options co;
      co.algorithm_type = ceres::DENSE_SVD;
      co.null_space_rank = -1;
      co.min_reciprocal_condition_number = 1e-14;
      co.num_threads = options.num_threads;
      ceres::Covariance cov(co);
      std::vector<std::pair<const double*, const double*>> blocks;
      for (int c = 0; c < num_cams; ++c) {
        if (!cam_used[c]) continue;
        const Camera& cam = s->cameras[c];
        blocks.emplace_back(cam.intrinsics.data(), cam.intrinsics.data());
        blocks.emplace_back(cam.cam_from_world.rotation.coeffs().data(),
                            cam.cam_from_world.rotation.coeffs().data());
        blocks.emplace_back(cam.cam_from_world.translation.data(),
                            cam.cam_from_world.translation.data());
      }
      // Residuals are in px with variance σ̂² (not 1): scale by the per-coordinate variance.
      const long dof = 2 * fin.count - problem.NumParameters();
      const double var = dof > 0 ? fin.sum_sq / dof : fin.Rms() * fin.Rms();
      if (cov.Compute(blocks, &problem)) {
        summary.covariance_ok = true;
        summary.sigma.assign(num_cams, {});
        for (int c = 0; c < num_cams; ++c) {
          if (!cam_used[c]) continue;
          const Camera& cam = s->cameras[c];
          double ki[kNumIntrinsics * kNumIntrinsics], qr[9], tt[9];
          cov.GetCovarianceBlock(cam.intrinsics.data(), cam.intrinsics.data(), ki);
          cov.GetCovarianceBlockInTangentSpace(cam.cam_from_world.rotation.coeffs().data(),
                                               cam.cam_from_world.rotation.coeffs().data(), qr);
          cov.GetCovarianceBlock(cam.cam_from_world.translation.data(),
                                 cam.cam_from_world.translation.data(), tt);
          auto& sg = summary.sigma[c];
          for (int k = 0; k < kNumIntrinsics; ++k)
            sg.intrinsics[k] = std::sqrt(std::max(0.0, ki[k * kNumIntrinsics + k] * var));
          for (int k = 0; k < 3; ++k) {
            // Ceres' quaternion tangent δ rotates by 2|δ|.
            sg.rotation_deg[k] = RadToDeg(2.0 * std::sqrt(std::max(0.0, qr[4 * k] * var)));
            sg.translation_mm[k] = std::sqrt(std::max(0.0, tt[4 * k] * var));
          }
        }
        summary.covariance_note = "ok (DENSE_SVD, scaled by residual variance)";
      } else {
        summary.covariance_note =
            "unavailable: the Jacobian is rank deficient (some parameters are not determined "
            "by these views)";
      }
    } else {
      summary.covariance_note = options.fix_intrinsics ? "not computed (intrinsics fixed)"
                                                       : "not computed";
    }
    break;
  }
  return summary;
}

}  // namespace wingbeat
