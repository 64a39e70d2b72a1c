#pragma once
// The solver bridge: an aerodynamic case built from the analysed kinematics and the morphology,
// the backends that compute its forces and power (quasi-steady blade elements, Navier–Stokes),
// and the result every backend returns (time histories per wing and body, cycle means, the
// seed's Table-1 row, the phase shares).
//
// Frames and units. The case works in a lab frame L fixed to the world: origin at the hinge
// midpoint at the start of the analysed cycle, axes the insect frame (CONVENTIONS §3) at the
// cycle's mean heading: X backward (horizontal), Y to the insect's right, Z up. Lengths in mm,
// times in s, velocities in mm/s in L; forces in µN, power in µW in the results. The CFD's
// dimensionless units (seed §2.3): length c̄, velocity U = 2Φnr₂, time c̄/U, Re = U c̄ / ν.
//
// Time: case time t = 0 is the start of a wingbeat (the foremost position, CONVENTIONS §7);
// the kinematics repeat with period T = 1/n (the mean cycle), the body translates at its mean
// velocity. A backend runs `cycles` wingbeats from t = 0 and analyses the last one.
//
// This header is the stable interface the NS adapter (solver_bridge/ns_backend.cc) builds on:
// WingSurface / BodySurface give lab-frame meshes with velocities at any t.

#include <array>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "core/analysis.h"
#include "core/conventions.h"
#include "core/morphology.h"
#include "core/progress.h"

namespace wingbeat::aero {

// ---------------------------------------------------------------------------------------------
// Kinematics at one instant.
struct WingState {
  double phi = 0, theta = 0, psi = 0;           // rad, relative to the stroke plane (§5)
  double phi_d = 0, theta_d = 0, psi_d = 0;     // rad/s
  double phi_dd = 0, theta_dd = 0, psi_dd = 0;  // rad/s²
  double dm = 0, dm_d = 0, dm_dd = 0;           // bending d_m: mm, mm/s, mm/s²
  double gamma = 0, gamma_d = 0, gamma_dd = 0;  // hindwing fold γ (§6b): rad, rad/s, rad/s²
};

struct BodyState {
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();    // hinge midpoint in L
  Eigen::Vector3d velocity_mm_s = Eigen::Vector3d::Zero();  // in L
  Eigen::Matrix3d lab_from_body = Eigen::Matrix3d::Identity();  // columns x_b, y_b, z_b in L
};

struct KinematicState {
  double t = 0;  // s, case time
  BodyState body;
  WingState wings[2];  // [0] right, [1] left
  const WingState& Wing(Side s) const { return wings[s == Side::kRight ? 0 : 1]; }
};

using KinematicsFn = std::function<KinematicState(double t)>;

// A lab-frame surface mesh: the wing's bent mid-surface (zero thickness) or a body ellipsoid.
struct SurfaceMeshL {
  std::vector<Eigen::Vector3d> points_mm, velocities_mm_s;  // per vertex, in L
  std::vector<std::array<int, 3>> triangles;                // vertex indices
  std::vector<Eigen::Vector2d> xi_eta_mm;                   // wing meshes: flat coordinates
  // Wing meshes with a fore/hindwing boundary: per triangle, 1 on the hindwing (§6b), else 0;
  // empty otherwise.
  std::vector<unsigned char> triangle_hindwing;
};

// A body ellipsoid at one instant, in L.
struct EllipsoidL {
  std::string name;
  Eigen::Vector3d center_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d semi_axes_mm = Eigen::Vector3d::Ones();
  Eigen::Matrix3d lab_from_ellipsoid = Eigen::Matrix3d::Identity();
  Eigen::Vector3d velocity_mm_s = Eigen::Vector3d::Zero();  // of the centre
};

// ---------------------------------------------------------------------------------------------
// The case: everything a backend needs.
struct AeroCase {
  std::string name = "recorded";  // "recorded", "normal-hovering", "revolving", …
  std::string origin;             // the analysis file it came from (error messages)
  Morphology morphology;
  double rho_kg_m3 = 1.184;       // air at 25 °C
  double nu_m2_s = 1.56e-5;
  double beta_rad = 0;            // stroke-plane angle (§4)
  double frequency_hz = 0;        // n; period T = 1/n
  double amplitude_rad = 0;       // Φ
  double wing_length_mm = 0, mean_chord_mm = 0, r2_mm = 0, area_mm2 = 0;
  double reference_velocity_m_s = 0;  // U = 2 Φ n r₂
  double reference_time_s = 0;        // c̄ / U
  double reynolds = 0;                // U c̄ / ν
  double advance_ratio = 0;           // J
  Eigen::Vector3d body_velocity_mm_s = Eigen::Vector3d::Zero();  // mean translation, in L
  // Weight the insect must carry, µN (0 = unknown): the seed's eq. 4.1 scaling of
  // Weis-Fogh's 0.245 µN by (R/0.62 mm)² (tip speed / 1.17 m/s)².
  double weight_estimate_uN = 0;
  KinematicsFn kinematics;
  std::vector<std::string> warnings;  // e.g. gaps bridged, spline kinematics not periodic
  // Contact at the clap, in mean chords (< 0: none). Measured or modelled wings (rigid plates
  // with one bending mode) pass through each other at the clap where real wings are pressed
  // together; the sample's truth crosses the midplane by up to 0.14 c̄ over t/T 0.42–0.54.
  // WingSurface flattens each wing's points that would lie nearer the body's midplane
  // (x_b z_b, through the hinge line's midpoint) than half this gap onto that distance, on
  // its own side; the velocity (a difference of positions) follows. WingPoint is not changed.
  // Only when both wings take part (wings_present).
  double clap_gap_c = 0.01;
  // Which wings take part ([0] right, [1] left). The steady revolving case has only the right
  // wing: two mirror-image wings revolving a full turn would pass through each other at
  // φ = ±90°. An absent wing's forces are zero in every result.
  std::array<bool, 2> wings_present{true, true};
  bool HasWing(Side s) const { return wings_present[s == Side::kRight ? 0 : 1]; }

