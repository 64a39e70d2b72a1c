#include "core/analysis.h"

#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat {
namespace {

// Linear interpolation of a gappy series at time t (NaN if a neighbour is a gap).
double InterpolateAt(const std::vector<double>& t, const std::vector<double>& y, double time) {
  if (time < t.front() || time > t.back()) return NAN;
  size_t i = 0;
  while (i + 1 < t.size() && t[i + 1] < time) ++i;
  if (i + 1 >= t.size()) return y.back();
  const double u = (time - t[i]) / (t[i + 1] - t[i]);
  return (1 - u) * y[i] + u * y[i + 1];
}

nlohmann::json VectorJson(const std::vector<double>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (double x : v) a.push_back(std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr));
  return a;
}

}  // namespace

void AnalysisOptions::Check() const {
  if (curve_points < 3) throw MakeError("analysis options: curve_points must be ≥ 3");
  if (!(nu_m2_s > 0)) throw MakeError("analysis options: nu must be positive");
  if (harmonics > 40) throw MakeError("analysis options: harmonics must be ≤ 40");
  wingbeat_options.Check();
}

double AnalysisResult::PhaseAt(double t, double* du_dt) const {
  const auto& beats = wings[0].wingbeats;
  size_t k = 0;
  while (k + 1 < beats.size() && t >= beats[k].t_end) ++k;
  const Wingbeat& b = beats[k];
  if (du_dt) *du_dt = 1.0 / b.Period();
  return k + (t - b.t_start) / b.Period();
}

SmoothValue AnalysisResult::Smooth(const AngleSeries& a, double t) const {
  if (options.smoothing == SmoothingMethod::kSpline) return a.spline.Evaluate(t);
  double du_dt = 0;
  const double u = PhaseAt(t, &du_dt);
  SmoothValue v = a.fourier.Evaluate(u);
  v.d1 *= du_dt;
  v.d2 *= du_dt * du_dt;
  return v;
}

