// The temporal refinement's prior (temporal_refinement.h): rows of P = Δ³ᵀΔ³. The conditional mean
// −Σ_{k≠i} P_ik x_k / P_ii must reproduce any quadratic sequence exactly (Δ³ annihilates it),
// at the ends of a run as well as inside; P is symmetric and its rows sum to zero. The roll's
// wingbeat mean (WingbeatMean) must remove a wingbeat-periodic error everywhere, keep a steady
// roll rate inside the run, and never reach across a gap.

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "core/truth_io.h"
#include "fitting/temporal_refinement.h"
#include "fitting/wingbeat_consistency.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

TEST(TemporalRefinement, InteriorRowIsTheSixthDifferenceStencil) {
  const std::array<double, 7> row = fitting::ThirdDifferenceRow(10, 30);
  const std::array<double, 7> expected = {-1, 6, -15, 20, -15, 6, -1};
  for (int d = 0; d < 7; ++d) EXPECT_DOUBLE_EQ(row[d], expected[d]) << "d = " << d - 3;
}

TEST(TemporalRefinement, RowsAreSymmetricSumToZeroAndStayInsideTheRun) {
  for (int n : {4, 5, 7, 12}) {
    for (int i = 0; i < n; ++i) {
      const std::array<double, 7> row = fitting::ThirdDifferenceRow(i, n);
      double sum = 0;
      for (int d = -3; d <= 3; ++d) {
        sum += row[d + 3];
        if (i + d < 0 || i + d >= n) {
          EXPECT_EQ(row[d + 3], 0) << "n " << n << " i " << i << " d " << d;
          continue;
        }
        EXPECT_DOUBLE_EQ(row[d + 3], fitting::ThirdDifferenceRow(i + d, n)[3 - d])
            << "n " << n << " i " << i << " d " << d;
      }
      EXPECT_NEAR(sum, 0, 1e-12) << "n " << n << " i " << i;
      EXPECT_GT(row[3], 0) << "n " << n << " i " << i;
    }
  }
  // The first sample of a run sits in one window only: weight 1, mean 3x₁ − 3x₂ + x₃.
  const std::array<double, 7> first = fitting::ThirdDifferenceRow(0, 9);
  EXPECT_DOUBLE_EQ(first[3], 1);
  EXPECT_DOUBLE_EQ(first[4], -3);
  EXPECT_DOUBLE_EQ(first[5], 3);
  EXPECT_DOUBLE_EQ(first[6], -1);
}

TEST(TemporalRefinement, ConditionalMeanReproducesQuadraticsButNotCubics) {
  const int n = 11;
  auto quadratic = [](int k) { return 2.0 - 0.7 * k + 0.3 * k * k; };
  auto cubic = [](int k) { return 0.05 * k * k * k; };
  for (int i = 0; i < n; ++i) {
    const std::array<double, 7> row = fitting::ThirdDifferenceRow(i, n);
    double mean_q = 0, mean_c = 0;
    for (int d = -3; d <= 3; ++d) {
      if (d == 0 || row[d + 3] == 0) continue;
      mean_q -= row[d + 3] * quadratic(i + d) / row[3];
      mean_c -= row[d + 3] * cubic(i + d) / row[3];
    }
    EXPECT_NEAR(mean_q, quadratic(i), 1e-9) << "i = " << i;
    // A cubic's third difference is constant, not zero: at the ends of the run the prior
    // pulls toward lower order (inside, the windows' contributions cancel).
    if (i == 0) {
      EXPECT_GT(std::abs(mean_c - cubic(i)), 0.1);
    }
  }
}

