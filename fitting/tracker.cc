#include "fitting/tracker.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "core/conventions.h"
#include "core/error.h"
#include "fitting/batch_common.h"

namespace wingbeat::fitting {
namespace {

// Extra starts: each wing turned by this about its span axis, both ways.
constexpr double kPitchStartDeg = 30;
// The mean overlaps and fits a track remembers.
constexpr size_t kRecentOverlaps = 10;
constexpr size_t kHistory = 3;

// `a` one step further from `b`, the step's angle scaled by `damping`. q and −q are the same
// rotation: the step is taken the short way round, or a sign flip between two fits would
// extrapolate a near-full turn.
Eigen::Quaterniond Extrapolate(const std::array<double, 4>& a, const std::array<double, 4>& b,
                               double damping) {
  const Eigen::Quaterniond qa = Quat(a), qb = Quat(b);
  Eigen::Quaterniond d = qa * qb.conjugate();
  if (d.w() < 0) d.coeffs() = -d.coeffs();
  Eigen::AngleAxisd step(d);
  step.angle() *= damping;
  return Eigen::Quaterniond(step) * qa;
}

void Store(const Eigen::Quaterniond& q, std::array<double, 4>* out) {
  *out = {q.x(), q.y(), q.z(), q.w()};
}

// The fitting starts around a prediction (FitFrame says why each).
std::vector<ModelParameters> Starts(const ModelParameters& predicted, const ModelParameters* last,
                                    const ModelParameters* periodic) {
  std::vector<ModelParameters> starts = {predicted};
  if (last) starts.push_back(*last);
  ModelParameters unbent = predicted;
  unbent.wing_bend = {0, 0};
  starts.push_back(unbent);
  for (int w = 0; w < 2; ++w)
    for (double sign : {-1.0, 1.0}) {
      ModelParameters turned = predicted;
      const Eigen::Matrix3d r = turned.WorldFromWing(w);
      const Eigen::Quaterniond q(Eigen::AngleAxisd(sign * DegToRad(kPitchStartDeg), r.col(1)) *
                                 Eigen::Quaterniond(r));
      Store(q, &turned.wing_rotation[w]);
      starts.push_back(turned);
    }
  if (periodic) {
    ModelParameters p = predicted;
    p.wing_rotation = periodic->wing_rotation;
    p.wing_bend = periodic->wing_bend;
    starts.push_back(p);
  }
  return starts;
}

}  // namespace

void TrackingOptions::Check() const {
  if (!(confident_cost_ratio >= 0))
    throw MakeError("fit: tracking.confident_cost_ratio must be ≥ 0 (0: off), got ",
                    confident_cost_ratio);
  if (!(redetect_overlap_drop >= 0 && redetect_overlap_drop < 1))
    throw MakeError("fit: tracking.redetect_overlap_drop must be in [0, 1) (0: off), got ",
                    redetect_overlap_drop);
  if (!(backward_if_inconsistent >= 0 && backward_if_inconsistent <= 1))
    throw MakeError("fit: tracking.backward_if_inconsistent must be in [0, 1], got ",
                    backward_if_inconsistent);
}

ModelParameters PredictNext(const ModelParameters& last, const ModelParameters* before_last,
                            double damping) {
  if (!before_last) return last;
  ModelParameters p = last;
  // The body's rotation is held: it turns by a fraction of a degree a frame (the body angle's
  // oscillation with the wingbeat) while the outline shows its roll only to σ ≈ 2° a frame, so
  // the difference of two fits is their noise, and a constant-velocity step doubles it. Carried
  // on, the roll wanders within a wingbeat and the wings are lost on blurred, turned rigs.
  Store(Extrapolate(last.body_rotation, before_last->body_rotation, 0), &p.body_rotation);
  for (int k = 0; k < 3; ++k)
    p.body_translation[k] +=
        damping * (last.body_translation[k] - before_last->body_translation[k]);
  for (int w = 0; w < 2; ++w) {
    Store(Extrapolate(last.wing_rotation[w], before_last->wing_rotation[w], damping),
          &p.wing_rotation[w]);
    p.wing_bend[w] += damping * (last.wing_bend[w] - before_last->wing_bend[w]);
  }
  return p;
}

ModelParameters TrackState::Predicted(const ModelParameters& start) const {
  if (history.empty()) return start;
  return PredictNext(history.back(), history.size() > 1 ? &history[history.size() - 2] : nullptr,
                     0.9);
}

void TrackState::Accept(const FrameFitResult& fit) {
  recent_overlap.push_back(MeanOverlap(fit));
  if (recent_overlap.size() > kRecentOverlaps) recent_overlap.pop_front();
  last_cost = fit.cost;
  last_iou = MeanOverlap(fit);
  history.push_back(fit.parameters);
  if (history.size() > kHistory) history.erase(history.begin());
}

Tracker::Tracker(BatchFrames* frames, const FrameFitter* fitter, TrackingOptions options,
                 AutoInitOptions auto_init, int threads)
    : frames_(frames),
      fitter_(fitter),
      options_(options),
      auto_init_(auto_init),
      threads_(threads) {
  options_.Check();
}

FrameFitResult Tracker::Step(int k, const ModelParameters& predicted,
                             const ModelParameters* periodic, const Eigen::Vector3d& up,
                             TrackState* state) {
  const std::vector<Silhouette> views = frames_->Silhouettes(k, &predicted);
  FrameFitResult best =
      FitFrame(views, predicted, state->history.empty() ? nullptr : &state->history.back(),
               periodic, state->last_cost, state->last_iou);
  // A velocity across a re-detection's jump would throw the next prediction off.
  if (Redetect(k, predicted, up, state->recent_overlap, &best)) state->history.clear();
  return best;
}

FrameFitResult Tracker::FitFrame(const std::vector<Silhouette>& views,
                                 const ModelParameters& predicted, const ModelParameters* last,
                                 const ModelParameters* periodic, double last_cost,
                                 double last_iou) {
  // Several starts, the lowest cost kept, one core each:
  //  * the motion prediction;
  //  * the last fit held still (a wing that stops at a stroke reversal overshoots it);
  //  * the prediction unbent (a wrong bending otherwise carries on from frame to frame);
  //  * each wing pitched ±30° about its own span axis: the fast pronation and supination
  //    turn a wing by up to ≈ 30° per frame about that axis, and near ψ ≈ 90° the two
  //    branches ψ and π − ψ look alike, so the prediction alone cannot tell which way it
  //    turns; both ways are fitted and the images decide (turning about the span does not
  //    depend on the stroke plane the angles are stored against);
  //  * the wings one wingbeat ago (or ahead, tracking backward) with this frame's body:
  //    recovers a wing lost in the last wingbeat as the motion repeats.
  const std::vector<ModelParameters> starts = Starts(predicted, last, periodic);
  std::vector<FrameFitResult> fits(starts.size());
  auto fit_starts = [&](int lo, int hi) {
#pragma omp parallel for num_threads(threads_) schedule(dynamic)
    for (int i = lo; i < hi; ++i) fits[i] = fitter_->Fit(views, starts[i], &predicted);
  };
  // Fast mode: the prediction and the last fit first; the other starts only when neither
  // looks like the last frame (cost within `confident_cost_ratio`, overlap within 0.02).
  const double lazy = options_.confident_cost_ratio;
  const int all = static_cast<int>(starts.size());
  const int first_round = lazy > 0 && last_cost > 0 ? std::min(2, all) : all;
  fit_starts(0, first_round);
  if (first_round < all) {
    int lowest = 0;
    for (int i = 1; i < first_round; ++i)
      if (fits[i].cost < fits[lowest].cost) lowest = i;
    const bool confident = fits[lowest].cost <= lazy * last_cost &&
                           MeanOverlap(fits[lowest]) >= last_iou - 0.02 && fits[0].flag.empty();
    if (confident)
      fits.resize(first_round);
    else
      fit_starts(first_round, all);
  }
  // Near-ties keep the branch closest to the prediction (the starts are in that order): a
  // mirrored pitch that explains the images equally well is the ambiguity itself, and
  // jumping to it on noise would swap branches silently.
  FrameFitResult best = fits[0];
  for (size_t i = 1; i < fits.size(); ++i)
    if (fits[i].cost < best.cost - kBranchMargin * best.cost) best = fits[i];
  return best;
}

bool Tracker::Redetect(int k, const ModelParameters& predicted, const Eigen::Vector3d& up,
                       const std::deque<double>& recent_overlap, FrameFitResult* best) {
  // A wing lost behind the body or the other wing does not come back from starts near the
  // prediction (they all inherit the loss). When the mean overlap falls well below its best of
  // the last 10 frames, or the frame is flagged, each wing's orientation is searched afresh
  // over the whole dark region (auto_initialize.h) and fitted from there; the lowest cost
  // among the fits that explain about as much of the silhouettes as the best of them wins
  // (the cost alone favours the hidden wing).
  bool lost = best->flag == "low_overlap";
  if (!recent_overlap.empty())
    lost = lost ||
           *std::max_element(recent_overlap.begin(), recent_overlap.end()) - MeanOverlap(*best) >
               options_.redetect_overlap_drop;
  if (!(options_.redetect_overlap_drop > 0 && lost)) return false;
  const std::vector<Silhouette> wide = frames_->Silhouettes(k, nullptr);
  const auto found = SearchWingOrientations(*fitter_, wide, best->parameters, up, auto_init_);
  std::vector<ModelParameters> retry = {best->parameters};
  for (int w = 0; w < 2; ++w)
    for (const Eigen::Matrix3d& r : found[w]) {
      ModelParameters p = best->parameters;
      Store(Eigen::Quaterniond(r), &p.wing_rotation[w]);
      p.wing_bend[w] = 0;
      retry.push_back(p);
    }
  std::vector<FrameFitResult> refits(retry.size());
#pragma omp parallel for num_threads(threads_) schedule(dynamic)
  for (int i = 0; i < static_cast<int>(retry.size()); ++i)
    refits[i] = fitter_->Fit(wide, retry[i], &predicted);
  double top = 0;
  for (const auto& f : refits) top = std::max(top, MeanOverlap(f));
  const double tolerance = auto_init_.overlap_tolerance;
  size_t chosen = 0;  // the tracked fit, refitted on the same region
  for (size_t i = 1; i < refits.size(); ++i)
    if (MeanOverlap(refits[i]) >= top - tolerance &&
        (MeanOverlap(refits[chosen]) < top - tolerance ||
         refits[i].cost < refits[chosen].cost * (1 - kBranchMargin)))
      chosen = i;
  ++redetections_;
  if (chosen == 0) return false;
  *best = refits[chosen];
  ++recoveries_;
  return true;
}

bool Tracker::RecoverBadGuess(int k, const Eigen::Vector3d& up, FrameFitResult* best,
                              std::string* note) {
  if (!options_.recover_bad_guess ||
      !(best->flag == "low_overlap" ||
        (best->flag.empty() && MeanOverlap(*best) < auto_init_.confident_overlap)))
    return false;
  try {
    const AutoInitResult report =
        AutoInitialize(*fitter_, frames_->StartSilhouettes(k), up, auto_init_);
    if (!report.fit.flag.empty() || MeanOverlap(report.fit) < MeanOverlap(*best) + 0.02)
      throw MakeError("the automatic search does no better (mean overlap ", MeanOverlap(report.fit),
                      ")");
    *note = "frame " + std::to_string(k) + ": the first-frame guess fits badly (mean overlap " +
            std::to_string(MeanOverlap(*best)) + "); using the automatic search instead (" +
            std::to_string(MeanOverlap(report.fit)) + ")";
    *best = report.fit;
    return true;
  } catch (const Error& e) {
    *note = std::string("frame ") + std::to_string(k) + ": the first-frame guess fits badly and " +
            e.what();
    return false;
  }
}

ModelParameters Tracker::BackwardStart(int k, const ModelParameters& forward,
                                       const Eigen::Vector3d& up) {
  // The forward pass may have lost a wing long before its end: the better of its fit and the
  // automatic search, on the same silhouettes.
  try {
    const std::vector<Silhouette> wide = frames_->Silhouettes(k, nullptr);
    const AutoInitResult a = AutoInitialize(*fitter_, wide, up, auto_init_);
    const FrameFitResult fw = fitter_->Fit(wide, forward, &forward);
    if (a.fit.flag.empty() && a.fit.cost < fw.cost * (1 - kBranchMargin)) return a.fit.parameters;
  } catch (const Error&) {
    // No automatic start there: the forward fit it is.
  }
  return forward;
}

std::vector<std::optional<ModelParameters>> Tracker::TrackBackward(
    const std::vector<FrameKinematics>& frames, double beta, double period_frames,
    const Eigen::Vector3d& up, const Progress& progress) {
  const int n = static_cast<int>(frames.size());
  std::vector<std::optional<ModelParameters>> back(n);
  int last = n - 1;
  while (last >= 0 && !frames[last].valid) --last;
  if (last < 2) return {};
  back[last] =
      BackwardStart(frames[last].frame, ModelParameters::FromFrame(frames[last], beta, up), up);
  TrackState state;
  state.history = {*back[last]};
  state.last_cost = frames[last].cost;
  state.last_iou = MeanFrameOverlap(frames[last]);
  const int period = static_cast<int>(std::lround(period_frames));
  for (int i = last - 1; i >= 0; --i) {
    if (progress.StopRequested()) return {};  // the forward series stands
    const int k = frames[i].frame;
    const ModelParameters predicted = state.Predicted(*back[last]);
    const ModelParameters* periodic = nullptr;  // one wingbeat ahead, from this pass
    if (period > 0 && options_.periodic_start && i + period < n &&
        frames[i + period].frame == k + period && back[i + period])
      periodic = &*back[i + period];
    const FrameFitResult r = Step(k, predicted, periodic, up, &state);
    progress.Report(n + (last - i), n + last, "fitting backward");
    if (!r.flag.empty()) continue;
    back[i] = r.parameters;
    state.Accept(r);
  }
  return back;
}

}  // namespace wingbeat::fitting