AnalysisResult Analyse(const KinematicSeries& series, const Morphology& morphology,
                       const AnalysisOptions& options) {
  options.Check();
  const size_t n = series.frames.size();
  if (n < 10) throw MakeError("analysis: ", n, " frames are too few (need several wingbeats)");
  AnalysisResult r;
  r.options = options;
  r.hinge_distance_mm = morphology.body.HingeDistance();
  const double wing_length = morphology.wing.WingLength();

  // Span and chord directions of each wing in its insect frame; gaps as NaN.
  std::vector<WingSpanSeries> spans(2);
  std::vector<std::vector<Eigen::Vector3d>> chords(2);
  for (size_t i = 0; i < n; ++i) {
    const FrameKinematics& f = series.frames[i];
    r.time_s.push_back(f.time_s);
    r.frame.push_back(f.frame);
    r.valid.push_back(f.valid);
    for (int w = 0; w < 2; ++w) {
      const Side side = w == 0 ? Side::kRight : Side::kLeft;
      spans[w].side = side;
      if (f.valid && f.Wing(side).valid) {
        const WingAxes<double> a = series.AxesInInsect(i, side);
        spans[w].e_r.push_back(a.e_r);
        chords[w].push_back(a.e_c);
      } else {
        spans[w].e_r.push_back(Eigen::Vector3d::Constant(NAN));
        chords[w].push_back(Eigen::Vector3d::Constant(NAN));
      }
    }
  }

  if (options.stroke_plane_deg) {
    r.beta = DegToRad(*options.stroke_plane_deg);
  } else {
    r.stroke_plane = EstimateStrokePlane(r.time_s, spans, wing_length, options.wingbeats,
                                         options.wingbeat_options);
    r.beta = r.stroke_plane.beta;
  }

  for (int w = 0; w < 2; ++w) {
    WingAnalysis& wa = r.wings[w];
    wa.side = spans[w].side;
    wa.phi.name = "phi";
    wa.theta.name = "theta";
    wa.psi.name = "psi";
    wa.dm_over_r.name = "dm_over_R";
    double psi_prev = NAN;
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d& e_r = spans[w].e_r[i];
      if (!e_r.allFinite()) {
        for (AngleSeries* a : {&wa.phi, &wa.theta, &wa.psi, &wa.dm_over_r}) a->raw.push_back(NAN);
        wa.tip_insect_mm.push_back(Eigen::Vector3d::Constant(NAN));
        continue;
      }
      const WingAngles<double> ang =
          WingAnglesFromAxesInInsect<double>(e_r, chords[w][i], r.beta, wa.side);
      // Keep ψ on the branch of the fit's own value (and continuous frame to frame).
      const double psi_ref = std::isfinite(psi_prev) ? psi_prev : series.frames[i].Wing(wa.side).psi;
      const double psi = UnwrapNear(ang.psi, psi_ref);
      psi_prev = psi;
      wa.phi.raw.push_back(RadToDeg(ang.phi));
      wa.theta.raw.push_back(RadToDeg(ang.theta));
      wa.psi.raw.push_back(RadToDeg(psi));
      wa.dm_over_r.raw.push_back(series.frames[i].Wing(wa.side).d_max_mm / wing_length);
      wa.tip_insect_mm.push_back(wing_length * e_r);
    }
    std::vector<double> phi_rad;
    for (double v : wa.phi.raw) phi_rad.push_back(DegToRad(v));
    wa.wingbeats = SegmentWingbeats(r.time_s, phi_rad, options.wingbeat_options);
    if (wa.wingbeats.empty())
      throw MakeError("analysis: no complete wingbeat of the ", SideName(wa.side),
                      " wing in frames ", r.frame.front(), "–", r.frame.back());
    if (options.wingbeats > 0 && static_cast<int>(wa.wingbeats.size()) > options.wingbeats)
      wa.wingbeats.resize(options.wingbeats);
    std::vector<double> freq, amp;
    for (const auto& b : wa.wingbeats) {
      freq.push_back(b.Frequency());
      amp.push_back(RadToDeg(b.Amplitude()));
    }
    wa.frequency_hz = ComputeMeanStd(freq);
    wa.amplitude_deg = ComputeMeanStd(amp);
  }

  // Smooth series over the analysed span, then mean ± s.d. curves over t/T.
  const double t_begin = r.wings[0].wingbeats.front().t_start;
  const double t_end = r.wings[0].wingbeats.back().t_end;
  for (auto& wa : r.wings) {
    for (AngleSeries* a : {&wa.phi, &wa.theta, &wa.psi, &wa.dm_over_r}) {
      std::vector<double> u, t, y;
      for (size_t i = 0; i < n; ++i) {
        if (r.time_s[i] < t_begin - 1e-12 || r.time_s[i] > t_end + 1e-12) continue;
        u.push_back(r.PhaseAt(r.time_s[i]));
        t.push_back(r.time_s[i]);
        y.push_back(a->raw[i]);
      }
      a->fourier = FourierSeries::Fit(u, y, 1.0, 0.0, options.harmonics);
      a->spline = PenalizedSpline::Fit(t, y);
      a->curve_mean.assign(options.curve_points, 0);
      a->curve_std.assign(options.curve_points, 0);
      for (int k = 0; k < options.curve_points; ++k) {
        const double frac = static_cast<double>(k) / (options.curve_points - 1);
        std::vector<double> values;
        for (const auto& b : wa.wingbeats)
          values.push_back(InterpolateAt(r.time_s, a->raw, b.t_start + frac * b.Period()));
        const MeanStd ms = ComputeMeanStd(values);
        a->curve_mean[k] = ms.mean;
        a->curve_std[k] = ms.std;
      }
    }
  }

  // Body angles per frame and the mean velocity (least-squares line through the positions).
  Eigen::Matrix2d ata = Eigen::Matrix2d::Zero();
  Eigen::Matrix<double, 2, 3> atp = Eigen::Matrix<double, 2, 3>::Zero();
  std::vector<double> chi;
  for (size_t i = 0; i < n; ++i) {
    const FrameKinematics& f = series.frames[i];
    const BodyAngles<double> a =
        BodyAnglesFromPose<double>(f.world_from_body.RotationMatrix(), series.Up());
    const bool ok = f.valid;
    r.body.yaw_deg.push_back(ok ? RadToDeg(a.yaw) : NAN);
    r.body.body_angle_deg.push_back(ok ? RadToDeg(a.body_angle) : NAN);
    r.body.roll_deg.push_back(ok ? RadToDeg(a.roll) : NAN);
    if (!ok || f.time_s < t_begin || f.time_s > t_end) continue;
    chi.push_back(RadToDeg(a.body_angle));
    const Eigen::Vector2d row(1, f.time_s - t_begin);
    ata += row * row.transpose();
    atp += row * f.world_from_body.translation.transpose();
  }
  if (ata(0, 0) < 2) throw MakeError("analysis: fewer than two valid body poses");
  r.body.velocity_mm_s = ata.ldlt().solve(atp).row(1).transpose();
  r.body.body_angle = ComputeMeanStd(chi);

  std::vector<double> all_freq, all_amp;
  for (const auto& wa : r.wings)
    for (const auto& b : wa.wingbeats) {
      all_freq.push_back(b.Frequency());
      all_amp.push_back(RadToDeg(b.Amplitude()));
    }
  r.frequency_hz = ComputeMeanStd(all_freq);
  r.amplitude_deg = ComputeMeanStd(all_amp);
  r.numbers = ComputeFlightNumbers(wing_length, morphology.wing.Area(),
                                   morphology.wing.RadiusOfGyration(), r.frequency_hz.mean,
                                   r.amplitude_deg.mean,
                                   r.body.velocity_mm_s.norm() * 1e-3, options.nu_m2_s);
  return r;
}