// A roll ramp plus a 5° error periodic over one wingbeat (11 samples, h = 5), in two runs of
// 30 and 12 samples split by one invalid sample.
TEST(TemporalRefinement, WingbeatMeanRemovesThePeriodicErrorAndKeepsTheRamp) {
  const int h = 5, period = 2 * h + 1;
  const double kPi = 3.14159265358979323846;
  std::vector<double> y, truth;
  std::vector<int> start, length;
  for (int i = 0; i < 43; ++i) {
    const double ramp = 0.002 * i;
    truth.push_back(ramp);
    y.push_back(i == 30 ? NAN : ramp + 0.087 * std::sin(2 * kPi * i / period + 0.4));
    start.push_back(i < 30 ? 0 : i == 30 ? -1 : 31);
    length.push_back(i < 30 ? 30 : i == 30 ? 0 : 12);
  }
  const std::vector<double> m = fitting::WingbeatMean(y, start, length, h);
  for (int i = 0; i < 30; ++i) {
    // Centred windows (h ≤ i < 30 − h): the ramp exactly. Shifted ones at the run's ends: the
    // periodic part still cancels; the ramp is off by its rate times the shift.
    const int shift = std::max(0, h - i) + std::max(0, i + h - 29);
    EXPECT_NEAR(m[i], truth[i] + (i < h ? 1 : -1) * 0.002 * shift, 1e-12) << "i " << i;
  }
  EXPECT_TRUE(std::isnan(m[30]));
  for (int i = 31; i < 43; ++i) {
    // The second run holds 12 ≥ 11 samples: its windows stay inside it.
    const int lo = std::clamp(i - h, 31, 42 - 2 * h);
    EXPECT_NEAR(m[i], 0.002 * (lo + h), 1e-12) << "i " << i;
  }
  // Angles near ±π are averaged across the cut, not through zero.
  std::vector<double> wrap(period);
  for (int i = 0; i < period; ++i) wrap[i] = i % 2 ? kPi - 0.01 : -kPi + 0.01;
  const std::vector<double> w = fitting::WingbeatMean(wrap, std::vector<int>(period, 0),
                                                      std::vector<int>(period, period), h);
  EXPECT_GT(std::abs(std::remainder(w[h], 2 * kPi)), kPi - 0.02);
  // NaN samples (frames whose roll is not trusted) are left out of the means and take their
  // window's mean of the rest; a window of NaN stays NaN.
  std::vector<double> gaps(3 * period, NAN);
  for (int i = 0; i < period; ++i) gaps[i] = i == 3 ? NAN : 0.01 * i;
  const std::vector<int> one_start(gaps.size(), 0), one_length(gaps.size(), int(gaps.size()));
  const std::vector<double> g = fitting::WingbeatMean(gaps, one_start, one_length, h);
  const double mean_without_3 = 0.01 * (period * (period - 1) / 2 - 3) / (period - 1);
  EXPECT_NEAR(g[0], mean_without_3, 1e-12);  // shifted to the run's start: samples 0…10
  EXPECT_NEAR(g[3], mean_without_3, 1e-12);  // a NaN sample takes the mean
  EXPECT_TRUE(std::isnan(g[2 * period + h]));  // nothing finite in its window
}

