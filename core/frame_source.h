#pragma once
// Random-access, frame-exact readers of one camera's frames. Read(i) returns the i-th frame of
// the source (0-based, in recording order) as a single-channel CV_8U or CV_16U image whose
// values use `BitDepth()` bits (a 12-bit camera gives 0..4095 in CV_16U).

#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

namespace wingbeat {

struct FrameSourceInfo {
  std::string kind;         // "image_sequence", "video", "mraw", "cine"
  std::string description;  // e.g. the folder and pattern, or the file
  int num_frames = 0;
  int width = 0;
  int height = 0;
  int bit_depth = 8;             // effective bits per pixel of the values Read() returns
  double frame_rate_hz = 0;      // 0 if the source does not say
  double shutter_s = 0;          // 0 if the source does not say
  long long start_frame = 0;     // trigger-relative number of frame 0 (Photron start frame,
                                 // Phantom FirstImageNo; 0 otherwise)
  std::string trigger_time;      // UTC trigger time, ISO 8601 (Phantom); empty if unknown
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual const FrameSourceInfo& Info() const = 0;
  // Throws wingbeat::Error naming the file and frame if the frame cannot be read.
  virtual cv::Mat Read(int index) = 0;
  int NumFrames() const { return Info().num_frames; }
};

// Frame `index` scaled to [0, 1] as CV_32F, using the source's bit depth.
cv::Mat ToUnitFloat(const cv::Mat& frame, int bit_depth);

}  // namespace wingbeat