  double Period() const { return 1.0 / frequency_hz; }
  KinematicState At(double t) const;  // throws when `kinematics` is empty

  // Frames of one wing at time t in L (§3–§5): axes and base position.
  WingAxes<double> WingAxesAt(Side side, const KinematicState& s) const;
  Eigen::Vector3d WingBaseAt(Side side, const KinematicState& s) const;
  // A point (ξ, η) of the bent wing, its hindwing folded by γ (§6, §6b), in L at time t, and
  // its velocity (central difference of the exact position over ±1e-5 T, so body translation
  // and rotation and the fold's rate are included).
  Eigen::Vector3d WingPoint(Side side, double t, double xi_mm, double eta_mm) const;
  Eigen::Vector3d WingPointVelocity(Side side, double t, double xi_mm, double eta_mm) const;
  // The wing's mid-surface as a triangle mesh with bending and the fold applied: `span` ×
  // `chord` cells on the planform (ξ uniform, η uniform between the planform's edges at each
  // ξ; with a fore/hindwing boundary, uniform on either side of it, one row of vertices on
  // the boundary so that no triangle straddles the fold), with the clap's contact
  // (clap_gap_c).
  SurfaceMeshL WingSurface(Side side, double t, int span = 20, int chord = 8) const;
  // How far the wing's surface (`span` × `chord` mesh, no contact) reaches past the body's
  // midplane onto the other wing's side at time t, mm (0 when it does not).
  double WingCrossingDepthMm(Side side, double t, int span = 20, int chord = 8) const;
  // The body's ellipsoids in L at time t.
  std::vector<EllipsoidL> BodyEllipsoids(double t) const;

