#pragma once
// Gaussian prior on the focal lengths around the nominal value (weak perspective makes f and
// the working distance trade off; the lens data sheet pins f down).

#include <ceres/autodiff_cost_function.h>

#include "calib/camera.h"

namespace wingbeat {

//   r = ( (fx − f_nominal) / σ_f ,  (fy − f_nominal) / σ_f )       [dimensionless]
struct FocalPrior {
  FocalPrior(double nominal_px, double sigma_px) : nominal_(nominal_px), sigma_(sigma_px) {}

  template <typename T>
  bool operator()(const T* intrinsics, T* residual) const {
    residual[0] = (intrinsics[kFx] - T(nominal_)) / T(sigma_);
    residual[1] = (intrinsics[kFy] - T(nominal_)) / T(sigma_);
    return true;
  }

  static ceres::CostFunction* Create(double nominal_px, double sigma_px) {
    return new ceres::AutoDiffCostFunction<FocalPrior, 2, kNumIntrinsics>(
        new FocalPrior(nominal_px, sigma_px));
  }

 private:
  double nominal_, sigma_;
};

}  // namespace wingbeat
