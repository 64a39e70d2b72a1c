// The aerodynamic case: the analysed mean wingbeat as a periodic kinematics evaluator in the
// lab frame L (aero.h), wing meshes with bending, body ellipsoids, and the counterfactual cases.

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/geometry.h"
#include "solver_bridge/aero.h"

namespace wingbeat::aero {
namespace {

// Fills the first and second derivatives of the wing angles of `s` at t by central
// differences of `angles` (used by the synthetic cases, whose angles are closed forms).
KinematicState WithDerivatives(const std::function<KinematicState(double)>& angles, double t,
                               double h) {
  KinematicState s = angles(t);
  const KinematicState a = angles(t - h), b = angles(t + h);
  for (int w = 0; w < 2; ++w) {
    WingState& o = s.wings[w];
    const WingState &m = a.wings[w], &p = b.wings[w];
    auto d1 = [&](double vm, double vp) { return (vp - vm) / (2 * h); };
    auto d2 = [&](double vm, double v0, double vp) { return (vp - 2 * v0 + vm) / (h * h); };
    o.phi_d = d1(m.phi, p.phi);
    o.theta_d = d1(m.theta, p.theta);
    o.psi_d = d1(m.psi, p.psi);
    o.dm_d = d1(m.dm, p.dm);
    o.phi_dd = d2(m.phi, o.phi, p.phi);
    o.theta_dd = d2(m.theta, o.theta, p.theta);
    o.psi_dd = d2(m.psi, o.psi, p.psi);
    o.dm_dd = d2(m.dm, o.dm, p.dm);
  }
  return s;
}

// The seed's eq. 4.1: Weis-Fogh's 0.245 µN for R = 0.62 mm and tip speed 1.17 m/s, scaled by
// wing area (∝ R²) and the square of the tip speed.
double WeightEstimate(double wing_length_mm, double tip_speed_m_s) {
  const double a = wing_length_mm / 0.62, b = tip_speed_m_s / 1.17;
  return 0.245 * a * a * b * b;
}

// Mean of a spline over [t0, t1].
double SplineMean(const PenalizedSpline& s, double t0, double t1) {
  const int n = 64;
  double sum = 0;
  for (int i = 0; i < n; ++i) sum += s.Evaluate(t0 + (t1 - t0) * (i + 0.5) / n).value;
  return sum / n;
}

}  // namespace

KinematicState AeroCase::At(double t) const {
  if (!kinematics) throw MakeError("aero case '", name, "': no kinematics");
  return kinematics(t);
}

WingAxes<double> AeroCase::WingAxesAt(Side side, const KinematicState& s) const {
  const WingState& w = s.Wing(side);
  const WingAxes<double> a = WingAxesInInsect(w.phi, w.theta, w.psi, beta_rad, side);
  // Insect frame in L (§3): X = horizontal projection of x_b, Z = up = L's z.
  const Eigen::Matrix3d lab_from_insect =
      WorldFromInsectRotation<double>(s.body.lab_from_body.col(0), Eigen::Vector3d::UnitZ());
  return {lab_from_insect * a.e_r, lab_from_insect * a.e_phi, lab_from_insect * a.e_n,
          lab_from_insect * a.e_c, lab_from_insect * a.e_w};
}

Eigen::Vector3d AeroCase::WingBaseAt(Side side, const KinematicState& s) const {
  const Eigen::Vector3d& hinge =
      side == Side::kRight ? morphology.body.right_hinge_b : morphology.body.left_hinge_b;
  return s.body.position_mm + s.body.lab_from_body * hinge;
}

Eigen::Vector3d AeroCase::WingPoint(Side side, double t, double xi_mm, double eta_mm) const {
  const KinematicState s = At(t);
  return WingSurfacePoint<double>(WingBaseAt(side, s), WingAxesAt(side, s), xi_mm, eta_mm,
                                  wing_length_mm, s.Wing(side).dm,
                                  morphology.Fold(s.Wing(side).gamma));
}

Eigen::Vector3d AeroCase::WingPointVelocity(Side side, double t, double xi_mm,
                                            double eta_mm) const {
  const double h = 1e-5 * Period();
  return (WingPoint(side, t + h, xi_mm, eta_mm) - WingPoint(side, t - h, xi_mm, eta_mm)) /
         (2 * h);
}

namespace {

// The chord row of the mesh that lies on the fore/hindwing boundary: the boundary's share of
// the chord at mid-span, kept off the edges; −1 without a boundary.
int FoldRow(const AeroCase& c, int chord) {
  if (!c.morphology.hindwing_boundary || chord < 2) return -1;
  const double xi = 0.5 * c.wing_length_mm;
  double lo = 0, hi = 0;
  if (!c.morphology.wing.ChordAt(xi, &lo, &hi) || !(hi > lo)) return -1;
  const double f = (c.morphology.hindwing_boundary->EtaAt(xi) - lo) / (hi - lo);
  return std::clamp(int(std::lround(f * chord)), 1, chord - 1);
}

// η of chord row j at ξ: uniform over [lo, hi], or with a fold row, uniform over
// [lo, η_b] and [η_b, hi]. Where the boundary leaves the chord, η_b is held a hair (1e-6 of
// the chord) inside it: that part's triangles are slivers, none of zero area.
double ChordRowEta(const AeroCase& c, double xi, double lo, double hi, int j, int chord, int j_fold) {
  if (j_fold < 0) return lo + (hi - lo) * j / chord;
  const double eb = std::clamp(c.morphology.hindwing_boundary->EtaAt(xi),
                               lo + 1e-6 * (hi - lo), hi - 1e-6 * (hi - lo));
  if (j <= j_fold) return lo + (eb - lo) * j / j_fold;
  return eb + (hi - eb) * (j - j_fold) / (chord - j_fold);
}

// AeroCase::WingSurface with the clap's gap `clap_gap_c` (< 0: no contact).
SurfaceMeshL WingMesh(const AeroCase& c, Side side, double t, int span, int chord,
                      double clap_gap_c) {
  if (span < 1 || chord < 1)
    throw MakeError("aero: wing mesh needs span, chord >= 1 (got ", span, ", ", chord, ")");
  const Planform& p = c.morphology.wing;
  const double R = c.wing_length_mm;
  const double h = 1e-5 * c.Period();
  const KinematicState s0 = c.At(t), sm = c.At(t - h), sp = c.At(t + h);
  // The clap's contact: at least half the gap from the midplane, on the wing's own side.
  const double half_gap = 0.5 * clap_gap_c * c.mean_chord_mm;
  const double own_side = side == Side::kRight ? 1.0 : -1.0;  // y_b of the right hinge > 0
  auto point = [&](const KinematicState& s, double xi, double eta) {
    Eigen::Vector3d x = WingSurfacePoint<double>(c.WingBaseAt(side, s), c.WingAxesAt(side, s),
                                                 xi, eta, R, s.Wing(side).dm,
                                                 c.morphology.Fold(s.Wing(side).gamma));
    if (clap_gap_c >= 0) {
      const Eigen::Vector3d n = own_side * s.body.lab_from_body.col(1);
      const double d = n.dot(x - s.body.position_mm);
      if (d < half_gap) x += (half_gap - d) * n;
    }
    return x;
  };
  SurfaceMeshL m;
  const int j_fold = FoldRow(c, chord);
  double last_lo = 0, last_hi = 0;
  for (int i = 0; i <= span; ++i) {
    const double xi = std::clamp(R * i / span, 1e-6 * R, R * (1 - 1e-6));
    double lo = 0, hi = 0;
    if (p.ChordAt(xi, &lo, &hi)) {
      last_lo = lo;
      last_hi = hi;
    } else {
      lo = last_lo;
      hi = last_hi;
    }
    for (int j = 0; j <= chord; ++j) {
      const double eta = ChordRowEta(c, xi, lo, hi, j, chord, j_fold);
      m.xi_eta_mm.emplace_back(xi, eta);
      m.points_mm.push_back(point(s0, xi, eta));
      m.velocities_mm_s.push_back((point(sp, xi, eta) - point(sm, xi, eta)) / (2 * h));
    }
  }
  for (int i = 0; i < span; ++i)
    for (int j = 0; j < chord; ++j) {
      const int a = i * (chord + 1) + j, b = a + 1, e = a + chord + 1, d = e + 1;
      m.triangles.push_back({a, e, b});
      m.triangles.push_back({b, e, d});
      if (j_fold >= 0)  // rows j, j + 1 behind the boundary row: the hindwing
        m.triangle_hindwing.insert(m.triangle_hindwing.end(), 2, j >= j_fold ? 1 : 0);
    }
  return m;
}

}  // namespace

SurfaceMeshL AeroCase::WingSurface(Side side, double t, int span, int chord) const {
  // The contact keeps two wings apart; a lone wing may cross the midplane (a full revolution).
  const bool both = wings_present[0] && wings_present[1];
  return WingMesh(*this, side, t, span, chord, both ? clap_gap_c : -1.0);
}

double AeroCase::WingCrossingDepthMm(Side side, double t, int span, int chord) const {
  const SurfaceMeshL m = WingMesh(*this, side, t, span, chord, -1);
  const KinematicState s = At(t);
  const Eigen::Vector3d n = (side == Side::kRight ? 1.0 : -1.0) * s.body.lab_from_body.col(1);
  double depth = 0;
  for (const Eigen::Vector3d& x : m.points_mm)
    depth = std::max(depth, -n.dot(x - s.body.position_mm));
  return depth;
}

std::vector<EllipsoidL> AeroCase::BodyEllipsoids(double t) const {
  const KinematicState s = At(t);
  std::vector<EllipsoidL> out;
  for (const Ellipsoid& e : morphology.body.ellipsoids) {
    EllipsoidL o;
    o.name = e.name;
    o.center_mm = s.body.position_mm + s.body.lab_from_body * e.center_b;
    o.semi_axes_mm = e.semi_axes;
    o.lab_from_ellipsoid = s.body.lab_from_body * e.body_from_ellipsoid.toRotationMatrix();
    o.velocity_mm_s = s.body.velocity_mm_s;  // the body does not rotate in the case
    out.push_back(o);
  }
  return out;
}

// ½ ρ U² S with U in m/s and S in mm²: N · 1e-6 = µN · 1 (the factors cancel).
double AeroCase::ForceScaleUN() const {
  return 0.5 * rho_kg_m3 * reference_velocity_m_s * reference_velocity_m_s * area_mm2;
}
double AeroCase::PowerScaleUW() const { return ForceScaleUN() * reference_velocity_m_s; }

namespace {

// Bad input first: the morphology, the wingbeats, the physical constants.
void CheckCaseInputs(const AnalysisResult& a, const CaseOptions& options, const std::string& origin) {
  if (!(a.morphology.wing.Area() > 0) || a.morphology.wing.outline().size() < 3)
    throw MakeError("aero: ", origin,
                    ": morphology.wing: missing or empty planform (the analysis must be run with "
                    "a morphology; see wingbeat morphology)");
  for (const WingAnalysis& w : a.wings)
    if (w.wingbeats.empty())
      throw MakeError("aero: ", origin, ": wings.", SideName(w.side),
                      ".wingbeats: no complete wingbeat was analysed");
  if (!(a.frequency_hz.mean > 0) || !(a.amplitude_deg.mean > 0))
    throw MakeError("aero: ", origin, ": frequency_hz / amplitude_deg: not positive");
  // Physical inputs: a negative or zero density or viscosity gives forces of either sign.
  if (!std::isfinite(options.rho_kg_m3) || !(options.rho_kg_m3 > 0))
    throw MakeError("aero: rho (air density) must be a finite number > 0 kg/m^3, got ",
                    options.rho_kg_m3);
  if (!std::isfinite(options.nu_m2_s) || options.nu_m2_s < 0)
    throw MakeError("aero: nu (kinematic viscosity) must be a finite number > 0 m^2/s, got ",
                    options.nu_m2_s);
  if (options.nu_m2_s == 0 && !(std::isfinite(a.numbers.nu_m2_s) && a.numbers.nu_m2_s > 0))
    throw MakeError("aero: ", origin, ": numbers.nu_m2_s must be a finite number > 0, got ",
                    a.numbers.nu_m2_s);
}

// The case's scales (§7) and the weight estimate of Cheng & Sun's eq. 4.1.
void SetScales(const AnalysisResult& a, AeroCase* c) {
  c->beta_rad = a.beta;
  c->frequency_hz = a.frequency_hz.mean;
  c->amplitude_rad = DegToRad(a.amplitude_deg.mean);
  c->wing_length_mm = a.morphology.wing.WingLength();
  c->area_mm2 = a.morphology.wing.Area();
  c->mean_chord_mm = a.morphology.wing.MeanChord();
  c->r2_mm = a.morphology.wing.RadiusOfGyration();
  const FlightNumbers fn =
      ComputeFlightNumbers(c->wing_length_mm, c->area_mm2, c->r2_mm, c->frequency_hz,
                           a.amplitude_deg.mean, a.numbers.body_speed_m_s, c->nu_m2_s);
  c->reference_velocity_m_s = fn.reference_velocity_m_s;
  c->reference_time_s = fn.reference_time_s;
  c->reynolds = fn.reynolds;
  c->advance_ratio = fn.advance_ratio;
  c->weight_estimate_uN = WeightEstimate(c->wing_length_mm, fn.mean_tip_speed_m_s);
}

// Lab frame L: the insect frame at the analysed span's mean body attitude. Returns the body's
// attitude in L; sets the body's velocity in L.
Eigen::Matrix3d LabFrame(const AnalysisResult& a, const CaseOptions& options, AeroCase* c) {
  const Eigen::Vector3d up = a.fits.Up();
  const double t0 = a.SpanBegin(), t1 = a.SpanEnd();
  BodyAngles<double> mean_angles{DegToRad(SplineMean(a.body.yaw_spline, t0, t1)),
                                 DegToRad(SplineMean(a.body.body_angle_spline, t0, t1)),
                                 DegToRad(SplineMean(a.body.roll_spline, t0, t1))};
  const Eigen::Matrix3d world_from_body = WorldFromBodyRotation<double>(mean_angles, up);
  const Eigen::Matrix3d world_from_lab = WorldFromInsectRotation<double>(world_from_body.col(0), up);
  c->body_velocity_mm_s = options.include_body_translation
                              ? Eigen::Vector3d(world_from_lab.transpose() * a.body.velocity_mm_s)
                              : Eigen::Vector3d::Zero();
  return world_from_lab.transpose() * world_from_body;
}

// The wing state of one wing at case time t from the smooth series φ, θ, ψ, d_m/R, γ: the
// Fourier series at phase u = n t (d/dt = n d/du), or the spline over the last analysed
// wingbeat, repeated.
WingState WingStateAt(const AngleSeries (&series)[5], bool fourier, const Wingbeat& last,
                      double n, double R, double t) {
  SmoothValue v[5];
  for (int q = 0; q < 5; ++q) {
    if (fourier) {
      v[q] = series[q].fourier.Evaluate(n * t);
      v[q].d1 *= n;
      v[q].d2 *= n * n;
    } else {
      const double T = 1.0 / n, Tk = last.Period();
      double tau = std::fmod(t, T);
      if (tau < 0) tau += T;
      v[q] = series[q].spline.Evaluate(last.t_start + tau * Tk / T);
      v[q].d1 *= Tk / T;
      v[q].d2 *= (Tk / T) * (Tk / T);
    }
  }
  WingState s;
  s.phi = DegToRad(v[0].value);
  s.phi_d = DegToRad(v[0].d1);
  s.phi_dd = DegToRad(v[0].d2);
  s.theta = DegToRad(v[1].value);
  s.theta_d = DegToRad(v[1].d1);
  s.theta_dd = DegToRad(v[1].d2);
  s.psi = DegToRad(v[2].value);
  s.psi_d = DegToRad(v[2].d1);
  s.psi_dd = DegToRad(v[2].d2);
  s.dm = v[3].value * R;
  s.dm_d = v[3].d1 * R;
  s.dm_dd = v[3].d2 * R;
  s.gamma = DegToRad(v[4].value);
  s.gamma_d = DegToRad(v[4].d1);
  s.gamma_dd = DegToRad(v[4].d2);
  return s;
}

// The case's kinematics from copies of the smooth series (the case outlives the analysis).
KinematicsFn Kinematics(const AnalysisResult& a, const AeroCase& c, const Eigen::Matrix3d& lab_from_body) {
  struct Series {
    AngleSeries s[2][5];
  };
  auto series = std::make_shared<Series>();
  for (int w = 0; w < 2; ++w) {
    series->s[w][0] = a.wings[w].phi;
    series->s[w][1] = a.wings[w].theta;
    series->s[w][2] = a.wings[w].psi;
    series->s[w][3] = a.wings[w].dm_over_r;
    series->s[w][4] = a.wings[w].gamma;
  }
  const bool fourier = a.options.smoothing == SmoothingMethod::kFourier;
  const Wingbeat last = a.wings[0].wingbeats.back();
  const double n = c.frequency_hz, R = c.wing_length_mm;
  const Eigen::Vector3d v_body = c.body_velocity_mm_s;
  return [series, fourier, last, n, R, v_body, lab_from_body](double t) {
    KinematicState k;
    k.t = t;
    k.body.position_mm = v_body * t;
    k.body.velocity_mm_s = v_body;
    k.body.lab_from_body = lab_from_body;
    for (int w = 0; w < 2; ++w) k.wings[w] = WingStateAt(series->s[w], fourier, last, n, R, t);
    return k;
  };
}

}  // namespace

AeroCase CaseFromAnalysis(const AnalysisResult& a, const CaseOptions& options) {
  const std::string origin = a.fits.source.empty() ? std::string("analysis") : a.fits.source;
  CheckCaseInputs(a, options, origin);
  AeroCase c;
  c.origin = origin;
  c.morphology = a.morphology;
  c.rho_kg_m3 = options.rho_kg_m3;
  c.nu_m2_s = options.nu_m2_s > 0 ? options.nu_m2_s : a.numbers.nu_m2_s;
  SetScales(a, &c);
  // Gaps: the smooth series bridge them; say so when they are many.
  size_t gaps = 0;
  for (bool v : a.valid) gaps += v ? 0 : 1;
  if (!a.valid.empty() && gaps > a.valid.size() / 10)
    c.warnings.push_back("kinematics: " + std::to_string(gaps) + " of " +
                         std::to_string(a.valid.size()) +
                         " frames are gaps; the smooth series bridge them");
  const Eigen::Matrix3d lab_from_body = LabFrame(a, options, &c);
  if (a.options.smoothing != SmoothingMethod::kFourier)
    c.warnings.push_back(
        "kinematics: spline smoothing is not periodic; the case repeats the last analysed "
        "wingbeat (expect a jump at each cycle start)");
  c.kinematics = Kinematics(a, c, lab_from_body);
  // The kinematics must be finite over the cycle (a broken series would poison every force).
  for (int i = 0; i < 16; ++i) {
    const KinematicState s = c.At(c.Period() * i / 16);
    for (const WingState& w : s.wings)
      if (!std::isfinite(w.phi + w.theta + w.psi + w.dm + w.gamma))
        throw MakeError("aero: ", origin, ": the smooth wing angles are not finite at t/T = ",
                        i / 16.0);
  }
  return c;
}

AeroCase NormalHoveringCase(const AeroCase& rec, double alpha_mid_deg, double rotation_fraction) {
  if (!(alpha_mid_deg > 0 && alpha_mid_deg < 90))
    throw MakeError("aero: normal hovering: mid-stroke angle of attack must be in (0, 90) deg, "
                    "not ", alpha_mid_deg);
  if (!(rotation_fraction > 0 && rotation_fraction < 0.5))
    throw MakeError("aero: normal hovering: rotation fraction must be in (0, 0.5)");
  AeroCase c = rec;
  c.name = "normal-hovering";
  c.beta_rad = 0;
  c.body_velocity_mm_s.setZero();
  // The stroke is symmetric about the lateral axis (φ̄ = 0), as in normal hovering
  // (Ellington 1984). Not the recorded mean φ: the sample's is −35°, which with Φ = 144° and
  // θ = 0 would sweep each wing past φ = −90°, through the other wing behind the body.
  if (!(rec.amplitude_rad < kPi))
    throw MakeError("aero: normal hovering: a stroke amplitude of ", RadToDeg(rec.amplitude_rad),
                    " deg in a horizontal plane makes the wings pass through each other "
                    "(needs < 180 deg)");
  const double phi_mean = 0;
  const double T = c.Period(), half_amp = 0.5 * c.amplitude_rad;
  const double alpha = DegToRad(alpha_mid_deg), width = rotation_fraction * T;
  Eigen::Matrix3d lab_from_body = rec.At(0).body.lab_from_body;
  // φ = φ̄ + (Φ/2) cos(2π t/T): t = 0 is the foremost position (start of the back sweep).
  // ψ = 90° + (90° − α_m) w(t): w = +1 in the back sweep (ψ = 180° − α_m, α = 180° − ψ),
  // −1 in the forth sweep (ψ = α_m); w ramps as sin(π (t − t_r)/width) across each reversal t_r.
  auto ramp = [width](double dt) {
    if (dt <= -0.5 * width) return -1.0;
    if (dt >= 0.5 * width) return 1.0;
    return std::sin(kPi * dt / width);
  };
  auto angles = [=](double t) {
    KinematicState k;
    k.t = t;
    k.body.lab_from_body = lab_from_body;
    double tau = std::fmod(t, T);
    if (tau < 0) tau += T;
    // Distance to the reversal at t = 0 (or T) and at T/2.
    const double d0 = tau < 0.5 * T ? tau : tau - T;
    const double w = tau < 0.25 * T || tau >= 0.75 * T ? ramp(d0) : -ramp(tau - 0.5 * T);
    for (WingState& s : k.wings) {
      s.phi = phi_mean + half_amp * std::cos(2 * kPi * t / T);
      s.theta = 0;
      s.psi = 0.5 * kPi + (0.5 * kPi - alpha) * w;
      s.dm = 0;
    }
    return k;
  };
  const double h = 1e-5 * T;
  c.kinematics = [angles, h](double t) { return WithDerivatives(angles, t, h); };
  c.advance_ratio = 0;
  return c;
}

RevolvingSpec InstantAtR2(const AeroCase& rec, Side side, double t) {
  const KinematicState s = rec.At(t);
  const WingAxes<double> ax = rec.WingAxesAt(side, s);
  const Eigen::Vector3d v = 1e-3 * rec.WingPointVelocity(side, t, rec.r2_mm, 0.0);  // m/s
  const Eigen::Vector3d v_perp = v - v.dot(ax.e_r) * ax.e_r;
  RevolvingSpec out;
  out.speed_r2_m_s = v_perp.norm();
  if (out.speed_r2_m_s > 0) {
    const double ca = std::min(1.0, std::abs(v_perp.dot(ax.e_c)) / out.speed_r2_m_s);
    out.alpha_rad = std::acos(ca);
  }
  return out;
}

AeroCase RevolvingCase(const AeroCase& rec, const RevolvingSpec& spec) {
  if (!(spec.speed_r2_m_s > 0))
    throw MakeError("aero: revolving case: the speed at r2 must be positive");
  AeroCase c = rec;
  c.name = "revolving";
  c.wings_present = {true, false};  // one wing, as in the seed (§4.3)
  c.beta_rad = 0;
  c.body_velocity_mm_s.setZero();
  const double omega = 1e3 * spec.speed_r2_m_s / rec.r2_mm;  // rad/s
  c.frequency_hz = omega / (2 * kPi);                         // one revolution per "cycle"
  const double psi = kPi - spec.alpha_rad;  // moving backward (φ decreasing): α = 180° − ψ
  const Eigen::Matrix3d lab_from_body = rec.At(0).body.lab_from_body;
  c.kinematics = [omega, psi, lab_from_body](double t) {
    KinematicState k;
    k.t = t;
    k.body.lab_from_body = lab_from_body;
    for (WingState& s : k.wings) {
      s.phi = -omega * t;
      s.phi_d = -omega;
      s.psi = psi;
    }
    return k;
  };
  return c;
}

}  // namespace wingbeat::aero
