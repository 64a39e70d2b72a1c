#include "core/analysis.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Dense>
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


// Raw angles of both wings at the stroke plane r->beta, and the tips in the insect frame.
void ComputeWingAngles(const KinematicSeries& series, const std::vector<WingSpanSeries>& spans,
                       const std::vector<std::vector<Eigen::Vector3d>>& chords,
                       double wing_length, AnalysisResult* r) {
  const size_t n = series.frames.size();
  for (int w = 0; w < 2; ++w) {
    WingAnalysis& wa = r->wings[w];
    for (AngleSeries* a : wa.Series()) a->raw.clear();
    wa.tip_insect_mm.clear();
    double psi_prev = NAN;
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d& e_r = spans[w].e_r[i];
      if (!e_r.allFinite()) {
        for (AngleSeries* a : wa.Series()) a->raw.push_back(NAN);
        wa.tip_insect_mm.push_back(Eigen::Vector3d::Constant(NAN));
        continue;
      }
      const WingAngles<double> ang =
          WingAnglesFromAxesInInsect<double>(e_r, chords[w][i], r->beta, wa.side);
      // Keep ψ on the branch of the fit's own value (and continuous frame to frame).
      const double psi_ref = std::isfinite(psi_prev) ? psi_prev : series.frames[i].Wing(wa.side).psi;
      const double psi = UnwrapNear(ang.psi, psi_ref);
      psi_prev = psi;
      wa.phi.raw.push_back(RadToDeg(ang.phi));
      wa.theta.raw.push_back(RadToDeg(ang.theta));
      wa.psi.raw.push_back(RadToDeg(psi));
      wa.dm_over_r.raw.push_back(series.frames[i].Wing(wa.side).d_max_mm / wing_length);
      wa.gamma.raw.push_back(RadToDeg(series.frames[i].Wing(wa.side).gamma));
      wa.tip_insect_mm.push_back(wing_length * e_r);
    }
  }
}

// Wingbeats of both wings from their raw φ (the first options.wingbeats of each).
void SegmentAll(const AnalysisOptions& options, AnalysisResult* r) {
  for (auto& wa : r->wings) {
    std::vector<double> phi_rad;
    for (double v : wa.phi.raw) phi_rad.push_back(DegToRad(v));
    wa.wingbeats = SegmentWingbeats(r->time_s, phi_rad, options.wingbeat_options);
    if (wa.wingbeats.empty())
      throw MakeError("analysis: no complete wingbeat of the ", SideName(wa.side),
                      " wing in frames ", r->frame.front(), "–", r->frame.back());
    if (options.wingbeats > 0 && static_cast<int>(wa.wingbeats.size()) > options.wingbeats)
      wa.wingbeats.resize(options.wingbeats);
  }
}

// Smooth representations over the analysed span: the selected one, or both.
void FitSmooth(const AnalysisOptions& options, bool both, AnalysisResult* r) {
  const bool fourier = both || options.smoothing == SmoothingMethod::kFourier;
  const bool spline = both || options.smoothing == SmoothingMethod::kSpline;
  const double t_begin = r->SpanBegin(), t_end = r->SpanEnd();
  for (auto& wa : r->wings)
    for (AngleSeries* a : wa.Series()) {
      std::vector<double> u, t, y;
      for (size_t i = 0; i < r->time_s.size(); ++i) {
        if (r->time_s[i] < t_begin - 1e-12 || r->time_s[i] > t_end + 1e-12) continue;
        u.push_back(r->PhaseAt(r->time_s[i]));
        t.push_back(r->time_s[i]);
        y.push_back(a->raw[i]);
      }
      if (fourier) a->fourier = FourierSeries::Fit(u, y, 1.0, 0.0, options.harmonics);
      if (spline) a->spline = PenalizedSpline::Fit(t, y);
    }
}

