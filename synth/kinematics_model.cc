#include "synth/kinematics_model.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat::synth {
namespace {

constexpr double kTwoPi = 2.0 * kPi;
constexpr int kDenseSamples = 1024;

double SecondDerivative(const PeriodicCurve& c, double u) {
  double s = 0;
  for (int k = 1; k <= c.Harmonics(); ++k) {
    const double w = kTwoPi * k;
    s -= w * w * (c.cos_terms[k - 1] * std::cos(w * u) + c.sin_terms[k - 1] * std::sin(w * u));
  }
  return s;
}

// Periodic shape-preserving cubic Hermite interpolation (Fritsch–Carlson slopes): no overshoot
// between key-points, so a key-point maximum stays the maximum.
double PeriodicPchip(const std::vector<Eigen::Vector2d>& kp, const std::vector<double>& slopes,
                     double u) {
  const int n = static_cast<int>(kp.size());
  u -= std::floor(u);
  // Interval i: [kp[i].x, kp[i+1].x] with wrap-around.
  int i = n - 1;
  for (int j = 0; j < n; ++j) {
    if (u < kp[j].x()) {
      i = j - 1;
      break;
    }
  }
  double x0, x1, y0, y1, m0, m1;
  if (i < 0) {  // before the first key-point: the wrap interval from the last
    x0 = kp[n - 1].x() - 1.0;
    x1 = kp[0].x();
    y0 = kp[n - 1].y();
    y1 = kp[0].y();
    m0 = slopes[n - 1];
    m1 = slopes[0];
  } else {
    const int j = (i + 1) % n;
    x0 = kp[i].x();
    x1 = (j == 0) ? kp[0].x() + 1.0 : kp[j].x();
    y0 = kp[i].y();
    y1 = kp[j].y();
    m0 = slopes[i];
    m1 = slopes[j];
  }
  const double h = x1 - x0;
  const double s = (u - x0) / h;
  const double h00 = (1 + 2 * s) * (1 - s) * (1 - s), h10 = s * (1 - s) * (1 - s);
  const double h01 = s * s * (3 - 2 * s), h11 = s * s * (s - 1);
  return h00 * y0 + h10 * h * m0 + h01 * y1 + h11 * h * m1;
}

double RefineExtremum(const PeriodicCurve& c, double u) {
  for (int it = 0; it < 30; ++it) {
    const double d2 = SecondDerivative(c, u);
    if (std::abs(d2) < 1e-12) break;
    const double step = c.Derivative(u) / d2;
    u -= std::clamp(step, -1e-3, 1e-3);
    if (std::abs(step) < 1e-13) break;
  }
  return u - std::floor(u);
}

double DenseArgExtremum(const PeriodicCurve& c, bool maximum) {
  const int n = 4096;
  int best = 0;
  double best_v = c(0);
  for (int i = 1; i < n; ++i) {
    const double v = c(static_cast<double>(i) / n);
    if (maximum ? v > best_v : v < best_v) {
      best_v = v;
      best = i;
    }
  }
  return RefineExtremum(c, static_cast<double>(best) / n);
}

nlohmann::json CurveOrNull(const PeriodicCurve& c) { return c.ToJson(); }

PeriodicCurve CurveField(const nlohmann::json& j, const std::string& key, const std::string& o) {
  return PeriodicCurve::FromJson(RequireField(j, key, o), o + "." + key);
}

WingKinematics WingFromJson(const nlohmann::json& j, const std::string& o) {
  WingKinematics w;
  w.phi_deg = CurveField(j, "phi_deg", o);
  w.theta_deg = CurveField(j, "theta_deg", o);
  w.psi_deg = CurveField(j, "psi_deg", o);
  w.dm_over_r = j.contains("dm_over_R") ? CurveField(j, "dm_over_R", o) : PeriodicCurve{};
  w.gamma_deg = j.contains("gamma_deg") ? CurveField(j, "gamma_deg", o) : PeriodicCurve{};
  return w;
}

nlohmann::json WingToJson(const WingKinematics& w) {
  nlohmann::json j = {{"phi_deg", CurveOrNull(w.phi_deg)},
                      {"theta_deg", CurveOrNull(w.theta_deg)},
                      {"psi_deg", CurveOrNull(w.psi_deg)},
                      {"dm_over_R", CurveOrNull(w.dm_over_r)}};
  const bool folds = w.gamma_deg.mean != 0 || w.gamma_deg.Harmonics() > 0;
  if (folds) j["gamma_deg"] = CurveOrNull(w.gamma_deg);  // absent: no fold
  return j;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
PeriodicCurve PeriodicCurve::Constant(double value) {
  PeriodicCurve c;
  c.mean = value;
  return c;
}

PeriodicCurve PeriodicCurve::FromKeyPoints(std::vector<Eigen::Vector2d> kp, int harmonics) {
  if (kp.size() < 2) throw Error("periodic curve: at least two key-points are needed");
  if (harmonics < 1 || harmonics > 64)
    throw MakeError("periodic curve: harmonics must be in [1, 64], got ", harmonics);
  for (auto& p : kp) p.x() -= std::floor(p.x());
  std::sort(kp.begin(), kp.end(), [](const auto& a, const auto& b) { return a.x() < b.x(); });
  const int n = static_cast<int>(kp.size());
  for (int i = 0; i + 1 < n; ++i)
    if (kp[i + 1].x() - kp[i].x() < 1e-9)
      throw MakeError("periodic curve: two key-points at the same phase ", kp[i].x());
  // Secants of each interval (with wrap-around) and Fritsch–Carlson slopes at the key-points.
  std::vector<double> secant(n);
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    const double dx = (j == 0 ? kp[0].x() + 1.0 : kp[j].x()) - kp[i].x();
    secant[i] = (kp[j].y() - kp[i].y()) / dx;
  }
  std::vector<double> slopes(n);
  for (int i = 0; i < n; ++i) {
    const double a = secant[(i + n - 1) % n], b = secant[i];
    slopes[i] = (a * b <= 0) ? 0.0 : 2.0 * a * b / (a + b);
  }
  PeriodicCurve c;
  c.cos_terms.assign(harmonics, 0.0);
  c.sin_terms.assign(harmonics, 0.0);
  // Uniform samples: the least-squares Fourier fit is the discrete projection.
  for (int s = 0; s < kDenseSamples; ++s) {
    const double u = static_cast<double>(s) / kDenseSamples;
    const double v = PeriodicPchip(kp, slopes, u);
    c.mean += v / kDenseSamples;
    for (int k = 1; k <= harmonics; ++k) {
      c.cos_terms[k - 1] += 2.0 * v * std::cos(kTwoPi * k * u) / kDenseSamples;
      c.sin_terms[k - 1] += 2.0 * v * std::sin(kTwoPi * k * u) / kDenseSamples;
    }
  }
  return c;
}

double PeriodicCurve::operator()(double u) const {
  double s = mean;
  for (int k = 1; k <= Harmonics(); ++k)
    s += cos_terms[k - 1] * std::cos(kTwoPi * k * u) + sin_terms[k - 1] * std::sin(kTwoPi * k * u);
  return s;
}

double PeriodicCurve::Derivative(double u) const {
  double s = 0;
  for (int k = 1; k <= Harmonics(); ++k) {
    const double w = kTwoPi * k;
    s += w * (-cos_terms[k - 1] * std::sin(w * u) + sin_terms[k - 1] * std::cos(w * u));
  }
  return s;
}

PeriodicCurve PeriodicCurve::Shifted(double du) const {
  // a cos(w(u+du)) + b sin(w(u+du)) = (a cos wdu + b sin wdu) cos wu + (b cos wdu − a sin wdu) sin wu
  PeriodicCurve c = *this;
  for (int k = 1; k <= Harmonics(); ++k) {
    const double w = kTwoPi * k * du;
    const double a = cos_terms[k - 1], b = sin_terms[k - 1];
    c.cos_terms[k - 1] = a * std::cos(w) + b * std::sin(w);
    c.sin_terms[k - 1] = b * std::cos(w) - a * std::sin(w);
  }
  return c;
}

nlohmann::json PeriodicCurve::ToJson() const {
  return {{"fourier", {{"mean", mean}, {"cos", cos_terms}, {"sin", sin_terms}}}};
}

PeriodicCurve PeriodicCurve::FromJson(const nlohmann::json& j, const std::string& origin) {
  if (j.is_number()) return Constant(j.get<double>());
  if (!j.is_object())
    throw MakeError(origin, ": expected a number, {\"fourier\": …} or {\"keypoints\": …}");
  if (j.contains("fourier")) {
    const auto& f = j.at("fourier");
    const std::string fo = origin + ".fourier";
    PeriodicCurve c;
    c.mean = NumberOr(f, "mean", 0.0, fo);
    auto read = [&](const char* key) {
      std::vector<double> v;
      if (!f.contains(key)) return v;
      if (!f.at(key).is_array()) throw MakeError(fo, ".", key, ": expected an array of numbers");
      for (const auto& x : f.at(key)) {
        if (!x.is_number()) throw MakeError(fo, ".", key, ": expected numbers");
        v.push_back(x.get<double>());
      }
      return v;
    };
    c.cos_terms = read("cos");
    c.sin_terms = read("sin");
    const size_t n = std::max(c.cos_terms.size(), c.sin_terms.size());
    c.cos_terms.resize(n, 0.0);
    c.sin_terms.resize(n, 0.0);
    return c;
  }
  if (j.contains("keypoints")) {
    const auto& k = j.at("keypoints");
    if (!k.is_array()) throw MakeError(origin, ".keypoints: expected [[u, value], ...]");
    std::vector<Eigen::Vector2d> kp;
    for (const auto& p : k) {
      if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number())
        throw MakeError(origin, ".keypoints: each entry must be [u, value]");
      kp.emplace_back(p[0].get<double>(), p[1].get<double>());
    }
    const int harmonics = static_cast<int>(NumberOr(j, "harmonics", 8, origin));
    try {
      return FromKeyPoints(kp, harmonics);
    } catch (const Error& e) {
      throw MakeError(origin, ": ", e.what());
    }
  }
  throw MakeError(origin, ": expected \"fourier\" or \"keypoints\"");
}

