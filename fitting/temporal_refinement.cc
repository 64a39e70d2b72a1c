#include "fitting/temporal_refinement.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/conventions.h"
#include "core/error.h"
#include "fitting/batch_common.h"

namespace wingbeat::fitting {
namespace {

// A frame is also started from its neighbours' interpolation when a wing of its own fit is
// this far from it.
constexpr double kSecondStartDeg = 3;
// ... and keeps its own fit where the refit's mean overlap is this much lower: a guard against
// spreading a neighbour's tracking error (a rig turned 40° lost its wings without it).
constexpr double kOverlapGuard = 0.03;
// What the cached silhouettes widen the prior's roi by (px): a frame's prior moves by more
// than this only in the first sweeps.
constexpr int kCachedRoiMarginPx = 16;

size_t SilhouetteBytes(const Silhouette& s) {
  size_t bytes = 0;
  for (const cv::Mat* m :
       {&s.darkness, &s.body_sdf, &s.wing_sdf, &s.edge_darkness, &s.body_mask, &s.wing_mask})
    bytes += m->total() * m->elemSize();
  return bytes;
}

size_t ViewsBytes(const std::vector<Silhouette>& views) {
  size_t bytes = 0;
  for (const Silhouette& v : views) bytes += SilhouetteBytes(v);
  return bytes;
}

// Σ_k a_k q_k over quaternions taken on q_ref's side, normalised (the weights sum to 1 and
// the rotations are close: a chordal mean).
std::array<double, 4> WeightedQuaternion(
    const std::vector<std::pair<double, Eigen::Quaterniond>>& terms,
    const Eigen::Quaterniond& ref) {
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  for (const auto& [a, q] : terms)
    sum += a * (q.coeffs().dot(ref.coeffs()) < 0 ? -q.coeffs() : q.coeffs());
  if (sum.norm() < 1e-9) return {ref.x(), ref.y(), ref.z(), ref.w()};
  sum.normalize();
  return {sum[0], sum[1], sum[2], sum[3]};
}

// The conditional mean of sample i given its neighbours: −Σ_{k≠i} P_ik x_k / P_ii (`row`: P's
// row i, ThirdDifferenceRow).
ModelParameters TemporalPrior(const std::vector<ModelParameters>& x, int i,
                              const std::array<double, 7>& row) {
  ModelParameters prior = x[i];
  std::vector<std::pair<double, Eigen::Quaterniond>> body_q, wing_q[2];
  for (auto& v : prior.body_translation) v = 0;
  prior.wing_bend = {0, 0};
  for (int d = -3; d <= 3; ++d) {
    if (d == 0 || row[d + 3] == 0) continue;
    const double a = -row[d + 3] / row[3];
    const ModelParameters& xk = x[i + d];
    body_q.push_back({a, Quat(xk.body_rotation)});
    for (int c = 0; c < 3; ++c) prior.body_translation[c] += a * xk.body_translation[c];
    for (int w = 0; w < 2; ++w) {
      wing_q[w].push_back({a, Quat(xk.wing_rotation[w])});
      prior.wing_bend[w] += a * xk.wing_bend[w];
    }
  }
  prior.body_rotation = WeightedQuaternion(body_q, Quat(x[i].body_rotation));
  for (int w = 0; w < 2; ++w)
    prior.wing_rotation[w] = WeightedQuaternion(wing_q[w], Quat(x[i].wing_rotation[w]));
  return prior;
}

// The prior's body turned about its long axis to `roll` (yaw and body angle kept), about the
// ellipsoids' centroid, so the body's outline stays where the neighbours put it and only the
// hinges move.
void WithRoll(double roll, const Eigen::Vector3d& centroid_b, const Eigen::Vector3d& up,
              ModelParameters* p) {
  const Rigid3d pose = p->WorldFromBody();
  BodyAngles<double> a = BodyAnglesFromPose<double>(pose.RotationMatrix(), up);
  a.roll = roll;
  const Eigen::Quaterniond q(WorldFromBodyRotation<double>(a, up));
  const Eigen::Vector3d t = pose * centroid_b - q * centroid_b;
  p->body_rotation = {q.x(), q.y(), q.z(), q.w()};
  p->body_translation = {t.x(), t.y(), t.z()};
}

}  // namespace

std::array<double, 7> ThirdDifferenceRow(int i, int n) {
  static constexpr double c[4] = {-1, 3, -3, 1};
  std::array<double, 7> row{};
  for (int j = std::max(0, i - 3); j <= std::min(i, n - 4); ++j)  // windows [j, j+3] holding i
    for (int k = j; k < j + 4; ++k) row[k - i + 3] += c[i - j] * c[k - j];
  return row;
}

std::vector<double> WingbeatMean(const std::vector<double>& y, const std::vector<int>& run_start,
                                 const std::vector<int>& run_length, int h) {
  std::vector<double> out = y;
  for (int i = 0; i < static_cast<int>(y.size()); ++i) {
    if (run_length[i] < 2 * h + 1) continue;
    const int lo = std::clamp(i - h, run_start[i], run_start[i] + run_length[i] - 1 - 2 * h);
    double ref = y[i];
    for (int k = lo; k <= lo + 2 * h && !std::isfinite(ref); ++k) ref = y[k];
    if (!std::isfinite(ref)) continue;
    double sum = 0;
    int n = 0;
    for (int k = lo; k <= lo + 2 * h; ++k)
      if (std::isfinite(y[k])) sum += std::remainder(y[k] - ref, 2 * kPi), ++n;
    out[i] = ref + sum / n;
  }
  return out;
}

FrameFitterOptions TemporalRefinementOptions::RefinementFrameOptions() {
  FrameFitterOptions o;
  o.prior_wing_rotation_deg = 2;
  o.prior_bend_over_r = 0.015;
  o.prior_body_rotation_deg = 0.5;
  o.prior_body_translation_mm = 0.002;
  o.roll_from_wings_deg = 0.5;
  o.wing_hidden_margin_px = 0;
  o.body_hidden_margin_px = -2.5;
  o.hide_outline_on_body_mask = true;
  o.outline_min_span = 0.25;
  o.membrane_edges_min_tip_distance_over_r = 0.3;
  return o;
}

void TemporalRefinementOptions::Check() const {
  frame.Check();
  if (sweeps < 0) throw MakeError("fit: refinement.sweeps must be ≥ 0, got ", sweeps);
  if (cache_mb < 0) throw MakeError("fit: refinement.cache_mb must be ≥ 0, got ", cache_mb);
  if (!(tolerance_deg >= 0) || !(tolerance_bend_over_r >= 0))
    throw MakeError("fit: the temporal refinement's tolerances must be ≥ 0, got ", tolerance_deg,
                    "° and ", tolerance_bend_over_r, " R");
  if (!(frame.membrane_edges_min_tip_distance_over_r >= 0))
    throw MakeError(
        "fit: refinement.frame.membrane_edges_min_tip_distance_over_r must "
        "be ≥ 0, got ",
        frame.membrane_edges_min_tip_distance_over_r);
}

TemporalRefinement::TemporalRefinement(BatchFrames* frames, const FrameFitter* passes,
                                       const Recording* recording,
                                       TemporalRefinementOptions options, int threads)
    : frames_(frames),
      passes_(passes),
      recording_(recording),
      options_(options),
      threads_(threads),
      silhouette_(frames->silhouette()) {
  options_.Check();
  silhouette_.edge_correction |= options_.edge_correction;
  for (int c = 0; c < recording_->NumCameras(); ++c)
    exposure_frames_.push_back(recording_->camera(c).shutter_s *
                               recording_->camera(c).frame_rate_hz);
  smear_on_ = options_.exposure_smear && silhouette_.edge_correction &&
              *std::max_element(exposure_frames_.begin(), exposure_frames_.end()) > 0;
}

void TemporalRefinement::Run(KinematicSeries* series, double period_frames,
                             const Eigen::Vector3d& up, const Progress& progress) {
  Prepare(series, period_frames, up);
  const long total = static_cast<long>(options_.sweeps) * n_;
  for (int sweep = 0; sweep < options_.sweeps; ++sweep) {
    const std::vector<char> active = Active();
    if (std::find(active.begin(), active.end(), 1) == active.end()) break;
    ++sweeps_;
    std::fill(moved_deg_.begin(), moved_deg_.end(), 0.0);
    std::fill(moved_bend_.begin(), moved_bend_.end(), 0.0);
    bool stopped = false;
    Sweep(sweep, active, up, progress, &stopped);
    if (stopped) return;  // the series as it stands is consistent
  }
  progress.Report(total, total, "temporal refinement");  // converged before the last sweep
  refined_frames_ = 0;
  for (char c : changed_) refined_frames_ += c;
}

void TemporalRefinement::Prepare(KinematicSeries* series, double period_frames,
                                 const Eigen::Vector3d& up) {
  series_frames_ = &series->frames;
  const std::vector<FrameKinematics>& frames = series->frames;
  beta_ = series->beta_ref;
  n_ = static_cast<int>(frames.size());
  FindRuns();
  x_.assign(n_, ModelParameters());
  rows_.assign(n_, {});
  for (int i = 0; i < n_; ++i) {
    if (frames[i].valid) x_[i] = ModelParameters::FromFrame(frames[i], beta_, up);
    if (run_length_[i] >= 4) rows_[i] = ThirdDifferenceRow(i - run_start_[i], run_length_[i]);
  }
  BuildFitters();
  RollTrend(period_frames, up);
  changed_.assign(n_, 0);
  // The guard compares with the overlap before any refinement, so it cannot creep sweep by sweep.
  own_overlap_.assign(n_, 0);
  for (int i = 0; i < n_; ++i) own_overlap_[i] = MeanFrameOverlap(frames[i]);
  const double inf = std::numeric_limits<double>::infinity();
  moved_deg_.assign(n_, inf);
  moved_bend_.assign(n_, inf);
  cached_.assign(n_, {});
  cached_bytes_ = 0;
  sweeps_ = silhouettes_ = 0;
}

// Runs of consecutive valid frames: the differences never reach across a gap.
void TemporalRefinement::FindRuns() {
  const std::vector<FrameKinematics>& frames = *series_frames_;
  run_start_.assign(n_, -1);
  run_length_.assign(n_, 0);
  for (int i = 0; i < n_;) {
    if (!frames[i].valid) {
      ++i;
      continue;
    }
    int j = i;
    while (j + 1 < n_ && frames[j + 1].valid && frames[j + 1].frame == frames[j].frame + 1) ++j;
    for (int k = i; k <= j; ++k) {
      run_start_[k] = i;
      run_length_[k] = j - i + 1;
    }
    i = j + 1;
  }
}

// One fitter per prior strength: the conditional prior's scale is σ / √P_ii. Built before the
// parallel sweeps, which only look them up (P_ii is an integer).
void TemporalRefinement::BuildFitters() {
  fitters_.clear();
  for (int i = 0; i < n_; ++i) {
    if (run_length_[i] < 4) continue;
    const int p_ii = static_cast<int>(rows_[i][3]);
    auto& f = fitters_[p_ii];
    if (f) continue;
    FrameFitterOptions o = options_.frame;
    const double s = 1 / std::sqrt(static_cast<double>(p_ii));
    o.prior_wing_rotation_deg = options_.frame.prior_wing_rotation_deg * s;
    o.prior_bend_over_r = options_.frame.prior_bend_over_r * s;
    o.prior_body_rotation_deg = options_.frame.prior_body_rotation_deg * s;
    o.prior_body_translation_mm = options_.frame.prior_body_translation_mm * s;
    f = std::make_unique<FrameFitter>(passes_->rig(), passes_->morphology(), o);
  }
}

// The roll averaged over one wingbeat, from the fits the refinement starts from. Where the
// passes fitted the roll with the wings, only those frames' rolls: the others (the clap) kept
// the outline's, which is biased.
void TemporalRefinement::RollTrend(double period_frames, const Eigen::Vector3d& up) {
  roll_trend_.clear();
  const int half_window = static_cast<int>(std::floor(period_frames / 2));
  if (!options_.roll_over_wingbeat || half_window < 3) return;
  const std::vector<FrameKinematics>& frames = *series_frames_;
  std::vector<double> roll(n_, NAN);
  const bool passes_fit_roll = passes_->options().roll_from_wings_deg > 0;
  for (int i = 0; i < n_; ++i)
    if (frames[i].valid && (!passes_fit_roll || passes_->RollFromWings(x_[i])))
      roll[i] = BodyAnglesFromPose<double>(x_[i].WorldFromBody().RotationMatrix(), up).roll;
  roll_trend_ = WingbeatMean(roll, run_start_, run_length_, half_window);
}

std::vector<char> TemporalRefinement::Active() const {
  std::vector<char> active(n_, 0);
  for (int i = 0; i < n_; ++i)
    for (int d = -3; d <= 3 && !active[i]; ++d)
      active[i] = i + d >= 0 && i + d < n_ &&
                  (moved_deg_[i + d] > options_.tolerance_deg ||
                   moved_bend_[i + d] > options_.tolerance_bend_over_r);
  return active;
}

void TemporalRefinement::Sweep(int sweep, const std::vector<char>& active,
                               const Eigen::Vector3d& up, const Progress& progress, bool* stopped) {
  const long total = static_cast<long>(options_.sweeps) * n_;
  // Four colours: frames 4 apart share no Δ³ window, so one colour's frames are independent.
  for (int colour = 0; colour < 4; ++colour) {
    if (progress.StopRequested()) {
      *stopped = true;
      return;
    }
    std::vector<int> todo;
    for (int i = colour; i < n_; i += 4)
      if (run_length_[i] >= 4 && active[i]) todo.push_back(i);
    // A chunk at a time: the priors and silhouettes serially where the frame sources decode in
    // order, the fits in parallel, the results stored serially.
    const size_t chunk = static_cast<size_t>(4 * threads_);
    for (size_t c0 = 0; c0 < todo.size(); c0 += chunk)
      RefineChunk(
          std::vector<int>(todo.begin() + c0, todo.begin() + std::min(todo.size(), c0 + chunk)),
          up);
    progress.Report(static_cast<long>(sweep) * n_ + std::min(n_, (colour + 1) * n_ / 4), total,
                    "temporal refinement");
  }
}

struct TemporalRefinement::Chunk {
  std::vector<int> frames;  // the series' indices
  std::vector<ModelParameters> priors;
  std::vector<std::vector<Silhouette>> views;
  std::vector<OutlineSmear> smears;
  std::vector<char> covered;  // the cached silhouettes cover the prior's roi
  std::vector<FrameFitResult> results;
};

void TemporalRefinement::RefineChunk(const std::vector<int>& todo, const Eigen::Vector3d& up) {
  Chunk chunk;
  chunk.frames = todo;
  PriorsAndViews(&chunk, up);
  MakeMissingViews(&chunk);
  FitChunk(&chunk);
  StoreChunk(chunk, up);
}

void TemporalRefinement::PriorsAndViews(Chunk* chunk, const Eigen::Vector3d& up) {
  const int m = static_cast<int>(chunk->frames.size());
  const int num_cameras = recording_->NumCameras();
  const Eigen::Vector3d centroid_b = passes_->morphology().body.EllipsoidCentroid();
  chunk->priors.resize(m);
  chunk->views.resize(m);
  chunk->smears.resize(m);
  chunk->covered.assign(m, 0);
#pragma omp parallel for num_threads(threads_) schedule(dynamic)
  for (int t = 0; t < m; ++t) {
    const int i = chunk->frames[t];
    ModelParameters& prior = chunk->priors[t];
    prior = TemporalPrior(x_, i, rows_[i]);
    if (!roll_trend_.empty() && std::isfinite(roll_trend_[i]))
      WithRoll(roll_trend_[i], centroid_b, up, &prior);
    if (smear_on_) chunk->smears[t] = ExposureSmear(i);
    bool inside = static_cast<int>(cached_[i].size()) == num_cameras;
    for (int c = 0; c < num_cameras && inside; ++c) {
      const cv::Rect need = passes_->RoiFor(prior, c);
      inside = (need & cached_[i][c].roi) == need;
    }
    chunk->covered[t] = inside;
  }
}

// The silhouettes of the frames whose cached ones do not cover the prior's roi, made over that
// roi widened by kCachedRoiMarginPx, in parallel over frames and cameras, and kept while the
// cache has room.
void TemporalRefinement::MakeMissingViews(Chunk* chunk) {
  const int m = static_cast<int>(chunk->frames.size());
  const int num_cameras = recording_->NumCameras();
  std::vector<int> misses;
  std::vector<std::vector<cv::Mat>> images(m);
  std::vector<std::vector<cv::Rect>> rois(m);
  for (int t = 0; t < m; ++t) {
    const int i = chunk->frames[t];
    if (chunk->covered[t]) {
      chunk->views[t] = cached_[i];
      continue;
    }
    misses.push_back(t);
    ++silhouettes_;
    images[t] = frames_->Read((*series_frames_)[i].frame);
    for (int c = 0; c < num_cameras; ++c) {
      cv::Rect roi = passes_->RoiFor(chunk->priors[t], c);
      if (roi.empty()) roi = cv::Rect(0, 0, 1, 1);
      const int g = kCachedRoiMarginPx;
      roi = cv::Rect(roi.x - g, roi.y - g, roi.width + 2 * g, roi.height + 2 * g) &
            cv::Rect(0, 0, images[t][c].cols, images[t][c].rows);
      rois[t].push_back(roi);
    }
    chunk->views[t].resize(num_cameras);
  }
  const int jobs = static_cast<int>(misses.size()) * num_cameras;
#pragma omp parallel for num_threads(threads_) schedule(dynamic)
  for (int j = 0; j < jobs; ++j) {
    const int t = misses[j / num_cameras], c = j % num_cameras;
    chunk->views[t][c] =
        MakeSilhouette(images[t][c], frames_->backgrounds()[c], silhouette_, rois[t][c]);
  }
  for (int t : misses)
    frames_->UseStillBodies((*series_frames_)[chunk->frames[t]].frame, &chunk->views[t]);
  const size_t cache_cap = static_cast<size_t>(options_.cache_mb) << 20;
  for (int t : misses) {
    const int i = chunk->frames[t];
    const size_t bytes = ViewsBytes(chunk->views[t]), old_bytes = ViewsBytes(cached_[i]);
    if (cached_bytes_ - old_bytes + bytes <= cache_cap) {
      cached_[i] = chunk->views[t];
      cached_bytes_ += bytes - old_bytes;
    }
  }
}

void TemporalRefinement::FitChunk(Chunk* chunk) const {
  const int m = static_cast<int>(chunk->frames.size());
  chunk->results.resize(m);
#pragma omp parallel for num_threads(threads_) schedule(dynamic)
  for (int t = 0; t < m; ++t) {
    const int i = chunk->frames[t];
    const ModelParameters& prior = chunk->priors[t];
    const OutlineSmear* smear = chunk->smears[t].per_view.empty() ? nullptr : &chunk->smears[t];
    const FrameFitter& fitter = *fitters_.at(static_cast<int>(rows_[i][3]));
    // From the frame's own fit and, where a wing is more than a few degrees from it, from the
    // neighbours' interpolation (close starts reach the same minimum); the lower joint cost
    // wins (both carry the same prior).
    FrameFitResult best = fitter.Fit(chunk->views[t], x_[i], &prior, smear);
    if (WingsApart(x_[i], prior, kSecondStartDeg)) {
      const FrameFitResult other = fitter.Fit(chunk->views[t], prior, &prior, smear);
      if (other.flag.empty() &&
          (!best.flag.empty() || other.cost + other.body_cost < best.cost + best.body_cost))
        best = other;
    }
    chunk->results[t] = std::move(best);
  }
}

void TemporalRefinement::StoreChunk(const Chunk& chunk, const Eigen::Vector3d& up) {
  const double wing_length = passes_->morphology().wing.WingLength();
  for (size_t t = 0; t < chunk.frames.size(); ++t) {
    const int i = chunk.frames[t];
    const FrameFitResult& best = chunk.results[t];
    if (!best.flag.empty()) continue;  // keep the frame as it was
    // A frame the neighbours pull away from its silhouettes (they are on a wrong branch there)
    // keeps its own fit: the prior must not spread a tracking error.
    if (MeanOverlap(best) < own_overlap_[i] - kOverlapGuard) continue;
    for (int w = 0; w < 2; ++w) {
      const double turn = RotationAngle(x_[i].WorldFromWing(w), best.parameters.WorldFromWing(w));
      const double bend = std::abs(best.parameters.wing_bend[w] - x_[i].wing_bend[w]);
      moved_deg_[i] = std::max(moved_deg_[i], RadToDeg(turn));
      moved_bend_[i] = std::max(moved_bend_[i], bend / wing_length);
    }
    x_[i] = best.parameters;
    FrameKinematics& f = (*series_frames_)[i];
    const double psi_ref[2] = {f.wings[0].psi, f.wings[1].psi};
    StoreFit(best, beta_, up, psi_ref, &f);
    changed_[i] = 1;
  }
}

// The exposure's smear of each outline point of frame i, from its neighbours' fits.
OutlineSmear TemporalRefinement::ExposureSmear(int i) const {
  const std::vector<FrameKinematics>& frames = *series_frames_;
  OutlineSmear out;
  out.silhouette = silhouette_;
  const bool before = i > 0 && frames[i - 1].valid, after = i + 1 < n_ && frames[i + 1].valid;
  if (!before && !after) return out;
  const ModelParameters& a = before ? x_[i - 1] : x_[i];
  const ModelParameters& b = after ? x_[i + 1] : x_[i];
  const double steps = (before ? 1 : 0) + (after ? 1 : 0);  // frames between a and b
  for (int c = 0; c < recording_->NumCameras(); ++c) {
    const ProjectedModel pa = passes_->Project(a, c), pb = passes_->Project(b, c);
    std::array<std::vector<Eigen::Vector2d>, 2> view;
    for (int w = 0; w < 2; ++w)
      for (size_t k = 0; k < pa.wings[w].size(); ++k) {
        const cv::Point2f d = (pb.wings[w][k] - pa.wings[w][k]) * (exposure_frames_[c] / steps);
        view[w].emplace_back(d.x, d.y);
      }
    out.per_view.push_back(std::move(view));
  }
  return out;
}

}  // namespace wingbeat::fitting
