#pragma once
// A small writer of Phantom .cine files for the tests, following Vision Research's published
// layout on its own (it shares no code with core/phantom_cine.cc): CINEFILEHEADER at 0,
// BITMAPINFOHEADER at 44, a 5692-byte SETUP (fields at their published offsets, the rest zero),
// the table of 64-bit image offsets, then each image's annotation block and pixels. Unpacked
// rows are written bottom-up (top-down with a negative biHeight), packed rows top-down; bFlipV
// reverses either. Bits are packed MSB first, one bit at a time.

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <vector>

#include <opencv2/core.hpp>

namespace wingbeat::test {

struct CineWriterOptions {
  int stored_bits = 8;  // 8 or 16 unpacked, 10 or 12 packed
  std::uint32_t real_bpp = 8;
  std::uint32_t frame_rate = 0;  // Hz
  std::uint32_t shutter_us = 0;  // legacy Shutter
  std::uint32_t shutter_ns = 0;  // ShutterNs
  std::int32_t first_image_no = 0;
  std::uint32_t trigger_seconds = 0;
  std::uint32_t trigger_fractions = 0;
  bool negative_height = false;
  bool flip_vertical = false;
  // Each image's annotation block is this many bytes plus 4 x (index % 3), so a reader must use
  // AnnotationSize rather than assume a size.
  std::uint32_t annotation_bytes = 8;
  bool images_in_reverse = false;  // store the last image first (the offset table still orders)
};

namespace cine_writer {

inline void Put16(std::vector<std::uint8_t>& b, std::size_t at, std::uint32_t v) {
  b[at] = static_cast<std::uint8_t>(v);
  b[at + 1] = static_cast<std::uint8_t>(v >> 8);
}
inline void Put32(std::vector<std::uint8_t>& b, std::size_t at, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) b[at + k] = static_cast<std::uint8_t>(v >> (8 * k));
}
inline void Put64(std::vector<std::uint8_t>& b, std::size_t at, std::uint64_t v) {
  for (int k = 0; k < 8; ++k) b[at + k] = static_cast<std::uint8_t>(v >> (8 * k));
}

// The pixels of `frame` as a cine image stores them.
inline std::vector<std::uint8_t> ImageBytes(const cv::Mat& frame, const CineWriterOptions& o) {
  const bool packed = o.stored_bits == 10 || o.stored_bits == 12;
  const bool bottom_up = (!packed && !o.negative_height) != o.flip_vertical;
  std::vector<std::uint8_t> out;
  std::uint64_t acc = 0;  // MSB-first bit accumulator for packed data
  int acc_bits = 0;
  for (int r = 0; r < frame.rows; ++r) {
    const int y = bottom_up ? frame.rows - 1 - r : r;
    for (int x = 0; x < frame.cols; ++x) {
      const std::uint32_t v =
          frame.depth() == CV_8U ? frame.at<std::uint8_t>(y, x) : frame.at<std::uint16_t>(y, x);
      if (o.stored_bits == 8) {
        out.push_back(static_cast<std::uint8_t>(v));
      } else if (o.stored_bits == 16) {
        out.push_back(static_cast<std::uint8_t>(v & 0xFF));
        out.push_back(static_cast<std::uint8_t>(v >> 8));
      } else {
        for (int bit = o.stored_bits - 1; bit >= 0; --bit) {
          acc = acc << 1 | ((v >> bit) & 1u);
          if (++acc_bits == 8) {
            out.push_back(static_cast<std::uint8_t>(acc));
            acc = 0;
            acc_bits = 0;
          }
        }
      }
    }
  }
  if (acc_bits != 0) throw std::runtime_error("cine writer: pixels do not fill whole bytes");
  return out;
}

}  // namespace cine_writer

// Layout constants the tests use to damage files on purpose.
constexpr std::size_t kCineBitmapAt = 44;
constexpr std::size_t kCineSetupAt = 84;
constexpr std::size_t kCineSetupBytes = 5692;
constexpr std::size_t kCineOffsetsAt = kCineSetupAt + kCineSetupBytes;

