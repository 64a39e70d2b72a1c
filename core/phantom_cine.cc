#include "core/phantom_cine.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <limits>

#include <opencv2/core.hpp>

#include "core/error.h"
#include "core/mapped_file.h"
#include "core/photron.h"

namespace wingbeat {
namespace {

// Field offsets of the published layout (see phantom_cine.h).
constexpr std::size_t kFileHeaderBytes = 44;
constexpr std::size_t kBitmapHeaderBytes = 40;
constexpr std::size_t kSetupMark = 140, kSetupLength = 142, kSetupFlipV = 760;
constexpr std::size_t kSetupFrameRate = 768, kSetupShutterUs = 772, kSetupRealBpp = 896;
constexpr std::size_t kSetupShutterNs = 1568;
// The setup must reach RealBPP; older, shorter setups lack the fields read here.
constexpr std::size_t kMinSetupBytes = kSetupRealBpp + 4;
constexpr std::uint32_t kBiPacked10 = 256, kBiPacked12 = 1024;

std::uint32_t U16(const std::uint8_t* p) { return static_cast<std::uint32_t>(p[0] | p[1] << 8); }
std::uint32_t U32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
         static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}
std::int32_t I32(const std::uint8_t* p) { return static_cast<std::int32_t>(U32(p)); }
std::uint64_t U64(const std::uint8_t* p) {
  return static_cast<std::uint64_t>(U32(p)) | static_cast<std::uint64_t>(U32(p + 4)) << 32;
}

// Throws unless [offset, offset + length) lies inside the file.
void RequireInside(std::uint64_t offset, std::uint64_t length, std::size_t size,
                   const std::string& origin, const std::string& what) {
  if (offset > size || length > size - offset)
    throw MakeError(origin, ": ", what, " (bytes ", offset, "..", offset + length,
                    ") lies past the end of the file (", size, " bytes; truncated?)");
}

void ParseFileHeader(const std::uint8_t* d, std::size_t size, const std::string& origin,
                     CineHeader& h) {
  if (size < kFileHeaderBytes || d[0] != 'C' || d[1] != 'I')
    throw MakeError(origin, ": not a Phantom cine file (no \"CI\" file header)");
  if (U16(d + 2) < kFileHeaderBytes)
    throw MakeError(origin, ": cine header size ", U16(d + 2), " is below ", kFileHeaderBytes);
  h.compression = static_cast<int>(U16(d + 4));
  h.first_movie_image = I32(d + 8);
  h.total_image_count = U32(d + 12);
  h.first_image_no = I32(d + 16);
  h.image_count = U32(d + 20);
  h.off_image_header = U32(d + 24);
  h.off_setup = U32(d + 28);
  h.off_image_offsets = U32(d + 32);
  h.trigger_fractions = U32(d + 36);
  h.trigger_seconds = U32(d + 40);
  if (h.compression != 0)
    throw MakeError(origin, ": cine compression ", h.compression,
                    h.compression == 1   ? " (JPEG)"
                    : h.compression == 2 ? " (colour CFA)"
                                         : "",
                    " is not supported; only grey, uncompressed cines are");
  if (h.image_count <= 0) throw MakeError(origin, ": cine ImageCount is 0 (no images)");
  if (h.total_image_count > 0 && h.image_count > h.total_image_count)
    throw MakeError(origin, ": cine ImageCount ", h.image_count, " exceeds TotalImageCount ",
                    h.total_image_count);
  if (h.image_count > std::numeric_limits<int>::max())
    throw MakeError(origin, ": more images than supported (", h.image_count, ")");
}

void ParseBitmapHeader(const std::uint8_t* d, std::size_t size, const std::string& origin,
                       CineHeader& h) {
  RequireInside(h.off_image_header, kBitmapHeaderBytes, size, origin,
                "BITMAPINFOHEADER at OffImageHeader");
  const std::uint8_t* b = d + h.off_image_header;
  const std::int32_t height = I32(b + 8);
  h.width = I32(b + 4);
  h.height = height < 0 ? -height : height;
  h.bit_count = static_cast<int>(U16(b + 14));
  h.bi_compression = U32(b + 16);
  h.size_image = U32(b + 20);
  h.bottom_up = height > 0;
  if (h.width <= 0 || h.height <= 0 || height == std::numeric_limits<std::int32_t>::min())
    throw MakeError(origin, ": image size ", h.width, "x", height, " is not positive");
  if (static_cast<long long>(h.width) * h.height > std::numeric_limits<std::int32_t>::max())
    throw MakeError(origin, ": image size ", h.width, "x", h.height, " is implausibly large");
  if (h.bit_count == 24 || h.bit_count == 48)
    throw MakeError(origin, ": colour cine (", h.bit_count,
                    " bits per pixel) is not supported; only monochrome");
}

void ParseSetup(const std::uint8_t* d, std::size_t size, const std::string& origin, CineHeader& h) {
  RequireInside(h.off_setup, kSetupLength + 2, size, origin, "SETUP at OffSetup");
  const std::uint8_t* s = d + h.off_setup;
  if (s[kSetupMark] != 'S' || s[kSetupMark + 1] != 'T')
    throw MakeError(origin, ": SETUP has no \"ST\" mark (an early cine layout, not supported)");
  const std::uint32_t length = U16(s + kSetupLength);
  if (length < kMinSetupBytes)
    throw MakeError(origin, ": SETUP Length ", length, " is below ", kMinSetupBytes,
                    " bytes (too old to hold FrameRate, Shutter and RealBPP)");
  RequireInside(h.off_setup, length, size, origin, "SETUP at OffSetup");
  h.flip_vertical = U32(s + kSetupFlipV) != 0;
  h.frame_rate_hz = U32(s + kSetupFrameRate);
  h.real_bpp = static_cast<int>(U32(s + kSetupRealBpp));
  const std::uint32_t shutter_ns = length >= kSetupShutterNs + 4 ? U32(s + kSetupShutterNs) : 0;
  h.exposure_s = shutter_ns > 0 ? shutter_ns * 1e-9 : U32(s + kSetupShutterUs) * 1e-6;
}

// Packing from biCompression and biBitCount; effective bits from RealBPP (when it fits).
void DerivePacking(const std::string& origin, CineHeader& h) {
  if (h.bi_compression == 0) {
    if (h.bit_count != 8 && h.bit_count != 16)
      throw MakeError(origin, ": unsupported biBitCount ", h.bit_count, " (expected 8 or 16)");
    h.packing = h.bit_count == 8 ? CinePacking::k8Bit : CinePacking::k16Bit;
  } else if (h.bi_compression == kBiPacked10 || h.bi_compression == kBiPacked12) {
    h.packing =
        h.bi_compression == kBiPacked10 ? CinePacking::k10BitPacked : CinePacking::k12BitPacked;
    h.bottom_up = false;  // packed frames are stored top-down
  } else {
    throw MakeError(origin, ": unsupported biCompression ", h.bi_compression,
                    " (expected 0 unpacked, 256 10-bit packed or 1024 12-bit packed)");
  }
  if (h.flip_vertical) h.bottom_up = !h.bottom_up;
  const int stored = h.StoredBits();
  h.effective_bits = h.real_bpp >= 1 && h.real_bpp <= stored ? h.real_bpp : stored;
  const long long pixels = static_cast<long long>(h.width) * h.height;
  if ((pixels * stored) % (stored == 10 ? 40 : stored == 12 ? 24 : 8) != 0)
    throw MakeError(origin, ": ", h.width, "x", h.height, " pixels do not fill whole ", stored,
                    "-bit packing groups");
  if (h.size_image != 0 && h.size_image != h.FrameBytes())
    throw MakeError(origin, ": biSizeImage ", h.size_image, " is not ", h.width, "x", h.height,
                    " x ", stored, " bits = ", h.FrameBytes(), " bytes (padded rows?)");
}

// The offset table lies in the file and every image could fit (its block is checked on read).
void CheckImageOffsets(const std::uint8_t* d, std::size_t size, const std::string& origin,
                       const CineHeader& h) {
  RequireInside(h.off_image_offsets, static_cast<std::uint64_t>(h.image_count) * 8, size, origin,
                "image offset table (ImageCount " + std::to_string(h.image_count) +
                    " x 8 bytes at OffImageOffsets)");
  const std::uint8_t* table = d + h.off_image_offsets;
  for (long long i = 0; i < h.image_count; ++i) {
    const std::uint64_t at = U64(table + 8 * i);
    RequireInside(at, 8 + static_cast<std::uint64_t>(h.FrameBytes()), size, origin,
                  "image " + std::to_string(i) + " at offset " + std::to_string(at));
  }
}

}  // namespace

