#include "core/stroke_plane.h"

#include <cmath>

#include <Eigen/Eigenvalues>

#include "core/error.h"

namespace wingbeat {

LineFit2d FitStrokePlaneLine(const std::vector<Eigen::Vector2d>& points_xz) {
  if (points_xz.size() < 2) throw MakeError("stroke plane: needs at least two tip points");
  LineFit2d fit;
  fit.num_points = static_cast<int>(points_xz.size());
  for (const auto& p : points_xz) fit.centroid += p;
  fit.centroid /= fit.num_points;
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : points_xz) cov += (p - fit.centroid) * (p - fit.centroid).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  Eigen::Vector2d d = eig.eigenvectors().col(1);  // largest eigenvalue: the line direction
  if (d.x() > 0) d = -d;                          // point forward (−X)
  fit.direction = d;
  fit.beta = std::atan2(d.y(), -d.x());
  fit.rms_distance = std::sqrt(std::max(0.0, eig.eigenvalues()(0)) / fit.num_points);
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

// e_r at a sub-frame time, interpolated between the bracketing samples and renormalised.
Eigen::Vector3d SpanAt(const std::vector<double>& t, const WingSpanSeries& wing, double time) {
  size_t i = 0;
  while (i + 1 < t.size() && t[i + 1] < time) ++i;
  if (i + 1 >= t.size()) return wing.e_r.back();
  const double u = (time - t[i]) / (t[i + 1] - t[i]);
  const Eigen::Vector3d a = wing.e_r[i], b = wing.e_r[i + 1];
  if (!a.allFinite()) return b;
  if (!b.allFinite()) return a;
  return ((1 - u) * a + u * b).normalized();
}

}  // namespace

StrokePlaneResult EstimateStrokePlane(const std::vector<double>& t,
                                      const std::vector<WingSpanSeries>& wings,
                                      double wing_length, int max_wingbeats,
                                      const WingbeatOptions& options) {
  if (wings.empty()) throw MakeError("stroke plane: no wing series given");
  for (const auto& w : wings)
    if (w.e_r.size() != t.size())
      throw MakeError("stroke plane: a wing series has ", w.e_r.size(), " samples, times have ",
                      t.size());
  StrokePlaneResult result;
  double beta = 0;
  for (int it = 1; it <= 20; ++it) {
    result.tip_points_xz.clear();
    for (size_t w = 0; w < wings.size(); ++w) {
      std::vector<Wingbeat> beats = SegmentWingbeats(t, PositionalAngle(wings[w], beta), options);
      if (max_wingbeats > 0 && static_cast<int>(beats.size()) > max_wingbeats)
        beats.resize(max_wingbeats);
      if (beats.empty())
        throw MakeError("stroke plane: no complete wingbeat found for the ",
                        SideName(wings[w].side), " wing");
      for (const auto& b : beats)
        for (double time : {b.t_start, b.t_phi_min}) {
          const Eigen::Vector3d e = SpanAt(t, wings[w], time);
          result.tip_points_xz.emplace_back(wing_length * e.x(), wing_length * e.z());
        }
      if (w == 0) result.wingbeats = beats;
    }
    result.line = FitStrokePlaneLine(result.tip_points_xz);
    const double change = std::abs(result.line.beta - beta);
    beta = result.line.beta;
    result.iterations = it;
    if (change < 1e-6) break;
  }
  result.beta = beta;
  return result;
}

}  // namespace wingbeat
