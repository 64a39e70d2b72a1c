// kinematics.json: AnalysisResult out and back in (see core/analysis.h and docs/formats.md).
// Everything the analysis holds is written — options, morphology, the per-frame input, the
// regressed stroke plane, wingbeats, raw angles at β, mean ± s.d. curves, the smooth
// representations as coefficients, body motion, flight numbers — so reading it back gives the
// same result (degree ↔ radian conversions aside, which round to the last bit). Derived views
// (smooth series sampled at the frames, the summary) are written for readers and recomputed.

#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "core/analysis.h"
#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat {
namespace {

constexpr int kAnalysisFormatVersion = 2;

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json VectorJson(const std::vector<double>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (double x : v) a.push_back(Num(x));
  return a;
}

nlohmann::json Vec3OrNull(const Eigen::Vector3d& v) {
  return v.allFinite() ? Vec3ToJson(v) : nlohmann::json(nullptr);
}

double ReadNum(const nlohmann::json& j, const std::string& key, const std::string& origin) {
  const auto& v = RequireField(j, key, origin);
  if (v.is_null()) return NAN;
  if (!v.is_number()) throw MakeError(origin, ": field '", key, "' must be a number or null");
  return v.get<double>();
}

int ReadInt(const nlohmann::json& j, const std::string& key, const std::string& origin) {
  const auto& v = RequireField(j, key, origin);
  if (!v.is_number_integer()) throw MakeError(origin, ": field '", key, "' must be an integer");
  return v.get<int>();
}

std::vector<double> ReadVector(const nlohmann::json& j, const std::string& key,
                               const std::string& origin) {
  const auto& v = RequireField(j, key, origin);
  if (!v.is_array()) throw MakeError(origin, ": field '", key, "' must be an array");
  std::vector<double> out;
  out.reserve(v.size());
  for (size_t i = 0; i < v.size(); ++i) {
    if (v[i].is_null()) {
      out.push_back(NAN);
    } else if (v[i].is_number()) {
      out.push_back(v[i].get<double>());
    } else {
      throw MakeError(origin, ": field '", key, "[", i, "]' must be a number or null");
    }
  }
  return out;
}

std::vector<Eigen::Vector3d> ReadVec3List(const nlohmann::json& j, const std::string& key,
                                          const std::string& origin) {
  const auto& v = RequireField(j, key, origin);
  if (!v.is_array()) throw MakeError(origin, ": field '", key, "' must be an array");
  std::vector<Eigen::Vector3d> out;
  for (size_t i = 0; i < v.size(); ++i) {
    if (v[i].is_null()) {
      out.push_back(Eigen::Vector3d::Constant(NAN));
      continue;
    }
    if (!v[i].is_array() || v[i].size() != 3 || !v[i][0].is_number() || !v[i][1].is_number() ||
        !v[i][2].is_number())
      throw MakeError(origin, ": field '", key, "[", i, "]' must be [x, y, z] or null");
    out.emplace_back(v[i][0].get<double>(), v[i][1].get<double>(), v[i][2].get<double>());
  }
  return out;
}

nlohmann::json Vec3ListJson(const std::vector<Eigen::Vector3d>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& x : v) a.push_back(Vec3OrNull(x));
  return a;
}

nlohmann::json MeanStdJson(const MeanStd& m) {
  return {{"mean", Num(m.mean)}, {"sd", Num(m.std)}, {"count", m.count}};
}
MeanStd ReadMeanStd(const nlohmann::json& j, const std::string& key, const std::string& origin) {
  const auto& m = RequireField(j, key, origin);
  const std::string o = origin + "." + key;
  return {ReadNum(m, "mean", o), ReadNum(m, "sd", o), ReadInt(m, "count", o)};
}

