#include "fitting/wingbeat_consistency.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/conventions.h"
#include "core/error.h"
#include "core/wingbeats.h"
#include "fitting/batch_common.h"

namespace wingbeat::fitting {
namespace {

// Finds the same phase as frame i in other wingbeats by matching both wings' φ.
class PhaseMatcher {
 public:
  PhaseMatcher(const std::vector<FrameKinematics>& frames, int i)
      : frames_(frames), i_(i), n_(static_cast<int>(frames.size())) {}

  // Linear between valid consecutive frames a, a + 1 around x.
  bool PairAt(double x, int* a, double* t) const {
    *a = static_cast<int>(std::floor(x));
    *t = x - *a;
    return *a >= 0 && *a + 1 < n_ && frames_[*a].valid && frames_[*a + 1].valid &&
           frames_[*a + 1].frame == frames_[*a].frame + 1;
  }

  // The phase of another wingbeat near x0: the shift within ±2 frames (quarter steps) that
  // best matches both wings' φ over ±4 frames around i, refined by a parabola.
  bool Align(double x0, double* found) const {
    double best = std::numeric_limits<double>::infinity();
    for (double x = x0 - 2; x <= x0 + 2 + 1e-9; x += 0.25) {
      const double m = Mismatch(x);
      if (m < best) {
        best = m;
        *found = x;
      }
    }
    if (!std::isfinite(best)) return false;
    // The parabola through the best step and its neighbours, to a fraction of a step.
    const double lo = Mismatch(*found - 0.25), hi = Mismatch(*found + 0.25);
    const double curvature = lo + hi - 2 * best;
    if (std::isfinite(lo) && std::isfinite(hi) && curvature > 0)
      *found += std::clamp(0.125 * (lo - hi) / curvature, -0.25, 0.25);
    return true;
  }

 private:
  // The mean squared difference of φ between frames i + d and x + d, |d| ≤ 4 (infinite with
  // fewer than 8 terms).
  double Mismatch(double x) const {
    double sum = 0;
    int used = 0;
    for (int d = -4; d <= 4; ++d) {
      if (i_ + d < 0 || i_ + d >= n_ || !frames_[i_ + d].valid ||
          frames_[i_ + d].frame != frames_[i_].frame + d)
        continue;
      int a;
      double t;
      if (!PairAt(x + d, &a, &t)) continue;
      for (int w = 0; w < 2; ++w) {
        const double e = (1 - t) * frames_[a].wings[w].phi + t * frames_[a + 1].wings[w].phi -
                         frames_[i_ + d].wings[w].phi;
        sum += e * e;
        ++used;
      }
    }
    return used >= 8 ? sum / used : std::numeric_limits<double>::infinity();
  }

