#pragma once
// Smooth representations of a sampled angle series, with analytic first and second
// derivatives, for the analysis and the CFD's resampled kinematics.
//
// FourierSeries:  f(t) = a₀ + Σ_{k=1..K} [a_k cos(kωt) + b_k sin(kωt)],  ω = 2π/T
//   fitted by least squares over the valid samples; K chosen by generalised cross-validation
//   GCV(K) = N·RSS / (N − (2K+1))² unless given.
// PenalizedSpline (P-spline, Eilers & Marx 1996): cubic B-splines on uniform knots with a
//   third-difference penalty, min Σ (y_i − s(t_i))² + λ Σ (Δ³c_j)²; λ by GCV with the exact
//   trace of the hat matrix (third differences: the penalty leaves quadratics free).
// Gaps (NaN samples or mask = false) are skipped, never treated as zeros.

#include <vector>

#include <Eigen/Core>

namespace wingbeat {

struct SmoothValue {
  double value = 0;
  double d1 = 0;  // per second
  double d2 = 0;  // per second²
};

class FourierSeries {
 public:
  FourierSeries() = default;
  // `harmonics` ≤ 0: choose 1..max_harmonics by GCV.
  static FourierSeries Fit(const std::vector<double>& t, const std::vector<double>& y,
                           double period_s, double t0_s, int harmonics = 0,
                           int max_harmonics = 12);

  SmoothValue Evaluate(double t) const;
  int harmonics() const { return static_cast<int>(a_.size()) - 1; }
  double period() const { return period_; }
  double t0() const { return t0_; }
  const std::vector<double>& a() const { return a_; }  // a₀, a₁, …
  const std::vector<double>& b() const { return b_; }  // b₀ = 0, b₁, …
  double gcv() const { return gcv_; }
  double residual_rms() const { return rms_; }

  // From stored coefficients (export/import round trips).
  FourierSeries(double period, double t0, std::vector<double> a, std::vector<double> b,
                double gcv = 0, double residual_rms = 0)
      : period_(period), t0_(t0), a_(std::move(a)), b_(std::move(b)), gcv_(gcv),
        rms_(residual_rms) {}

 private:
  double period_ = 1, t0_ = 0;
  std::vector<double> a_, b_;
  double gcv_ = 0, rms_ = 0;
};

class PenalizedSpline {
 public:
  PenalizedSpline() = default;
  // `segments` B-spline intervals over [min t, max t] (0: about one per 3 samples, ≤ 200);
  // `lambda` < 0: chosen by GCV over a log grid.
  static PenalizedSpline Fit(const std::vector<double>& t, const std::vector<double>& y,
                             int segments = 0, double lambda = -1);

  SmoothValue Evaluate(double t) const;  // outside the data range: clamped to the ends
  double lambda() const { return lambda_; }
  double effective_dof() const { return edf_; }
  double residual_rms() const { return rms_; }
  double t_min() const { return t_min_; }
  double t_max() const { return t_max_; }
  const Eigen::VectorXd& coefficients() const { return coef_; }  // segments + 3 B-spline weights

  // From stored coefficients (export/import round trips); throws on fewer than 5 coefficients
  // or an empty range.
  static PenalizedSpline FromCoefficients(double t_min, double t_max, Eigen::VectorXd coef,
                                          double lambda = 0, double effective_dof = 0,
                                          double residual_rms = 0);

 private:
  double t_min_ = 0, t_max_ = 1, h_ = 1;
  Eigen::VectorXd coef_;
  double lambda_ = 0, edf_ = 0, rms_ = 0;
};

}  // namespace wingbeat