nlohmann::json WingbeatsJson(const std::vector<Wingbeat>& beats) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& b : beats)
    a.push_back({{"t_start_s", b.t_start},
                 {"t_end_s", b.t_end},
                 {"first_sample", b.first_sample},
                 {"last_sample", b.last_sample},
                 {"frequency_hz", b.Frequency()},
                 {"amplitude_deg", RadToDeg(b.Amplitude())},
                 {"phi_max_deg", RadToDeg(b.phi_max)},
                 {"phi_min_deg", RadToDeg(b.phi_min)},
                 {"t_phi_min_s", b.t_phi_min},
                 {"t_phi_min_over_T", (b.t_phi_min - b.t_start) / b.Period()}});
  return a;
}
std::vector<Wingbeat> ReadWingbeats(const nlohmann::json& j, const std::string& key,
                                    const std::string& origin) {
  const auto& a = RequireField(j, key, origin);
  if (!a.is_array()) throw MakeError(origin, ": field '", key, "' must be an array");
  std::vector<Wingbeat> out;
  for (size_t i = 0; i < a.size(); ++i) {
    const std::string o = origin + "." + key + "[" + std::to_string(i) + "]";
    Wingbeat b;
    b.t_start = RequireNumber(a[i], "t_start_s", o);
    b.t_end = RequireNumber(a[i], "t_end_s", o);
    if (!(b.t_end > b.t_start)) throw MakeError(o, ": t_end_s must be after t_start_s");
    b.first_sample = ReadInt(a[i], "first_sample", o);
    b.last_sample = ReadInt(a[i], "last_sample", o);
    b.phi_max = DegToRad(RequireNumber(a[i], "phi_max_deg", o));
    b.phi_min = DegToRad(RequireNumber(a[i], "phi_min_deg", o));
    b.t_phi_min = RequireNumber(a[i], "t_phi_min_s", o);
    out.push_back(b);
  }
  return out;
}

nlohmann::json FourierJson(const FourierSeries& f) {
  return {{"variable", "wingbeat phase u (period 1)"},
          {"period", f.period()},
          {"t0", f.t0()},
          {"a", f.a()},
          {"b", f.b()},
          {"harmonics", f.harmonics()},
          {"gcv", Num(f.gcv())},
          {"residual_rms", Num(f.residual_rms())}};
}
FourierSeries ReadFourier(const nlohmann::json& j, const std::string& origin) {
  std::vector<double> a = ReadVector(j, "a", origin), b = ReadVector(j, "b", origin);
  if (a.size() != b.size() || a.empty())
    throw MakeError(origin, ": 'a' and 'b' must be non-empty and of equal length");
  return FourierSeries(RequireNumber(j, "period", origin), RequireNumber(j, "t0", origin),
                       std::move(a), std::move(b), ReadNum(j, "gcv", origin),
                       ReadNum(j, "residual_rms", origin));
}

nlohmann::json SplineJson(const PenalizedSpline& s) {
  std::vector<double> c(s.coefficients().data(),
                        s.coefficients().data() + s.coefficients().size());
  return {{"variable", "time t (s)"},
          {"basis", "uniform cubic B-splines on [t_min, t_max]"},
          {"t_min", s.t_min()},
          {"t_max", s.t_max()},
          {"coefficients", c},
          {"lambda", Num(s.lambda())},
          {"effective_dof", Num(s.effective_dof())},
          {"residual_rms", Num(s.residual_rms())}};
}
PenalizedSpline ReadSpline(const nlohmann::json& j, const std::string& origin) {
  const std::vector<double> c = ReadVector(j, "coefficients", origin);
  Eigen::VectorXd coef = Eigen::Map<const Eigen::VectorXd>(c.data(), c.size());
  try {
    return PenalizedSpline::FromCoefficients(RequireNumber(j, "t_min", origin),
                                             RequireNumber(j, "t_max", origin), coef,
                                             ReadNum(j, "lambda", origin),
                                             ReadNum(j, "effective_dof", origin),
                                             ReadNum(j, "residual_rms", origin));
  } catch (const Error& e) {
    throw MakeError(origin, ": ", e.what());
  }
}

const char* SmoothingName(SmoothingMethod m) {
  return m == SmoothingMethod::kSpline ? "spline" : "fourier";
}

