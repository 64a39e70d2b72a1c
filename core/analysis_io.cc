#include "core/analysis_io.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat {
namespace {

constexpr int kNumSeries = 5;  // φ, θ, ψ, d_m/R, γ (WingAnalysis::Series)
const AngleSeries* Angles(const WingAnalysis& w, int k) { return w.Series()[k]; }
const char* kAngleNames[kNumSeries] = {"phi", "theta", "psi", "dm_over_R", "gamma"};
const char* kAngleUnits[kNumSeries] = {"deg", "deg", "deg", "", "deg"};
bool IsAngle(int k) { return kAngleUnits[k][0] != 0; }

bool InSpan(const AnalysisResult& r, double t) {
  return t >= r.SpanBegin() - 1e-12 && t <= r.SpanEnd() + 1e-12;
}

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace

std::string CsvNumber(double v) {
  if (!std::isfinite(v)) return "NaN";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.10g", v);
  return buf;
}

void WriteFramesCsv(const AnalysisResult& r, const std::filesystem::path& path) {
  std::ostringstream out;
  out << "frame,time_s,valid,phase,x_mm,y_mm,z_mm,yaw_deg,body_angle_deg,roll_deg";
  for (const auto& w : r.wings) {
    const std::string s = SideName(w.side);
    for (int k = 0; k < kNumSeries; ++k) {
      const std::string u = IsAngle(k) ? std::string("_") + kAngleUnits[k] : "";
      const std::string name = s + "_" + kAngleNames[k];
      out << "," << name << "_raw" << u << "," << name << "_smooth" << u << "," << name << "_d1"
          << (IsAngle(k) ? "_deg_s" : "_per_s") << "," << name << "_d2"
          << (IsAngle(k) ? "_deg_s2" : "_per_s2");
    }
  }
  out << "\n";
  for (size_t i = 0; i < r.time_s.size(); ++i) {
    const double t = r.time_s[i];
    const bool in = InSpan(r, t);
    out << r.frame[i] << "," << CsvNumber(t) << "," << (r.valid[i] ? 1 : 0) << ","
        << CsvNumber(in ? r.PhaseAt(t) : NAN);
    for (int k = 0; k < 3; ++k) out << "," << CsvNumber(r.body.position_mm[i](k));
    out << "," << CsvNumber(r.body.yaw_deg[i]) << "," << CsvNumber(r.body.body_angle_deg[i])
        << "," << CsvNumber(r.body.roll_deg[i]);
    for (const auto& w : r.wings)
      for (int k = 0; k < kNumSeries; ++k) {
        const AngleSeries& a = *Angles(w, k);
        const SmoothValue v = in ? r.Smooth(a, t) : SmoothValue{NAN, NAN, NAN};
        out << "," << CsvNumber(a.raw[i]) << "," << CsvNumber(v.value) << "," << CsvNumber(v.d1)
            << "," << CsvNumber(v.d2);
      }
    out << "\n";
  }
  WriteTextFileAtomically(path, out.str());
}

void WriteCurvesCsv(const AnalysisResult& r, const std::filesystem::path& path) {
  std::ostringstream out;
  out << "t_over_T";
  for (const auto& w : r.wings)
    for (int k = 0; k < kNumSeries; ++k) {
      const std::string u = IsAngle(k) ? std::string("_") + kAngleUnits[k] : "";
      const std::string name = std::string(SideName(w.side)) + "_" + kAngleNames[k];
      out << "," << name << "_mean" << u << "," << name << "_sd" << u;
    }
  out << "\n";
  const int cp = r.options.curve_points;
  for (int i = 0; i < cp; ++i) {
    out << CsvNumber(static_cast<double>(i) / (cp - 1));
    for (const auto& w : r.wings)
      for (int k = 0; k < kNumSeries; ++k) {
        const AngleSeries& a = *Angles(w, k);
        out << "," << CsvNumber(a.curve_mean[i]) << "," << CsvNumber(a.curve_std[i]);
      }
    out << "\n";
  }
  WriteTextFileAtomically(path, out.str());
}

ResampledKinematics ResampleSmooth(const AnalysisResult& r, double dt, double t0, double t1) {
  if (!(dt > 0) || !std::isfinite(dt)) throw MakeError("resampling: dt must be positive, got ", dt);
  const double b = r.SpanBegin(), e = r.SpanEnd();
  const double tol = 1e-9 * (e - b);
  if (!(t0 >= b - tol) || !(t1 <= e + tol) || !(t1 >= t0))
    throw MakeError("resampling: range [", t0, ", ", t1, "] s must lie inside the analysed span [",
                    b, ", ", e, "] s");
  const double count = std::floor((t1 - t0) / dt + 1e-9) + 1;
  if (count > 1e7) throw MakeError("resampling: ", count, " samples are too many (dt too small)");
  ResampledKinematics k;
  k.beta_deg = RadToDeg(r.beta);
  k.dt_s = dt;
  k.smoothing = r.options.smoothing == SmoothingMethod::kSpline ? "spline" : "fourier";
  k.mean_body_velocity_mm_s = r.body.velocity_mm_s;
  k.mean_chord_mm = r.numbers.mean_chord_mm;
  k.reference_velocity_m_s = r.numbers.reference_velocity_m_s;
  k.reference_time_s = r.numbers.reference_time_s;
  k.reynolds = r.numbers.reynolds;
  for (int w = 0; w < 2; ++w) k.wings[w].side = r.wings[w].side;
  const int n = static_cast<int>(count);
  for (int i = 0; i < n; ++i) {
    const double t = std::min(t0 + i * dt, e);
    k.time_s.push_back(t);
    k.phase.push_back(r.PhaseAt(t));
    for (int w = 0; w < 2; ++w) {
      const WingAnalysis& wa = r.wings[w];
      k.wings[w].phi.push_back(r.Smooth(wa.phi, t));
      k.wings[w].theta.push_back(r.Smooth(wa.theta, t));
      k.wings[w].psi.push_back(r.Smooth(wa.psi, t));
      k.wings[w].dm_over_r.push_back(r.Smooth(wa.dm_over_r, t));
      k.wings[w].gamma.push_back(r.Smooth(wa.gamma, t));
    }
    Eigen::Vector3d p, v;
    for (int c = 0; c < 3; ++c) {
      const SmoothValue s = r.body.position_spline[c].Evaluate(t);
      p(c) = s.value;
      v(c) = s.d1;
    }
    k.body_position_mm.push_back(p);
    k.body_velocity_mm_s.push_back(v);
    k.yaw_deg.push_back(r.body.yaw_spline.Evaluate(t).value);
    k.body_angle_deg.push_back(r.body.body_angle_spline.Evaluate(t).value);
    k.roll_deg.push_back(r.body.roll_spline.Evaluate(t).value);
  }
  return k;
}

nlohmann::json ResampledKinematics::ToJson() const {
  auto series = [](const std::vector<SmoothValue>& v, bool angle) {
    nlohmann::json value = nlohmann::json::array(), d1 = nlohmann::json::array(),
                   d2 = nlohmann::json::array();
    for (const auto& s : v) {
      value.push_back(Num(s.value));
      d1.push_back(Num(s.d1));
      d2.push_back(Num(s.d2));
    }
    return nlohmann::json{{"unit", angle ? "deg" : "d_m/R"},
                          {"value", value},
                          {"d1", d1},
                          {"d2", d2}};
  };
  nlohmann::json wings_json;
  for (const auto& w : wings)
    wings_json[SideName(w.side)] = {{"phi", series(w.phi, true)},
                                    {"theta", series(w.theta, true)},
                                    {"psi", series(w.psi, true)},
                                    {"dm_over_R", series(w.dm_over_r, false)},
                                    {"gamma", series(w.gamma, true)}};
  nlohmann::json pos = nlohmann::json::array(), vel = nlohmann::json::array();
  for (size_t i = 0; i < time_s.size(); ++i) {
    pos.push_back(Vec3ToJson(body_position_mm[i]));
    vel.push_back(Vec3ToJson(body_velocity_mm_s[i]));
  }
  return {{"format", "wingbeat-cfd-kinematics"},
          {"version", 1},
          {"conventions", kConventionsVersion},
          {"units",
           {{"time", "s"}, {"angles", "deg"}, {"d1", "per s"}, {"d2", "per s^2"},
            {"bending", "d_m / R"}, {"length", "mm"}, {"velocity", "mm/s"}}},
          {"note", "wing angles relative to the stroke plane beta_deg (CONVENTIONS §4-§5); "
                   "body = hinge midpoint in the world frame"},
          {"smoothing", smoothing},
          {"beta_deg", beta_deg},
          {"dt_s", dt_s},
          {"reference",
           {{"mean_chord_mm", mean_chord_mm},
            {"velocity_m_s", reference_velocity_m_s},
            {"time_s", reference_time_s},
            {"Re", reynolds}}},
          {"time_s", time_s},
          {"phase", phase},
          {"wings", wings_json},
          {"body",
           {{"position_mm", pos},
            {"velocity_mm_s", vel},
            {"mean_velocity_mm_s", Vec3ToJson(mean_body_velocity_mm_s)},
            {"yaw_deg", yaw_deg},
            {"body_angle_deg", body_angle_deg},
            {"roll_deg", roll_deg}}}};
}

void ResampledKinematics::SaveJson(const std::filesystem::path& path) const {
  WriteJsonFile(path, ToJson());
}

void ResampledKinematics::SaveCsv(const std::filesystem::path& path) const {
  std::ostringstream out;
  out << "time_s,phase";
  for (const auto& w : wings) {
    const std::string s = SideName(w.side);
    for (const char* a : {"phi", "theta", "psi"})
      out << "," << s << "_" << a << "_deg," << s << "_" << a << "_d1_deg_s," << s << "_" << a
          << "_d2_deg_s2";
    out << "," << s << "_dm_over_R," << s << "_dm_over_R_d1_per_s," << s << "_dm_over_R_d2_per_s2";
    out << "," << s << "_gamma_deg," << s << "_gamma_d1_deg_s," << s << "_gamma_d2_deg_s2";
  }
  out << ",x_mm,y_mm,z_mm,vx_mm_s,vy_mm_s,vz_mm_s,yaw_deg,body_angle_deg,roll_deg\n";
  for (size_t i = 0; i < time_s.size(); ++i) {
    out << CsvNumber(time_s[i]) << "," << CsvNumber(phase[i]);
    for (const auto& w : wings)
      for (const auto* v : {&w.phi, &w.theta, &w.psi, &w.dm_over_r, &w.gamma})
        out << "," << CsvNumber((*v)[i].value) << "," << CsvNumber((*v)[i].d1) << ","
            << CsvNumber((*v)[i].d2);
    for (int c = 0; c < 3; ++c) out << "," << CsvNumber(body_position_mm[i](c));
    for (int c = 0; c < 3; ++c) out << "," << CsvNumber(body_velocity_mm_s[i](c));
    out << "," << CsvNumber(yaw_deg[i]) << "," << CsvNumber(body_angle_deg[i]) << ","
        << CsvNumber(roll_deg[i]) << "\n";
  }
  WriteTextFileAtomically(path, out.str());
}

const char* TrackedPointName(int point) {
  static const char* names[kNumTrackedPoints] = {"right_wing_tip", "left_wing_tip",
                                                 "right_wing_base", "left_wing_base",
                                                 "head", "abdomen_tip"};
  if (point < 0 || point >= kNumTrackedPoints) return "?";
  return names[point];
}

TrackedPoints ComputeTrackedPoints(const KinematicSeries& series, const Morphology& morphology) {
  TrackedPoints out;
  if (series.frames.empty()) return out;
  int first = series.frames.front().frame, last = first;
  std::map<int, size_t> index;
  for (size_t i = 0; i < series.frames.size(); ++i) {
    const int f = series.frames[i].frame;
    first = std::min(first, f);
    last = std::max(last, f);
    if (!index.emplace(f, i).second)
      throw MakeError("tracked points: frame ", f, " appears twice in the series");
  }
  if (last - first > 10'000'000) throw MakeError("tracked points: frame range too large");
  const double r_len = morphology.wing.WingLength();
  const BodyMorphology& b = morphology.body;
  for (int f = first; f <= last; ++f) {
    std::array<Eigen::Vector3d, kNumTrackedPoints> row;
    row.fill(Eigen::Vector3d::Constant(NAN));
    const auto it = index.find(f);
    if (it != index.end() && series.frames[it->second].valid) {
      const size_t i = it->second;
      const FrameKinematics& fk = series.frames[i];
      const Rigid3d& wb = fk.world_from_body;
      row[kRightWingBase] = wb * b.right_hinge_b;
      row[kLeftWingBase] = wb * b.left_hinge_b;
      row[kHead] = wb * b.head_b;
      row[kAbdomenTip] = wb * b.abdomen_tip_b;
      const Eigen::Matrix3d world_from_insect = series.WorldFromInsect(i);
      for (Side s : {Side::kRight, Side::kLeft}) {
        if (!fk.Wing(s).valid) continue;
        const Eigen::Vector3d e_r = world_from_insect * series.AxesInInsect(i, s).e_r;
        const bool right = s == Side::kRight;
        row[right ? kRightWingTip : kLeftWingTip] =
            row[right ? kRightWingBase : kLeftWingBase] + r_len * e_r;
      }
    }
    out.frame.push_back(f);
    out.points_W.push_back(row);
  }
  return out;
}

void WriteDltdvXyzPts(const TrackedPoints& points, const std::filesystem::path& path) {
  std::ostringstream out;
  for (int p = 0; p < kNumTrackedPoints; ++p) {
    if (p) out << ",";
    out << "pt" << p + 1 << "_X,pt" << p + 1 << "_Y,pt" << p + 1 << "_Z";
  }
  out << "\n";
  for (const auto& row : points.points_W) {
    for (int p = 0; p < kNumTrackedPoints; ++p)
      for (int c = 0; c < 3; ++c) out << (p || c ? "," : "") << CsvNumber(row[p](c));
    out << "\n";
  }
  WriteTextFileAtomically(path, out.str());
}

}  // namespace wingbeat
