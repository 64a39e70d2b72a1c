// Analysis math against analytic truth and the seed's Table 1: smoothing, wingbeats, stroke
// plane, flight numbers.

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "core/conventions.h"
#include "core/error.h"
#include "core/flight_numbers.h"
#include "core/smoothing.h"
#include "core/stroke_plane.h"
#include "core/wingbeats.h"

namespace wingbeat {
namespace {

constexpr double kFps = 10000, kFreq = 361;

// φ(t) in degrees: foremost (max) at t = 0, three harmonics, and its derivatives.
SmoothValue PhiTruth(double t) {
  const double w = 2 * kPi * kFreq;
  SmoothValue v;
  v.value = 5 + 72 * std::cos(w * t) + 6 * std::cos(2 * w * t) + 3 * std::sin(3 * w * t);
  v.d1 = -72 * w * std::sin(w * t) - 12 * w * std::sin(2 * w * t) + 9 * w * std::cos(3 * w * t);
  v.d2 = -72 * w * w * std::cos(w * t) - 24 * w * w * std::cos(2 * w * t) -
         27 * w * w * std::sin(3 * w * t);
  return v;
}

struct NoisySeries {
  std::vector<double> t, y;
};
NoisySeries MakeNoisyPhi(int frames, double sigma_deg, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, sigma_deg);
  NoisySeries s;
  for (int i = 0; i < frames; ++i) {
    s.t.push_back(i / kFps);
    s.y.push_back(PhiTruth(i / kFps).value + noise(rng));
  }
  return s;
}

template <typename Smooth>
void ExpectAccurate(const Smooth& f, const NoisySeries& s, double value_tol_deg,
                    double d1_rel_tol, double d2_rel_tol) {
  double e0 = 0, e1 = 0, e2 = 0, r1 = 0, r2 = 0;
  int n = 0;
  for (double t : s.t) {
    if (t < 0.1 / kFreq || t > s.t.back() - 0.1 / kFreq) continue;  // ends matter less
    const SmoothValue v = f.Evaluate(t), truth = PhiTruth(t);
    e0 += std::pow(v.value - truth.value, 2);
    e1 += std::pow(v.d1 - truth.d1, 2);
    e2 += std::pow(v.d2 - truth.d2, 2);
    r1 += truth.d1 * truth.d1;
    r2 += truth.d2 * truth.d2;
    ++n;
  }
  EXPECT_LT(std::sqrt(e0 / n), value_tol_deg);
  EXPECT_LT(std::sqrt(e1 / r1), d1_rel_tol);
  EXPECT_LT(std::sqrt(e2 / r2), d2_rel_tol);
}

TEST(Smoothing, FourierBringsOneDegreeNoiseBelowPointFour) {
  const NoisySeries s = MakeNoisyPhi(170, 1.0, 1);
  const FourierSeries f = FourierSeries::Fit(s.t, s.y, 1 / kFreq, 0.0);
  EXPECT_GE(f.harmonics(), 3);  // GCV keeps the real harmonics
  EXPECT_LE(f.harmonics(), 6);  // and does not chase the noise
  ExpectAccurate(f, s, 0.4, 0.05, 0.10);
}

// A local smoother cannot reach the Fourier series' 0.4°: the third harmonic here has only
// 9 samples per cycle, so the spline must keep about N/4 degrees of freedom (error ≈ σ·√(1/4)).
// It is the alternative for non-periodic records; the test pins its measured accuracy.
TEST(Smoothing, SplineHalvesOneDegreeNoise) {
  const NoisySeries s = MakeNoisyPhi(170, 1.0, 2);
  const PenalizedSpline f = PenalizedSpline::Fit(s.t, s.y);
  ExpectAccurate(f, s, 0.6, 0.05, 0.25);
}

TEST(Smoothing, GapsAreSkippedNotZeros) {
  NoisySeries s = MakeNoisyPhi(170, 1.0, 3);
  for (int i = 40; i < 52; ++i) s.y[i] = std::nan("");
  const FourierSeries f = FourierSeries::Fit(s.t, s.y, 1 / kFreq, 0.0);
  ExpectAccurate(f, s, 0.5, 0.06, 0.12);
  // A short gap for the spline (a long one in a 160 000 °/s swing is a cubic's guess).
  NoisySeries g = MakeNoisyPhi(170, 1.0, 3);
  for (int i = 44; i < 48; ++i) g.y[i] = std::nan("");
  const PenalizedSpline p = PenalizedSpline::Fit(g.t, g.y);
  EXPECT_LT(std::abs(p.Evaluate(g.t[46]).value - PhiTruth(g.t[46]).value), 1.5);
}

TEST(Smoothing, FixedHarmonicsAndTooFewSamples) {
  const NoisySeries s = MakeNoisyPhi(170, 0.0, 4);
  const FourierSeries f = FourierSeries::Fit(s.t, s.y, 1 / kFreq, 0.0, 3);
  EXPECT_EQ(f.harmonics(), 3);
  EXPECT_NEAR(f.a()[1], 72, 1e-9);
  EXPECT_NEAR(f.b()[3], 3, 1e-9);
  EXPECT_THROW(FourierSeries::Fit({0, 1e-4}, {1, 2}, 1 / kFreq, 0.0, 3), Error);
}

TEST(Wingbeats, SegmentsNoisyPhiWithGaps) {
  NoisySeries s = MakeNoisyPhi(190, 1.0, 5);
  for (int i = 60; i < 64; ++i) s.y[i] = std::nan("");
  std::vector<double> phi_rad;
  for (double v : s.y) phi_rad.push_back(DegToRad(v));
  const auto beats = SegmentWingbeats(s.t, phi_rad);
  // 190 frames = 6.86 periods: maxima at 0 (the record's first frame: not a located maximum),
  // T, …, 6T, so five complete wingbeats.
  ASSERT_EQ(beats.size(), 5u);
  // The true maximum of PhiTruth is near t = k T (shifted slightly by the harmonics).
  double t_max = 0, best = -1e9;
  for (double t = -0.1 / kFreq; t < 0.1 / kFreq; t += 1e-8)
    if (PhiTruth(t).value > best) {
      best = PhiTruth(t).value;
      t_max = t;
    }
  for (size_t k = 0; k < beats.size(); ++k) {
    EXPECT_NEAR(beats[k].t_start, t_max + (k + 1) / kFreq, 0.2 / kFps);
    EXPECT_NEAR(beats[k].Frequency(), kFreq, 0.005 * kFreq);
    EXPECT_NEAR(RadToDeg(beats[k].phi_max), best, 1.5);  // one noisy peak (σ = 1°)
  }
  std::vector<double> amp;
  for (const auto& b : beats) amp.push_back(RadToDeg(b.Amplitude()));
  EXPECT_NEAR(ComputeMeanStd(amp).mean, best - [] {
    double lo = 1e9;
    for (double t = 0; t < 1 / kFreq; t += 1e-7) lo = std::min(lo, PhiTruth(t).value);
    return lo;
  }(), 0.5);
}

TEST(Wingbeats, DominantFrequency) {
  const NoisySeries s = MakeNoisyPhi(170, 2.0, 6);
  EXPECT_NEAR(DominantFrequency(s.t, s.y, 50, 2000), kFreq, 0.01 * kFreq);
}

// §4 on an analytic motion e_r(t) of period T: the tips at the minimum and the maximum of X in
// each of `beats` wingbeats (golden section about the given phases), regressed.
template <typename SpanFn>
double RuleBetaDeg(SpanFn e_r, double period, int beats, double fore_phase, double rear_phase) {
  std::vector<Eigen::Vector2d> points;
  for (int k = 1; k <= beats; ++k)
    for (double sign : {1.0, -1.0}) {
      auto f = [&](double t) { return sign * e_r(t).x(); };
      const double t0 = (k + (sign > 0 ? fore_phase : rear_phase)) * period;
      double a = t0 - 0.25 * period, b = t0 + 0.25 * period;
      for (int it = 0; it < 100; ++it) {
        const double c = b - 0.618034 * (b - a), d = a + 0.618034 * (b - a);
        if (f(c) < f(d)) b = d; else a = c;
      }
      const Eigen::Vector3d e = e_r(0.5 * (a + b));
      points.emplace_back(e.x(), e.z());
    }
  return RadToDeg(FitStrokePlaneLine(points).beta);
}

TEST(StrokePlane, RecoversTheRulesBetaFromSampledSpans) {
  for (double beta_deg : {-15.0, 0.0, 25.0, 60.0}) {
    const double beta = DegToRad(beta_deg);
    // Figure-eight deviation, zero at both φ extremes.
    const double phi_max = DegToRad(83.41187), phi_min = DegToRad(-61.77097);  // PhiTruth
    auto e_r = [&](double time, Side side) {
      const double phi = DegToRad(PhiTruth(time).value);
      const double theta = DegToRad(12) * (phi - phi_max) * (phi - phi_min) /
                           std::pow(0.5 * (phi_max - phi_min), 2);
      return WingAxesInInsect(phi, theta, 0.5, beta, side).e_r;
    };
    std::vector<double> t;
    WingSpanSeries right{Side::kRight, {}}, left{Side::kLeft, {}};
    for (int i = 0; i < 200; ++i) {
      t.push_back(i / kFps);
      right.e_r.push_back(e_r(i / kFps, Side::kRight));
      left.e_r.push_back(e_r(i / kFps, Side::kLeft));
    }
    right.e_r[77] = Eigen::Vector3d::Constant(std::nan(""));  // a flagged frame
    const StrokePlaneResult r = EstimateStrokePlane(t, {right, left}, 0.61);
    const double reference = RuleBetaDeg([&](double time) { return e_r(time, Side::kRight); },
                                         1 / kFreq, 6, 0.0, 0.5);
    EXPECT_NEAR(RadToDeg(r.beta), reference, 0.05) << "beta " << beta_deg;
    EXPECT_NEAR(reference, beta_deg, 5.0);  // the deviation tilts the line, but not far
    EXPECT_EQ(r.wingbeats.size(), 6u);
    EXPECT_EQ(r.tip_points_xz.size(), 24u);
  }
}

// §4 takes the foremost and rearmost positions as the extremes of X, not of φ. Here θ is
// θ₀ + θ₁ sin ωt while φ peaks at ωt = 0, π: the deviation moves the tip's extremes of X away
// from the φ extremes. β must match the rule evaluated on the analytic motion (dense sampling,
// golden section) and differ from the maximum-φ line.
TEST(StrokePlane, ForemostIsTheMinimumOfXNotTheMaximumOfPhi) {
  const double w = 2 * kPi * kFreq, r = 0.6;
  auto e_r = [&](double time) {
    const double phi = DegToRad(10 + 70 * std::cos(w * time));
    const double theta = DegToRad(15 + 25 * std::sin(w * time));
    return WingAxesInInsect(phi, theta, 0.0, 0.0, Side::kRight).e_r;
  };
  const double period = 1 / kFreq;
  std::vector<Eigen::Vector2d> at_phi_extremes;
  for (int k = 1; k <= 6; ++k)
    for (double phase : {0.0, 0.5}) {
      const Eigen::Vector3d e = e_r((k + phase) * period);
      at_phi_extremes.emplace_back(e.x(), e.z());
    }
  const double beta_rule = RuleBetaDeg(e_r, period, 6, 0.0, 0.5);
  const double beta_phi = RadToDeg(FitStrokePlaneLine(at_phi_extremes).beta);
  EXPECT_GT(std::abs(beta_rule - beta_phi), 1.0);

  std::vector<double> t;
  WingSpanSeries right{Side::kRight, {}};
  for (int i = 0; i < 210; ++i) {
    t.push_back(i / kFps);
    right.e_r.push_back(e_r(i / kFps));
  }
  const StrokePlaneResult res = EstimateStrokePlane(t, {right}, r);
  EXPECT_NEAR(RadToDeg(res.beta), beta_rule, 0.05) << "max-phi line " << beta_phi;
  ASSERT_EQ(res.extremes.size(), 12u);
  EXPECT_TRUE(res.extremes[0].foremost);
  EXPECT_FALSE(res.extremes[1].foremost);
}

// Seed Table 1: R, S, n, Φ, r₂ = 0.64 R → Re, for all eight wasps. Re ∝ Φ n S (R cancels), and
// the table is consistent with one viscosity only near ν = 1.50e-5 m²/s (all eight within 3% for
// ν ∈ [1.498, 1.504]e-5): with CONVENTIONS' default 1.56e-5, EF5, EF6 and EF8 come out 4–6.5%
// low, more than the rounding of S to 0.01 mm² allows. So the seed used ν ≈ 1.5e-5.
TEST(FlightNumbers, ReynoldsMatchesSeedTable1) {
  struct Row { const char* id; double R, S, n, Phi, Re; };
  const Row rows[] = {{"EF1", 0.61, 0.14, 361, 144, 10.6}, {"EF2", 0.59, 0.13, 362, 149, 10.2},
                      {"EF3", 0.59, 0.13, 365, 146, 10.1}, {"EF4", 0.61, 0.14, 360, 148, 10.8},
                      {"EF5", 0.62, 0.14, 349, 145, 10.6}, {"EF6", 0.62, 0.14, 345, 142, 10.5},
                      {"EF7", 0.59, 0.13, 336, 141, 9.0},  {"EF8", 0.57, 0.12, 345, 149, 9.3}};
  for (const Row& r : rows) {
    const FlightNumbers f = ComputeFlightNumbers(r.R, r.S, 0.64 * r.R, r.n, r.Phi, 0, 1.50e-5);
    EXPECT_NEAR(f.reynolds / r.Re, 1.0, 0.03) << r.id << " Re=" << f.reynolds;
  }
}

TEST(FlightNumbers, AdvanceRatioAndReferenceScales) {
  const FlightNumbers f = ComputeFlightNumbers(0.61, 0.14, 0.39, 361, 144, 0.11, 1.56e-5);
  const double tip = 2 * DegToRad(144) * 361 * 0.61e-3;
  EXPECT_NEAR(f.mean_tip_speed_m_s, tip, 1e-12);
  EXPECT_NEAR(f.advance_ratio, 0.11 / tip, 1e-12);
  EXPECT_NEAR(f.reference_time_s * f.reference_velocity_m_s, 0.14 / 0.61 * 1e-3, 1e-15);
  EXPECT_THROW(ComputeFlightNumbers(0.61, 0.14, 0.39, 0, 144, 0, 1.56e-5), Error);
}

}  // namespace
}  // namespace wingbeat