nlohmann::json OptionsJson(const AnalysisOptions& o) {
  return {{"wingbeats", o.wingbeats},
          {"harmonics", o.harmonics},
          {"smoothing", SmoothingName(o.smoothing)},
          {"curve_points", o.curve_points},
          {"nu_m2_s", o.nu_m2_s},
          {"stroke_plane_deg", o.stroke_plane_deg ? nlohmann::json(*o.stroke_plane_deg)
                                                  : nlohmann::json(nullptr)},
          {"wingbeat_options",
           {{"min_frequency_hz", o.wingbeat_options.min_frequency_hz},
            {"max_frequency_hz", o.wingbeat_options.max_frequency_hz},
            {"min_valid_fraction", o.wingbeat_options.min_valid_fraction}}}};
}
AnalysisOptions ReadOptions(const nlohmann::json& j, const std::string& origin) {
  AnalysisOptions o;
  o.wingbeats = ReadInt(j, "wingbeats", origin);
  o.harmonics = ReadInt(j, "harmonics", origin);
  const std::string sm = RequireString(j, "smoothing", origin);
  if (sm == "fourier") {
    o.smoothing = SmoothingMethod::kFourier;
  } else if (sm == "spline") {
    o.smoothing = SmoothingMethod::kSpline;
  } else {
    throw MakeError(origin, ": field 'smoothing' must be \"fourier\" or \"spline\", not \"", sm,
                    "\"");
  }
  o.curve_points = ReadInt(j, "curve_points", origin);
  o.nu_m2_s = RequireNumber(j, "nu_m2_s", origin);
  const double beta = ReadNum(j, "stroke_plane_deg", origin);
  if (std::isfinite(beta)) o.stroke_plane_deg = beta;
  const auto& w = RequireField(j, "wingbeat_options", origin);
  o.wingbeat_options.min_frequency_hz = RequireNumber(w, "min_frequency_hz", origin);
  o.wingbeat_options.max_frequency_hz = RequireNumber(w, "max_frequency_hz", origin);
  o.wingbeat_options.min_valid_fraction = RequireNumber(w, "min_valid_fraction", origin);
  o.Check();
  return o;
}

nlohmann::json NumbersJson(const FlightNumbers& f) {
  return {{"wing_length_mm", f.wing_length_mm},
          {"wing_area_mm2", f.wing_area_mm2},
          {"mean_chord_mm", f.mean_chord_mm},
          {"r2_mm", f.r2_mm},
          {"frequency_hz", f.frequency_hz},
          {"amplitude_deg", f.amplitude_deg},
          {"body_speed_m_s", f.body_speed_m_s},
          {"nu_m2_s", f.nu_m2_s},
          {"reference_velocity_m_s", f.reference_velocity_m_s},
          {"mean_tip_speed_m_s", f.mean_tip_speed_m_s},
          {"reynolds", f.reynolds},
          {"advance_ratio", f.advance_ratio},
          {"reference_time_s", f.reference_time_s}};
}
FlightNumbers ReadNumbers(const nlohmann::json& j, const std::string& o) {
  FlightNumbers f;
  f.wing_length_mm = RequireNumber(j, "wing_length_mm", o);
  f.wing_area_mm2 = RequireNumber(j, "wing_area_mm2", o);
  f.mean_chord_mm = RequireNumber(j, "mean_chord_mm", o);
  f.r2_mm = RequireNumber(j, "r2_mm", o);
  f.frequency_hz = RequireNumber(j, "frequency_hz", o);
  f.amplitude_deg = RequireNumber(j, "amplitude_deg", o);
  f.body_speed_m_s = RequireNumber(j, "body_speed_m_s", o);
  f.nu_m2_s = RequireNumber(j, "nu_m2_s", o);
  f.reference_velocity_m_s = RequireNumber(j, "reference_velocity_m_s", o);
  f.mean_tip_speed_m_s = RequireNumber(j, "mean_tip_speed_m_s", o);
  f.reynolds = RequireNumber(j, "reynolds", o);
  f.advance_ratio = RequireNumber(j, "advance_ratio", o);
  f.reference_time_s = RequireNumber(j, "reference_time_s", o);
  return f;
}