// ---------------------------------------------------------------------------------------------
Eigen::Vector3d WingState::SurfacePoint(double xi, double eta, double wing_length) const {
  const double xb = std::clamp(xi, 0.0, wing_length);
  const Eigen::Vector3d w = FoldedWingCoordinates(fold, xi, eta);
  return base_W + w.x() * axes_W.e_r + w.y() * axes_W.e_c +
         (w.z() + BendingDisplacement(xb, wing_length, d_max_mm)) * axes_W.e_w;
}

void KinematicsModel::Check() const {
  if (!(frequency_hz > 0) || !std::isfinite(frequency_hz))
    throw MakeError("kinematics '", name, "': wingbeat frequency must be positive");
  if (!std::isfinite(stroke_plane_deg) || std::abs(stroke_plane_deg) > 90)
    throw MakeError("kinematics '", name, "': stroke-plane angle must be within ±90°");
  if (!(gravity_W.norm() > 0)) throw MakeError("kinematics '", name, "': gravity_W is zero");
  if (std::abs(body.body_angle_deg) >= 89.0)
    throw MakeError("kinematics '", name,
                    "': body angle must be within ±89° (the insect frame needs a horizontal x_b)");
}

BodyAngles<double> KinematicsModel::BodyAnglesAt(double time_s) const {
  const double u = Phase(time_s);
  BodyAngles<double> a;
  a.yaw = DegToRad(body.yaw_deg + body.yaw_rate_deg_s * time_s);
  a.body_angle = DegToRad(body.body_angle_deg + body.body_angle_oscillation_deg *
                                                    std::sin(kTwoPi * (u + body.body_angle_oscillation_phase)));
  a.roll = DegToRad(body.roll_deg);
  return a;
}

