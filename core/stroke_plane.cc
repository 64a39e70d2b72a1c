#include "core/stroke_plane.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "core/error.h"

namespace wingbeat {

LineFit2d FitStrokePlaneLine(const std::vector<Eigen::Vector2d>& points_xz) {
  if (points_xz.size() < 2) throw MakeError("stroke plane: needs at least two tip points");
  LineFit2d fit;
  fit.num_points = static_cast<int>(points_xz.size());
  for (const auto& p : points_xz) fit.centroid += p;
  fit.centroid /= fit.num_points;
  double sxx = 0, sxz = 0;
  for (const auto& p : points_xz) {
    const Eigen::Vector2d d = p - fit.centroid;
    sxx += d.x() * d.x();
    sxz += d.x() * d.y();
  }
  if (!(sxx > 1e-12 * fit.num_points))
    throw MakeError("stroke plane: the foremost and rearmost tip points do not spread along X");
  const double b = sxz / sxx;  // Z = a + b X
  fit.direction = Eigen::Vector2d(-1, -b).normalized();
  fit.beta = std::atan(-b);
  double ss = 0;
  for (const auto& p : points_xz) {
    const Eigen::Vector2d d = p - fit.centroid;
    ss += std::pow(d.y() - b * d.x(), 2) / (1 + b * b);
  }
  fit.rms_distance = std::sqrt(ss / fit.num_points);
  return fit;
}

std::vector<double> PositionalAngle(const WingSpanSeries& wing, double beta) {
  const Mat3<double> s_from_insect = InsectFromStrokePlane(beta).transpose();
  std::vector<double> phi(wing.e_r.size());
  for (size_t i = 0; i < wing.e_r.size(); ++i) {
    Eigen::Vector3d e = wing.e_r[i];
    if (!e.allFinite()) {
      phi[i] = std::nan("");
      continue;
    }
    if (wing.side == Side::kLeft) e.y() = -e.y();
    const Eigen::Vector3d s = s_from_insect * e;
    phi[i] = std::atan2(-s.x(), s.y());
  }
  return phi;
}

namespace {

constexpr int kHalfWindow = 3;  // samples either side of a sampled extremum

// Polynomial in τ = (t − t_c) / h through the valid samples within kHalfWindow of `center`:
// the interpolating one (degree 6 through seven samples, 4 through five or six), else a
// least-squares parabola through three or four; empty if fewer than 3.
Eigen::VectorXd LocalPolynomial(const std::vector<double>& t, const std::vector<double>& y,
                                int center, double h) {
  std::vector<int> rows;
  const int n = static_cast<int>(t.size());
  for (int i = std::max(0, center - kHalfWindow); i <= std::min(n - 1, center + kHalfWindow); ++i)
    if (std::isfinite(y[i])) rows.push_back(i);
  if (rows.size() < 3) return {};
  if (rows.size() == 6) rows.pop_back();  // five of them, centred as well as the gap allows
  const int degree = rows.size() == 7 ? 6 : rows.size() >= 5 ? 4 : 2;
  Eigen::MatrixXd a(rows.size(), degree + 1);
  Eigen::VectorXd b(rows.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    const double tau = (t[rows[r]] - t[center]) / h;
    for (int k = 0; k <= degree; ++k) a(r, k) = std::pow(tau, k);
    b(r) = y[rows[r]];
  }
  return a.colPivHouseholderQr().solve(b);
}

double Polynomial(const Eigen::VectorXd& c, double tau, int derivative) {
  double v = 0;
  for (int k = derivative; k < c.size(); ++k) {
    double f = 1;
    for (int m = 0; m < derivative; ++m) f *= k - m;
    v += f * c(k) * std::pow(tau, k - derivative);
  }
  return v;
}

// Sub-frame extremum near sample `center` of the polynomial's kind; false if none within
// ±1.5 samples.
bool RefineExtremum(const std::vector<double>& t, const std::vector<double>& x,
                    const std::vector<double>& z, int center, bool minimum, TipExtreme* out) {
  const int n = static_cast<int>(t.size());
  const double h = center + 1 < n ? t[center + 1] - t[center] : t[center] - t[center - 1];
  const Eigen::VectorXd cx = LocalPolynomial(t, x, center, h);
  const Eigen::VectorXd cz = LocalPolynomial(t, z, center, h);
  if (cx.size() == 0 || cz.size() == 0) return false;
  double tau = 0;
  for (int it = 0; it < 30; ++it) {
    const double d2 = Polynomial(cx, tau, 2);
    if (minimum ? d2 <= 0 : d2 >= 0) return false;
    const double step = Polynomial(cx, tau, 1) / d2;
    tau = std::clamp(tau - step, -1.5, 1.5);
    if (std::abs(step) < 1e-12) break;
  }
  if (std::abs(tau) >= 1.5) return false;
  out->foremost = minimum;
  out->t = t[center] + tau * h;
  out->xz = Eigen::Vector2d(Polynomial(cx, tau, 0), Polynomial(cz, tau, 0));
  return true;
}

// Samples whose X is the lowest among the valid samples within half a period either side,
// away from the record's ends (a located minimum needs samples on both sides).
std::vector<int> ForemostSamples(const std::vector<double>& t, const std::vector<double>& x,
                                 double period) {
  std::vector<int> out;
  const int n = static_cast<int>(t.size());
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(x[i])) continue;
    if (t[i] - t.front() < 0.1 * period || t.back() - t[i] < 0.1 * period) continue;
    bool lowest = true;
    for (int j = i - 1; j >= 0 && t[i] - t[j] <= 0.5 * period && lowest; --j)
      lowest = !(std::isfinite(x[j]) && x[j] < x[i]);
    for (int j = i + 1; j < n && t[j] - t[i] <= 0.5 * period && lowest; ++j)
      lowest = !(std::isfinite(x[j]) && x[j] <= x[i]);
    if (lowest) out.push_back(i);
  }
  return out;
}