// γ = 0 throughout (a file from before the hindwing fold), with φ's gaps and span.
void FlatGamma(const AngleSeries& phi, int curve_points, AngleSeries* gamma) {
  gamma->raw.clear();
  for (double v : phi.raw) gamma->raw.push_back(std::isfinite(v) ? 0.0 : NAN);
  gamma->curve_mean.assign(curve_points, 0.0);
  gamma->curve_std.assign(curve_points, 0.0);
  gamma->fourier = FourierSeries(1.0, 0.0, {0.0}, {0.0});
  gamma->spline = PenalizedSpline::FromCoefficients(
      phi.spline.t_min(), phi.spline.t_max(), Eigen::VectorXd::Zero(phi.spline.coefficients().size()));
}

// One series of a wing (kinematics.json's wings.<side>.angles.<name>): `frames` raw values,
// the curves at `curve_points`, the smooth representations.
void ReadSeries(const nlohmann::json& angles, const std::string& origin, const std::string& wo,
                size_t frames, int curve_points, AngleSeries* a) {
  const std::string ao = wo + "." + a->name;
  const auto& aj = RequireField(angles, a->name, wo);
  a->raw = ReadVector(aj, "raw", ao);
  if (a->raw.size() != frames)
    throw MakeError(origin, ": ", ao + ".raw", " has ", a->raw.size(), " entries, expected ",
                    frames);
  a->curve_mean = ReadVector(aj, "mean_over_t_T", ao);
  a->curve_std = ReadVector(aj, "std_over_t_T", ao);
  if (static_cast<int>(a->curve_mean.size()) != curve_points ||
      a->curve_std.size() != a->curve_mean.size())
    throw MakeError(ao, ": mean/std curves must have options.curve_points entries");
  a->fourier = ReadFourier(RequireField(aj, "fourier_in_phase", ao), ao + ".fourier_in_phase");
  a->spline = ReadSpline(RequireField(aj, "spline_in_t", ao), ao + ".spline_in_t");
}

AngleSeries* AngleByName(WingAnalysis& w, const std::string& name) {
  for (AngleSeries* a : w.Series())
    if (a->name == name) return a;
  return nullptr;
}

// The stroke plane's foremost and rearmost positions (§4), as kinematics.json holds them.
nlohmann::json TipExtremesJson(const std::vector<TipExtreme>& extremes) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& e : extremes)
    out.push_back({{"wing", e.wing}, {"foremost", e.foremost}, {"t_s", e.t},
                   {"tip_xz_mm", {e.xz.x(), e.xz.y()}}});
  return out;
}

std::vector<TipExtreme> ReadTipExtremes(const nlohmann::json& ex, const std::string& origin) {
  if (!ex.is_array()) throw MakeError(origin, " must be an array");
  std::vector<TipExtreme> out;
  for (size_t i = 0; i < ex.size(); ++i) {
    const std::string eo = origin + "[" + std::to_string(i) + "]";
    TipExtreme e;
    e.wing = ReadInt(ex[i], "wing", eo);
    e.foremost = RequireField(ex[i], "foremost", eo).get<bool>();
    e.t = RequireNumber(ex[i], "t_s", eo);
    e.xz = RequireVector(ex[i], "tip_xz_mm", 2, eo);
    out.push_back(e);
  }
  return out;
}

}  // namespace

