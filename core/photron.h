#pragma once
// Photron FASTCAM recordings: raw frames in a .mraw file described by a .cihx (XML, possibly
// after a binary prefix) or a .cih (text "Key : Value" lines) header. The .mraw is memory-mapped
// so a 20 GB recording costs no RAM beyond the pages a read touches.
//
// Pixel layouts (row-major, frames back to back, no padding):
//   8 bit:          one byte per pixel.
//   12 bit packed:  3 bytes hold 2 pixels, big-end first: p0 = b0<<4 | b1>>4,
//                   p1 = (b1&0xF)<<8 | b2.
//   16 bit:         little-endian uint16; the effective bits (e.g. 12) sit in the lower bits
//                   or the higher bits (effectiveBit side); Read() always returns them as
//                   0..2^bits-1.

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/frame_source.h"
#include "core/mapped_file.h"

namespace wingbeat {

enum class MrawPacking { k8Bit, k12BitPacked, k16Bit };
enum class EffectiveBitSide { kLower, kHigher };
enum class CihKind { kCihx, kCih };

struct PhotronHeader {
  int width = 0;
  int height = 0;
  long long total_frames = 0;
  long long start_frame = 0;  // trigger-relative number of the first frame (may be negative)
  double frame_rate_hz = 0;   // 0 if the header does not say
  double shutter_s = 0;       // 0 if the header does not say
  int color_bit = 0;          // bits per stored pixel: 8, 12 (packed) or 16
  int effective_bit_depth = 0;
  EffectiveBitSide effective_bit_side = EffectiveBitSide::kLower;

  MrawPacking Packing() const;  // throws for an unsupported color_bit
  long long FrameBytes() const;

  // Reads a .cihx or .cih (chosen by extension; .cihx content is also recognised by "<cih>").
  static PhotronHeader Read(const std::filesystem::path& path);
  static PhotronHeader ParseCihx(const std::string& text, const std::string& origin);
  static PhotronHeader ParseCih(const std::string& text, const std::string& origin);
};

// The header next to a .mraw: same stem with .cihx, then .cih. Throws if neither exists.
std::filesystem::path FindCihHeader(const std::filesystem::path& mraw_path);

// 12-bit packed <-> 16-bit values; `pixels` must be even. Exposed for tests and the writer.
void Unpack12(const std::uint8_t* packed, std::uint16_t* pixels, long long num_pixels);
void Pack12(const std::uint16_t* pixels, std::uint8_t* packed, long long num_pixels);

class MrawSource : public FrameSource {
 public:
  // `header` empty: FindCihHeader(mraw_path).
  explicit MrawSource(const std::filesystem::path& mraw_path,
                      const std::filesystem::path& header = {});
  ~MrawSource() override;
  MrawSource(const MrawSource&) = delete;
  MrawSource& operator=(const MrawSource&) = delete;

  const FrameSourceInfo& Info() const override { return info_; }
  // Thread-safe: reads only the mapping.
  cv::Mat Read(int index) override;
  const PhotronHeader& Header() const { return header_; }

 private:
  std::filesystem::path path_;
  PhotronHeader header_;
  FrameSourceInfo info_;
  MappedFile file_;
  const std::uint8_t* data_ = nullptr;  // file_.data()
  std::size_t mapped_bytes_ = 0;        // file_.size()
};

struct MrawWriterOptions {
  int width = 0;
  int height = 0;
  MrawPacking packing = MrawPacking::k16Bit;
  // Bits used by the values given to Append(): 8 for k8Bit, 12 for k12BitPacked, 1..16 for
  // k16Bit (where `side` says whether they are stored in the lower or higher bits).
  int effective_bits = 12;
  EffectiveBitSide side = EffectiveBitSide::kLower;
  double frame_rate_hz = 0;  // written if > 0
  double shutter_s = 0;      // written if > 0
  long long start_frame = 0;
  CihKind header_kind = CihKind::kCihx;

  void Check() const;
};

// Writes a .mraw frame by frame into a temporary beside it and, on Close(), renames it into
// place and writes its header next to it (same stem, .cihx or .cih): a failure or a killed
// process leaves the old file or none, never half of one. Used by tests.
class MrawWriter {
 public:
  MrawWriter(const std::filesystem::path& mraw_path, const MrawWriterOptions& options);
  ~MrawWriter();  // without Close(), discards the temporary (nothing is written)
  MrawWriter(const MrawWriter&) = delete;
  MrawWriter& operator=(const MrawWriter&) = delete;

  // `frame`: width × height, single channel; CV_8U for k8Bit, CV_16U otherwise, values within
  // effective_bits (0..2^bits-1, unshifted even for side kHigher).
  void Append(const cv::Mat& frame);
  // Flushes the data and writes the header; returns the header's path.
  std::filesystem::path Close();
  long long NumFrames() const { return num_frames_; }

 private:
  std::filesystem::path path_, tmp_;
  MrawWriterOptions options_;
  std::ofstream out_;
  long long num_frames_ = 0;
  bool closed_ = false;
  std::vector<std::uint8_t> buffer_;
};

// Writes `frames` in one go (see MrawWriter); returns the header's path.
std::filesystem::path WriteMraw(const std::filesystem::path& mraw_path,
                                const std::vector<cv::Mat>& frames,
                                const MrawWriterOptions& options);

// Header text for `header` (ignores its width/height consistency; used by the writer).
std::string FormatCihx(const PhotronHeader& header);
std::string FormatCih(const PhotronHeader& header);

}  // namespace wingbeat