nlohmann::json AnalysisResult::ToJson() const {
  nlohmann::json wings_json;
  for (const auto& wa : wings) {
    nlohmann::json beats = nlohmann::json::array();
    for (const auto& b : wa.wingbeats)
      beats.push_back({{"t_start_s", b.t_start},
                       {"t_end_s", b.t_end},
                       {"frequency_hz", b.Frequency()},
                       {"amplitude_deg", RadToDeg(b.Amplitude())},
                       {"phi_max_deg", RadToDeg(b.phi_max)},
                       {"phi_min_deg", RadToDeg(b.phi_min)},
                       {"t_phi_min_over_T", (b.t_phi_min - b.t_start) / b.Period()}});
    nlohmann::json angles;
    for (const AngleSeries* a : {&wa.phi, &wa.theta, &wa.psi, &wa.dm_over_r}) {
      const bool is_angle = a->name != "dm_over_R";
      angles[a->name] = {
          {"unit", is_angle ? "deg" : "d_m/R"},
          {"raw", VectorJson(a->raw)},
          {"mean_over_t_T", VectorJson(a->curve_mean)},
          {"std_over_t_T", VectorJson(a->curve_std)},
          {"fourier_in_phase",
           {{"a", a->fourier.a()}, {"b", a->fourier.b()}, {"harmonics", a->fourier.harmonics()},
            {"residual_rms", a->fourier.residual_rms()}}}};
    }
    wings_json[SideName(wa.side)] = {
        {"wingbeats", beats},
        {"frequency_hz", {{"mean", wa.frequency_hz.mean}, {"sd", wa.frequency_hz.std}}},
        {"amplitude_deg", {{"mean", wa.amplitude_deg.mean}, {"sd", wa.amplitude_deg.std}}},
        {"angles", angles}};
  }
  nlohmann::json plane = {{"beta_deg", RadToDeg(beta)},
                          {"imposed", options.stroke_plane_deg.has_value()},
                          {"points", stroke_plane.tip_points_xz.size()},
                          {"rms_distance_mm", stroke_plane.line.rms_distance}};
  const FlightNumbers& f = numbers;
  return {{"format", "wingbeat-analysis"},
          {"version", 1},
          {"conventions", kConventionsVersion},
          {"units",
           {{"length", "mm"}, {"time", "s"}, {"angles", "deg"}, {"speed", "m/s"},
            {"bending", "d_m / R"}}},
          {"stroke_plane", plane},
          {"frames", frame},
          {"time_s", time_s},
          {"wings", wings_json},
          {"body",
           {{"yaw_deg", VectorJson(body.yaw_deg)},
            {"body_angle_deg", VectorJson(body.body_angle_deg)},
            {"roll_deg", VectorJson(body.roll_deg)},
            {"velocity_mm_s", Vec3ToJson(body.velocity_mm_s)},
            {"body_angle_mean_deg", body.body_angle.mean}}},
          {"summary",
           {{"J", f.advance_ratio},
            {"n_hz", f.frequency_hz},
            {"n_sd_hz", frequency_hz.std},
            {"Phi_deg", f.amplitude_deg},
            {"Phi_sd_deg", amplitude_deg.std},
            {"wingbeats_per_wing", wings[0].wingbeats.size()},
            {"R_mm", f.wing_length_mm},
            {"S_mm2", f.wing_area_mm2},
            {"l_r_mm", hinge_distance_mm},
            {"mean_chord_mm", f.mean_chord_mm},
            {"r2_mm", f.r2_mm},
            {"U_m_s", f.reference_velocity_m_s},
            {"mean_tip_speed_m_s", f.mean_tip_speed_m_s},
            {"Re", f.reynolds},
            {"nu_m2_s", f.nu_m2_s},
            {"beta_deg", RadToDeg(beta)}}}};
}

std::string AnalysisResult::SummaryTable() const {
  char buf[512];
  std::snprintf(buf, sizeof(buf),
                "%-6s %-12s %-12s %-7s %-8s %-7s %-6s %-6s\n"
                "%-6.3f %5.0f±%-6.0f %5.1f±%-6.1f %-7.3f %-8.4f %-7.3f %-6.1f %-6.1f\n",
                "J", "n (Hz)", "Phi (deg)", "R (mm)", "S (mm2)", "l_r", "Re", "beta",
                numbers.advance_ratio, frequency_hz.mean, frequency_hz.std, amplitude_deg.mean,
                amplitude_deg.std, numbers.wing_length_mm,
                numbers.wing_area_mm2, hinge_distance_mm, numbers.reynolds, RadToDeg(beta));
  return buf;
}

}  // namespace wingbeat
