#include "core/wingbeats.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "core/error.h"
#include "core/geometry.h"

namespace wingbeat {
namespace {

// Least-squares quadratic through the valid samples within ±half_width of t_c; returns the
// vertex (time, value) if the fit is a proper extremum of the wanted kind inside the window.
bool RefineExtremum(const std::vector<double>& t, const std::vector<double>& y, int center,
                    double half_width, bool maximum, double* t_ext, double* y_ext) {
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d aty = Eigen::Vector3d::Zero();
  int count = 0;
  const double tc = t[center];
  for (int i = center; i >= 0 && tc - t[i] <= half_width; --i) {
    if (!std::isfinite(y[i])) continue;
    const Eigen::Vector3d r(1, t[i] - tc, (t[i] - tc) * (t[i] - tc));
    ata += r * r.transpose();
    aty += r * y[i];
    ++count;
  }
  for (int i = center + 1; i < static_cast<int>(t.size()) && t[i] - tc <= half_width; ++i) {
    if (!std::isfinite(y[i])) continue;
    const Eigen::Vector3d r(1, t[i] - tc, (t[i] - tc) * (t[i] - tc));
    ata += r * r.transpose();
    aty += r * y[i];
    ++count;
  }
  if (count < 4) return false;
  const Eigen::Vector3d c = ata.ldlt().solve(aty);
  if (maximum ? c(2) >= 0 : c(2) <= 0) return false;
  const double dt = -c(1) / (2 * c(2));
  if (std::abs(dt) > half_width) return false;
  *t_ext = tc + dt;
  *y_ext = c(0) + c(1) * dt + c(2) * dt * dt;
  return true;
}

}  // namespace

void WingbeatOptions::Check() const {
  if (!(min_frequency_hz > 0) || !(max_frequency_hz > min_frequency_hz))
    throw MakeError("wingbeat options: need 0 < min_frequency_hz < max_frequency_hz");
  if (!(min_valid_fraction >= 0 && min_valid_fraction <= 1))
    throw MakeError("wingbeat options: min_valid_fraction must lie in [0, 1]");
}

double DominantFrequency(const std::vector<double>& t, const std::vector<double>& y,
                         double f_min, double f_max) {
  std::vector<double> tv, yv;
  for (size_t i = 0; i < t.size(); ++i)
    if (std::isfinite(y[i])) {
      tv.push_back(t[i]);
      yv.push_back(y[i]);
    }
  if (tv.size() < 8) throw MakeError("wingbeats: fewer than 8 valid samples of phi");
  const double span = tv.back() - tv.front();
  double mean = 0;
  for (double v : yv) mean += v;
  mean /= yv.size();
  // Resolution: a fraction of 1/span; the scan then refines around the best frequency.
  auto power = [&](double f) {
    Eigen::Matrix2d ata = Eigen::Matrix2d::Zero();
    Eigen::Vector2d aty = Eigen::Vector2d::Zero();
    for (size_t i = 0; i < tv.size(); ++i) {
      const Eigen::Vector2d r(std::cos(2 * kPi * f * tv[i]), std::sin(2 * kPi * f * tv[i]));
      ata += r * r.transpose();
      aty += r * (yv[i] - mean);
    }
    return aty.dot(ata.ldlt().solve(aty));
  };
  const double f_hi = std::min(f_max, 0.5 * (tv.size() - 1) / span);  // below Nyquist
  const double f_lo = std::max(f_min, 1.5 / span);                     // ≥ 1.5 cycles in view
  if (!(f_hi > f_lo)) throw MakeError("wingbeats: the record is too short to find a frequency");
  const double df = 0.1 / span;
  double best_f = f_lo, best_p = -1;
  for (double f = f_lo; f <= f_hi; f += df) {
    const double p = power(f);
    if (p > best_p) {
      best_p = p;
      best_f = f;
    }
  }
  // Golden-section refinement inside ±df.
  double a = best_f - df, b = best_f + df;
  for (int it = 0; it < 40; ++it) {
    const double c = b - 0.618034 * (b - a), d = a + 0.618034 * (b - a);
    if (power(c) > power(d)) b = d; else a = c;
  }
  return 0.5 * (a + b);
}

std::vector<Wingbeat> SegmentWingbeats(const std::vector<double>& t, const std::vector<double>& phi,
                                       const WingbeatOptions& options) {
  options.Check();
  if (t.size() != phi.size()) throw MakeError("wingbeats: times and phi differ in length");
  const double f = DominantFrequency(t, phi, options.min_frequency_hz, options.max_frequency_hz);
  const double period = 1.0 / f;
  const int n = static_cast<int>(t.size());
  // The local parabola needs at least five samples, also at low frame rates (≈ 14 per wingbeat).
  const double dt = n > 1 ? (t.back() - t.front()) / (n - 1) : 0;
  const double refine_half_width = std::max(0.08 * period, 2.5 * dt);

  // Candidate maxima: the largest valid sample within ±0.35 T; refined by a local parabola.
  struct Extremum { double t, value; int index; };
  auto find = [&](bool maximum) {
    std::vector<Extremum> out;
    for (int i = 0; i < n; ++i) {
      if (!std::isfinite(phi[i])) continue;
      bool is_ext = true;
      for (int j = i - 1; j >= 0 && t[i] - t[j] <= 0.35 * period && is_ext; --j)
        if (std::isfinite(phi[j]) && (maximum ? phi[j] > phi[i] : phi[j] < phi[i])) is_ext = false;
      for (int j = i + 1; j < n && t[j] - t[i] <= 0.35 * period && is_ext; ++j)
        if (std::isfinite(phi[j]) && (maximum ? phi[j] >= phi[i] : phi[j] <= phi[i]))
          is_ext = false;
      if (!is_ext) continue;
      // Not at the record's edge: a true extremum has samples on both sides.
      if (t[i] - t.front() < 0.1 * period || t.back() - t[i] < 0.1 * period) continue;
      Extremum e{t[i], phi[i], i};
      if (RefineExtremum(t, phi, i, refine_half_width, maximum, &e.t, &e.value)) out.push_back(e);
    }
    return out;
  };
  const std::vector<Extremum> maxima = find(true), minima = find(false);

  std::vector<Wingbeat> beats;
  for (size_t k = 0; k + 1 < maxima.size(); ++k) {
    const Extremum& a = maxima[k];
    const Extremum& b = maxima[k + 1];
    const double dt = b.t - a.t;
    if (dt < 0.6 * period || dt > 1.5 * period) continue;
    int valid = 0, total = 0;
    for (int i = a.index; i <= b.index; ++i) {
      ++total;
      if (std::isfinite(phi[i])) ++valid;
    }
    if (valid < options.min_valid_fraction * total) continue;
    Wingbeat w;
    w.t_start = a.t;
    w.t_end = b.t;
    w.first_sample = a.index;
    w.last_sample = b.index;
    w.phi_max = a.value;
    w.phi_min = std::numeric_limits<double>::infinity();
    for (const auto& m : minima)
      if (m.t > a.t && m.t < b.t && m.value < w.phi_min) {
        w.phi_min = m.value;
        w.t_phi_min = m.t;
      }
    if (!std::isfinite(w.phi_min)) continue;
    beats.push_back(w);
  }
  return beats;
}

MeanStd ComputeMeanStd(const std::vector<double>& values) {
  MeanStd m;
  for (double v : values)
    if (std::isfinite(v)) {
      m.mean += v;
      ++m.count;
    }
  if (m.count == 0) return {std::nan(""), std::nan(""), 0};
  m.mean /= m.count;
  double ss = 0;
  for (double v : values)
    if (std::isfinite(v)) ss += (v - m.mean) * (v - m.mean);
  m.std = m.count > 1 ? std::sqrt(ss / (m.count - 1)) : 0;
  return m;
}

}  // namespace wingbeat
