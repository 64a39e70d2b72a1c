#pragma once
// The stroke plane by the seed's regression (CONVENTIONS §4): in each wingbeat take the wing-tip
// points at the foremost and rearmost positions, project them onto the insect's X–Z plane and
// fit one line through all of them (orthogonal regression, so a steep line is as well posed as
// a flat one). β is the line's angle from horizontal, positive when its anterior (−X) end is
// higher. Because "foremost" means maximum φ, which itself depends on β, the fit iterates:
// β₀ = 0 → φ → extremes → line → β₁ → … until β changes by < 1e-6 rad.

#include <vector>

#include <Eigen/Core>

#include "core/conventions.h"
#include "core/wingbeats.h"

namespace wingbeat {

struct LineFit2d {
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  Eigen::Vector2d direction = Eigen::Vector2d::UnitX();  // unit, pointing forward (−X)
  double beta = 0;                                        // rad
  double rms_distance = 0;                                // of the points from the line
  int num_points = 0;
};

// Orthogonal regression of (X, Z) points.
LineFit2d FitStrokePlaneLine(const std::vector<Eigen::Vector2d>& points_xz);

// One wing's span direction e_r per sample, in that wing's insect frame (NaN = gap).
struct WingSpanSeries {
  Side side = Side::kRight;
  std::vector<Eigen::Vector3d> e_r;
};

struct StrokePlaneResult {
  double beta = 0;  // rad
  LineFit2d line;
  std::vector<Wingbeat> wingbeats;  // of the first wing, at the final β
  std::vector<Eigen::Vector2d> tip_points_xz;  // the points regressed (tip at distance R)
  int iterations = 0;
};

// φ of a wing at stroke-plane angle β, for each sample (NaN where e_r is NaN).
std::vector<double> PositionalAngle(const WingSpanSeries& wing, double beta);

// `max_wingbeats` ≤ 0: all complete wingbeats; otherwise the first that many.
StrokePlaneResult EstimateStrokePlane(const std::vector<double>& t,
                                      const std::vector<WingSpanSeries>& wings,
                                      double wing_length, int max_wingbeats = 6,
                                      const WingbeatOptions& options = {});

}  // namespace wingbeat
