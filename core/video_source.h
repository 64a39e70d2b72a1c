#pragma once
// A camera's frames as one video file, decoded with OpenCV's FFmpeg backend, with frame-exact
// random access: Read(n) returns the n-th decoded frame whatever order frames are asked in.

#include <filesystem>
#include <memory>

#include <opencv2/videoio.hpp>

#include "core/frame_source.h"

namespace wingbeat {

struct VideoSourceOptions {
  // A target at most this many frames ahead is reached by decoding forward, not by seeking:
  // cheaper for inter-coded video and immune to inexact seeks.
  int max_forward_decode = 16;
  // At open, frames [0, seek_check_span) are decoded in order and a few of them compared with
  // the same frames reached by seeking; any difference means seeking is not exact for this
  // file and every access then decodes forward (from the start when going back). 0 disables.
  int seek_check_span = 48;

  void Check() const;
};

class VideoSource : public FrameSource {
 public:
  explicit VideoSource(const std::filesystem::path& path, const VideoSourceOptions& options = {});

  const FrameSourceInfo& Info() const override { return info_; }
  cv::Mat Read(int index) override;
  // False when the open-time check found seeking inexact (reads then decode forward).
  bool SeekingIsExact() const { return seek_exact_; }
  // The container's playback rate; Info().frame_rate_hz stays 0 (see the .cc for why).
  double PlaybackRateHz() const { return playback_rate_hz_; }

 private:
  void Reopen();
  bool SeekTo(int index);  // positions the decoder so that the next decoded frame is `index`
  void DecodeForwardTo(int index);
  cv::Mat DecodeNext();    // empty at the end of the stream
  int CountByDecoding();
  void CheckSeeking();

  std::filesystem::path path_;
  VideoSourceOptions options_;
  FrameSourceInfo info_;
  cv::VideoCapture capture_;
  int next_index_ = 0;  // index of the frame the decoder will return next
  bool seek_exact_ = true;
  double playback_rate_hz_ = 0;
  int cached_index_ = -1;  // the last frame returned, so repeated reads decode nothing
  cv::Mat cached_frame_;
};

}  // namespace wingbeat
