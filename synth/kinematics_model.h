#pragma once
// The analytic motion of a synthetic insect: smooth periodic wing angles φ, θ, ψ and bending
// d_m per wing (CONVENTIONS §4–§6), and the body pose over time (§2, §3). Evaluated at any time;
// JSON in and out so users can describe their own insects.

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "core/conventions.h"
#include "core/geometry.h"
#include "core/morphology.h"

namespace wingbeat::synth {

// A smooth periodic function of the wingbeat phase u = t/T:
//   f(u) = mean + Σ_k cos_terms[k-1] cos(2πku) + sin_terms[k-1] sin(2πku).
// A Fourier series keeps every derivative continuous, so later stages (derivatives, forces) see
// a physically smooth motion.
struct PeriodicCurve {
  double mean = 0;
  std::vector<double> cos_terms;
  std::vector<double> sin_terms;

  static PeriodicCurve Constant(double value);
  // A smooth curve close to the key-points (u in [0, 1), value): a shape-preserving periodic
  // Hermite interpolant (no overshoot) sampled densely, then least-squares fitted with
  // `harmonics` terms. It passes near, not exactly through, sharp key-points.
  static PeriodicCurve FromKeyPoints(std::vector<Eigen::Vector2d> keypoints, int harmonics);

  double operator()(double u) const;
  double Derivative(double u) const;  // df/du
  PeriodicCurve Shifted(double du) const;  // g(u) = f(u + du)
  int Harmonics() const { return static_cast<int>(cos_terms.size()); }

  // {"fourier": {"mean", "cos": [...], "sin": [...]}} or {"keypoints": [[u, v], ...],
  // "harmonics": 8}; a bare number is a constant.
  nlohmann::json ToJson() const;
  static PeriodicCurve FromJson(const nlohmann::json& j, const std::string& origin);
};

// One wing's angles relative to the stroke plane (degrees), bending d_m / R and the hindwing
// fold γ (degrees, §6b; zero unless a fold is asked for, and only a morphology with a
// hindwing boundary folds).
struct WingKinematics {
  PeriodicCurve phi_deg;
  PeriodicCurve theta_deg;
  PeriodicCurve psi_deg;
  PeriodicCurve dm_over_r;
  PeriodicCurve gamma_deg;

  std::array<PeriodicCurve*, 5> Curves() {
    return {&phi_deg, &theta_deg, &psi_deg, &dm_over_r, &gamma_deg};
  }
};

// Body pose over time. The position is that of the body-frame origin (hinge midpoint, §2):
//   p(t) = position_mm + velocity_mm_s · t + oscillation_mm ∘ sin(2π(u + oscillation_phase)),
// with u the wingbeat phase. Orientation from yaw (turning at yaw_rate_deg_s), body angle χ and
// roll (§2), χ oscillating with the wingbeat by body_angle_oscillation_deg.
struct BodyMotion {
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_mm_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d oscillation_mm = Eigen::Vector3d::Zero();
  double oscillation_phase = 0;  // in wingbeat cycles
  double yaw_deg = 0;
  double yaw_rate_deg_s = 0;  // a slow turn: yaw(t) = yaw_deg + yaw_rate_deg_s · t
  double body_angle_deg = 45;
  double roll_deg = 0;
  double body_angle_oscillation_deg = 0;
  double body_angle_oscillation_phase = 0;  // in wingbeat cycles
};

// The pose of one wing at one instant, everything in the world frame W.
struct WingState {
  Side side = Side::kRight;
  double phi = 0, theta = 0, psi = 0;  // radians, relative to the stroke plane
  double d_max_mm = 0;                 // bending d_m (mm)
  double gamma = 0;                    // hindwing fold γ (rad, §6b)
  HindwingFold<double> fold;           // the morphology's boundary with γ (none without one)
  Eigen::Vector3d base_W = Eigen::Vector3d::Zero();
  WingAxes<double> axes_W;             // e_r, e_phi, e_n, e_c, e_w in W

