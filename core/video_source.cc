#include "core/video_source.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace wingbeat {

void VideoSourceOptions::Check() const {
  if (max_forward_decode < 0) throw MakeError("video: max_forward_decode must be >= 0");
  if (seek_check_span < 0) throw MakeError("video: seek_check_span must be >= 0");
}

VideoSource::VideoSource(const std::filesystem::path& path, const VideoSourceOptions& options)
    : path_(path), options_(options) {
  options_.Check();
  const std::string name = path_.string();
  if (!std::filesystem::is_regular_file(path_)) throw MakeError(name, ": video file not found");
  Reopen();
  info_.kind = "video";
  info_.description = name;
  info_.width = static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_WIDTH));
  info_.height = static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_HEIGHT));
  info_.bit_depth = 8;
  // A container's rate is the playback rate (high-speed footage is usually exported at 25-30
  // fps, and many containers cannot even represent 10 kHz), not the capture rate: it is shown,
  // but the manifest's frame_rate_hz is what counts.
  const double fps = capture_.get(cv::CAP_PROP_FPS);
  playback_rate_hz_ = std::isfinite(fps) && fps > 0 ? fps : 0;
  info_.frame_rate_hz = 0;

  // The container's frame count is an estimate for some formats (duration × rate): trust it
  // only if its last frame decodes and nothing follows; otherwise count by decoding.
  const double stated = capture_.get(cv::CAP_PROP_FRAME_COUNT);
  int count = std::isfinite(stated) ? static_cast<int>(std::lround(stated)) : 0;
  bool count_ok = false;
  if (count > 0 && SeekTo(count - 1)) {
    const cv::Mat last = DecodeNext();
    count_ok = !last.empty() && next_index_ == count && !capture_.grab();
  }
  if (!count_ok) count = CountByDecoding();
  if (count <= 0) throw MakeError(name, ": video holds no decodable frame");
  info_.num_frames = count;
  Reopen();
  CheckSeeking();
  char rate[64];
  std::snprintf(rate, sizeof(rate), " (playback rate %.6g fps)", playback_rate_hz_);
  if (playback_rate_hz_ > 0) info_.description += rate;
  if (!seek_exact_) info_.description += " (seeking inexact: frames are decoded forward)";
}

void VideoSource::Reopen() {
  capture_.release();
  if (!capture_.open(path_.string(), cv::CAP_FFMPEG))
    throw MakeError(path_.string(), ": cannot open video (FFmpeg backend)");
  next_index_ = 0;
}

cv::Mat VideoSource::DecodeNext() {
  cv::Mat frame;
  if (!capture_.read(frame) || frame.empty()) return {};
  ++next_index_;
  if (frame.channels() == 3) {
    cv::cvtColor(frame, frame, cv::COLOR_BGR2GRAY);
  } else if (frame.channels() == 4) {
    cv::cvtColor(frame, frame, cv::COLOR_BGRA2GRAY);
  }
  if (frame.depth() != CV_8U)
    throw MakeError(path_.string(), ": frame ", next_index_ - 1, " is not 8-bit");
  return frame;
}

int VideoSource::CountByDecoding() {
  Reopen();
  int count = 0;
  while (capture_.grab()) ++count;
  return count;
}

bool VideoSource::SeekTo(int index) {
  if (index == next_index_) return true;
  if (!capture_.set(cv::CAP_PROP_POS_FRAMES, index)) return false;
  const double pos = capture_.get(cv::CAP_PROP_POS_FRAMES);
  if (std::lround(pos) != index) return false;
  next_index_ = index;
  return true;
}

void VideoSource::DecodeForwardTo(int index) {
  if (index < next_index_) Reopen();
  while (next_index_ < index) {
    if (!capture_.grab())
      throw MakeError(path_.string(), ": frame ", next_index_, " could not be decoded");
    ++next_index_;
  }
}

void VideoSource::CheckSeeking() {
  const int span = std::min(options_.seek_check_span, info_.num_frames);
  if (span < 3) return;
  // Frames near the end of the span, in the middle and near the start: a seek must land on
  // each exactly, including backwards.
  const int probes[] = {span - 1, span / 2, span / 5 + 1};
  cv::Mat expected[3];
  for (int i = 0; i < span; ++i) {
    const cv::Mat frame = DecodeNext();
    if (frame.empty())
      throw MakeError(path_.string(), ": frame ", i, " could not be decoded");
    for (int p = 0; p < 3; ++p)
      if (probes[p] == i) expected[p] = frame;
  }
  for (int p = 0; p < 3 && seek_exact_; ++p) {
    if (!SeekTo(probes[p])) {
      seek_exact_ = false;
      break;
    }
    const cv::Mat got = DecodeNext();
    seek_exact_ = !got.empty() && got.size() == expected[p].size() &&
                  cv::norm(got, expected[p], cv::NORM_INF) == 0;
  }
  Reopen();
}

cv::Mat VideoSource::Read(int index) {
  if (index < 0 || index >= info_.num_frames)
    throw MakeError(path_.string(), ": frame ", index, " out of range (0..",
                    info_.num_frames - 1, ")");
  if (index == cached_index_) return cached_frame_.clone();
  const bool close_ahead =
      index >= next_index_ && index - next_index_ <= options_.max_forward_decode;
  if (close_ahead || !seek_exact_) {
    DecodeForwardTo(index);
  } else if (!SeekTo(index)) {
    // A failed seek leaves the decoder position unknown: start over and decode forward.
    Reopen();
    DecodeForwardTo(index);
  }
  cv::Mat frame = DecodeNext();
  if (frame.empty()) {
    cached_index_ = -1;
    Reopen();  // the decoder may be anywhere now
    throw MakeError(path_.string(), ": frame ", index, " could not be decoded");
  }
  if (frame.cols != info_.width || frame.rows != info_.height)
    throw MakeError(path_.string(), ": frame ", index, " is ", frame.cols, "x", frame.rows,
                    ", expected ", info_.width, "x", info_.height);
  cached_index_ = index;
  cached_frame_ = frame;
  return frame.clone();
}

}  // namespace wingbeat
