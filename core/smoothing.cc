#include "core/smoothing.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "core/error.h"
#include "core/geometry.h"

namespace wingbeat {
namespace {

void ValidSamples(const std::vector<double>& t, const std::vector<double>& y,
                  std::vector<double>* tv, std::vector<double>* yv) {
  if (t.size() != y.size())
    throw MakeError("smoothing: ", t.size(), " times but ", y.size(), " values");
  for (size_t i = 0; i < t.size(); ++i)
    if (std::isfinite(t[i]) && std::isfinite(y[i])) {
      tv->push_back(t[i]);
      yv->push_back(y[i]);
    }
}

Eigen::MatrixXd FourierDesign(const std::vector<double>& t, double omega, double t0, int k_max) {
  Eigen::MatrixXd a(t.size(), 2 * k_max + 1);
  for (size_t i = 0; i < t.size(); ++i) {
    a(i, 0) = 1;
    for (int k = 1; k <= k_max; ++k) {
      a(i, 2 * k - 1) = std::cos(k * omega * (t[i] - t0));
      a(i, 2 * k) = std::sin(k * omega * (t[i] - t0));
    }
  }
  return a;
}

// Uniform cubic B-spline: the four non-zero basis values (and derivatives in s) on a segment.
void CubicBasis(double s, double b[4], double d1[4], double d2[4]) {
  const double r = 1 - s;
  b[0] = r * r * r / 6;
  b[1] = (3 * s * s * s - 6 * s * s + 4) / 6;
  b[2] = (-3 * s * s * s + 3 * s * s + 3 * s + 1) / 6;
  b[3] = s * s * s / 6;
  d1[0] = -r * r / 2;
  d1[1] = (3 * s * s - 4 * s) / 2;
  d1[2] = (-3 * s * s + 2 * s + 1) / 2;
  d1[3] = s * s / 2;
  d2[0] = r;
  d2[1] = 3 * s - 2;
  d2[2] = -3 * s + 1;
  d2[3] = s;
}

}  // namespace

FourierSeries FourierSeries::Fit(const std::vector<double>& t_in, const std::vector<double>& y_in,
                                 double period_s, double t0_s, int harmonics, int max_harmonics) {
  if (!(period_s > 0)) throw MakeError("Fourier smoothing: period must be positive");
  std::vector<double> t, y;
  ValidSamples(t_in, y_in, &t, &y);
  const int n = static_cast<int>(t.size());
  const int k_cap = std::min(max_harmonics, (n - 2) / 2);
  if (k_cap < 1 || (harmonics > 0 && 2 * harmonics + 1 > n))
    throw MakeError("Fourier smoothing: ", n, " valid samples are too few for the harmonics asked");
  const double omega = 2 * kPi / period_s;
  const Eigen::Map<const Eigen::VectorXd> yv(y.data(), n);

  int best_k = harmonics;
  double best_gcv = 0;
  Eigen::VectorXd best_coef;
  const int k_lo = harmonics > 0 ? harmonics : 1;
  const int k_hi = harmonics > 0 ? harmonics : k_cap;
  best_gcv = std::numeric_limits<double>::infinity();
  for (int k = k_lo; k <= k_hi; ++k) {
    const Eigen::MatrixXd a = FourierDesign(t, omega, t0_s, k);
    const Eigen::VectorXd c = a.colPivHouseholderQr().solve(yv);
    const double rss = (a * c - yv).squaredNorm();
    const double dof = n - (2.0 * k + 1);
    const double gcv = dof > 0 ? n * rss / (dof * dof) : std::numeric_limits<double>::infinity();
    if (gcv < best_gcv || harmonics > 0) {
      best_gcv = gcv;
      best_k = k;
      best_coef = c;
    }
  }
  FourierSeries f;
  f.period_ = period_s;
  f.t0_ = t0_s;
  f.a_.assign(best_k + 1, 0);
  f.b_.assign(best_k + 1, 0);
  f.a_[0] = best_coef(0);
  for (int k = 1; k <= best_k; ++k) {
    f.a_[k] = best_coef(2 * k - 1);
    f.b_[k] = best_coef(2 * k);
  }
  f.gcv_ = best_gcv;
  const Eigen::MatrixXd a = FourierDesign(t, omega, t0_s, best_k);
  f.rms_ = std::sqrt((a * best_coef - yv).squaredNorm() / n);
  return f;
}

SmoothValue FourierSeries::Evaluate(double t) const {
  const double omega = 2 * kPi / period_;
  SmoothValue v;
  v.value = a_.empty() ? 0 : a_[0];
  for (size_t k = 1; k < a_.size(); ++k) {
    const double w = k * omega, c = std::cos(w * (t - t0_)), s = std::sin(w * (t - t0_));
    v.value += a_[k] * c + b_[k] * s;
    v.d1 += w * (-a_[k] * s + b_[k] * c);
    v.d2 += -w * w * (a_[k] * c + b_[k] * s);
  }
  return v;
}

PenalizedSpline PenalizedSpline::Fit(const std::vector<double>& t_in,
                                     const std::vector<double>& y_in, int segments,
                                     double lambda) {
  std::vector<double> t, y;
  ValidSamples(t_in, y_in, &t, &y);
  const int n = static_cast<int>(t.size());
  if (n < 6) throw MakeError("spline smoothing: needs at least 6 valid samples, got ", n);
  PenalizedSpline s;
  s.t_min_ = *std::min_element(t.begin(), t.end());
  s.t_max_ = *std::max_element(t.begin(), t.end());
  if (!(s.t_max_ > s.t_min_)) throw MakeError("spline smoothing: all samples at one time");
  const int m = segments > 0 ? segments : std::clamp(n / 3, 4, 200);
  s.h_ = (s.t_max_ - s.t_min_) / m;
  const int nb = m + 3;

  Eigen::MatrixXd btb = Eigen::MatrixXd::Zero(nb, nb);
  Eigen::VectorXd bty = Eigen::VectorXd::Zero(nb);
  std::vector<int> first(n);
  std::vector<std::array<double, 4>> rows(n);
  for (int i = 0; i < n; ++i) {
    const double u = (t[i] - s.t_min_) / s.h_;
    const int j = std::clamp(static_cast<int>(std::floor(u)), 0, m - 1);
    double b[4], d1[4], d2[4];
    CubicBasis(u - j, b, d1, d2);
    first[i] = j;
    for (int p = 0; p < 4; ++p) {
      rows[i][p] = b[p];
      bty(j + p) += b[p] * y[i];
      for (int q = 0; q < 4; ++q) btb(j + p, j + q) += b[p] * b[q];
    }
  }
  Eigen::MatrixXd d = Eigen::MatrixXd::Zero(nb - 3, nb);
  for (int r = 0; r < nb - 3; ++r) {
    d(r, r) = -1;
    d(r, r + 1) = 3;
    d(r, r + 2) = -3;
    d(r, r + 3) = 1;
  }
  const Eigen::MatrixXd penalty = d.transpose() * d;
  const double scale = btb.trace() / penalty.trace();

  auto solve = [&](double lam, Eigen::VectorXd* coef, double* edf, double* rss) {
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(btb + lam * penalty);
    *coef = ldlt.solve(bty);
    *edf = ldlt.solve(btb).trace();
    double r = 0;
    for (int i = 0; i < n; ++i) {
      double fit = 0;
      for (int p = 0; p < 4; ++p) fit += rows[i][p] * (*coef)(first[i] + p);
      r += (y[i] - fit) * (y[i] - fit);
    }
    *rss = r;
  };

  double best_gcv = std::numeric_limits<double>::infinity();
  std::vector<double> grid;
  if (lambda >= 0) {
    grid.push_back(lambda);
  } else {
    for (double e = -8; e <= 6; e += 0.25) grid.push_back(scale * std::pow(10.0, e));
  }
  for (double lam : grid) {
    Eigen::VectorXd coef;
    double edf, rss;
    solve(lam, &coef, &edf, &rss);
    const double dof = n - edf;
    const double gcv = dof > 0.5 ? n * rss / (dof * dof) : std::numeric_limits<double>::infinity();
    if (gcv < best_gcv || lambda >= 0) {
      best_gcv = gcv;
      s.coef_ = coef;
      s.lambda_ = lam;
      s.edf_ = edf;
      s.rms_ = std::sqrt(rss / n);
    }
  }
  return s;
}

PenalizedSpline PenalizedSpline::FromCoefficients(double t_min, double t_max,
                                                  Eigen::VectorXd coef, double lambda,
                                                  double effective_dof, double residual_rms) {
  if (coef.size() < 5 || !(t_max > t_min))
    throw MakeError("spline smoothing: stored spline needs ≥ 5 coefficients and t_max > t_min");
  PenalizedSpline s;
  s.t_min_ = t_min;
  s.t_max_ = t_max;
  s.h_ = (t_max - t_min) / static_cast<double>(coef.size() - 3);
  s.coef_ = std::move(coef);
  s.lambda_ = lambda;
  s.edf_ = effective_dof;
  s.rms_ = residual_rms;
  return s;
}

SmoothValue PenalizedSpline::Evaluate(double t) const {
  const int m = static_cast<int>(coef_.size()) - 3;
  const double u = (std::clamp(t, t_min_, t_max_) - t_min_) / h_;
  const int j = std::clamp(static_cast<int>(std::floor(u)), 0, m - 1);
  double b[4], d1[4], d2[4];
  CubicBasis(u - j, b, d1, d2);
  SmoothValue v;
  for (int p = 0; p < 4; ++p) {
    v.value += b[p] * coef_(j + p);
    v.d1 += d1[p] * coef_(j + p) / h_;
    v.d2 += d2[p] * coef_(j + p) / (h_ * h_);
  }
  return v;
}

}  // namespace wingbeat