  // §6, §6b: base + ξ' e_r + η' e_c + (ζ' + d(ξ)) e_w, (ξ', η', ζ') the folded flat wing. ξ is
  // clamped to [0, R] for the bending only, so marginal hairs beyond the tip continue straight.
  Eigen::Vector3d SurfacePoint(double xi, double eta, double wing_length) const;
  Eigen::Vector3d Tip(double wing_length) const { return base_W + wing_length * axes_W.e_r; }
};

struct InsectState {
  double time_s = 0;
  double phase = 0;  // wingbeat phase u (t/T plus the wingbeat count)
  Rigid3d world_from_body;
  Eigen::Matrix3d world_from_insect = Eigen::Matrix3d::Identity();  // §3 rotation
  WingState wings[2];  // [0] right, [1] left
  const WingState& Wing(Side side) const { return wings[side == Side::kRight ? 0 : 1]; }
};

struct KinematicsModel {
  std::string name;
  double frequency_hz = 361;      // n
  double stroke_plane_deg = 0;    // β (§4)
  double start_phase = 0;         // wingbeat phase at t = 0 (0 = foremost position)
  Eigen::Vector3d gravity_W{0, 0, -1};
  WingKinematics right;
  WingKinematics left;
  BodyMotion body;

  void Check() const;
  Eigen::Vector3d Up() const { return -gravity_W.normalized(); }
  double Phase(double time_s) const { return start_phase + frequency_hz * time_s; }
  Rigid3d WorldFromBody(double time_s) const;
  BodyAngles<double> BodyAnglesAt(double time_s) const;  // radians
  const WingKinematics& Wing(Side side) const { return side == Side::kRight ? right : left; }
  InsectState Evaluate(double time_s, const Morphology& morphology) const;

  nlohmann::json ToJson() const;
  static KinematicsModel FromJson(const nlohmann::json& j, const std::string& origin);
  static KinematicsModel Load(const std::filesystem::path& path);
  void Save(const std::filesystem::path& path) const;
};

// Derived quantities (§7), sampled over one wingbeat of the model.
double StrokeAmplitudeDeg(const KinematicsModel& model, Side side);
// J = |mean body velocity| / (2 Φ n R), Φ of the right wing.
double AdvanceRatio(const KinematicsModel& model, double wing_length);
// Phase (in [0, 1)) of the maximum and minimum of φ of one wing.
double PhaseOfMaxPhi(const KinematicsModel& model, Side side);
double PhaseOfMinPhi(const KinematicsModel& model, Side side);
// §4 stroke-plane angle (degrees): the least-squares line through both wings' tip points at
// their foremost and rearmost positions (the extremes of X in the insect frame) over
// `wingbeats` wingbeats.
double RegressionStrokePlaneDeg(const KinematicsModel& model, const Morphology& morphology,
                                int wingbeats = 6);

// Adds the fling's hindwing fold (§6b) to both wings, after Cheng & Sun ("the forewing could
// rotate relative to the hindwing around the leading edge of the hindwing, which happened
// during the fling"; the leading edges open first while the hindwings stay together): γ = 0
// until just before the clap (the minimum of φ, u_c), rising to `peak_deg` at the fling's start
// (u_c + 0.06) and back to 0 in the early forth sweep (u_c + 0.22). 0 < peak_deg ≤ 90.
void AddFlingFold(KinematicsModel* model, double peak_deg);
// A fore/hindwing boundary for a planform without a measured one: the line through the points
// at 55 % of the chord at 0.2 R and 0.85 R (the hindwing's leading edge of a wasp's linked
// wings lies behind the forewing's middle).
HindwingBoundary DefaultHindwingBoundary(const Planform& planform);

// The same motion with its wing angles relative to the plane `beta_deg` (re-expressed and
// refitted with 60 harmonics) and its phase re-origined at the right wing's maximum of φ in
// that plane (§7), so that analyses in that plane compare with it directly.
KinematicsModel InStrokePlane(const KinematicsModel& model, double beta_deg);

}  // namespace wingbeat::synth
