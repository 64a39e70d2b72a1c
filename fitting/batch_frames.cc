#include "fitting/batch_frames.h"

#include <algorithm>
#include <exception>

#include "core/error.h"

namespace wingbeat::fitting {

void BatchFramesOptions::Check() const {
  if (cache_mb < 0) throw MakeError("fit: frame_access.cache_mb must be ≥ 0, got ", cache_mb);
}

BatchFrames::BatchFrames(Recording* recording, const FrameFitter* fitter,
                         SilhouetteOptions silhouette, BatchFramesOptions options, int threads)
    : recording_(recording),
      fitter_(fitter),
      silhouette_(silhouette),
      options_(options),
      threads_(threads) {
  options_.Check();
  EstimateBackgrounds();
}

void BatchFrames::EstimateBackgrounds() {
  const int begin = recording_->SyncBegin(), end = recording_->SyncEnd();
  const int n = std::min(silhouette_.background_frames, end - begin);
  if (n < 3)
    throw MakeError(recording_->Manifest().manifest_path.string(), ": only ", end - begin,
                    " synchronized frames; the background model needs at least 3");
  std::vector<std::vector<cv::Mat>> frames(recording_->NumCameras());
  for (int i = 0; i < n; ++i) {
    const int k = begin + static_cast<int>((static_cast<long long>(i) * (end - begin - 1)) /
                                           std::max(1, n - 1));
    for (int c = 0; c < recording_->NumCameras(); ++c)
      frames[c].push_back(ToUnitFloat(recording_->Read(c, k), recording_->camera(c).bit_depth));
  }
  // The per-pixel medians, one camera per core (the frame reads above stay serial: a video
  // source decodes sequentially).
  backgrounds_.assign(frames.size(), BackgroundModel());
#pragma omp parallel for num_threads(threads_) schedule(dynamic)
  for (int c = 0; c < static_cast<int>(frames.size()); ++c)
    backgrounds_[c] = BackgroundModel::Estimate(frames[c], silhouette_);
  // A camera whose frames' core darkness (which sets τ_body) is well above the still body's
  // typical darkness (membranes over each other darker than a grey body, a wing's root over its
  // thorax) takes every body mask from the still frames.
  const int k0 = std::min(begin + 3 * kStillHalfWindow, end - 1);
  const std::vector<std::vector<cv::Mat>> nearby = NearbyFrames(k0);
  still_body_.assign(backgrounds_.size(), 0);
  for (size_t c = 0; c < backgrounds_.size(); ++c) {
    const double still = StillBodyDarkness(nearby[c], backgrounds_[c], silhouette_);
    still_body_[c] = still < kStillBodyRatio * backgrounds_[c].levels().body;
  }
}

std::vector<std::vector<cv::Mat>> BatchFrames::NearbyFrames(int k) {
  std::vector<std::vector<cv::Mat>> nearby(recording_->NumCameras());
  for (int j = -kStillHalfWindow; j <= kStillHalfWindow; ++j) {
    const int i = k + 3 * j;
    if (i < recording_->SyncBegin() || i >= recording_->SyncEnd()) continue;
    const std::vector<cv::Mat> frames = Read(i);
    for (size_t c = 0; c < nearby.size(); ++c) nearby[c].push_back(frames[c]);
  }
  return nearby;
}

void BatchFrames::UseStillBodies(int k, std::vector<Silhouette>* views) {
  if (std::find(still_body_.begin(), still_body_.end(), 1) == still_body_.end()) return;
  const std::vector<std::vector<cv::Mat>> nearby = NearbyFrames(k);
#pragma omp parallel for num_threads(threads_) schedule(dynamic)
  for (int c = 0; c < static_cast<int>(views->size()); ++c)
    if (still_body_[c])
      (*views)[c] = WithStillBody((*views)[c], nearby[c], backgrounds_[c], silhouette_);
}

std::vector<cv::Mat> BatchFrames::Read(int k) {
  const int n = recording_->NumCameras();
  std::vector<cv::Mat> raw(n), out(n);
  std::vector<int> missing;
  for (int c = 0; c < n; ++c) {
    if (auto it = cache_.find({c, k}); it != cache_.end())
      raw[c] = it->second;
    else
      missing.push_back(c);
  }
  std::vector<std::exception_ptr> errors(n);
#pragma omp parallel for num_threads(threads_) schedule(dynamic)
  for (int j = 0; j < n; ++j) {
    try {
      if (raw[j].empty()) raw[j] = recording_->Read(j, k);  // not cached
      out[j] = ToUnitFloat(raw[j], recording_->camera(j).bit_depth);
    } catch (...) {
      errors[j] = std::current_exception();
    }
  }
  decoded_ += static_cast<long>(missing.size());
  for (int c = 0; c < n; ++c) {
    if (errors[c]) std::rethrow_exception(errors[c]);
    if (out[c].empty())
      throw MakeError("fit: camera '", recording_->camera(c).name, "' frame ", k, " is empty");
  }
  for (int c : missing) Keep(c, k, raw[c]);
  return out;
}

// Keeps a frame as read, dropping the oldest ones to stay within the cache's memory.
void BatchFrames::Keep(int camera, int k, const cv::Mat& raw) {
  const size_t cap = static_cast<size_t>(options_.cache_mb) << 20;
  const size_t bytes = raw.total() * raw.elemSize();
  if (bytes > cap) return;
  while (cache_bytes_ + bytes > cap && !cache_order_.empty()) {
    auto old = cache_.find(cache_order_.front());
    cache_bytes_ -= old->second.total() * old->second.elemSize();
    cache_.erase(old);
    cache_order_.pop_front();
  }
  cache_.emplace(std::make_pair(camera, k), raw);
  cache_order_.emplace_back(camera, k);
  cache_bytes_ += bytes;
}

std::vector<Silhouette> BatchFrames::Silhouettes(int k, const ModelParameters* predicted) {
  const SilhouetteOptions& so = silhouette_;
  const int n = recording_->NumCameras();
  const std::vector<cv::Mat> frames = Read(k);
  std::vector<Silhouette> views(n);
#pragma omp parallel for num_threads(threads_) schedule(dynamic)
  for (int c = 0; c < n; ++c) {
    const cv::Rect roi = predicted ? fitter_->RoiFor(*predicted, c)
                                   : DarkRegion(frames[c], backgrounds_[c], so,
                                                fitter_->options().roi_margin_px);
    views[c] = MakeSilhouette(frames[c], backgrounds_[c], so,
                              roi.empty() ? cv::Rect(0, 0, 1, 1) : roi);
  }
  UseStillBodies(k, &views);
  return views;
}

std::vector<Silhouette> BatchFrames::StartSilhouettes(int k) {
  return Silhouettes(k, nullptr);  // the still bodies where tracking takes them
}

}  // namespace wingbeat::fitting