Rigid3d KinematicsModel::WorldFromBody(double time_s) const {
  const double u = Phase(time_s);
  const Eigen::Vector3d p = body.position_mm + body.velocity_mm_s * time_s +
                            body.oscillation_mm * std::sin(kTwoPi * (u + body.oscillation_phase));
  return Rigid3d(Eigen::Matrix3d(WorldFromBodyRotation(BodyAnglesAt(time_s), Up())), p);
}

InsectState KinematicsModel::Evaluate(double time_s, const Morphology& morphology) const {
  InsectState s;
  s.time_s = time_s;
  s.phase = Phase(time_s);
  s.world_from_body = WorldFromBody(time_s);
  const Eigen::Matrix3d r = s.world_from_body.RotationMatrix();
  s.world_from_insect = WorldFromInsectRotation<double>(r.col(0), Up());
  const double beta = DegToRad(stroke_plane_deg);
  const double wing_length = morphology.wing.WingLength();
  for (int i = 0; i < 2; ++i) {
    const Side side = i == 0 ? Side::kRight : Side::kLeft;
    const WingKinematics& k = Wing(side);
    WingState& w = s.wings[i];
    w.side = side;
    w.phi = DegToRad(k.phi_deg(s.phase));
    w.theta = DegToRad(k.theta_deg(s.phase));
    w.psi = DegToRad(k.psi_deg(s.phase));
    w.d_max_mm = k.dm_over_r(s.phase) * wing_length;
    w.gamma = DegToRad(k.gamma_deg(s.phase));
    w.fold = morphology.Fold(w.gamma);
    w.base_W = s.world_from_body *
               (side == Side::kRight ? morphology.body.right_hinge_b : morphology.body.left_hinge_b);
    const WingAxes<double> a = WingAxesInInsect(w.phi, w.theta, w.psi, beta, side);
    const Eigen::Matrix3d& m = s.world_from_insect;
    w.axes_W = {m * a.e_r, m * a.e_phi, m * a.e_n, m * a.e_c, m * a.e_w};
  }
  return s;
}