namespace {

// One angle's series: raw, the curve over t/T, its Fourier and spline fits, and the smooth
// value with its derivatives at the frames inside the analysed span (NaN outside).
nlohmann::json AngleSeriesJson(const AnalysisResult& r, const AngleSeries& a) {
  const size_t n = r.time_s.size();
  const double span_begin = r.SpanBegin(), span_end = r.SpanEnd();
  std::vector<double> v(n, NAN), d1(n, NAN), d2(n, NAN);
  for (size_t i = 0; i < n; ++i) {
    const double t = r.time_s[i];
    if (t < span_begin - 1e-12 || t > span_end + 1e-12) continue;
    const SmoothValue s = r.Smooth(a, t);
    v[i] = s.value;
    d1[i] = s.d1;
    d2[i] = s.d2;
  }
  return {{"unit", a.name != "dm_over_R" ? "deg" : "d_m/R"},
          {"raw", VectorJson(a.raw)},
          {"mean_over_t_T", VectorJson(a.curve_mean)},
          {"std_over_t_T", VectorJson(a.curve_std)},
          {"fourier_in_phase", FourierJson(a.fourier)},
          {"spline_in_t", SplineJson(a.spline)},
          {"smooth_at_frames",
           {{"method", SmoothingName(r.options.smoothing)},
            {"value", VectorJson(v)},
            {"d1_per_s", VectorJson(d1)},
            {"d2_per_s2", VectorJson(d2)}}}};
}

nlohmann::json WingsJson(const AnalysisResult& r) {
  nlohmann::json wings_json;
  for (const auto& wa : r.wings) {
    nlohmann::json angles;
    for (const AngleSeries* a : wa.Series()) angles[a->name] = AngleSeriesJson(r, *a);
    wings_json[SideName(wa.side)] = {{"wingbeats", WingbeatsJson(wa.wingbeats)},
                                     {"frequency_hz", MeanStdJson(wa.frequency_hz)},
                                     {"amplitude_deg", MeanStdJson(wa.amplitude_deg)},
                                     {"angles", angles},
                                     {"tip_insect_mm", Vec3ListJson(wa.tip_insect_mm)}};
  }
  return wings_json;
}

nlohmann::json StrokePlaneJson(const AnalysisResult& r) {
  const StrokePlaneResult& sp = r.stroke_plane;
  nlohmann::json tips = nlohmann::json::array();
  for (const auto& p : sp.tip_points_xz) tips.push_back({p.x(), p.y()});
  return {{"beta_deg", RadToDeg(r.beta)},
          {"imposed", r.options.stroke_plane_deg.has_value()},
          {"regressed_beta_deg", RadToDeg(sp.beta)},
          {"points", sp.tip_points_xz.size()},
          {"rms_distance_mm", sp.line.rms_distance},
          {"line",
           {{"centroid_xz_mm", {sp.line.centroid.x(), sp.line.centroid.y()}},
            {"direction_xz", {sp.line.direction.x(), sp.line.direction.y()}},
            {"beta_deg", RadToDeg(sp.line.beta)},
            {"rms_distance_mm", sp.line.rms_distance},
            {"num_points", sp.line.num_points}}},
          {"rule", "foremost and rearmost tip positions (minima and maxima of X), least squares "
                   "Z = a + bX, beta = atan(-b)"},
          {"tip_points_xz_mm", tips},
          {"extremes", TipExtremesJson(sp.extremes)},
          {"wingbeats", WingbeatsJson(sp.wingbeats)}};
}

nlohmann::json BodyJson(const AnalysisResult& r) {
  const BodyAnalysis& body = r.body;
  const size_t n = r.time_s.size();
  std::vector<Eigen::Vector3d> pos(n), vel(n);  // the smooth body motion at the frames
  for (size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      const SmoothValue s = body.position_spline[k].Evaluate(r.time_s[i]);
      pos[i](k) = s.value;
      vel[i](k) = s.d1;
    }
  return {{"yaw_deg", VectorJson(body.yaw_deg)},
          {"body_angle_deg", VectorJson(body.body_angle_deg)},
          {"roll_deg", VectorJson(body.roll_deg)},
          {"position_mm", Vec3ListJson(body.position_mm)},
          {"velocity_mm_s", Vec3ToJson(body.velocity_mm_s)},
          {"body_angle_mean_deg", Num(body.body_angle.mean)},
          {"body_angle", MeanStdJson(body.body_angle)},
          {"position_spline_mm", {SplineJson(body.position_spline[0]),
                                  SplineJson(body.position_spline[1]),
                                  SplineJson(body.position_spline[2])}},
          {"yaw_spline_deg", SplineJson(body.yaw_spline)},
          {"body_angle_spline_deg", SplineJson(body.body_angle_spline)},
          {"roll_spline_deg", SplineJson(body.roll_spline)},
          {"smooth_at_frames",
           {{"position_mm", Vec3ListJson(pos)}, {"velocity_mm_s", Vec3ListJson(vel)}}}};
}

nlohmann::json SummaryJson(const AnalysisResult& r) {
  const FlightNumbers& f = r.numbers;
  return {{"J", f.advance_ratio},
          {"n_hz", f.frequency_hz},
          {"n_sd_hz", Num(r.frequency_hz.std)},
          {"Phi_deg", f.amplitude_deg},
          {"Phi_sd_deg", Num(r.amplitude_deg.std)},
          {"wingbeats_per_wing", r.wings[0].wingbeats.size()},
          {"R_mm", f.wing_length_mm},
          {"S_mm2", f.wing_area_mm2},
          {"l_r_mm", r.hinge_distance_mm},
          {"mean_chord_mm", f.mean_chord_mm},
          {"r2_mm", f.r2_mm},
          {"r2_over_R", f.r2_mm / f.wing_length_mm},
          {"U_m_s", f.reference_velocity_m_s},
          {"mean_tip_speed_m_s", f.mean_tip_speed_m_s},
          {"Re", f.reynolds},
          {"nu_m2_s", f.nu_m2_s},
          {"beta_deg", RadToDeg(r.beta)},
          {"body_angle_deg", Num(r.body.body_angle.mean)},
          {"body_speed_m_s", f.body_speed_m_s}};
}

const nlohmann::json& UnitsJson() {
  static const nlohmann::json units = {
      {"length", "mm"}, {"time", "s"}, {"angles", "deg"}, {"angular_rate", "deg/s"},
      {"angular_acceleration", "deg/s^2"}, {"bending", "d_m / R"},
      {"bending_rate", "1/s"}, {"speed", "m/s (summary), mm/s (body)"},
      {"frequency", "Hz"}, {"area", "mm^2"}, {"viscosity", "m^2/s"}};
  return units;
}

}  // namespace

