#pragma once
// Vision Research Phantom recordings: a .cine file holds its headers and its frames. The file is
// memory-mapped, so a 20 GB recording costs no RAM beyond the pages a read touches.
//
// Layout (Vision Research's published cine file format; little-endian, offsets in bytes):
//   CINEFILEHEADER at 0: Type "CI" (0), Headersize (2), Compression (4: 0 grey, 1 JPEG,
//     2 uninterpolated colour), Version (6), FirstMovieImage (8, int32), TotalImageCount (12),
//     FirstImageNo (16, int32: trigger-relative number of the first saved image), ImageCount
//     (20), OffImageHeader (24), OffSetup (28), OffImageOffsets (32), TriggerTime (36: uint32
//     fractions of a second in units of 2^-32 s, then uint32 seconds since 1970, UTC).
//   BITMAPINFOHEADER at OffImageHeader: biWidth (4, int32), biHeight (8, int32), biBitCount
//     (14), biCompression (16: 0 unpacked, 256 10-bit packed, 1024 12-bit packed),
//     biSizeImage (20).
//   SETUP at OffSetup: Mark "ST" (140), Length (142: bytes of the setup), bFlipV (760),
//     FrameRate (768, uint32 Hz), Shutter (772, uint32 µs), RealBPP (896, uint32 effective bits),
//     ShutterNs (1568, uint32 ns; preferred to Shutter when Length covers it and it is non-zero).
//   Image offsets at OffImageOffsets: ImageCount int64 file positions, one per image. Each image
//     starts with an annotation block whose first uint32 is its size (AnnotationSize, counting
//     itself and the uint32 ImageSize that ends the block); the pixels follow the block.
//
// Pixels: unpacked frames hold 8-bit bytes or 16-bit little-endian words (the RealBPP effective
// bits in the lower bits), rows bottom-up as in a bitmap (top-down when biHeight < 0). Packed
// frames are one MSB-first bit stream of top-down rows: 10 bit = 4 pixels in 5 bytes, 12 bit =
// 2 pixels in 3 bytes (as Photron's). bFlipV set reverses the row order of either kind; the
// packed and bFlipV rules are those of FFmpeg's cine demuxer. Phantom's 10-bit packed codes are a
// companded form of 12-bit sensor values (Vision Research's LinLUT expands them); Read()
// returns the 10-bit codes as stored, with bit depth 10.

#include <cstdint>
#include <filesystem>
#include <string>

#include "core/frame_source.h"
#include "core/mapped_file.h"

namespace wingbeat {

enum class CinePacking { k8Bit, k16Bit, k10BitPacked, k12BitPacked };

struct CineHeader {
  // CINEFILEHEADER
  int compression = 0;
  long long first_movie_image = 0;
  long long total_image_count = 0;
  long long first_image_no = 0;  // trigger-relative number of image 0 of the file
  long long image_count = 0;
  std::uint32_t off_image_header = 0;
  std::uint32_t off_setup = 0;
  std::uint32_t off_image_offsets = 0;
  std::uint32_t trigger_seconds = 0;    // since 1970-01-01, UTC
  std::uint32_t trigger_fractions = 0;  // units of 2^-32 s
  // BITMAPINFOHEADER
  int width = 0;
  int height = 0;     // |biHeight|
  int bit_count = 0;  // biBitCount
  std::uint32_t bi_compression = 0;
  long long size_image = 0;  // biSizeImage (0 if the file leaves it out)
  // SETUP
  bool flip_vertical = false;  // bFlipV
  double frame_rate_hz = 0;    // 0 if the setup does not say
  double exposure_s = 0;       // ShutterNs, else Shutter; 0 if neither says
  int real_bpp = 0;            // RealBPP as stored (0 if absent)
  // Derived
  CinePacking packing = CinePacking::k8Bit;
  int effective_bits = 8;  // bits of the values Read() returns
  bool bottom_up = true;   // stored rows run from the bottom of the image to the top

  int StoredBits() const;  // 8, 10, 12 or 16
  long long FrameBytes() const;
  // UTC trigger time, ISO 8601 with microseconds ("2024-05-01T12:34:56.789012Z"); empty if 0.
  std::string TriggerTimeText() const;

  // Parses and checks the headers of a cine file held in `data` (`size` bytes); `origin` names
  // the file in errors. Does not look at the images' annotation blocks.
  static CineHeader Parse(const std::uint8_t* data, std::size_t size, const std::string& origin);
};

// 10-bit packed -> 16-bit values (4 pixels in 5 bytes, MSB first); `num_pixels` a multiple of 4.
void Unpack10(const std::uint8_t* packed, std::uint16_t* pixels, long long num_pixels);

class CineSource : public FrameSource {
 public:
  explicit CineSource(const std::filesystem::path& cine_path);
  ~CineSource() override;
  CineSource(const CineSource&) = delete;
  CineSource& operator=(const CineSource&) = delete;

  const FrameSourceInfo& Info() const override { return info_; }
  // Thread-safe: reads only the mapping. Frame i is the file's i-th saved image (trigger-
  // relative number Header().first_image_no + i).
  cv::Mat Read(int index) override;
  const CineHeader& Header() const { return header_; }

 private:
  const std::uint8_t* ImagePixels(int index) const;  // checks the image's annotation block
  cv::Mat Decode(const std::uint8_t* pixels) const;  // rows as stored

  std::filesystem::path path_;
  CineHeader header_;
  FrameSourceInfo info_;
  MappedFile file_;
  const std::uint8_t* data_ = nullptr;  // file_.data()
  std::size_t mapped_bytes_ = 0;        // file_.size()
};

}  // namespace wingbeat