nlohmann::json KinematicsModel::ToJson() const {
  return {{"format", "wingbeat-synth-kinematics"},
          {"version", 1},
          {"conventions", kConventionsVersion},
          {"name", name},
          {"units", {{"angles", "deg"}, {"length", "mm"}, {"time", "s"},
                     {"curves", "functions of the wingbeat phase u = t/T (Fourier series)"}}},
          {"wingbeat_frequency_hz", frequency_hz},
          {"stroke_plane_deg", stroke_plane_deg},
          {"start_phase", start_phase},
          {"gravity_W", Vec3ToJson(gravity_W)},
          {"wings", {{"right", WingToJson(right)}, {"left", WingToJson(left)}}},
          {"body",
           {{"position_mm", Vec3ToJson(body.position_mm)},
            {"velocity_mm_s", Vec3ToJson(body.velocity_mm_s)},
            {"oscillation_mm", Vec3ToJson(body.oscillation_mm)},
            {"oscillation_phase", body.oscillation_phase},
            {"yaw_deg", body.yaw_deg},
            {"yaw_rate_deg_s", body.yaw_rate_deg_s},
            {"body_angle_deg", body.body_angle_deg},
            {"roll_deg", body.roll_deg},
            {"body_angle_oscillation_deg", body.body_angle_oscillation_deg},
            {"body_angle_oscillation_phase", body.body_angle_oscillation_phase}}}};
}

KinematicsModel KinematicsModel::FromJson(const nlohmann::json& j, const std::string& origin) {
  if (j.contains("format") && j.at("format") != "wingbeat-synth-kinematics")
    throw MakeError(origin, ": field 'format' is ", j.at("format").dump(),
                    ", expected \"wingbeat-synth-kinematics\"");
  KinematicsModel m;
  m.name = j.value("name", std::string("custom"));
  m.frequency_hz = RequireNumber(j, "wingbeat_frequency_hz", origin);
  m.stroke_plane_deg = NumberOr(j, "stroke_plane_deg", 0, origin);
  m.start_phase = NumberOr(j, "start_phase", 0, origin);
  if (j.contains("gravity_W")) m.gravity_W = RequireVector3(j, "gravity_W", origin);
  const auto& wings = RequireField(j, "wings", origin);
  m.right = WingFromJson(RequireField(wings, "right", origin + ".wings"), origin + ".wings.right");
  // The left wing defaults to the mirror image of the right (same angles, §5).
  m.left = wings.contains("left") ? WingFromJson(wings.at("left"), origin + ".wings.left") : m.right;
  if (j.contains("body")) {
    const auto& b = j.at("body");
    const std::string bo = origin + ".body";
    if (b.contains("position_mm")) m.body.position_mm = RequireVector3(b, "position_mm", bo);
    if (b.contains("velocity_mm_s")) m.body.velocity_mm_s = RequireVector3(b, "velocity_mm_s", bo);
    if (b.contains("oscillation_mm"))
      m.body.oscillation_mm = RequireVector3(b, "oscillation_mm", bo);
    m.body.oscillation_phase = NumberOr(b, "oscillation_phase", 0, bo);
    m.body.yaw_deg = NumberOr(b, "yaw_deg", 0, bo);
    m.body.yaw_rate_deg_s = NumberOr(b, "yaw_rate_deg_s", 0, bo);
    m.body.body_angle_deg = NumberOr(b, "body_angle_deg", 45, bo);
    m.body.roll_deg = NumberOr(b, "roll_deg", 0, bo);
    m.body.body_angle_oscillation_deg = NumberOr(b, "body_angle_oscillation_deg", 0, bo);
    m.body.body_angle_oscillation_phase = NumberOr(b, "body_angle_oscillation_phase", 0, bo);
  }
  try {
    m.Check();
  } catch (const Error& e) {
    throw MakeError(origin, ": ", e.what());
  }
  return m;
}