nlohmann::json AnalysisResult::ToJson() const {
  std::vector<double> t_over_T;
  const int cp = options.curve_points;
  for (int k = 0; k < cp; ++k) t_over_T.push_back(static_cast<double>(k) / (cp - 1));
  std::vector<bool> valid_copy = valid;
  return {{"format", "wingbeat-analysis"},
          {"version", kAnalysisFormatVersion},
          {"conventions", conventions.empty() ? kConventionsVersion : conventions},
          {"units", UnitsJson()},
          {"options", OptionsJson(options)},
          {"morphology", morphology.ToJson()},
          {"fits", fits.ToJson()},
          {"stroke_plane", StrokePlaneJson(*this)},
          {"analysed_span_s", {SpanBegin(), SpanEnd()}},
          {"frames", frame},
          {"time_s", time_s},
          {"valid", valid_copy},
          {"t_over_T", t_over_T},
          {"wings", WingsJson(*this)},
          {"body", BodyJson(*this)},
          {"frequency_hz", MeanStdJson(frequency_hz)},
          {"amplitude_deg", MeanStdJson(amplitude_deg)},
          {"hinge_distance_mm", hinge_distance_mm},
          {"numbers", NumbersJson(numbers)},
          {"summary", SummaryJson(*this)}};
}

namespace {

void CheckLength(size_t got, size_t n, const std::string& what) {
  if (got != n) throw MakeError(what, " has ", got, " entries, expected ", n);
}

void ReadFrames(const nlohmann::json& j, const std::string& origin, AnalysisResult* r) {
  r->time_s = ReadVector(j, "time_s", origin);
  const auto& frames = RequireField(j, "frames", origin);
  const auto& valid = RequireField(j, "valid", origin);
  const size_t n = r->time_s.size();
  if (!frames.is_array() || frames.size() != n || !valid.is_array() || valid.size() != n)
    throw MakeError(origin, ": 'frames', 'valid' and 'time_s' must be arrays of equal length");
  for (size_t i = 0; i < n; ++i) {
    if (!frames[i].is_number_integer() || !valid[i].is_boolean())
      throw MakeError(origin, ": frames[", i, "] must be an integer and valid[", i, "] a boolean");
    r->frame.push_back(frames[i].get<int>());
    r->valid.push_back(valid[i].get<bool>());
  }
}

void ReadStrokePlane(const nlohmann::json& plane, const std::string& po, AnalysisResult* r) {
  r->beta = DegToRad(RequireNumber(plane, "beta_deg", po));
  StrokePlaneResult& sp = r->stroke_plane;
  sp.beta = DegToRad(RequireNumber(plane, "regressed_beta_deg", po));
  const auto& line = RequireField(plane, "line", po);
  const std::string lo = po + ".line";
  sp.line.centroid = RequireVector(line, "centroid_xz_mm", 2, lo);
  sp.line.direction = RequireVector(line, "direction_xz", 2, lo);
  sp.line.beta = DegToRad(RequireNumber(line, "beta_deg", lo));
  sp.line.rms_distance = RequireNumber(line, "rms_distance_mm", lo);
  sp.line.num_points = ReadInt(line, "num_points", lo);
  const auto& tips = RequireField(plane, "tip_points_xz_mm", po);
  if (!tips.is_array()) throw MakeError(po, ": 'tip_points_xz_mm' must be an array");
  for (size_t i = 0; i < tips.size(); ++i) {
    if (!tips[i].is_array() || tips[i].size() != 2 || !tips[i][0].is_number() ||
        !tips[i][1].is_number())
      throw MakeError(po, ": tip_points_xz_mm[", i, "] must be [x, z]");
    sp.tip_points_xz.emplace_back(tips[i][0].get<double>(), tips[i][1].get<double>());
  }
  sp.wingbeats = ReadWingbeats(plane, "wingbeats", po);
  if (plane.contains("extremes"))  // absent in a version-1 file
    sp.extremes = ReadTipExtremes(plane.at("extremes"), po + ".extremes");
}

void ReadWing(const nlohmann::json& wj, const std::string& origin, const std::string& wo,
              size_t n, int curve_points, WingAnalysis* wa) {
  wa->wingbeats = ReadWingbeats(wj, "wingbeats", wo);
  if (wa->wingbeats.empty()) throw MakeError(wo, ": no wingbeats");
  wa->frequency_hz = ReadMeanStd(wj, "frequency_hz", wo);
  wa->amplitude_deg = ReadMeanStd(wj, "amplitude_deg", wo);
  wa->tip_insect_mm = ReadVec3List(wj, "tip_insect_mm", wo);
  CheckLength(wa->tip_insect_mm.size(), n, origin + ": " + wo + ".tip_insect_mm");
  wa->phi.name = "phi";
  wa->theta.name = "theta";
  wa->psi.name = "psi";
  wa->dm_over_r.name = "dm_over_R";
  wa->gamma.name = "gamma";
  const auto& angles = RequireField(wj, "angles", wo);
  for (const char* name : {"phi", "theta", "psi", "dm_over_R", "gamma"}) {
    AngleSeries* a = AngleByName(*wa, name);
    if (a == &wa->gamma && !angles.contains(name))  // written before the fold (§6b)
      FlatGamma(wa->phi, curve_points, a);
    else
      ReadSeries(angles, origin, wo + ".angles", n, curve_points, a);
  }
}

void ReadBody(const nlohmann::json& body, const std::string& origin, const std::string& bo,
              size_t n, BodyAnalysis* b) {
  b->yaw_deg = ReadVector(body, "yaw_deg", bo);
  b->body_angle_deg = ReadVector(body, "body_angle_deg", bo);
  b->roll_deg = ReadVector(body, "roll_deg", bo);
  b->position_mm = ReadVec3List(body, "position_mm", bo);
  CheckLength(b->yaw_deg.size(), n, origin + ": " + bo + ".yaw_deg");
  CheckLength(b->body_angle_deg.size(), n, origin + ": " + bo + ".body_angle_deg");
  CheckLength(b->roll_deg.size(), n, origin + ": " + bo + ".roll_deg");
  CheckLength(b->position_mm.size(), n, origin + ": " + bo + ".position_mm");
  b->velocity_mm_s = RequireVector3(body, "velocity_mm_s", bo);
  b->body_angle = ReadMeanStd(body, "body_angle", bo);
  const auto& ps = RequireField(body, "position_spline_mm", bo);
  if (!ps.is_array() || ps.size() != 3)
    throw MakeError(bo, ": 'position_spline_mm' must hold three splines (x, y, z)");
  for (int k = 0; k < 3; ++k)
    b->position_spline[k] =
        ReadSpline(ps[k], bo + ".position_spline_mm[" + std::to_string(k) + "]");
  b->yaw_spline = ReadSpline(RequireField(body, "yaw_spline_deg", bo), bo + ".yaw_spline_deg");
  b->body_angle_spline =
      ReadSpline(RequireField(body, "body_angle_spline_deg", bo), bo + ".body_angle_spline_deg");
  b->roll_spline = ReadSpline(RequireField(body, "roll_spline_deg", bo), bo + ".roll_spline_deg");
}

}  // namespace

