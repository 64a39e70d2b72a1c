#pragma once
// Weak priors toward the motion prediction, so a frame where a wing is hidden (clap, overlap
// with the body) stays near where the motion says it is rather than drifting:
//
//   quaternion:  r = 2 · vec(q_pred⁻¹ ⊗ q) / σ_rad        (≈ rotation vector, small angles)
//   vector:      r = (x − x_pred) / σ

#include <array>

#include <Eigen/Geometry>

namespace wingbeat::fitting {

struct QuaternionPriorCost {
  QuaternionPriorCost(const std::array<double, 4>& predicted_xyzw, double sigma_rad)
      : predicted(predicted_xyzw[3], predicted_xyzw[0], predicted_xyzw[1], predicted_xyzw[2]),
        sigma(sigma_rad) {}

  template <typename T>
  bool operator()(const T* q, T* residual) const {
    const Eigen::Quaternion<T> qq(q[3], q[0], q[1], q[2]);
    Eigen::Quaternion<T> d = predicted.conjugate().cast<T>() * qq;
    if (d.w() < T(0)) d.coeffs() = -d.coeffs();  // the shorter way round
    residual[0] = T(2) * d.x() / T(sigma);
    residual[1] = T(2) * d.y() / T(sigma);
    residual[2] = T(2) * d.z() / T(sigma);
    return true;
  }

  Eigen::Quaterniond predicted;
  double sigma;
};

template <int N>
struct VectorPriorCost {
  VectorPriorCost(const double* predicted_values, double sigma) : sigma(sigma) {
    for (int k = 0; k < N; ++k) predicted[k] = predicted_values[k];
  }

  template <typename T>
  bool operator()(const T* x, T* residual) const {
    for (int k = 0; k < N; ++k) residual[k] = (x[k] - T(predicted[k])) / T(sigma);
    return true;
  }

  double predicted[N];
  double sigma;
};

}  // namespace wingbeat::fitting