// The bytes of a cine file holding `frames` (CV_8U for 8 bits, CV_16U otherwise).
inline std::vector<std::uint8_t> BuildCine(const std::vector<cv::Mat>& frames,
                                           const CineWriterOptions& o) {
  using namespace cine_writer;
  const int n = static_cast<int>(frames.size());
  const int w = frames.at(0).cols, h = frames.at(0).rows;
  const std::uint32_t frame_bytes =
      static_cast<std::uint32_t>(static_cast<long long>(w) * h * o.stored_bits / 8);
  std::vector<std::uint8_t> b(kCineOffsetsAt + 8 * static_cast<std::size_t>(n), 0);
  // CINEFILEHEADER
  b[0] = 'C';
  b[1] = 'I';
  Put16(b, 2, 44);                                                // Headersize
  Put16(b, 4, 0);                                                 // Compression: grey
  Put16(b, 6, 1);                                                 // Version
  Put32(b, 8, static_cast<std::uint32_t>(o.first_image_no - 5));  // FirstMovieImage
  Put32(b, 12, static_cast<std::uint32_t>(n + 10));               // TotalImageCount
  Put32(b, 16, static_cast<std::uint32_t>(o.first_image_no));     // FirstImageNo
  Put32(b, 20, static_cast<std::uint32_t>(n));                    // ImageCount
  Put32(b, 24, kCineBitmapAt);
  Put32(b, 28, kCineSetupAt);
  Put32(b, 32, kCineOffsetsAt);
  Put32(b, 36, o.trigger_fractions);
  Put32(b, 40, o.trigger_seconds);
  // BITMAPINFOHEADER
  const std::size_t bi = kCineBitmapAt;
  Put32(b, bi + 0, 40);
  Put32(b, bi + 4, static_cast<std::uint32_t>(w));
  Put32(b, bi + 8, static_cast<std::uint32_t>(o.negative_height ? -h : h));
  Put16(b, bi + 12, 1);                            // biPlanes
  Put16(b, bi + 14, o.stored_bits == 8 ? 8 : 16);  // biBitCount
  Put32(b, bi + 16, o.stored_bits == 10 ? 256 : o.stored_bits == 12 ? 1024 : 0);
  Put32(b, bi + 20, frame_bytes);  // biSizeImage
  // SETUP
  const std::size_t s = kCineSetupAt;
  b[s + 140] = 'S';
  b[s + 141] = 'T';
  Put16(b, s + 142, kCineSetupBytes);  // Length
  Put32(b, s + 760, o.flip_vertical ? 1 : 0);
  Put32(b, s + 768, o.frame_rate);
  Put32(b, s + 772, o.shutter_us);
  Put32(b, s + 896, o.real_bpp);
  Put32(b, s + 1568, o.shutter_ns);
  // Images after the offset table.
  for (int k = 0; k < n; ++k) {
    const int i = o.images_in_reverse ? n - 1 - k : k;
    const std::uint32_t annotation = o.annotation_bytes + 4 * static_cast<std::uint32_t>(i % 3);
    const std::size_t at = b.size();
    Put64(b, kCineOffsetsAt + 8 * static_cast<std::size_t>(i), at);
    b.resize(at + annotation, 0xA5);  // filler the reader must skip
    Put32(b, at, annotation);
    Put32(b, at + annotation - 4, frame_bytes);
    const std::vector<std::uint8_t> pixels = ImageBytes(frames[i], o);
    b.insert(b.end(), pixels.begin(), pixels.end());
  }
  return b;
}

inline void WriteBytes(const std::filesystem::path& path, const std::vector<std::uint8_t>& b) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

inline void WriteCine(const std::filesystem::path& path, const std::vector<cv::Mat>& frames,
                      const CineWriterOptions& o) {
  WriteBytes(path, BuildCine(frames, o));
}

}  // namespace wingbeat::test