  // Dimensionless scaling (seed §2.3).
  double LengthScaleMm() const { return mean_chord_mm; }
  double VelocityScaleMmS() const { return 1e3 * reference_velocity_m_s; }
  double ForceScaleUN() const;   // ½ ρ U² S (both wings' coefficients use one wing's S), µN
  double PowerScaleUW() const;   // ½ ρ U³ S, µW
};

// Builds the recorded case from an analysis (kinematics.json). Throws (naming the file) when
// the morphology is missing or degenerate, no complete wingbeat was analysed, or the smooth
// series are unusable. Gaps in the raw data are bridged by the smooth series and reported in
// `warnings` when they exceed 10% of the analysed frames.
struct CaseOptions {
  double rho_kg_m3 = 1.184;
  double nu_m2_s = 0;  // 0: the analysis' ν
  bool include_body_translation = true;
};
AeroCase CaseFromAnalysis(const AnalysisResult& analysis, const CaseOptions& options = {});

// The seed's §6 counterfactual: the same insect (morphology, n, Φ, Re) with normal-hovering
// kinematics: horizontal stroke plane, φ(t) = (Φ/2) cos(2πt/T) about φ̄ = 0, θ = 0, no
// bending, mid-stroke angle of attack α_m with the pitch reversing over `rotation_fraction` of
// the cycle at each stroke reversal (symmetric rotation), body hovering (no translation).
AeroCase NormalHoveringCase(const AeroCase& recorded, double alpha_mid_deg,
                            double rotation_fraction = 0.2);

// The seed's §4.3 steady comparison: the wing revolving steadily (θ = 0, no bending, β = 0,
// φ̇ constant) at the speed at r₂ and the angle of attack of `side` at time `t` of `recorded`.
// The revolving case's "period" is one revolution.
struct RevolvingSpec {
  double speed_r2_m_s = 0;  // |v| at r₂
  double alpha_rad = 0;     // geometric angle of attack at r₂
};
RevolvingSpec InstantAtR2(const AeroCase& recorded, Side side, double t);
AeroCase RevolvingCase(const AeroCase& recorded, const RevolvingSpec& spec);

// ---------------------------------------------------------------------------------------------
// Results. Vectors in L: x backward, y right, z up; "vertical" = +z, "horizontal" = forward
// (−x). Lift/drag of a wing: the force components perpendicular / parallel to the velocity of
// its point at r₂ (§7); drag positive against the velocity, lift the magnitude of the rest with
// the sign of its vertical component.
struct ForceSample {
  Eigen::Vector3d force_uN = Eigen::Vector3d::Zero();     // total aerodynamic force on the part
  Eigen::Vector3d pressure_uN = Eigen::Vector3d::Zero();  // pressure (normal-to-surface) part
  Eigen::Vector3d viscous_uN = Eigen::Vector3d::Zero();   // viscous (tangential) part
  // The flat-plate added-mass estimate, −(π/4) ρ c² dξ d(v·n)/dt n over strips (Sane &
  // Dickinson 2002): a term of the QS force; for NS, the part of its force it accounts for.
  // Included in force_uN either way.
  Eigen::Vector3d added_mass_uN = Eigen::Vector3d::Zero();
  double lift_uN = 0, drag_uN = 0;
  double power_uW = 0;  // aerodynamic power the wing spends, −∫ f·v dA
  Eigen::Vector3d velocity_r2_mm_s = Eigen::Vector3d::Zero();
  double alpha_r2_deg = 0;  // angle of attack at r₂ (0…90°)
  // A wing's hindwing part (§6b, behind the fore/hindwing boundary): its share of force_uN
  // and power_uW (zero without a boundary, and in NS with the slab plate model). The
  // forewing's is the rest.
  Eigen::Vector3d hindwing_force_uN = Eigen::Vector3d::Zero();
  double hindwing_power_uW = 0;
  double Vertical() const { return force_uN.z(); }
  double Horizontal() const { return -force_uN.x(); }  // forward positive
};

// Sets f's lift and drag relative to the velocity v of the r₂ point: drag = −F·v̂ (along the
// motion, positive against it), lift = |F − (F·v̂) v̂| with the sign of its vertical component.
void LiftDrag(const Eigen::Vector3d& v, ForceSample* f);

struct TimeHistory {
  std::vector<double> t_s;       // case time of the analysed cycle
  std::vector<double> t_over_T;  // 0 … 1
  std::vector<ForceSample> wings[2];  // [0] right, [1] left
  std::vector<ForceSample> body;
  std::vector<ForceSample> total;  // wings + body
};

// Cycle means of one part (trapezoid over the analysed cycle).
struct CycleMean {
  Eigen::Vector3d force_uN = Eigen::Vector3d::Zero();
  Eigen::Vector3d pressure_uN = Eigen::Vector3d::Zero(), viscous_uN = Eigen::Vector3d::Zero();
  Eigen::Vector3d added_mass_uN = Eigen::Vector3d::Zero();
  double lift_uN = 0, drag_uN = 0, power_uW = 0;
  Eigen::Vector3d hindwing_force_uN = Eigen::Vector3d::Zero();  // the hindwing part's share
  double hindwing_power_uW = 0;
  double vertical_uN() const { return force_uN.z(); }
  double horizontal_uN() const { return -force_uN.x(); }
};

// The seed's Table 1 columns (both wings together).
struct TableRow {
  double F_w_uN = 0;     // |cycle-mean force of the wings|
  double eta_deg = 0;    // its angle from vertical
  double F_wh_uN = 0;    // its horizontal part (forward positive)
  double D_b_uN = 0;     // cycle-mean body drag (against the body's velocity)
  double P_m_uW = 0;     // cycle-mean aerodynamic power, both wings
  double specific_power_W_N = 0;  // P_m / (F_w − D_b)
  double vertical_uN = 0;         // cycle-mean vertical force of the wings
};

// Phases of one wingbeat found from the kinematics of the right wing (seed Fig. 6/7 and §5):
//   rowing:       t = 0 (foremost φ) → the lowest wing-tip point of the back sweep
//   clap_up:      → the highest tip point after the rearmost φ (wings clap and move up)
//   fling:        → |ψ̇| falls below half its forth-sweep peak (the wings rotate open)
//   forth_sweep:  → t = T (the return forward).
struct Phase {
  std::string name;
  double t0_over_T = 0, t1_over_T = 0;
  double vertical_share = 0;  // ∫ F_v dt over the phase / over the cycle (wings)
  double power_share = 0;     // ∫ P dt over the phase / over the cycle
  double mean_vertical_uN = 0, mean_power_uW = 0;  // phase means
  double mean_added_mass_vertical_uN = 0;  // phase mean of the wings' added-mass estimate
};
std::vector<Phase> FindPhases(const AeroCase& c, int samples = 400);

struct AeroResult {
  std::string backend, case_name, coefficients;
  double frequency_hz = 0, reynolds = 0, reference_velocity_m_s = 0, mean_chord_mm = 0;
  double force_scale_uN = 0, power_scale_uW = 0;
  int cycles_run = 0;
  double cycle_change = 0;  // max relative change of the cycle-mean wing force, last two cycles
  TimeHistory history;
  CycleMean wings[2], body, total, wings_sum;
  TableRow table;
  std::vector<Phase> phases;
  double weight_estimate_uN = 0;
  double seconds = 0;
  std::vector<std::string> warnings;
  // Whether the forces are split into the forewing and hindwing parts (§6b; a morphology with
  // a fore/hindwing boundary, in NS on sharp plates): aero.json then gives each part's means.
  bool parts_resolved = false;

