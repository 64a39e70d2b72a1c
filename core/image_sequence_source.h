#pragma once
// A camera's frames as numbered image files (PNG/TIFF/BMP, 8 or 16 bit) in one folder.

#include <filesystem>
#include <optional>
#include <string>

#include "core/frame_source.h"

namespace wingbeat {

// A printf-style file name pattern with exactly one integer field, e.g. "frame_%06d.png".
// Parsed by hand (not handed to printf) so a stray "%s" in a manifest cannot crash us.
class NumberedFileName {
 public:
  // Throws naming `origin` if the pattern has no integer field, several, or another field.
  NumberedFileName(const std::string& pattern, const std::string& origin);
  std::string Format(long long number) const;

 private:
  std::string prefix_, suffix_;
  int width_ = 0;
  bool zero_pad_ = false;
};

struct ImageSequenceOptions {
  std::filesystem::path folder;
  std::string pattern = "frame_%06d.png";
  int first_number = 0;
  // Effective bits of 16-bit files (e.g. 12 for a 12-bit camera); 16 if unset. 8-bit files are
  // always 8.
  std::optional<int> sixteen_bit_depth;

  void Check() const;
};

class ImageSequenceSource : public FrameSource {
 public:
  // Counts the frames by probing consecutive numbers from first_number (the first missing
  // number ends the sequence) and reads the first frame for its size and depth.
  explicit ImageSequenceSource(const ImageSequenceOptions& options);

  const FrameSourceInfo& Info() const override { return info_; }
  cv::Mat Read(int index) override;
  std::filesystem::path FramePath(int index) const;

 private:
  cv::Mat Load(const std::filesystem::path& file) const;  // Decode + CheckFrame
  static cv::Mat Decode(const std::filesystem::path& file);  // grey, as stored
  // Same size and depth as the first frame, values within the bit depth.
  void CheckFrame(const std::filesystem::path& file, const cv::Mat& image) const;

  ImageSequenceOptions options_;
  NumberedFileName file_name_;
  FrameSourceInfo info_;
  int cv_depth_ = CV_8U;
};

}  // namespace wingbeat
