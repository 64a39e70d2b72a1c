#pragma once
// The prior on a wing's hindwing fold γ (§6b) toward the flat wing, γ = 0:
//
//   r = h(γ / σ),   h(e) = e  (|e| ≤ 1),   h(e) = sign(e) √(2|e| − 1)  (|e| > 1)
//
// (h of wing_view_cost.h with δ = 1): ½ r² is Gaussian within ±σ and grows only linearly
// beyond, so small folds the images barely show are drawn to 0, while a fold the images show
// clearly is pulled back by a bounded gradient (1/σ per rad) instead of one growing with γ.

#include "fitting/cost_functions/wing_view_cost.h"

namespace wingbeat::fitting {

struct FoldPriorCost {
  explicit FoldPriorCost(double sigma_rad) : sigma(sigma_rad) {}

  template <typename T>
  bool operator()(const T* gamma, T* residual) const {
    residual[0] = HuberResidual(gamma[0] / T(sigma), 1.0);
    return true;
  }

  double sigma;
};

}  // namespace wingbeat::fitting