// The valid sample of largest X strictly between two samples, or −1 if too few are valid.
int RearmostSample(const std::vector<double>& x, int a, int b, double min_valid_fraction) {
  int best = -1, valid = 0;
  for (int i = a + 1; i < b; ++i) {
    if (!std::isfinite(x[i])) continue;
    ++valid;
    if (best < 0 || x[i] > x[best]) best = i;
  }
  return valid >= min_valid_fraction * (b - a - 1) ? best : -1;
}

}  // namespace

std::vector<TipExtreme> FindTipExtremes(const std::vector<double>& t, const WingSpanSeries& wing,
                                        double wing_length, int max_pairs,
                                        const WingbeatOptions& options) {
  options.Check();
  std::vector<double> x(t.size()), z(t.size());
  for (size_t i = 0; i < t.size(); ++i) {
    x[i] = wing_length * wing.e_r[i].x();  // NaN in a gap
    z[i] = wing_length * wing.e_r[i].z();
  }
  const double period =
      1.0 / DominantFrequency(t, x, options.min_frequency_hz, options.max_frequency_hz);
  std::vector<TipExtreme> fore;
  for (int i : ForemostSamples(t, x, period)) {
    TipExtreme e;
    if (RefineExtremum(t, x, z, i, /*minimum=*/true, &e)) fore.push_back(e);
  }
  std::vector<int> fore_index;
  for (const auto& e : fore)
    fore_index.push_back(static_cast<int>(std::lower_bound(t.begin(), t.end(), e.t) - t.begin()));
  std::vector<TipExtreme> pairs;
  for (size_t k = 0; k + 1 < fore.size(); ++k) {
    if (max_pairs > 0 && static_cast<int>(pairs.size()) >= 2 * max_pairs) break;
    const double dt = fore[k + 1].t - fore[k].t;
    if (dt < 0.6 * period || dt > 1.5 * period) continue;
    const int i = RearmostSample(x, fore_index[k] - 1, fore_index[k + 1],
                                 options.min_valid_fraction);
    TipExtreme rear;
    if (i < 0 || !RefineExtremum(t, x, z, i, /*minimum=*/false, &rear)) continue;
    pairs.push_back(fore[k]);
    pairs.push_back(rear);
  }
  return pairs;
}

StrokePlaneResult EstimateStrokePlane(const std::vector<double>& t,
                                      const std::vector<WingSpanSeries>& wings,
                                      double wing_length, int max_wingbeats,
                                      const WingbeatOptions& options) {
  if (wings.empty()) throw MakeError("stroke plane: no wing series given");
  StrokePlaneResult result;
  for (size_t w = 0; w < wings.size(); ++w) {
    if (wings[w].e_r.size() != t.size())
      throw MakeError("stroke plane: a wing series has ", wings[w].e_r.size(),
                      " samples, times have ", t.size());
    std::vector<TipExtreme> pairs =
        FindTipExtremes(t, wings[w], wing_length, max_wingbeats, options);
    if (pairs.empty())
      throw MakeError("stroke plane: no complete wingbeat (foremost to foremost position) "
                      "found for the ", SideName(wings[w].side), " wing");
    for (auto& e : pairs) {
      e.wing = static_cast<int>(w);
      result.extremes.push_back(e);
      result.tip_points_xz.push_back(e.xz);
    }
  }
  result.line = FitStrokePlaneLine(result.tip_points_xz);
  result.beta = result.line.beta;
  result.wingbeats = SegmentWingbeats(t, PositionalAngle(wings[0], result.beta), options);
  return result;
}

}  // namespace wingbeat