  const std::vector<FrameKinematics>& frames_;
  int i_, n_;
};

// The phases (fractional frame indices) of frame i in the wingbeats around it. Each wingbeat
// is searched from the last one found, so the period's error does not add up.
std::vector<double> OtherWingbeatPhases(const PhaseMatcher& matcher, int i, int n,
                                        double period_frames) {
  std::vector<double> phases;
  for (int dir : {-1, 1}) {
    // A wingbeat with a gap (flagged frames) at this phase is stepped over. Six wingbeats each
    // way at most: the neighbours are what the frame should resemble (an insect's wingbeats
    // drift over a long recording), and the work per frame stays bounded.
    int steps = 0;
    for (double x = i + dir * period_frames, found = 0; x > -3 && x < n + 2 && steps < 6;
         x += dir * period_frames, ++steps) {
      if (!matcher.Align(x, &found)) continue;
      // Aligned by the frames around it, the phase itself may fall on a gap or past either end
      // of the record: then it has nothing to interpolate.
      int a;
      double t;
      if (matcher.PairAt(found, &a, &t)) phases.push_back(found);
      x = found;
    }
  }
  return phases;
}

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Each wing's angles and d_m in *consensus: their medians over the frames interpolated at
// `phases`.
void MedianWings(const std::vector<FrameKinematics>& frames, int i, const PhaseMatcher& matcher,
                 const std::vector<double>& phases, FrameKinematics* consensus) {
  for (int w = 0; w < 2; ++w) {
    std::vector<double> phi, theta, psi, dm;
    for (double x : phases) {
      int a;
      double t;
      matcher.PairAt(x, &a, &t);  // true: checked by OtherWingbeatPhases
      const WingFrame &wa = frames[a].wings[w], &wb = frames[a + 1].wings[w];
      phi.push_back((1 - t) * wa.phi + t * wb.phi);
      theta.push_back((1 - t) * wa.theta + t * wb.theta);
      const double psi_a = UnwrapNear(wa.psi, frames[i].wings[w].psi);
      psi.push_back((1 - t) * psi_a + t * UnwrapNear(wb.psi, psi_a));
      dm.push_back((1 - t) * wa.d_max_mm + t * wb.d_max_mm);
    }
    WingFrame& c = consensus->wings[w];
    c.phi = Median(phi);
    c.theta = Median(theta);
    c.psi = Median(psi);
    c.d_max_mm = Median(dm);
  }
}

// The wingbeat period (frames) from the periodogram of the right wing's φ; 0 where too little
// of it is known.
double PeriodFromSeries(const KinematicSeries& series) {
  std::vector<double> t, phi;
  RightWingPhi(series.frames, &t, &phi);
  try {
    const WingbeatOptions wo;
    return series.frame_rate_hz /
           DominantFrequency(t, phi, wo.min_frequency_hz, wo.max_frequency_hz);
  } catch (const Error&) {
    return 0;
  }
}

}  // namespace

bool WingbeatConsensus(const std::vector<FrameKinematics>& frames, int i, double period_frames,
                       FrameKinematics* consensus, int* wingbeats) {
  const int n = static_cast<int>(frames.size());
  *consensus = frames[i];
  if (wingbeats) *wingbeats = 0;
  if (!(period_frames > 4) || !frames[i].valid) return false;
  const PhaseMatcher matcher(frames, i);
  const std::vector<double> phases = OtherWingbeatPhases(matcher, i, n, period_frames);
  if (phases.size() < 3) return false;
  MedianWings(frames, i, matcher, phases, consensus);
  if (wingbeats) *wingbeats = static_cast<int>(phases.size());
  return true;
}

double WingbeatDeviationDeg(const FrameKinematics& f, const FrameKinematics& consensus) {
  double dev = 0;
  for (int w = 0; w < 2; ++w) {
    const WingFrame &a = f.wings[w], &b = consensus.wings[w];
    dev = std::max({dev, std::abs(a.phi - b.phi), std::abs(a.theta - b.theta),
                    std::abs(UnwrapNear(a.psi, b.psi) - b.psi)});
  }
  return RadToDeg(dev);
}

void WingbeatConsistencyOptions::Check() const {
  if (!(max_deviation_deg >= 0))
    throw MakeError("fit: consistency.max_deviation_deg must be ≥ 0 (0: off), got ",
                    max_deviation_deg);
  if (!(overlap_tolerance >= 0 && ambiguity_cost_ratio >= 1))
    throw MakeError(
        "fit: consistency.overlap_tolerance must be ≥ 0 and consistency.ambiguity_cost_ratio ≥ 1");
}

WingbeatConsistency::WingbeatConsistency(BatchFrames* frames, const FrameFitter* fitter,
                                         WingbeatConsistencyOptions options, int threads)
    : frames_(frames), fitter_(fitter), options_(options), threads_(threads) {
  options_.Check();
}

void WingbeatConsistency::Reconcile(KinematicSeries* series, double period_frames,
                                    const Eigen::Vector3d& up, bool flag_ambiguous,
                                    const Progress& progress) {
  std::vector<FrameKinematics>& frames = series->frames;
  // The period from the passes, else (the right wing's φ too broken to count wingbeats) from
  // the periodogram of what was fitted: the alignment absorbs its error.
  if (!(period_frames > 4)) period_frames = PeriodFromSeries(*series);
  if (!(period_frames > 0)) return;  // too little of φ to find a frequency
  // The frame's body stays as fitted (the consensus differs in the wings only): the passes'
  // body stage from scratch turned single frames' roll by 5–10° on the heavy rigs.
  FrameFitterOptions wings_only = fitter_->options();
  wings_only.fit_body = false;
  const FrameFitter fitter(fitter_->rig(), fitter_->morphology(), wings_only);
  for (size_t i = 0; i < frames.size(); ++i) {
    if (progress.StopRequested()) return;
    FrameKinematics consensus;
    if (!WingbeatConsensus(frames, static_cast<int>(i), period_frames, &consensus) ||
        WingbeatDeviationDeg(frames[i], consensus) <= options_.max_deviation_deg)
      continue;
    ReconcileFrame(fitter, consensus, series->beta_ref, up, flag_ambiguous, &frames[i]);
  }
}

void WingbeatConsistency::ReconcileFrame(const FrameFitter& fitter,
                                         const FrameKinematics& consensus, double beta,
                                         const Eigen::Vector3d& up, bool flag_ambiguous,
                                         FrameKinematics* f) {
  const ModelParameters own = ModelParameters::FromFrame(*f, beta, up);
  const ModelParameters alt = ModelParameters::FromFrame(consensus, beta, up);
  const std::vector<Silhouette> wide = frames_->Silhouettes(f->frame, nullptr);
  FrameFitResult r_own, r_alt;
#pragma omp parallel sections num_threads(std::min(2, threads_))
  {
#pragma omp section
    r_own = fitter.Fit(wide, own, &own);
#pragma omp section
    r_alt = fitter.Fit(wide, alt, &alt);
  }
  if (!r_alt.flag.empty()) return;
  if (r_alt.cost < r_own.cost &&
      MeanOverlap(r_alt) >= MeanOverlap(r_own) - options_.overlap_tolerance) {
    const double psi_ref[2] = {consensus.wings[0].psi, consensus.wings[1].psi};
    const BodyUncertainty body_sd = f->body_sd;  // not refitted, so its σ stands
    StoreFit(r_alt, beta, up, psi_ref, f);
    f->body_sd = body_sd;
    ++reconciled_;
  } else if (flag_ambiguous && WingsApart(r_alt.parameters, own, options_.max_deviation_deg) &&
             r_alt.cost < options_.ambiguity_cost_ratio * r_own.cost) {
    // Both explain the images: the one the other wingbeats agree with costs a little more.
    // The frame keeps its own fit, marked, rather than a silent choice between branches.
    f->flag = "ambiguous";
    f->valid = false;
    for (auto& w : f->wings) w.valid = false;
    ++ambiguous_;
  }
}

}  // namespace wingbeat::fitting