int CineHeader::StoredBits() const {
  switch (packing) {
    case CinePacking::k8Bit:
      return 8;
    case CinePacking::k16Bit:
      return 16;
    case CinePacking::k10BitPacked:
      return 10;
    case CinePacking::k12BitPacked:
      return 12;
  }
  return 0;
}

long long CineHeader::FrameBytes() const {
  return static_cast<long long>(width) * height * StoredBits() / 8;
}

std::string CineHeader::TriggerTimeText() const {
  if (trigger_seconds == 0 && trigger_fractions == 0) return {};
  const std::time_t seconds = trigger_seconds;
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  const long long micro = (static_cast<long long>(trigger_fractions) * 1000000) >> 32;
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%04d-%02d-%02dT%02d:%02d:%02d.%06lldZ", utc.tm_year + 1900,
                utc.tm_mon + 1, utc.tm_mday, utc.tm_hour, utc.tm_min, utc.tm_sec, micro);
  return buf;
}

CineHeader CineHeader::Parse(const std::uint8_t* data, std::size_t size,
                             const std::string& origin) {
  CineHeader h;
  ParseFileHeader(data, size, origin, h);
  ParseBitmapHeader(data, size, origin, h);
  ParseSetup(data, size, origin, h);
  DerivePacking(origin, h);
  CheckImageOffsets(data, size, origin, h);
  return h;
}