// The sample's truth (six and a half wingbeats at 10 000 fps, 27.7 frames each): the same
// phase of the other wingbeats reproduces every frame's wings, through the period's error
// (it is found by matching φ, not by counting frames), and a corrupted frame stands out by
// its corruption while its consensus stays the truth's.
TEST(WingbeatConsensus, TheOtherWingbeatsReproduceAPeriodicSeriesAndExposeACorruptedFrame) {
  const KinematicSeries truth =
      LoadSyntheticTruth(test::SourceDir() / "sample_frames" / "truth" / "truth.json");
  const std::vector<FrameKinematics>& frames = truth.frames;
  const double period = truth.frame_rate_hz / 361.0;  // the preset's frequency
  ASSERT_GT(frames.size(), 170u);
  double worst = 0, sum2 = 0;
  int n = 0;
  for (int i = 0; i < static_cast<int>(frames.size()); ++i) {
    FrameKinematics c;
    int beats = 0;
    // 4 % off the period: the alignment finds each wingbeat anyway.
    if (!fitting::WingbeatConsensus(frames, i, 1.04 * period, &c, &beats)) continue;
    EXPECT_GE(beats, 5) << "frame " << i;
    const double dev = fitting::WingbeatDeviationDeg(frames[i], c);
    worst = std::max(worst, dev);
    sum2 += dev * dev;
    ++n;
  }
  EXPECT_EQ(n, static_cast<int>(frames.size()));
  // Linear interpolation between frames where ψ turns fastest (the fling) costs a little.
  EXPECT_LT(worst, 2.0);
  EXPECT_LT(std::sqrt(sum2 / n), 0.8);  // measured 0.63° RMS, worst 1.27°

  std::vector<FrameKinematics> corrupted = frames;
  const int k = 66;  // t/T ≈ 0.18, the rowing
  corrupted[k].wings[0].psi += DegToRad(60);
  corrupted[k].wings[1].phi -= DegToRad(25);
  FrameKinematics c;
  ASSERT_TRUE(fitting::WingbeatConsensus(corrupted, k, period, &c));
  EXPECT_NEAR(fitting::WingbeatDeviationDeg(corrupted[k], c), 60, 3);
  EXPECT_LT(fitting::WingbeatDeviationDeg(frames[k], c), 3);
  // The body is the frame's own.
  EXPECT_EQ(c.world_from_body.translation, corrupted[k].world_from_body.translation);
  // One wingbeat later, the corrupted frame is one of the others: outvoted.
  ASSERT_TRUE(fitting::WingbeatConsensus(corrupted, k + 28, period, &c));
  EXPECT_LT(fitting::WingbeatDeviationDeg(frames[k + 28], c), 3);

  // A gap at this phase one wingbeat on (flagged frames) is stepped over: the wingbeats
  // beyond it still count.
  {
    std::vector<FrameKinematics> gappy = frames;
    for (int j = k + 28 - 6; j <= k + 28 + 6; ++j) gappy[j].valid = false;
    int all = 0, with_gap = 0;
    ASSERT_TRUE(fitting::WingbeatConsensus(frames, k, period, &c, &all));
    ASSERT_TRUE(fitting::WingbeatConsensus(gappy, k, period, &c, &with_gap));
    EXPECT_EQ(with_gap, all - 1);
    EXPECT_LT(fitting::WingbeatDeviationDeg(frames[k], c), 2);
  }
  // A gap of two frames exactly at this phase one wingbeat on, the frames around it valid:
  // the alignment finds the phase from its neighbours, but there is nothing to interpolate at
  // it. Flagged frames may carry NaN; the consensus used to interpolate them (and, at the
  // record's ends, frames past its last), and a wing refitted from that NaN start aborted the
  // process inside Ceres.
  {
    std::vector<FrameKinematics> holed = frames;
    int all = 0;
    ASSERT_TRUE(fitting::WingbeatConsensus(frames, k, period, &c, &all));
    const double phase = k + period;  // where the next wingbeat's match lies
    for (int j = static_cast<int>(std::floor(phase)); j <= static_cast<int>(std::floor(phase)) + 1; ++j) {
      holed[j].valid = false;
      for (auto& w : holed[j].wings) w.phi = w.theta = w.psi = w.d_max_mm = NAN;
    }
    int beats = 0;
    ASSERT_TRUE(fitting::WingbeatConsensus(holed, k, period, &c, &beats));
    for (const auto& w : c.wings)
      EXPECT_TRUE(std::isfinite(w.phi) && std::isfinite(w.theta) && std::isfinite(w.psi) &&
                  std::isfinite(w.d_max_mm));
    EXPECT_EQ(beats, all - 1);
    EXPECT_LT(fitting::WingbeatDeviationDeg(frames[k], c), 2);
    // Every frame of the record, to its last: finite wherever a consensus is found.
    for (int i = 0; i < static_cast<int>(holed.size()); ++i) {
      if (!fitting::WingbeatConsensus(holed, i, period, &c)) continue;
      for (const auto& w : c.wings)
        ASSERT_TRUE(std::isfinite(w.phi) && std::isfinite(w.psi)) << "frame " << i;
    }
  }
  // A long record: six wingbeats each way at most. The truth's first 166 frames (six
  // wingbeats of 27.7) repeated three times, so its wingbeats continue across the joins.
  {
    std::vector<FrameKinematics> long_run;
    for (int copy = 0; copy < 3; ++copy)
      for (int j = 0; j < 166; ++j) {
        long_run.push_back(frames[j]);
        long_run.back().frame = copy * 166 + j;
      }
    int beats = 0;
    ASSERT_TRUE(fitting::WingbeatConsensus(long_run, 250, period, &c, &beats));
    EXPECT_EQ(beats, 12);
  }
  // Fewer than three other wingbeats: no consensus.
  const std::vector<FrameKinematics> short_run(frames.begin(), frames.begin() + 80);
  EXPECT_FALSE(fitting::WingbeatConsensus(short_run, 40, period, &c));
  // Nor for an invalid frame.
  corrupted[k].valid = false;
  EXPECT_FALSE(fitting::WingbeatConsensus(corrupted, k, period, &c));
}

}  // namespace
}  // namespace wingbeat