// Gauss–Newton step on the boundaries τ_0 … τ_K of the right wing's wingbeats (the phase map
// u(t) = k + (t − τ_k)/(τ_{k+1} − τ_k)) minimising Σ (y_i − F(u(t_i)))² over φ, θ, ψ of both
// wings, with the phase-Fourier templates F held fixed. Returns the largest change (s). Only
// for contiguous wingbeats; the overall shift is pinned later by RefineWingbeats (φ maximum).
double RegisterPhaseMap(AnalysisResult* r) {
  std::vector<Wingbeat>& beats = r->wings[0].wingbeats;
  const int nb = static_cast<int>(beats.size());
  for (int k = 0; k + 1 < nb; ++k)
    if (std::abs(beats[k].t_end - beats[k + 1].t_start) > 1e-12) return 0;  // a gap: leave it
  std::vector<double> tau(nb + 1);
  for (int k = 0; k < nb; ++k) tau[k] = beats[k].t_start;
  tau[nb] = beats.back().t_end;
  Eigen::MatrixXd jtj = Eigen::MatrixXd::Zero(nb + 1, nb + 1);
  Eigen::VectorXd jtr = Eigen::VectorXd::Zero(nb + 1);
  for (const auto& wa : r->wings)
    for (const AngleSeries* a : {&wa.phi, &wa.theta, &wa.psi}) {
      int k = 0;
      for (size_t i = 0; i < r->time_s.size(); ++i) {
        const double t = r->time_s[i];
        if (t < tau[0] || t > tau[nb] || !std::isfinite(a->raw[i])) continue;
        while (k + 1 < nb && t >= tau[k + 1]) ++k;
        const double period = tau[k + 1] - tau[k];
        const double s = (t - tau[k]) / period;
        const SmoothValue f = a->fourier.Evaluate(k + s);
        const double res = a->raw[i] - f.value;
        // ∂res/∂τ = −F'(u) ∂u/∂τ;  ∂u/∂τ_k = (s − 1)/P,  ∂u/∂τ_{k+1} = −s/P.
        const double g0 = -f.d1 * (s - 1) / period, g1 = f.d1 * s / period;
        jtj(k, k) += g0 * g0;
        jtj(k, k + 1) += g0 * g1;
        jtj(k + 1, k) += g0 * g1;
        jtj(k + 1, k + 1) += g1 * g1;
        jtr(k) += g0 * res;
        jtr(k + 1) += g1 * res;
      }
    }
  const double mean_period = (tau[nb] - tau[0]) / nb;
  for (int k = 0; k <= nb; ++k) jtj(k, k) += 1e-9 * jtj.diagonal().maxCoeff() + 1e-30;
  const Eigen::VectorXd step = -jtj.ldlt().solve(jtr);
  if (!step.allFinite()) return 0;
  double moved = 0;
  for (int k = 0; k <= nb; ++k) {
    const double d = std::clamp(step(k), -0.02 * mean_period, 0.02 * mean_period);
    tau[k] += d;
    moved = std::max(moved, std::abs(d));
  }
  for (int k = 0; k < nb; ++k)
    if (!(tau[k + 1] > tau[k])) return 0;
  for (int k = 0; k < nb; ++k) {
    beats[k].t_start = tau[k];
    beats[k].t_end = tau[k + 1];
  }
  return moved;
}

// The extremum of the smooth φ nearest t0 (within ±0.2 T): a fine scan, then Newton steps.
bool SmoothExtremum(const AnalysisResult& r, const AngleSeries& phi, double t0, double period,
                    bool maximum, double* t_ext, double* value_deg) {
  const double sign = maximum ? 1 : -1;
  double best_t = t0, best = -1e300;
  const int steps = 80;
  for (int k = -steps; k <= steps; ++k) {
    const double t = t0 + 0.2 * period * k / steps;
    const double v = sign * r.Smooth(phi, t).value;
    if (v > best) {
      best = v;
      best_t = t;
    }
  }
  const double h = 0.2 * period / steps;
  if (std::abs(best_t - t0) > 0.2 * period - 1.5 * h) return false;  // no interior extremum
  double t = best_t;
  for (int it = 0; it < 20; ++it) {
    const SmoothValue v = r.Smooth(phi, t);
    if (!(sign * v.d2 < 0)) break;
    const double step = std::clamp(-v.d1 / v.d2, -h, h);
    t += step;
    if (std::abs(step) < 1e-12 * period) break;
  }
  if (std::abs(t - best_t) > 1.5 * h) t = best_t;
  *t_ext = t;
  *value_deg = r.Smooth(phi, t).value;
  return true;
}