void Unpack10(const std::uint8_t* packed, std::uint16_t* pixels, long long num_pixels) {
  for (long long i = 0; i + 3 < num_pixels; i += 4, packed += 5) {
    pixels[i] = static_cast<std::uint16_t>(packed[0] << 2 | packed[1] >> 6);
    pixels[i + 1] = static_cast<std::uint16_t>((packed[1] & 0x3F) << 4 | packed[2] >> 4);
    pixels[i + 2] = static_cast<std::uint16_t>((packed[2] & 0x0F) << 6 | packed[3] >> 2);
    pixels[i + 3] = static_cast<std::uint16_t>((packed[3] & 0x03) << 8 | packed[4]);
  }
}

CineSource::CineSource(const std::filesystem::path& cine_path) : path_(cine_path) {
  const std::string name = path_.string();
  if (!std::filesystem::is_regular_file(path_)) throw MakeError(name, ": .cine file not found");
  file_ = MappedFile(path_);
  if (file_.size() == 0) throw MakeError(name, ": empty file, not a Phantom cine file");
  data_ = file_.data();
  mapped_bytes_ = file_.size();
  header_ = CineHeader::Parse(data_, mapped_bytes_, name);
  ImagePixels(static_cast<int>(header_.image_count) - 1);  // a cut-off file loses its end
  info_.kind = "cine";
  info_.description =
      name + " (" + std::to_string(header_.StoredBits()) +
      (header_.packing == CinePacking::k10BitPacked || header_.packing == CinePacking::k12BitPacked
           ? "-bit packed)"
           : "-bit)");
  info_.num_frames = static_cast<int>(header_.image_count);
  info_.width = header_.width;
  info_.height = header_.height;
  info_.bit_depth = header_.effective_bits;
  info_.frame_rate_hz = header_.frame_rate_hz;
  info_.shutter_s = header_.exposure_s;
  info_.start_frame = header_.first_image_no;
  info_.trigger_time = header_.TriggerTimeText();
}

CineSource::~CineSource() = default;

const std::uint8_t* CineSource::ImagePixels(int index) const {
  const std::string name = path_.string();
  const std::uint64_t at = U64(data_ + header_.off_image_offsets + 8 * static_cast<size_t>(index));
  const std::uint32_t annotation = U32(data_ + at);  // inside: CheckImageOffsets
  if (annotation < 8)
    throw MakeError(name, ": image ", index, " has AnnotationSize ", annotation,
                    " (below the 8 bytes of its size fields)");
  const std::string what = "image " + std::to_string(index);
  RequireInside(at, annotation, mapped_bytes_, name, what + " annotation block");
  const std::uint32_t image_size = U32(data_ + at + annotation - 4);
  if (image_size != header_.FrameBytes())
    throw MakeError(name, ": image ", index, " holds ", image_size, " bytes, not ",
                    header_.FrameBytes(), " (", header_.width, "x", header_.height, " x ",
                    header_.StoredBits(), " bits)");
  RequireInside(at + annotation, image_size, mapped_bytes_, name, what + " pixels");
  return data_ + at + annotation;
}

cv::Mat CineSource::Decode(const std::uint8_t* pixels) const {
  const long long n = static_cast<long long>(header_.width) * header_.height;
  if (header_.packing == CinePacking::k8Bit) {
    cv::Mat out(header_.height, header_.width, CV_8U);
    std::memcpy(out.data, pixels, static_cast<size_t>(n));
    return out;
  }
  cv::Mat out(header_.height, header_.width, CV_16U);
  std::uint16_t* px = out.ptr<std::uint16_t>();
  switch (header_.packing) {
    case CinePacking::k10BitPacked:
      Unpack10(pixels, px, n);
      break;
    case CinePacking::k12BitPacked:
      Unpack12(pixels, px, n);
      break;
    default:
      for (long long i = 0; i < n; ++i) px[i] = static_cast<std::uint16_t>(U16(pixels + 2 * i));
  }
  return out;
}

cv::Mat CineSource::Read(int index) {
  if (index < 0 || index >= info_.num_frames)
    throw MakeError(path_.string(), ": frame ", index, " out of range (0..", info_.num_frames - 1,
                    ")");
  cv::Mat frame = Decode(ImagePixels(index));
  if (header_.bottom_up) {
    cv::Mat upright;
    cv::flip(frame, upright, 0);
    frame = upright;
  }
  // Values beyond RealBPP bits would break Read()'s 0..2^bits-1 promise; saturate them.
  if (header_.effective_bits < header_.StoredBits())
    cv::min(frame, cv::Scalar((1 << header_.effective_bits) - 1), frame);
  return frame;
}

}  // namespace wingbeat
