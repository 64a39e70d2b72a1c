#pragma once
// The batch's access to a recording's frames: each synchronized frame of every camera decoded
// once and kept (the passes, the merge and the refinement read each frame again), the
// per-camera background models, and the silhouettes the fits are made on.

#include <deque>
#include <map>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "core/recording.h"
#include "fitting/frame_fitter.h"
#include "fitting/silhouette.h"

namespace wingbeat::fitting {

struct BatchFramesOptions {
  // The frames read are kept up to this much memory (MiB; 0: each read decodes), the oldest
  // dropped first: a PNG at 896 × 488 takes a third of its silhouettes' time to decode.
  int cache_mb = 1024;
  void Check() const;
};

class BatchFrames {
 public:
  // `fitter` places the rois around predicted models; the background models are estimated
  // here (SilhouetteOptions::background_frames spread over the synchronized range).
  BatchFrames(Recording* recording, const FrameFitter* fitter, SilhouetteOptions silhouette,
              BatchFramesOptions options, int threads);

  // Synchronized frame k of every camera scaled to [0, 1] (CV_32F). The cameras are read in
  // parallel (each has its own source), and the frames as read are kept. Throws naming the
  // camera and frame for an empty or unreadable frame. Not thread-safe.
  std::vector<cv::Mat> Read(int k);

  // The silhouettes of synchronized frame k, each around the predicted model's projection
  // (nullptr: around the frame's whole dark region).
  std::vector<Silhouette> Silhouettes(int k, const ModelParameters* predicted);
  // The automatic search's views: Silhouettes(k, nullptr), whose bodies come from the still
  // parts of the frames around k on the cameras tracking takes them from (UseStillBodies).
  std::vector<Silhouette> StartSilhouettes(int k);
  // `views` with their bodies from the still parts of the frames around k (WithStillBody) on
  // the cameras whose frames are darker than their still body.
  void UseStillBodies(int k, std::vector<Silhouette>* views);

  const std::vector<BackgroundModel>& backgrounds() const { return backgrounds_; }
  const SilhouetteOptions& silhouette() const { return silhouette_; }
  // Camera frames decoded so far (the cache's misses; the background model's own reads aside).
  long decoded() const { return decoded_; }

 private:
  void EstimateBackgrounds();
  // Per camera, frames k + 3 j, |j| ≤ kStillHalfWindow, within the recording (a wingbeat's
  // sweep at 10 kHz and some 300 Hz).
  std::vector<std::vector<cv::Mat>> NearbyFrames(int k);
  void Keep(int camera, int k, const cv::Mat& raw);

  static constexpr int kStillHalfWindow = 4;
  // A camera whose frames' core darkness exceeds the still body's typical darkness by more
  // than 1 / kStillBodyRatio takes every body mask from the still frames.
  static constexpr double kStillBodyRatio = 0.9;

  Recording* recording_;
  const FrameFitter* fitter_;
  SilhouetteOptions silhouette_;
  BatchFramesOptions options_;
  int threads_;
  std::vector<BackgroundModel> backgrounds_;
  std::vector<char> still_body_;                         // per camera
  std::map<std::pair<int, int>, cv::Mat> cache_;          // (camera, frame) → as read
  std::deque<std::pair<int, int>> cache_order_;           // oldest first, for eviction
  size_t cache_bytes_ = 0;
  long decoded_ = 0;
};

}  // namespace wingbeat::fitting