// Foremost and rearmost instants of every analysed wingbeat from the smooth φ. All refined from
// the current phase map first, then assigned (the map depends on the right wing's wingbeats).
// Returns the largest change of a wingbeat start (s).
// A φ extremum of one wingbeat from that wingbeat's own samples: the template's extremum (the
// smooth series at t0) plus the mean offset of the raw values from the template within ±3
// frames. The smooth series is one template for all wingbeats, so its extrema alone would give
// every wingbeat the same Φ and hide the beat-to-beat spread; a parabola through the raw values
// instead would be biased at a sharp, asymmetric peak. Falls back to the template's value when
// fewer than five samples are valid there.
double RawExtremumDeg(const AnalysisResult& r, const AngleSeries& phi, double t0,
                      double template_deg) {
  const size_t n = r.time_s.size();
  const double dt = n > 1 ? (r.time_s.back() - r.time_s.front()) / (n - 1) : 0;
  if (!(dt > 0)) return template_deg;
  double offset = 0;
  int count = 0;
  for (size_t i = 0; i < n; ++i) {
    if (std::abs(r.time_s[i] - t0) > 3.5 * dt || !std::isfinite(phi.raw[i])) continue;
    offset += phi.raw[i] - r.Smooth(phi, r.time_s[i]).value;
    ++count;
  }
  return count < 5 ? template_deg : template_deg + offset / count;
}

double RefineWingbeats(AnalysisResult* r) {
  std::vector<Wingbeat> refined[2];
  for (int w = 0; w < 2; ++w) {
    const WingAnalysis& wa = r->wings[w];
    for (const Wingbeat& b : wa.wingbeats) {
      Wingbeat nb = b;
      const double period = b.Period();
      double t = 0, v = 0;
      if (SmoothExtremum(*r, wa.phi, b.t_start, period, true, &t, &v)) {
        nb.t_start = t;
        nb.phi_max = DegToRad(v);
      }
      if (SmoothExtremum(*r, wa.phi, b.t_end, period, true, &t, &v)) nb.t_end = t;
      if (SmoothExtremum(*r, wa.phi, b.t_phi_min, period, false, &t, &v)) {
        nb.t_phi_min = t;
        nb.phi_min = DegToRad(v);
      }
      if (!(nb.t_end > nb.t_phi_min && nb.t_phi_min > nb.t_start)) nb = b;  // keep the sampled one
      refined[w].push_back(nb);
    }
  }
  double moved = 0;
  for (int w = 0; w < 2; ++w) {
    for (size_t k = 0; k < refined[w].size(); ++k)
      moved = std::max({moved, std::abs(refined[w][k].t_start - r->wings[w].wingbeats[k].t_start),
                        std::abs(refined[w][k].t_end - r->wings[w].wingbeats[k].t_end)});
    r->wings[w].wingbeats = refined[w];
  }
  return moved;
}

// The tip (X, Z) of a wing at time t from the smooth φ, θ (in the plane β), in its insect frame.
Eigen::Vector2d SmoothTip(const AnalysisResult& r, const WingAnalysis& wa, double beta,
                          double wing_length, double t) {
  const double phi = DegToRad(r.Smooth(wa.phi, t).value);
  const double theta = DegToRad(r.Smooth(wa.theta, t).value);
  const Eigen::Vector3d e_r = WingAxesInInsect<double>(phi, theta, 0.0, beta, wa.side).e_r;
  return wing_length * Eigen::Vector2d(e_r.x(), e_r.z());
}

// Each foremost (rearmost) position moved to the minimum (maximum) of the smooth X(t) within
// ±1.5 frame intervals (golden section), the tip point taken there.
void RefineTipExtremes(const AnalysisResult& r, double beta, double wing_length,
                       std::vector<TipExtreme>* extremes) {
  const size_t n = r.time_s.size();
  const double h = n > 1 ? (r.time_s.back() - r.time_s.front()) / (n - 1) : 0;
  for (TipExtreme& e : *extremes) {
    const WingAnalysis& wa = r.wings[e.wing];
    const double sign = e.foremost ? 1 : -1;
    auto f = [&](double t) { return sign * SmoothTip(r, wa, beta, wing_length, t).x(); };
    double a = e.t - 1.5 * h, b = e.t + 1.5 * h;
    for (int it = 0; it < 60; ++it) {
      const double c = b - 0.618034 * (b - a), d = a + 0.618034 * (b - a);
      if (f(c) < f(d)) b = d; else a = c;
    }
    const double t = 0.5 * (a + b);
    if (std::abs(t - e.t) > 1.45 * h) continue;  // no interior extremum: keep the sampled one
    e.t = t;
    e.xz = SmoothTip(r, wa, beta, wing_length, t);
  }
}

}  // namespace