KinematicsModel KinematicsModel::Load(const std::filesystem::path& path) {
  return FromJson(ReadJsonFile(path), path.string());
}

void KinematicsModel::Save(const std::filesystem::path& path) const {
  WriteJsonFile(path, ToJson());
}

// ---------------------------------------------------------------------------------------------
double PhaseOfMaxPhi(const KinematicsModel& model, Side side) {
  return DenseArgExtremum(model.Wing(side).phi_deg, true);
}

double PhaseOfMinPhi(const KinematicsModel& model, Side side) {
  return DenseArgExtremum(model.Wing(side).phi_deg, false);
}

double StrokeAmplitudeDeg(const KinematicsModel& model, Side side) {
  const PeriodicCurve& phi = model.Wing(side).phi_deg;
  return phi(PhaseOfMaxPhi(model, side)) - phi(PhaseOfMinPhi(model, side));
}

double AdvanceRatio(const KinematicsModel& model, double wing_length) {
  // The oscillation averages out over a wingbeat; the mean velocity is the drift.
  const double amplitude = DegToRad(StrokeAmplitudeDeg(model, Side::kRight));
  return model.body.velocity_mm_s.norm() / (2.0 * amplitude * model.frequency_hz * wing_length);
}

namespace {

// Tip − base of one wing in its insect frame, (X, Z), at wingbeat phase u (§3–§5).
Eigen::Vector2d InsectTipXz(const KinematicsModel& model, Side side, double wing_length,
                            double u) {
  const WingKinematics& w = model.Wing(side);
  const Eigen::Vector3d e_r =
      WingAxesInInsect<double>(DegToRad(w.phi_deg(u)), DegToRad(w.theta_deg(u)), 0.0,
                               DegToRad(model.stroke_plane_deg), side)
          .e_r;
  return wing_length * Eigen::Vector2d(e_r.x(), e_r.z());
}

// Phase in [0, 1) of the minimum (maximum) of the tip's X: a dense scan, then golden section.
double PhaseOfTipExtremum(const KinematicsModel& model, Side side, double r, bool maximum) {
  const double sign = maximum ? -1 : 1;
  auto f = [&](double u) { return sign * InsectTipXz(model, side, r, u).x(); };
  const int n = 4096;
  int best = 0;
  for (int i = 1; i < n; ++i)
    if (f(static_cast<double>(i) / n) < f(static_cast<double>(best) / n)) best = i;
  double a = (best - 1.0) / n, b = (best + 1.0) / n;
  for (int it = 0; it < 80; ++it) {
    const double c = b - 0.618034 * (b - a), d = a + 0.618034 * (b - a);
    if (f(c) < f(d)) b = d; else a = c;
  }
  return 0.5 * (a + b);
}

}  // namespace

namespace {

// Fourier coefficients (mean, `harmonics` pairs) of uniform samples of one period.
PeriodicCurve FourierOfSamples(const std::vector<double>& v, int harmonics) {
  const int n = static_cast<int>(v.size());
  PeriodicCurve c;
  for (double x : v) c.mean += x / n;
  for (int k = 1; k <= harmonics; ++k) {
    double a = 0, b = 0;
    for (int i = 0; i < n; ++i) {
      a += 2.0 / n * v[i] * std::cos(kTwoPi * k * i / n);
      b += 2.0 / n * v[i] * std::sin(kTwoPi * k * i / n);
    }
    c.cos_terms.push_back(a);
    c.sin_terms.push_back(b);
  }
  return c;
}

// One wing's φ, θ, ψ re-expressed relative to the plane β (rad), ψ kept continuous.
WingKinematics WingInPlane(const KinematicsModel& m, Side side, double beta) {
  const WingKinematics& w = m.Wing(side);
  const int n = 2048, harmonics = 60;
  std::vector<double> phi(n), theta(n), psi(n);
  for (int i = 0; i < n; ++i) {
    const double u = static_cast<double>(i) / n;
    const WingAxes<double> a =
        WingAxesInInsect<double>(DegToRad(w.phi_deg(u)), DegToRad(w.theta_deg(u)),
                                 DegToRad(w.psi_deg(u)), DegToRad(m.stroke_plane_deg), side);
    const WingAngles<double> g = WingAnglesFromAxesInInsect<double>(a.e_r, a.e_c, beta, side);
    phi[i] = RadToDeg(g.phi);
    theta[i] = RadToDeg(g.theta);
    psi[i] = RadToDeg(UnwrapNear(g.psi, DegToRad(i ? psi[i - 1] : w.psi_deg(0.0))));
  }
  WingKinematics out = w;
  out.phi_deg = FourierOfSamples(phi, harmonics);
  out.theta_deg = FourierOfSamples(theta, harmonics);
  out.psi_deg = FourierOfSamples(psi, harmonics);
  return out;
}

}  // namespace

