#pragma once
// The stroke plane of CONVENTIONS §4 (Cheng & Sun's regression, made exact). Per wing, the tip
// point is tip − base in that wing's insect frame, (X, Z). The foremost positions are the
// minima of X(t) that are the lowest within half a period either side (T from the dominant
// period of X); the rearmost is the maximum of X between two consecutive foremost positions.
// One (foremost, rearmost) pair per wingbeat and wing; an ordinary least-squares line
// Z = a + b·X through all of them gives β = atan(−b), positive when the anterior (−X) end is
// higher. Nothing depends on β, so there is no iteration.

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

// Ordinary least-squares line Z = a + b·X through (X, Z) points; β = atan(−b).
LineFit2d FitStrokePlaneLine(const std::vector<Eigen::Vector2d>& points_xz);

// One wing's span direction e_r per sample, in that wing's insect frame (NaN = gap).
struct WingSpanSeries {
  Side side = Side::kRight;
  std::vector<Eigen::Vector3d> e_r;
};

// A foremost (minimum of X) or rearmost (maximum of X) position of one wing's tip.
struct TipExtreme {
  int wing = 0;        // index into the wings given
  bool foremost = true;
  double t = 0;        // s, sub-frame
  Eigen::Vector2d xz;  // tip − base, (X, Z) in the insect frame, mm
};

struct StrokePlaneResult {
  double beta = 0;  // rad
  LineFit2d line;
  std::vector<Wingbeat> wingbeats;  // of the first wing, in the final plane
  std::vector<TipExtreme> extremes;            // the positions regressed, pair by pair
  std::vector<Eigen::Vector2d> tip_points_xz;  // their (X, Z), in the same order
};

// φ of a wing at stroke-plane angle β, for each sample (NaN where e_r is NaN).
std::vector<double> PositionalAngle(const WingSpanSeries& wing, double beta);

// The (foremost, rearmost) pairs of one wing's tip, X = R e_r·X̂, in time order; sub-frame
// times from a local polynomial through the samples. `max_pairs` ≤ 0: all complete pairs.
std::vector<TipExtreme> FindTipExtremes(const std::vector<double>& t, const WingSpanSeries& wing,
                                        double wing_length, int max_pairs,
                                        const WingbeatOptions& options = {});

// The §4 plane from the sampled series. `max_wingbeats` ≤ 0: every complete wingbeat;
// otherwise the first that many per wing.
StrokePlaneResult EstimateStrokePlane(const std::vector<double>& t,
                                      const std::vector<WingSpanSeries>& wings,
                                      double wing_length, int max_wingbeats = 6,
                                      const WingbeatOptions& options = {});

}  // namespace wingbeat