AnalysisResult AnalysisResult::FromJson(const nlohmann::json& j, const std::string& origin) {
  if (!j.is_object() || j.value("format", std::string()) != "wingbeat-analysis")
    throw MakeError(origin, ": not a wingbeat analysis file (field 'format' must be "
                            "\"wingbeat-analysis\")");
  const int version = ReadInt(j, "version", origin);
  if (version != kAnalysisFormatVersion)
    throw MakeError(origin, ": analysis format version ", version, " cannot be read (this build "
                    "reads version ", kAnalysisFormatVersion, "; re-run 'wingbeat analyse')");
  AnalysisResult r;
  r.conventions = j.value("conventions", std::string());
  if (r.conventions != kConventionsVersion && r.conventions != kConventionsVersion1)
    throw MakeError(origin, ": field 'conventions' is not \"", kConventionsVersion, "\"");
  r.options = ReadOptions(RequireField(j, "options", origin), origin + ".options");
  r.morphology = Morphology::FromJson(RequireField(j, "morphology", origin), origin + ".morphology");
  r.fits = KinematicSeries::FromJson(RequireField(j, "fits", origin), origin + ".fits");
  ReadFrames(j, origin, &r);
  const size_t n = r.time_s.size();
  ReadStrokePlane(RequireField(j, "stroke_plane", origin), origin + ".stroke_plane", &r);
  const auto& wings = RequireField(j, "wings", origin);
  for (int w = 0; w < 2; ++w) {
    const Side side = w == 0 ? Side::kRight : Side::kLeft;
    r.wings[w].side = side;
    ReadWing(RequireField(wings, SideName(side), origin + ".wings"), origin,
             origin + ".wings." + SideName(side), n, r.options.curve_points, &r.wings[w]);
  }
  ReadBody(RequireField(j, "body", origin), origin, origin + ".body", n, &r.body);
  r.frequency_hz = ReadMeanStd(j, "frequency_hz", origin);
  r.amplitude_deg = ReadMeanStd(j, "amplitude_deg", origin);
  r.hinge_distance_mm = RequireNumber(j, "hinge_distance_mm", origin);
  r.numbers = ReadNumbers(RequireField(j, "numbers", origin), origin + ".numbers");
  return r;
}

AnalysisResult AnalysisResult::Load(const std::filesystem::path& path) {
  return FromJson(ReadJsonFile(path), path.string());
}

void AnalysisResult::Save(const std::filesystem::path& path) const { WriteJsonFile(path, ToJson()); }

std::string AnalysisResult::SummaryTable() const {
  char buf[1024];
  std::snprintf(buf, sizeof(buf),
                "%-7s %-14s %-14s %-7s %-8s %-7s %-6s | %-9s %-6s\n"
                "%-7.3f %6.1f +- %-5.1f %6.1f +- %-5.1f %-7.3f %-8.4f %-7.3f %-6.2f | %-9.2f %-6d\n",
                "J", "n (Hz)", "Phi (deg)", "R (mm)", "S (mm2)", "l_r(mm)", "Re", "beta(deg)",
                "beats", numbers.advance_ratio, frequency_hz.mean, frequency_hz.std,
                amplitude_deg.mean, amplitude_deg.std, numbers.wing_length_mm,
                numbers.wing_area_mm2, hinge_distance_mm, numbers.reynolds, RadToDeg(beta),
                static_cast<int>(wings[0].wingbeats.size()));
  return buf;
}

}  // namespace wingbeat