void AddFlingFold(KinematicsModel* model, double peak_deg) {
  if (!(peak_deg > 0 && peak_deg <= 90))
    throw MakeError("kinematics '", model->name, "': the fling fold must be in (0, 90] deg, got ",
                    peak_deg);
  for (Side side : {Side::kRight, Side::kLeft}) {
    const double u_c = PhaseOfMinPhi(*model, side);
    // Key-points relative to the clap; the flat part holds γ = 0 over the rest of the cycle.
    PeriodicCurve fold = PeriodicCurve::FromKeyPoints(
        {{0.0, 0.0}, {0.11, peak_deg}, {0.27, 0.0}, {0.6, 0.0}}, 24);
    const double start = u_c - 0.05;
    WingKinematics& w = side == Side::kRight ? model->right : model->left;
    w.gamma_deg = fold.Shifted(-start);
  }
}

HindwingBoundary DefaultHindwingBoundary(const Planform& planform) {
  const double r = planform.WingLength();
  HindwingBoundary h;
  for (auto [frac, point] : {std::pair{0.2, &h.a}, std::pair{0.85, &h.b}}) {
    double lo = 0, hi = 0;
    if (!planform.ChordAt(frac * r, &lo, &hi))
      throw MakeError("hindwing boundary: the planform has no chord at ", frac, " R");
    *point = Eigen::Vector2d(frac * r, lo + 0.55 * (hi - lo));
  }
  h.Check(planform, "default hindwing boundary");
  return h;
}

KinematicsModel InStrokePlane(const KinematicsModel& model, double beta_deg) {
  KinematicsModel m = model;
  m.right = WingInPlane(model, Side::kRight, DegToRad(beta_deg));
  m.left = WingInPlane(model, Side::kLeft, DegToRad(beta_deg));
  m.stroke_plane_deg = beta_deg;
  // Re-origin the phase at the right wing's maximum of φ in the new plane (§7).
  const double du = PhaseOfMaxPhi(m, Side::kRight);
  for (WingKinematics* w : {&m.right, &m.left})
    for (PeriodicCurve* c : w->Curves()) *c = c->Shifted(du);
  m.start_phase -= du;
  m.body.oscillation_phase += du;
  m.body.body_angle_oscillation_phase += du;
  return m;
}

double RegressionStrokePlaneDeg(const KinematicsModel& model, const Morphology& morphology,
                                int wingbeats) {
  const double r = morphology.wing.WingLength();
  std::vector<Eigen::Vector2d> xz;
  for (Side side : {Side::kRight, Side::kLeft}) {
    // The motion is periodic, so every wingbeat's foremost and rearmost tips are the same.
    const double u_fore = PhaseOfTipExtremum(model, side, r, false);
    const double u_rear = PhaseOfTipExtremum(model, side, r, true);
    for (int w = 0; w < wingbeats; ++w) {
      xz.push_back(InsectTipXz(model, side, r, u_fore + w));
      xz.push_back(InsectTipXz(model, side, r, u_rear + w));
    }
  }
  // Least-squares line Z = a + b X; anterior (−X) end higher means b < 0 and β > 0.
  double mx = 0, mz = 0;
  for (const auto& p : xz) {
    mx += p.x() / xz.size();
    mz += p.y() / xz.size();
  }
  double sxx = 0, sxz = 0;
  for (const auto& p : xz) {
    sxx += (p.x() - mx) * (p.x() - mx);
    sxz += (p.x() - mx) * (p.y() - mz);
  }
  return RadToDeg(std::atan(-sxz / sxx));
}

}  // namespace wingbeat::synth
