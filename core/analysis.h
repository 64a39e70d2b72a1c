#pragma once
// Turns per-frame kinematics into what a paper reports (CONVENTIONS §4–§7): the regressed
// stroke plane β, wing angles relative to it, wingbeats with n and Φ, mean ± s.d. over the
// wingbeats, smooth series with analytic derivatives, body angles and velocity, J and Re.
//
// Smooth series: a Fourier series in the wingbeat phase u(t) (u = k at the start of wingbeat k,
// linear in between), so a frequency that drifts between wingbeats does not smear harmonics;
// d/dt = (du/dt)·d/du. Or a P-spline in t. Flagged frames are gaps.

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "core/flight_numbers.h"
#include "core/kinematic_series.h"
#include "core/morphology.h"
#include "core/smoothing.h"
#include "core/stroke_plane.h"
#include "core/wingbeats.h"

namespace wingbeat {

enum class SmoothingMethod { kFourier, kSpline };

struct AnalysisOptions {
  int wingbeats = 6;        // analysed wingbeats (≤ 0: all complete ones)
  int harmonics = 0;        // Fourier harmonics (≤ 0: by GCV)
  SmoothingMethod smoothing = SmoothingMethod::kFourier;
  int curve_points = 101;   // samples of the mean ± s.d. curves over t/T
  double nu_m2_s = 1.56e-5;
  std::optional<double> stroke_plane_deg;  // impose β instead of regressing it
  WingbeatOptions wingbeat_options;
  void Check() const;
};

// One angle of one wing: raw per-frame values at β, the smooth representation, and the
// mean ± s.d. over wingbeats as a function of t/T.
struct AngleSeries {
  std::string name;                 // "phi", "theta", "psi", "dm_over_R", "gamma"
  std::vector<double> raw;          // per frame (deg, or d_m/R); NaN = gap
  std::vector<double> curve_mean;   // over t/T
  std::vector<double> curve_std;
  FourierSeries fourier;            // in wingbeat phase u (period 1)
  PenalizedSpline spline;           // in t
};

struct WingAnalysis {
  Side side = Side::kRight;
  std::vector<Wingbeat> wingbeats;  // the analysed ones
  MeanStd frequency_hz, amplitude_deg;
  AngleSeries phi, theta, psi, dm_over_r;
  AngleSeries gamma;  // the hindwing fold γ (deg, §6b), as d_m: per frame, mean ± s.d.
  std::vector<Eigen::Vector3d> tip_insect_mm;  // per frame, relative to the wing base

  // Every series of the wing in file order: φ, θ, ψ, d_m/R, γ.
  std::array<AngleSeries*, 5> Series() { return {&phi, &theta, &psi, &dm_over_r, &gamma}; }
  std::array<const AngleSeries*, 5> Series() const {
    return {&phi, &theta, &psi, &dm_over_r, &gamma};
  }
};

struct BodyAnalysis {
  std::vector<double> yaw_deg, body_angle_deg, roll_deg;  // per frame (NaN = gap)
  std::vector<Eigen::Vector3d> position_mm;               // per frame: hinge midpoint in W
  Eigen::Vector3d velocity_mm_s = Eigen::Vector3d::Zero();  // mean, least squares
  MeanStd body_angle;
  // Smooth body motion over the analysed span (P-splines in t, GCV): position x, y, z (mm in W)
  // and yaw, body angle χ, roll (deg).
  PenalizedSpline position_spline[3];
  PenalizedSpline yaw_spline, body_angle_spline, roll_spline;
};

struct AnalysisResult {
  std::vector<double> time_s;
  std::vector<int> frame;
  std::vector<bool> valid;
  double beta = 0;  // rad
  StrokePlaneResult stroke_plane;
  WingAnalysis wings[2];  // [0] right, [1] left
  BodyAnalysis body;
  MeanStd frequency_hz, amplitude_deg;  // over the wingbeats of both wings
  FlightNumbers numbers;
  double hinge_distance_mm = 0;
  AnalysisOptions options;
  KinematicSeries fits;   // the per-frame input (raw fits or truth), as given
  Morphology morphology;  // the morphology analysed with
  // The conventions the file was written under (empty: this build's). A version-1 file's angles
  // are relative to the older stroke plane (the maximum-φ positions); UsesOldStrokePlane says so.
  std::string conventions;
  bool UsesOldStrokePlane() const { return conventions == kConventionsVersion1; }
  // A one-line note for the user when UsesOldStrokePlane(); empty otherwise.
  std::string ConventionsNote(const std::string& origin) const;

  // The analysed span: start of the first to end of the last analysed wingbeat (right wing).
  double SpanBegin() const { return wings[0].wingbeats.front().t_start; }
  double SpanEnd() const { return wings[0].wingbeats.back().t_end; }
  // Wingbeat phase u at time t from the right wing's wingbeats (extrapolated at the ends).
  double PhaseAt(double t, double* du_dt = nullptr) const;
  // A smooth angle (deg or d_m/R) with d/dt and d²/dt² at time t.
  SmoothValue Smooth(const AngleSeries& a, double t) const;
  const WingAnalysis& Wing(Side s) const { return wings[s == Side::kRight ? 0 : 1]; }

  // kinematics.json: everything above (units and conventions version stated), plus the smooth
  // series with derivatives sampled at the frames. FromJson reads it back exactly (export →
  // import → export reproduces the file; the smooth representations are stored as coefficients).
  nlohmann::json ToJson() const;
  static AnalysisResult FromJson(const nlohmann::json& j, const std::string& origin);
  static AnalysisResult Load(const std::filesystem::path& path);
  void Save(const std::filesystem::path& path) const;
  // The Table-1-style row: J, n ± s.d., Φ ± s.d., R, S, l_r, Re (and β).
  std::string SummaryTable() const;
};

AnalysisResult Analyse(const KinematicSeries& series, const Morphology& morphology,
                       const AnalysisOptions& options);

}  // namespace wingbeat
