#include "core/image_sequence_source.h"

#include <cctype>
#include <cstdio>
#include <limits>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace wingbeat {
namespace {

// Probing past the last frame finds a gap: a frame missing in the middle of the sequence.
constexpr int kGapLookahead = 100;

}  // namespace

NumberedFileName::NumberedFileName(const std::string& pattern, const std::string& origin) {
  bool found = false;
  std::string* out = &prefix_;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') {
      *out += pattern[i];
      continue;
    }
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      *out += '%';
      ++i;
      continue;
    }
    size_t j = i + 1;
    bool zero_pad = false;
    if (j < pattern.size() && pattern[j] == '0') {
      zero_pad = true;
      ++j;
    }
    int width = 0;
    while (j < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[j])) &&
           width < 100)
      width = width * 10 + (pattern[j++] - '0');
    if (j >= pattern.size() || (pattern[j] != 'd' && pattern[j] != 'i' && pattern[j] != 'u'))
      throw MakeError(origin, ": pattern '", pattern,
                      "' may only hold an integer field such as %06d");
    if (found)
      throw MakeError(origin, ": pattern '", pattern, "' has more than one number field");
    found = true;
    zero_pad_ = zero_pad;
    width_ = width;
    out = &suffix_;
    i = j;
  }
  if (!found)
    throw MakeError(origin, ": pattern '", pattern, "' has no number field (e.g. %06d)");
}

std::string NumberedFileName::Format(long long number) const {
  char digits[128];
  std::snprintf(digits, sizeof(digits), zero_pad_ ? "%0*lld" : "%*lld", width_, number);
  return prefix_ + digits + suffix_;
}

void ImageSequenceOptions::Check() const {
  if (folder.empty()) throw MakeError("image sequence: folder is empty");
  if (sixteen_bit_depth && (*sixteen_bit_depth < 1 || *sixteen_bit_depth > 16))
    throw MakeError(folder.string(), ": bit_depth ", *sixteen_bit_depth,
                    " is not in 1..16");
}

ImageSequenceSource::ImageSequenceSource(const ImageSequenceOptions& options)
    : options_(options), file_name_(options.pattern, options.folder.string()) {
  options_.Check();
  const std::string folder = options_.folder.string();
  if (!std::filesystem::is_directory(options_.folder))
    throw MakeError(folder, ": image folder does not exist");
  const std::filesystem::path first = FramePath(0);
  if (!std::filesystem::exists(first))
    throw MakeError(folder, ": no frames: first file ", first.filename().string(),
                    " (pattern '", options_.pattern, "', first_number ",
                    options_.first_number, ") does not exist");

  long long count = 1;
  while (count < std::numeric_limits<int>::max() &&
         std::filesystem::exists(options_.folder /
                                 file_name_.Format(options_.first_number + count)))
    ++count;
  info_.num_frames = static_cast<int>(count);

  info_.kind = "image_sequence";
  info_.description = (options_.folder / options_.pattern).string() + ", " +
                      std::to_string(count) + " frames found";
  for (int k = 1; k <= kGapLookahead; ++k) {
    const std::string later = file_name_.Format(options_.first_number + count + k);
    // A frame missing in the middle: the frames after it would be silently dropped.
    if (std::filesystem::exists(options_.folder / later))
      throw MakeError(folder, ": frame file ",
                      file_name_.Format(options_.first_number + count), " is missing though ",
                      later, " exists after it (frame ", count,
                      " of the sequence); the frames must be numbered without gaps");
  }

  const cv::Mat image = Decode(first);
  cv_depth_ = image.depth();
  if (cv_depth_ != CV_8U && cv_depth_ != CV_16U)
    throw MakeError(first.string(), ": unsupported pixel type (only 8- and 16-bit images)");
  info_.width = image.cols;
  info_.height = image.rows;
  info_.bit_depth = cv_depth_ == CV_8U ? 8 : options_.sixteen_bit_depth.value_or(16);
  CheckFrame(first, image);
}

std::filesystem::path ImageSequenceSource::FramePath(int index) const {
  return options_.folder / file_name_.Format(static_cast<long long>(options_.first_number) + index);
}

cv::Mat ImageSequenceSource::Read(int index) {
  if (index < 0 || index >= info_.num_frames)
    throw MakeError(options_.folder.string(), ": frame ", index, " out of range (0..",
                    info_.num_frames - 1, ")");
  return Load(FramePath(index));
}

cv::Mat ImageSequenceSource::Load(const std::filesystem::path& file) const {
  cv::Mat image = Decode(file);
  CheckFrame(file, image);
  return image;
}

cv::Mat ImageSequenceSource::Decode(const std::filesystem::path& file) {
  const std::string name = file.string();
  cv::Mat image = cv::imread(name, cv::IMREAD_UNCHANGED);
  if (image.empty()) throw MakeError(name, ": cannot read image (missing or corrupt)");
  if (image.channels() == 3) {
    cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, image, cv::COLOR_BGRA2GRAY);
  } else if (image.channels() != 1) {
    throw MakeError(name, ": unsupported number of channels ", image.channels());
  }
  return image;
}

void ImageSequenceSource::CheckFrame(const std::filesystem::path& file,
                                     const cv::Mat& image) const {
  const std::string name = file.string();
  if (image.cols != info_.width || image.rows != info_.height)
    throw MakeError(name, ": image is ", image.cols, "x", image.rows,
                    " but the first frame of the sequence is ", info_.width, "x",
                    info_.height);
  if (image.depth() != cv_depth_)
    throw MakeError(name, ": image is ", image.depth() == CV_8U ? 8 : 16,
                    "-bit but the first frame of the sequence is ",
                    cv_depth_ == CV_8U ? 8 : 16, "-bit");
  if (cv_depth_ == CV_16U && info_.bit_depth < 16) {
    double max_value = 0;
    cv::minMaxLoc(image, nullptr, &max_value);
    if (max_value > (1 << info_.bit_depth) - 1)
      throw MakeError(name, ": pixel value ", max_value, " exceeds the stated bit_depth ",
                      info_.bit_depth);
  }
}

}  // namespace wingbeat