  nlohmann::json ToJson() const;
  void SaveJson(const std::filesystem::path& path) const;
  // Throws naming the Table-1 number or the time sample that is not finite, or a negative mean
  // mechanical power.
  void CheckPhysical() const;
  // One row per time sample: t, t/T, per wing and total: Fx Fy Fz, vertical, horizontal, lift,
  // drag, pressure and viscous vertical parts, added-mass vertical, power; body drag.
  void SaveCsv(const std::filesystem::path& path) const;
  std::string TableText() const;  // the Table-1 row with a header
};

// A result carrying the case's identity, scales and warnings (both backends start from it).
AeroResult ResultFor(const AeroCase& c, std::string backend, std::string coefficients);


// Fills cycle means, Table-1 row and phase shares from `history` (shared by all backends).
void Summarise(const AeroCase& c, AeroResult* r);

// ---------------------------------------------------------------------------------------------
// Backends.
enum class Preset { kQuick, kStandard, kFine };
Preset PresetFromName(const std::string& name);  // "quick", "standard", "fine"
const char* PresetName(Preset p);

struct AeroOptions {
  Preset preset = Preset::kQuick;
  int cycles = 0;          // 0: the preset's (QS: 1, it has no memory; NS: 3/5/5, warm ones included)
  int samples_per_cycle = 0;  // 0: the preset's (QS: 200/400/800)
  std::string coefficients = "auto";  // QS: "auto", "dickinson", "low-re", or a JSON file
  bool include_body = true;
  std::string plate_model = "sharp";  // NS: how the wings are immersed, "sharp" or "slab"
  double cells_per_chord = 0;  // NS: > 0 overrides the preset's near-field c̄/h (grid studies)
  double stretch_ratio = 0;    // NS: >= 1 overrides the preset's maximum cell growth
  double cfl = 0;              // NS: > 0 overrides the adaptive step's CFL (0.5)
  int warm_cycles = -1;        // NS: >= 0 overrides the wingbeats first run on a 2× coarser grid
};

class AeroBackend {
 public:
  virtual ~AeroBackend() = default;
  virtual std::string Name() const = 0;
  virtual AeroResult Run(const AeroCase& c, const AeroOptions& options,
                         const Progress& progress) = 0;
};

// "quasi-steady" (alias "qs") or "ns". Throws for an unknown name; "ns" throws a clear
// "not available yet" error until the NS solver's moving thin plates are wired.
std::unique_ptr<AeroBackend> MakeAeroBackend(const std::string& name);
std::vector<std::string> AeroBackendNames();

// One wing's flat-plate added-mass force at case time t (µN, L), summed over `strips` spanwise
// strips: the quasi-steady backend's added-mass term, which the NS backend reports beside its
// own (total) force.
Eigen::Vector3d FlatPlateAddedMassUN(const AeroCase& c, Side side, double t, int strips = 40);

// ---------------------------------------------------------------------------------------------
// Quasi-steady translational coefficients as a function of the angle of attack α (rad):
//   C_L = l0 + l1 sin(l2 α + l3),   C_D = d0 − d1 cos(d2 α + d3)
// Dickinson et al. (1999), Re ~ 100+: l = (0.225, 1.58, 2.13, −7.20°),
//   d = (1.92, 1.55, 2.04, −9.82°).
// Low Re: the same form fitted to the bundled CFD of a revolving plate at Re 10.5 (the sample's
// Re and aspect ratio; `wingbeat cfd qs-coefficients`, constants in aero_result.cc).
struct ForceCoefficients {
  std::string name;
  double l0 = 0, l1 = 0, l2 = 2, l3 = 0;
  double d0 = 0, d1 = 0, d2 = 2, d3 = 0;
  double c_rot = -1;  // rotational coefficient; < 0: π(3/4 − x̂₀) (Sane & Dickinson 2002)
  double CL(double alpha) const;
  double CD(double alpha) const;
  static ForceCoefficients Dickinson1999();
  static ForceCoefficients LowRe();
  // {"name", "CL": [l0,l1,l2,l3_deg], "CD": [d0,d1,d2,d3_deg], "C_rot"(optional)}
  static ForceCoefficients Load(const std::filesystem::path& path);
  // "auto": Dickinson for Re ≥ 75, else low-Re; or a name, or a file.
  static ForceCoefficients Select(const std::string& spec, double reynolds);
};

}  // namespace wingbeat::aero
