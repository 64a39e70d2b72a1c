#include "synth/presets.h"

#include <cmath>

#include "core/error.h"

namespace wingbeat::synth {
namespace {

// A paddle-shaped wing on a narrow stalk: chord c(s) (s = ξ/R) is a smooth maximum of a
// constant stalk width and an elliptical blade; the pitch axis runs at 20 % of the chord from
// the leading edge. Counter-clockwise in (ξ, η): leading edge base → tip, trailing edge back.
std::vector<Eigen::Vector2d> PaddleOutline(double r, double stalk, double blade_max,
                                           int samples) {
  const double centre = 0.62, half = 0.38, p = 6.0;
  auto chord = [&](double s) {
    const double e = 1.0 - std::pow((s - centre) / half, 2);
    const double blade = e > 0 ? blade_max * std::sqrt(e) : 0.0;
    // Taper the stalk to nothing at the tip so the tip is a single point.
    const double st = stalk * std::sqrt(std::max(0.0, 1.0 - s * s));
    return std::pow(std::pow(st, p) + std::pow(blade, p), 1.0 / p);
  };
  std::vector<Eigen::Vector2d> le, te;
  for (int i = 0; i <= samples; ++i) {
    const double s = 0.5 * (1.0 - std::cos(kPi * i / samples));  // dense at base and tip
    const double c = chord(s);
    le.emplace_back(s * r, -0.2 * c);
    te.emplace_back(s * r, 0.8 * c);
  }
  std::vector<Eigen::Vector2d> outline = le;  // ends with the tip (chord 0)
  for (int i = samples - 1; i >= 0; --i) outline.push_back(te[i]);
  return outline;
}

Planform EncarsiaPlanform() {
  const double r = 0.61, target_area = 0.14, stalk = 0.04;
  double blade = 0.37;
  for (int it = 0; it < 6; ++it) {  // area is nearly proportional to the blade chord
    const Planform p(PaddleOutline(r, stalk, blade, 64), "encarsia planform");
    blade *= target_area / p.Area();
  }
  return Planform(PaddleOutline(r, stalk, blade, 64), "encarsia planform");
}

void ShiftAll(KinematicsModel* m, double du) {
  for (WingKinematics* w : {&m->right, &m->left})
    for (PeriodicCurve* c : w->Curves()) *c = c->Shifted(du);
}

// Makes the key-point design exact where the conventions need it:
//  - the wingbeat starts at the maximum of φ (§7): re-phase so it sits at t/T = 0;
//  - Φ exactly `amplitude_deg`, scaling about φ_min (which sets the clap geometry);
//  - θ equal at the foremost and rearmost positions, so the §4 regression line through the
//    tip points is parallel to the stroke plane and the regression recovers β exactly.
void FinishWingbeat(KinematicsModel* m, double amplitude_deg) {
  ShiftAll(m, PhaseOfMaxPhi(*m, Side::kRight));
  PeriodicCurve& phi = m->right.phi_deg;
  const double lo = phi(PhaseOfMinPhi(*m, Side::kRight));
  const double k = amplitude_deg / StrokeAmplitudeDeg(*m, Side::kRight);
  phi.mean = lo + (phi.mean - lo) * k;
  for (double& a : phi.cos_terms) a *= k;
  for (double& b : phi.sin_terms) b *= k;
  ShiftAll(m, PhaseOfMaxPhi(*m, Side::kRight));  // (scaling keeps it, but be exact)
  const double u_min = PhaseOfMinPhi(*m, Side::kRight);
  PeriodicCurve& theta = m->right.theta_deg;
  if (theta.Harmonics() == 0) {
    theta.cos_terms = {0.0};
    theta.sin_terms = {0.0};
  }
  // θ += δ w(u), w(u) = (1 − cos 2π(u − u_min)) / (1 − cos 2π u_min): w(u_min) = 0, w(0) = 1.
  const double delta = theta(u_min) - theta(0.0);
  const double den = 1.0 - std::cos(2 * kPi * u_min);
  theta.mean += delta / den;
  theta.cos_terms[0] -= delta * std::cos(2 * kPi * u_min) / den;
  theta.sin_terms[0] -= delta * std::sin(2 * kPi * u_min) / den;
  m->left = m->right;
}

PeriodicCurve Curve(std::vector<Eigen::Vector2d> kp, int harmonics = 10) {
  return PeriodicCurve::FromKeyPoints(std::move(kp), harmonics);
}

}  // namespace

std::vector<std::string> PresetNames() { return {"encarsia", "hover"}; }

Preset MakePreset(const std::string& name) {
  Preset p;
  p.name = name;
  p.morphology = EncarsiaMorphology();
  p.appearance = EncarsiaAppearance();
  if (name == "encarsia") {
    p.description = "Encarsia formosa: rowing, dorsal clap and fling, slow ascent (Cheng & Sun)";
    p.kinematics = EncarsiaKinematics();
  } else if (name == "hover") {
    p.description = "E. formosa morphology with normal hovering kinematics (horizontal stroke plane)";
    p.kinematics = HoverKinematics();
  } else {
    throw MakeError("unknown synthetic preset '", name, "' (expected encarsia or hover)");
  }
  p.morphology.name = name;
  return p;
}

Morphology EncarsiaMorphology() {
  Morphology m;
  m.name = "encarsia";
  m.wing = EncarsiaPlanform();
  BodyMorphology& b = m.body;
  // Body frame B: x_b backward, y_b right, z_b dorsal; origin at the hinge midpoint (§2).
  b.head_b = {-0.24, 0, -0.04};
  b.abdomen_tip_b = {0.445, 0, -0.04};
  b.left_hinge_b = {0, -0.105, 0};  // l_r = 0.21 mm
  b.right_hinge_b = {0, 0.105, 0};
  auto ell = [](const char* name, Eigen::Vector3d c, Eigen::Vector3d s) {
    Ellipsoid e;
    e.name = name;
    e.center_b = c;
    e.semi_axes = s;
    return e;
  };
  b.ellipsoids = {ell("head", {-0.17, 0, -0.04}, {0.07, 0.12, 0.095}),
                  ell("thorax", {0.02, 0, -0.045}, {0.145, 0.11, 0.105}),
                  ell("abdomen", {0.27, 0, -0.05}, {0.175, 0.10, 0.085})};
  b.Check("encarsia morphology");
  return m;
}

InsectAppearance EncarsiaAppearance() {
  InsectAppearance a;
  // Legs hang below the thorax (−z_b, and backward so they hang roughly vertically at a body
  // angle near 50°); antennae are elbowed, from the front of the head.
  auto pair = [&](const char* name, std::vector<Eigen::Vector3d> pts, double radius) {
    for (double side : {1.0, -1.0}) {
      Appendage app;
      app.name = std::string(name) + (side > 0 ? "_right" : "_left");
      app.radius_mm = radius;
      for (const auto& p : pts) app.points_b.emplace_back(p.x(), side * p.y(), p.z());
      a.appendages.push_back(app);
    }
  };
  pair("foreleg", {{-0.06, 0.05, -0.13}, {-0.10, 0.15, -0.20}, {0.02, 0.19, -0.34}, {0.10, 0.20, -0.40}}, 0.007);
  pair("midleg", {{0.03, 0.06, -0.14}, {0.06, 0.19, -0.19}, {0.18, 0.24, -0.33}, {0.27, 0.25, -0.38}}, 0.007);
  pair("hindleg", {{0.10, 0.05, -0.13}, {0.18, 0.18, -0.20}, {0.36, 0.22, -0.30}, {0.48, 0.23, -0.33}}, 0.008);
  pair("antenna", {{-0.22, 0.03, 0.0}, {-0.30, 0.06, 0.07}, {-0.34, 0.09, 0.09}, {-0.46, 0.14, 0.06}, {-0.56, 0.18, 0.0}}, 0.0065);
  return a;
}

KinematicsModel EncarsiaKinematics() {
  KinematicsModel m;
  m.name = "encarsia";
  m.frequency_hz = 361;
  m.stroke_plane_deg = 25;
  // Phases t/T from the foremost position. Back sweep ("rowing", fast, downward and backward,
  // wing surface near horizontal: ψ ≈ 180° − β − AoA-ish ≈ 150°) 0 → 0.3; dorsal clap at the
  // rearmost position ≈ 0.45 (φ ≈ −100°: the tips meet over the midline, ψ ≈ 90°: the wings
  // stand face to face, dorsal surfaces together); the clapped wings rise (θ up to ≈ 35°),
  // then fling open (ψ 90° → 45°) ≈ 0.5 – 0.65; hover-like forth sweep (ψ ≈ 45°) to ≈ 0.9,
  // whose end swings up (θ ≈ 32°) while the wing supinates (ψ → 150°) for the next rowing.
  m.right.phi_deg = Curve({{0, 44}, {0.1, 22}, {0.2, -35}, {0.3, -80}, {0.36, -96},
                           {0.45, -100.5}, {0.52, -98}, {0.58, -86}, {0.65, -66}, {0.75, -30},
                           {0.85, 15}, {0.93, 38}});
  m.right.theta_deg = Curve({{0, 35}, {0.1, 20}, {0.2, 2}, {0.27, -5}, {0.33, 14}, {0.39, 29},
                             {0.45, 35}, {0.52, 45}, {0.6, 45}, {0.7, 32}, {0.8, 26},
                             {0.88, 33}, {0.94, 44}});
  m.right.psi_deg = Curve({{0, 120}, {0.08, 150}, {0.2, 155}, {0.3, 135}, {0.38, 100},
                           {0.45, 90}, {0.53, 88}, {0.6, 76}, {0.67, 58}, {0.75, 45},
                           {0.82, 42}, {0.88, 50}, {0.94, 80}});
  // Bending: large during rowing and clap-fling, small (slightly ventral) in the forth sweep.
  m.right.dm_over_r = Curve({{0, 0.03}, {0.08, 0.08}, {0.18, 0.12}, {0.3, 0.10}, {0.42, 0.09},
                             {0.5, 0.10}, {0.58, 0.10}, {0.66, 0.07}, {0.74, 0.03},
                             {0.8, -0.01}, {0.9, -0.02}});
  m.left = m.right;
  FinishWingbeat(&m, 144.0);
  BodyMotion& b = m.body;
  b.yaw_deg = 30;
  b.body_angle_deg = 58;
  b.roll_deg = 0;
  b.body_angle_oscillation_deg = 1.5;
  b.body_angle_oscillation_phase = 0.25;
  b.oscillation_mm = {0.002, 0.002, 0.005};
  b.oscillation_phase = 0.1;
  // Slow ascent, slightly forward: J = |v| / (2 Φ n R) = 0.055.
  const double j = 0.055, r = 0.61;
  const double speed = j * 2.0 * DegToRad(144.0) * m.frequency_hz * r;
  const double yaw = DegToRad(b.yaw_deg);
  const Eigen::Vector3d heading(std::cos(yaw), std::sin(yaw), 0);
  b.velocity_mm_s = speed * (0.25 * heading + Eigen::Vector3d::UnitZ()).normalized();
  m.Check();
  return m;
}

KinematicsModel HoverKinematics() {
  KinematicsModel m;
  m.name = "hover";
  m.frequency_hz = 361;
  m.stroke_plane_deg = 0;
  m.right.phi_deg = PeriodicCurve{0.0, {65.0}, {0.0}};              // Φ = 130°
  m.right.theta_deg = PeriodicCurve{0.0, {0.0, 4.0}, {0.0, 0.0}};   // shallow figure-of-eight
  // AoA 45° in mid-stroke (back sweep: 180° − ψ), rotation through 90° at each reversal.
  m.right.psi_deg = Curve({{0, 90}, {0.07, 130}, {0.25, 135}, {0.43, 130}, {0.5, 90},
                           {0.57, 50}, {0.75, 45}, {0.93, 50}}, 8);
  m.right.dm_over_r = PeriodicCurve{0.0, {0.0, 0.0}, {0.0, 0.015}};
  m.left = m.right;
  FinishWingbeat(&m, 130.0);
  m.body.yaw_deg = 30;
  m.body.body_angle_deg = 40;
  m.body.body_angle_oscillation_deg = 1.0;
  m.body.oscillation_mm = {0, 0, 0.003};
  m.Check();
  return m;
}

void CentreTrajectory(KinematicsModel* model, const Eigen::Vector3d& centre_W, double t0,
                      double t1) {
  const double tm = 0.5 * (t0 + t1);
  model->body.position_mm = centre_W - model->body.velocity_mm_s * tm;
}

void RigOptions::Check() const {
  if (width < 64 || height < 64 || width > 8192 || height > 8192)
    throw MakeError("rig: image size ", width, "x", height, " out of range [64, 8192]");
  if (!(std::abs(turn_deg) <= 180 && std::abs(tilt_deg) <= 30))
    throw MakeError("rig: turn ", turn_deg, " deg must be in [-180, 180] and tilt ", tilt_deg,
                    " deg in [-30, 30] (the top camera must stay above the insect)");
  if (!(pixel_size_mm >= 0.001 && pixel_size_mm <= 0.05))
    throw MakeError("rig: pixel size ", pixel_size_mm, " mm must be in [0.001, 0.05]");
  for (const CameraOffset& o : offsets)
    if (!(o.axis_turn_rad.norm() <= DegToRad(30) && std::abs(o.roll_deg) <= 45 &&
          o.aim_offset_mm.norm() <= 2))
      throw Error("rig: a camera offset exceeds 30 deg of turn, 45 deg of roll or 2 mm of aim");
}

CameraRig PresetRig(const RigOptions& options) {
  options.Check();
  struct Spec {
    const char* name;
    Eigen::Vector3d direction;  // from the view centre toward the camera
    Eigen::Vector3d up;
    double distance_mm, k1, p1, p2;
    Eigen::Vector2d pp_offset;
  };
  const Spec specs[3] = {
      {"cam1", {1, -0.07, 0.05}, {0, 0, 1}, 195, 1.8, 2e-3, -1e-3, {14, -9}},
      {"cam2", {0.06, 1, 0.04}, {0, 0, 1}, 210, -2.2, -1.5e-3, 2e-3, {-11, 7}},
      {"cam3", {-0.05, 0.07, 1}, {1, 0, 0}, 200, 1.2, 1e-3, 1e-3, {6, 12}},
  };
  CameraRig rig;
  rig.gravity_W = {0, 0, -1};
  const Eigen::Matrix3d turn =
      (Eigen::AngleAxisd(DegToRad(options.tilt_deg), Eigen::Vector3d::UnitX()) *
       Eigen::AngleAxisd(DegToRad(options.turn_deg), Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  for (int i = 0; i < 3; ++i) {
    Spec s = specs[i];
    const CameraOffset& off = options.offsets[i];
    s.direction = turn * s.direction;
    s.up = turn * s.up;
    if (off.axis_turn_rad.norm() > 0) {
      const Eigen::AngleAxisd r(off.axis_turn_rad.norm(), off.axis_turn_rad.normalized());
      s.direction = r * s.direction;
      s.up = r * s.up;
    }
    const Eigen::Vector3d aim = options.look_at_W + off.aim_offset_mm;
    const Eigen::Vector3d eye = aim + s.distance_mm * s.direction.normalized();
    const double f = s.distance_mm / options.pixel_size_mm;
    Rigid3d cam_from_world = LookAt(eye, aim, s.up);
    if (off.roll_deg != 0)  // about the optical axis (camera z)
      cam_from_world = Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(DegToRad(off.roll_deg),
                                                                    Eigen::Vector3d::UnitZ())),
                               Eigen::Vector3d::Zero()) *
                       cam_from_world;
    Camera c = Camera::Pinhole(s.name, options.width, options.height, f,
                               0.5 * (options.width - 1) + s.pp_offset.x(),
                               0.5 * (options.height - 1) + s.pp_offset.y(), cam_from_world);
    c.intrinsics[kFy] = f * 1.0004;  // square-ish pixels, not exactly
    c.intrinsics[kK1] = s.k1;
    c.intrinsics[kP1] = s.p1;
    c.intrinsics[kP2] = s.p2;
    rig.cameras.push_back(c);
  }
  return rig;
}

}  // namespace wingbeat::synth
