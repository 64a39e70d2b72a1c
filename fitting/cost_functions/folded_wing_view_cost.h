#pragma once
// One wing in one view on the folded surface of §6b, with the fold angle γ a parameter: the
// residuals of WingViewCost (wing_view_cost.h) at
//
//   p(ξ, η) = base_W + ξ' e_r + η' e_c + (ζ' + d(ξ)) e_w
//   (ξ', η', ζ') = a + ((w − a)·l) l + s (cos γ n + sin γ ẑ)   for s = (w − a)·n > 0 (the hindwing)
//                = (ξ, η, 0)                                  otherwise (the forewing)
//
// so a hindwing the images show away from the forewing's plane pulls γ there. The samples, the
// loss and the visibility are the caller's, as for WingViewCost; `cost.fold` must hold the
// morphology's boundary (its own γ is not used).

#include <utility>

#include "fitting/cost_functions/wing_view_cost.h"

namespace wingbeat::fitting {

struct FoldedWingViewCost {
  explicit FoldedWingViewCost(WingViewCost cost) : cost(std::move(cost)) {}

  int NumResiduals() const { return cost.NumResiduals(); }

  template <typename T>
  bool operator()(const T* wing_q, const T* bend, const T* gamma, T* residual) const {
    return cost.Evaluate(wing_q, bend, T(0), gamma[0], residual);
  }

  WingViewCost cost;
};

}  // namespace wingbeat::fitting