void AnalysisOptions::Check() const {
  if (curve_points < 3) throw MakeError("analysis options: curve_points must be ≥ 3");
  if (!(nu_m2_s > 0)) throw MakeError("analysis options: nu must be positive");
  if (harmonics > 40) throw MakeError("analysis options: harmonics must be ≤ 40");
  wingbeat_options.Check();
}

std::string AnalysisResult::ConventionsNote(const std::string& origin) const {
  if (!UsesOldStrokePlane()) return {};
  return origin + " was written under " + kConventionsVersion1 +
         ": its angles are relative to the older stroke plane (through the maximum-phi "
         "positions); re-run 'wingbeat analyse' for the plane of Cheng & Sun (the extremes of X)";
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

namespace {

// Span and chord directions of each wing in its insect frame per frame (gaps as NaN); the
// frames' times, numbers and validity into r.
void WingDirections(const KinematicSeries& series, AnalysisResult* r,
                    std::vector<WingSpanSeries>* spans,
                    std::vector<std::vector<Eigen::Vector3d>>* chords) {
  spans->assign(2, WingSpanSeries());
  chords->assign(2, {});
  for (size_t i = 0; i < series.frames.size(); ++i) {
    const FrameKinematics& f = series.frames[i];
    r->time_s.push_back(f.time_s);
    r->frame.push_back(f.frame);
    r->valid.push_back(f.valid);
    for (int w = 0; w < 2; ++w) {
      const Side side = w == 0 ? Side::kRight : Side::kLeft;
      (*spans)[w].side = side;
      if (f.valid && f.Wing(side).valid) {
        const WingAxes<double> a = series.AxesInInsect(i, side);
        (*spans)[w].e_r.push_back(a.e_r);
        (*chords)[w].push_back(a.e_c);
      } else {
        (*spans)[w].e_r.push_back(Eigen::Vector3d::Constant(NAN));
        (*chords)[w].push_back(Eigen::Vector3d::Constant(NAN));
      }
    }
  }
  for (int w = 0; w < 2; ++w) {
    WingAnalysis& wa = r->wings[w];
    wa.side = (*spans)[w].side;
    wa.phi.name = "phi";
    wa.theta.name = "theta";
    wa.psi.name = "psi";
    wa.dm_over_r.name = "dm_over_R";
    wa.gamma.name = "gamma";
  }
}

// The wingbeats and smooth series at the current β: segmented, fitted, and (Fourier) the
// wingbeat boundaries registered to the template, since whole wingbeats of data time them, not
// a few samples at the peak (a phase-map error of 0.005 T is degrees at mid-stroke); then the
// wingbeat starts refined and refitted until they settle.
void SegmentAndSmooth(const AnalysisOptions& options, AnalysisResult* r) {
  SegmentAll(options, r);
  FitSmooth(options, /*both=*/false, r);
  if (options.smoothing == SmoothingMethod::kFourier) {
    for (int k = 0; k < 30; ++k) {
      const double moved = RegisterPhaseMap(r);
      FitSmooth(options, /*both=*/false, r);
      if (moved < 1e-6 * (r->SpanEnd() - r->SpanBegin()) / r->wings[0].wingbeats.size()) break;
    }
  }
  for (int k = 0; k < 8; ++k) {
    const double moved = RefineWingbeats(r);
    FitSmooth(options, /*both=*/false, r);
    if (moved < 1e-5 * (r->SpanEnd() - r->SpanBegin()) / r->wings[0].wingbeats.size()) break;
  }
}

// β: imposed, or §4's regression. The first estimate (EstimateStrokePlane) locates the
// foremost and rearmost positions in the samples; they are then refined on the smooth series
// (sub-frame exact for a clean record, where a polynomial through a few samples of an
// asymmetric peak is biased), the line is regressed again and the angles re-expressed. The
// positions do not depend on β; the loop only lets the smooth series settle in the new plane.
void StrokePlaneAndAngles(const KinematicSeries& series, const std::vector<WingSpanSeries>& spans,
                          const std::vector<std::vector<Eigen::Vector3d>>& chords,
                          double wing_length, const AnalysisOptions& options, AnalysisResult* r) {
  double beta = 0;
  if (options.stroke_plane_deg) {
    beta = DegToRad(*options.stroke_plane_deg);
  } else {
    r->stroke_plane = EstimateStrokePlane(r->time_s, spans, wing_length, options.wingbeats,
                                          options.wingbeat_options);
    beta = r->stroke_plane.beta;
  }
  const int max_iterations = options.stroke_plane_deg ? 1 : 12;
  for (int it = 1; it <= max_iterations; ++it) {
    r->beta = beta;
    ComputeWingAngles(series, spans, chords, wing_length, r);
    SegmentAndSmooth(options, r);
    if (options.stroke_plane_deg) break;
    RefineTipExtremes(*r, beta, wing_length, &r->stroke_plane.extremes);
    r->stroke_plane.tip_points_xz.clear();
    for (const TipExtreme& e : r->stroke_plane.extremes) r->stroke_plane.tip_points_xz.push_back(e.xz);
    r->stroke_plane.line = FitStrokePlaneLine(r->stroke_plane.tip_points_xz);
    r->stroke_plane.wingbeats = r->wings[0].wingbeats;
    const double change = std::abs(r->stroke_plane.line.beta - beta);
    beta = r->stroke_plane.line.beta;
    r->stroke_plane.beta = beta;
    if (change < 1e-9) break;  // the angles were computed at a β within 1e-9 rad of this one
  }
  FitSmooth(options, /*both=*/true, r);
}

// Φ of one wingbeat from its own samples (foremost at its start, rearmost inside it).
double BeatAmplitudeDeg(const AnalysisResult& r, const WingAnalysis& wa, const Wingbeat& b) {
  return RawExtremumDeg(r, wa.phi, b.t_start, RadToDeg(b.phi_max)) -
         RawExtremumDeg(r, wa.phi, b.t_phi_min, RadToDeg(b.phi_min));
}

// n and Φ per wing (mean ± s.d. over its wingbeats), and the mean ± s.d. curves over t/T of
// every series from the raw values of the analysed wingbeats.
void WingStatistics(const AnalysisOptions& options, AnalysisResult* r) {
  for (auto& wa : r->wings) {
    std::vector<double> freq, amp;
    for (const auto& b : wa.wingbeats) {
      freq.push_back(b.Frequency());
      amp.push_back(BeatAmplitudeDeg(*r, wa, b));
    }
    wa.frequency_hz = ComputeMeanStd(freq);
    wa.amplitude_deg = ComputeMeanStd(amp);
    for (AngleSeries* a : wa.Series()) {
      a->curve_mean.assign(options.curve_points, 0);
      a->curve_std.assign(options.curve_points, 0);
      for (int k = 0; k < options.curve_points; ++k) {
        const double frac = static_cast<double>(k) / (options.curve_points - 1);
        std::vector<double> values;
        for (const auto& b : wa.wingbeats)
          values.push_back(InterpolateAt(r->time_s, a->raw, b.t_start + frac * b.Period()));
        const MeanStd ms = ComputeMeanStd(values);
        a->curve_mean[k] = ms.mean;
        a->curve_std[k] = ms.std;
      }
    }
  }
}

// Body angles per frame, the mean body angle and the mean velocity (least-squares line
// through the positions) over the analysed span.
void BodyAnglesAndVelocity(const KinematicSeries& series, AnalysisResult* r) {
  const double t_begin = r->SpanBegin(), t_end = r->SpanEnd();
  Eigen::Matrix2d ata = Eigen::Matrix2d::Zero();
  Eigen::Matrix<double, 2, 3> atp = Eigen::Matrix<double, 2, 3>::Zero();
  std::vector<double> chi;
  for (const FrameKinematics& f : series.frames) {
    const BodyAngles<double> a =
        BodyAnglesFromPose<double>(f.world_from_body.RotationMatrix(), series.Up());
    const bool ok = f.valid;
    r->body.yaw_deg.push_back(ok ? RadToDeg(a.yaw) : NAN);
    r->body.body_angle_deg.push_back(ok ? RadToDeg(a.body_angle) : NAN);
    r->body.roll_deg.push_back(ok ? RadToDeg(a.roll) : NAN);
    r->body.position_mm.push_back(ok ? f.world_from_body.translation
                                     : Eigen::Vector3d::Constant(NAN));
    if (!ok || f.time_s < t_begin || f.time_s > t_end) continue;
    chi.push_back(RadToDeg(a.body_angle));
    const Eigen::Vector2d row(1, f.time_s - t_begin);
    ata += row * row.transpose();
    atp += row * f.world_from_body.translation.transpose();
  }
  if (ata(0, 0) < 2) throw MakeError("analysis: fewer than two valid body poses");
  r->body.velocity_mm_s = ata.ldlt().solve(atp).row(1).transpose();
  r->body.body_angle = ComputeMeanStd(chi);
}

// Smooth body motion (every valid frame, so it can be resampled anywhere in the recording);
// the yaw unwrapped first.
void SmoothBodyMotion(AnalysisResult* r) {
  std::vector<double> yaw_unwrapped;
  double prev = NAN;
  for (double y : r->body.yaw_deg) {
    if (!std::isfinite(y)) {
      yaw_unwrapped.push_back(NAN);
      continue;
    }
    const double u = std::isfinite(prev) ? RadToDeg(UnwrapNear(DegToRad(y), DegToRad(prev))) : y;
    yaw_unwrapped.push_back(u);
    prev = u;
  }
  for (int k = 0; k < 3; ++k) {
    std::vector<double> p;
    for (const auto& x : r->body.position_mm) p.push_back(x(k));
    r->body.position_spline[k] = PenalizedSpline::Fit(r->time_s, p);
  }
  r->body.yaw_spline = PenalizedSpline::Fit(r->time_s, yaw_unwrapped);
  r->body.body_angle_spline = PenalizedSpline::Fit(r->time_s, r->body.body_angle_deg);
  r->body.roll_spline = PenalizedSpline::Fit(r->time_s, r->body.roll_deg);
}

// n and Φ over both wings' wingbeats, and the flight numbers (§7).
void FlightSummary(const Morphology& morphology, double wing_length, const AnalysisOptions& options,
                   AnalysisResult* r) {
  std::vector<double> all_freq, all_amp;
  for (const auto& wa : r->wings)
    for (const auto& b : wa.wingbeats) {
      all_freq.push_back(b.Frequency());
      all_amp.push_back(BeatAmplitudeDeg(*r, wa, b));
    }
  r->frequency_hz = ComputeMeanStd(all_freq);
  r->amplitude_deg = ComputeMeanStd(all_amp);
  r->numbers = ComputeFlightNumbers(wing_length, morphology.wing.Area(),
                                    morphology.wing.RadiusOfGyration(), r->frequency_hz.mean,
                                    r->amplitude_deg.mean,
                                    r->body.velocity_mm_s.norm() * 1e-3, options.nu_m2_s);
}

}  // namespace

AnalysisResult Analyse(const KinematicSeries& series, const Morphology& morphology,
                       const AnalysisOptions& options) {
  options.Check();
  const size_t n = series.frames.size();
  if (n < 10) throw MakeError("analysis: ", n, " frames are too few (need several wingbeats)");
  AnalysisResult r;
  r.options = options;
  r.hinge_distance_mm = morphology.body.HingeDistance();
  const double wing_length = morphology.wing.WingLength();
  r.fits = series;
  if (!(r.fits.wing_length_mm > 0)) r.fits.wing_length_mm = wing_length;
  r.morphology = morphology;
  std::vector<WingSpanSeries> spans;
  std::vector<std::vector<Eigen::Vector3d>> chords;
  WingDirections(series, &r, &spans, &chords);
  StrokePlaneAndAngles(series, spans, chords, wing_length, options, &r);
  WingStatistics(options, &r);
  BodyAnglesAndVelocity(series, &r);
  SmoothBodyMotion(&r);
  FlightSummary(morphology, wing_length, options, &r);
  return r;
}

}  // namespace wingbeat
