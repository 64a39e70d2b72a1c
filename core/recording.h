#pragma once
// An opened recording: the manifest plus one frame source per camera, checked against each
// other, and the range of synchronized frames every camera has.
//
// Synchronized frame k is camera c's frame k + frame_offset_c; [SyncBegin(), SyncEnd()) is every
// k valid in all cameras. Nothing big is cached: each Read() decodes from the source.
// Not thread-safe (video sources keep decoder state): open one Recording per thread.

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/frame_source.h"
#include "core/recording_manifest.h"

namespace wingbeat {

struct RecordingCamera {
  std::string name;
  CameraStreamSpec spec;      // as written in the manifest
  FrameSourceInfo source;     // as the source states it
  int frame_offset = 0;
  double frame_rate_hz = 0;   // manifest's value, else the source's; 0 if neither says
  double shutter_s = 0;       // manifest's value, else the source's; 0 if neither says
  int bit_depth = 8;          // the source's (checked against the manifest's)
  // This camera's own frames [first, last] expressed as synchronized frame numbers.
  long long SyncFirst() const { return -static_cast<long long>(frame_offset); }
  long long SyncLast() const { return source.num_frames - 1LL - frame_offset; }
};

class Recording {
 public:
  static Recording Open(const std::filesystem::path& manifest_path);
  static Recording Open(const RecordingManifest& manifest);

  Recording(Recording&&) noexcept;
  Recording& operator=(Recording&&) noexcept;
  ~Recording();

  const RecordingManifest& Manifest() const { return manifest_; }
  const std::string& Name() const { return manifest_.name; }
  int NumCameras() const { return static_cast<int>(cameras_.size()); }
  const RecordingCamera& camera(int i) const;
  // The rig's common frame rate (cameras that state one must agree); 0 if none states it.
  double FrameRateHz() const { return frame_rate_hz_; }

  // Half-open range of synchronized frame numbers k valid in every camera (may start < 0 when
  // offsets are positive).
  int SyncBegin() const { return sync_begin_; }
  int SyncEnd() const { return sync_end_; }
  int NumSyncFrames() const { return sync_end_ - sync_begin_; }
  // Duration of the synchronized range; 0 if the frame rate is unknown.
  double SyncDurationS() const;

  // Camera `cam`'s image at synchronized frame k. Throws naming the camera and frame if k is
  // outside [SyncBegin(), SyncEnd()) or the frame cannot be read.
  cv::Mat Read(int cam, int k);
  std::vector<cv::Mat> ReadAll(int k);

  // Human-readable summary: cameras and the synchronized range.
  std::string Describe() const;

 private:
  Recording() = default;

  RecordingManifest manifest_;
  std::vector<RecordingCamera> cameras_;
  std::vector<std::unique_ptr<FrameSource>> sources_;
  double frame_rate_hz_ = 0;
  int sync_begin_ = 0;
  int sync_end_ = 0;
};

}  // namespace wingbeat
