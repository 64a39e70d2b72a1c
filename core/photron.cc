#include "core/photron.h"

#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <system_error>

#include <opencv2/core.hpp>

#include "core/error.h"
#include "core/json_io.h"
#include "core/mapped_file.h"
#include "core/output_files.h"

namespace wingbeat {
namespace {

std::string Trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return {};
  const size_t e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string ReadWholeFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw MakeError(path.string(), ": cannot open header file");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

long long ParseInteger(const std::string& value, const std::string& field,
                       const std::string& origin) {
  const std::string v = Trim(value);
  long long out = 0;
  const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), out);
  if (v.empty() || ec != std::errc() || end != v.data() + v.size())
    throw MakeError(origin, ": field '", field, "' is '", v, "', not an integer");
  return out;
}

double ParseReal(const std::string& value, const std::string& field, const std::string& origin) {
  const std::string v = Trim(value);
  char* end = nullptr;
  errno = 0;
  const double out = std::strtod(v.c_str(), &end);
  if (v.empty() || errno != 0 || end != v.c_str() + v.size() || !std::isfinite(out))
    throw MakeError(origin, ": field '", field, "' is '", v, "', not a number");
  return out;
}

// Photron writes shutter times as "1/20000" (.cih) or as a number; a number above 1 can only
// be the denominator (no high-speed shutter stays open a second), so both forms are accepted.
double ParseShutter(const std::string& value, const std::string& field,
                    const std::string& origin) {
  const std::string v = Trim(value);
  const size_t slash = v.find('/');
  double seconds;
  if (slash != std::string::npos) {
    const double num = ParseReal(v.substr(0, slash), field, origin);
    const double den = ParseReal(v.substr(slash + 1), field, origin);
    if (den == 0) throw MakeError(origin, ": field '", field, "' is '", v, "', divides by 0");
    seconds = num / den;
  } else {
    seconds = ParseReal(v, field, origin);
    if (seconds > 1) seconds = 1.0 / seconds;
  }
  if (seconds < 0) throw MakeError(origin, ": field '", field, "' is negative");
  return seconds;
}

EffectiveBitSide ParseSide(const std::string& value, const std::string& field,
                           const std::string& origin) {
  const std::string v = Lower(Trim(value));
  if (v == "lower") return EffectiveBitSide::kLower;
  if (v == "higher") return EffectiveBitSide::kHigher;
  throw MakeError(origin, ": field '", field, "' is '", Trim(value),
                  "', expected Higher or Lower");
}

// The text between <name ...> and </name> inside [begin, end), or nullopt.
std::optional<std::pair<size_t, size_t>> FindElement(const std::string& xml, size_t begin,
                                                     size_t end, const std::string& name) {
  const std::string open = "<" + name;
  const std::string close = "</" + name + ">";
  size_t at = begin;
  while ((at = xml.find(open, at)) != std::string::npos && at < end) {
    const size_t after = at + open.size();
    if (after < xml.size() && (xml[after] == '>' || std::isspace(static_cast<unsigned char>(
                                                        xml[after])))) {
      const size_t content = xml.find('>', after);
      if (content == std::string::npos || content >= end) return std::nullopt;
      if (xml[content - 1] == '/') return std::make_pair(content + 1, content + 1);  // <a/>
      const size_t stop = xml.find(close, content + 1);
      if (stop == std::string::npos || stop > end) return std::nullopt;
      return std::make_pair(content + 1, stop);
    }
    at = after;
  }
  return std::nullopt;
}

// Value of a '/'-separated element path below <cih>, e.g. "frameInfo/totalFrame".
std::optional<std::string> CihxValue(const std::string& xml, const std::string& path) {
  size_t begin = 0, end = xml.size();
  std::stringstream parts(path);
  std::string part;
  while (std::getline(parts, part, '/')) {
    const auto range = FindElement(xml, begin, end, part);
    if (!range) return std::nullopt;
    std::tie(begin, end) = *range;
  }
  return Trim(xml.substr(begin, end - begin));
}

void Validate(PhotronHeader& h, const std::string& origin) {
  if (h.width <= 0 || h.height <= 0)
    throw MakeError(origin, ": image size ", h.width, "x", h.height, " is not positive");
  if (h.total_frames <= 0) throw MakeError(origin, ": total frame count ", h.total_frames,
                                           " holds no frames");
  if (h.color_bit != 8 && h.color_bit != 12 && h.color_bit != 16)
    throw MakeError(origin, ": unsupported bit depth ", h.color_bit,
                    " (color bit must be 8, 12 (packed) or 16; colour recordings are not "
                    "supported)");
  if (h.effective_bit_depth == 0) h.effective_bit_depth = h.color_bit;
  if (h.color_bit == 8) h.effective_bit_depth = 8;  // 8-bit files have no spare bits
  if (h.effective_bit_depth < 1 || h.effective_bit_depth > h.color_bit)
    throw MakeError(origin, ": effective bit depth ", h.effective_bit_depth, " does not fit ",
                    h.color_bit, "-bit pixels");
  if ((static_cast<long long>(h.width) * h.height * h.color_bit) % 8 != 0)
    throw MakeError(origin, ": width x height x bits = ", h.width, " x ", h.height, " x ",
                    h.color_bit, " is not a whole number of bytes per frame");
}

std::string FormatNumber(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.10g", v);
  return buf;
}

}  // namespace

MrawPacking PhotronHeader::Packing() const {
  switch (color_bit) {
    case 8: return MrawPacking::k8Bit;
    case 12: return MrawPacking::k12BitPacked;
    case 16: return MrawPacking::k16Bit;
  }
  throw MakeError("unsupported Photron bit depth ", color_bit);
}

long long PhotronHeader::FrameBytes() const {
  return static_cast<long long>(width) * height * color_bit / 8;
}

PhotronHeader PhotronHeader::ParseCihx(const std::string& text, const std::string& origin) {
  // Real .cihx files start with a binary block; the XML is what lies within <cih>...</cih>.
  const size_t begin = text.find("<cih>");
  const size_t end = text.rfind("</cih>");
  if (begin == std::string::npos || end == std::string::npos || end < begin)
    throw MakeError(origin, ": no <cih>...</cih> element (not a .cihx header)");
  const std::string xml = text.substr(begin + 5, end - begin - 5);
  auto required = [&](const std::string& path) {
    const auto v = CihxValue(xml, path);
    if (!v) throw MakeError(origin, ": missing field '", path, "'");
    return *v;
  };
  PhotronHeader h;
  h.total_frames = ParseInteger(required("frameInfo/totalFrame"), "frameInfo/totalFrame", origin);
  if (auto v = CihxValue(xml, "frameInfo/startFrame"))
    h.start_frame = ParseInteger(*v, "frameInfo/startFrame", origin);
  if (auto v = CihxValue(xml, "recordInfo/recordRate"))
    h.frame_rate_hz = ParseReal(*v, "recordInfo/recordRate", origin);
  if (auto v = CihxValue(xml, "recordInfo/shutterSpeed"))
    h.shutter_s = ParseShutter(*v, "recordInfo/shutterSpeed", origin);
  h.width = static_cast<int>(ParseInteger(required("imageDataInfo/resolution/width"),
                                          "imageDataInfo/resolution/width", origin));
  h.height = static_cast<int>(ParseInteger(required("imageDataInfo/resolution/height"),
                                           "imageDataInfo/resolution/height", origin));
  h.color_bit = static_cast<int>(ParseInteger(required("imageDataInfo/colorInfo/bit"),
                                              "imageDataInfo/colorInfo/bit", origin));
  if (auto v = CihxValue(xml, "imageDataInfo/effectiveBit/depth"))
    h.effective_bit_depth =
        static_cast<int>(ParseInteger(*v, "imageDataInfo/effectiveBit/depth", origin));
  if (auto v = CihxValue(xml, "imageDataInfo/effectiveBit/side"))
    h.effective_bit_side = ParseSide(*v, "imageDataInfo/effectiveBit/side", origin);
  if (auto v = CihxValue(xml, "imageFileInfo/fileFormat"); v && Lower(*v) != "mraw")
    throw MakeError(origin, ": field 'imageFileInfo/fileFormat' is '", *v,
                    "'; only MRaw recordings are supported");
  Validate(h, origin);
  return h;
}

PhotronHeader PhotronHeader::ParseCih(const std::string& text, const std::string& origin) {
  std::map<std::string, std::string> fields;
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    const size_t colon = line.find(':');
    if (line.empty() || line[0] == '#' || colon == std::string::npos) continue;
    fields.emplace(Trim(line.substr(0, colon)), Trim(line.substr(colon + 1)));
  }
  auto find = [&](const std::string& key) -> std::optional<std::string> {
    auto it = fields.find(key);
    if (it == fields.end()) return std::nullopt;
    return it->second;
  };
  auto required = [&](const std::string& key) {
    const auto v = find(key);
    if (!v) throw MakeError(origin, ": missing field '", key, "'");
    return *v;
  };
  PhotronHeader h;
  h.total_frames = ParseInteger(required("Total Frame"), "Total Frame", origin);
  if (auto v = find("Start Frame")) h.start_frame = ParseInteger(*v, "Start Frame", origin);
  if (auto v = find("Record Rate(fps)"))
    h.frame_rate_hz = ParseReal(*v, "Record Rate(fps)", origin);
  if (auto v = find("Shutter Speed(s)"))
    h.shutter_s = ParseShutter(*v, "Shutter Speed(s)", origin);
  h.width = static_cast<int>(ParseInteger(required("Image Width"), "Image Width", origin));
  h.height = static_cast<int>(ParseInteger(required("Image Height"), "Image Height", origin));
  h.color_bit = static_cast<int>(ParseInteger(required("Color Bit"), "Color Bit", origin));
  if (auto v = find("EffectiveBit Depth"))
    h.effective_bit_depth = static_cast<int>(ParseInteger(*v, "EffectiveBit Depth", origin));
  if (auto v = find("EffectiveBit Side"))
    h.effective_bit_side = ParseSide(*v, "EffectiveBit Side", origin);
  if (auto v = find("File Format"); v && Lower(*v) != "mraw")
    throw MakeError(origin, ": field 'File Format' is '", *v,
                    "'; only MRaw recordings are supported");
  Validate(h, origin);
  return h;
}

PhotronHeader PhotronHeader::Read(const std::filesystem::path& path) {
  if (!std::filesystem::is_regular_file(path))
    throw MakeError(path.string(), ": Photron header not found");
  const std::string text = ReadWholeFile(path);
  if (Lower(path.extension().string()) == ".cihx" || text.find("<cih>") != std::string::npos)
    return ParseCihx(text, path.string());
  return ParseCih(text, path.string());
}

std::filesystem::path FindCihHeader(const std::filesystem::path& mraw_path) {
  for (const char* ext : {".cihx", ".cih"}) {
    std::filesystem::path candidate = mraw_path;
    candidate.replace_extension(ext);
    if (std::filesystem::exists(candidate)) return candidate;
  }
  std::filesystem::path stem = mraw_path;
  stem.replace_extension();
  throw MakeError(mraw_path.string(), ": no Photron header (looked for ", stem.string(),
                  ".cihx and .cih; name one with \"header\")");
}

void Unpack12(const std::uint8_t* packed, std::uint16_t* pixels, long long num_pixels) {
  for (long long i = 0; i + 1 < num_pixels; i += 2, packed += 3) {
    pixels[i] = static_cast<std::uint16_t>(packed[0] << 4 | packed[1] >> 4);
    pixels[i + 1] = static_cast<std::uint16_t>((packed[1] & 0xF) << 8 | packed[2]);
  }
}

void Pack12(const std::uint16_t* pixels, std::uint8_t* packed, long long num_pixels) {
  for (long long i = 0; i + 1 < num_pixels; i += 2, packed += 3) {
    packed[0] = static_cast<std::uint8_t>(pixels[i] >> 4);
    packed[1] = static_cast<std::uint8_t>((pixels[i] & 0xF) << 4 | (pixels[i + 1] >> 8 & 0xF));
    packed[2] = static_cast<std::uint8_t>(pixels[i + 1] & 0xFF);
  }
}

MrawSource::MrawSource(const std::filesystem::path& mraw_path,
                       const std::filesystem::path& header)
    : path_(mraw_path) {
  const std::string name = path_.string();
  if (!std::filesystem::is_regular_file(path_)) throw MakeError(name, ": .mraw file not found");
  const std::filesystem::path header_path = header.empty() ? FindCihHeader(path_) : header;
  header_ = PhotronHeader::Read(header_path);

  file_ = MappedFile(path_);
  const long long expected = header_.total_frames * header_.FrameBytes();
  if (static_cast<long long>(file_.size()) != expected)
    throw MakeError(name, ": file is ", static_cast<long long>(file_.size()), " bytes but ",
                    header_path.string(), " describes ", header_.total_frames, " frames x ",
                    header_.FrameBytes(), " bytes = ", expected, " bytes",
                    static_cast<long long>(file_.size()) < expected ? " (truncated recording?)"
                                                                    : "");
  if (header_.total_frames > std::numeric_limits<int>::max())
    throw MakeError(name, ": more frames than supported (", header_.total_frames, ")");
  data_ = file_.data();
  mapped_bytes_ = file_.size();

  info_.kind = "mraw";
  info_.description = name + " (header " + header_path.filename().string() + ", " +
                      std::to_string(header_.color_bit) +
                      (header_.color_bit == 12 ? "-bit packed)" : "-bit)");
  info_.num_frames = static_cast<int>(header_.total_frames);
  info_.width = header_.width;
  info_.height = header_.height;
  info_.bit_depth = header_.effective_bit_depth;
  info_.frame_rate_hz = header_.frame_rate_hz;
  info_.shutter_s = header_.shutter_s;
  info_.start_frame = header_.start_frame;
}

MrawSource::~MrawSource() = default;

cv::Mat MrawSource::Read(int index) {
  if (index < 0 || index >= info_.num_frames)
    throw MakeError(path_.string(), ": frame ", index, " out of range (0..",
                    info_.num_frames - 1, ")");
  const std::uint8_t* frame = data_ + static_cast<size_t>(index) * header_.FrameBytes();
  const long long num_pixels = static_cast<long long>(header_.width) * header_.height;
  switch (header_.Packing()) {
    case MrawPacking::k8Bit: {
      cv::Mat out(header_.height, header_.width, CV_8U);
      std::memcpy(out.data, frame, static_cast<size_t>(num_pixels));
      return out;
    }
    case MrawPacking::k12BitPacked: {
      cv::Mat out(header_.height, header_.width, CV_16U);
      Unpack12(frame, out.ptr<std::uint16_t>(), num_pixels);
      if (header_.effective_bit_depth < 12) {
        // Fewer effective bits in a 12-bit word: apply the side like 16-bit data.
        const int spare = 12 - header_.effective_bit_depth;
        const auto mask = static_cast<std::uint16_t>((1u << header_.effective_bit_depth) - 1);
        std::uint16_t* px = out.ptr<std::uint16_t>();
        for (long long i = 0; i < num_pixels; ++i)
          px[i] = header_.effective_bit_side == EffectiveBitSide::kHigher
                      ? static_cast<std::uint16_t>(px[i] >> spare)
                      : static_cast<std::uint16_t>(px[i] & mask);
      }
      return out;
    }
    case MrawPacking::k16Bit: {
      cv::Mat out(header_.height, header_.width, CV_16U);
      std::uint16_t* px = out.ptr<std::uint16_t>();
      std::memcpy(px, frame, static_cast<size_t>(num_pixels) * 2);
      if constexpr (std::endian::native == std::endian::big)
        for (long long i = 0; i < num_pixels; ++i)
          px[i] = static_cast<std::uint16_t>(px[i] >> 8 | px[i] << 8);
      const int spare = 16 - header_.effective_bit_depth;
      if (spare > 0) {
        if (header_.effective_bit_side == EffectiveBitSide::kHigher) {
          for (long long i = 0; i < num_pixels; ++i)
            px[i] = static_cast<std::uint16_t>(px[i] >> spare);
        } else {
          // Unused high bits should be 0; masking keeps Read()'s 0..2^bits-1 promise.
          const auto mask = static_cast<std::uint16_t>((1u << header_.effective_bit_depth) - 1);
          for (long long i = 0; i < num_pixels; ++i) px[i] &= mask;
        }
      }
      return out;
    }
  }
  return {};
}

void MrawWriterOptions::Check() const {
  if (width <= 0 || height <= 0)
    throw MakeError("mraw writer: image size ", width, "x", height, " is not positive");
  switch (packing) {
    case MrawPacking::k8Bit:
      if (effective_bits != 8) throw MakeError("mraw writer: 8-bit data needs effective_bits 8");
      break;
    case MrawPacking::k12BitPacked:
      if (effective_bits != 12)
        throw MakeError("mraw writer: 12-bit packed data needs effective_bits 12");
      if ((static_cast<long long>(width) * height) % 2 != 0)
        throw MakeError("mraw writer: 12-bit packing needs an even pixel count, got ", width,
                        "x", height);
      break;
    case MrawPacking::k16Bit:
      if (effective_bits < 1 || effective_bits > 16)
        throw MakeError("mraw writer: effective_bits ", effective_bits, " is not in 1..16");
      break;
  }
  if (frame_rate_hz < 0 || shutter_s < 0)
    throw MakeError("mraw writer: frame rate and shutter must not be negative");
}

MrawWriter::MrawWriter(const std::filesystem::path& mraw_path, const MrawWriterOptions& options)
    : path_(mraw_path), tmp_(TemporaryBeside(mraw_path)), options_(options) {
  options_.Check();
  CheckOutputFile(path_, /*force=*/true);  // never replaces a device, folder or pipe
  out_.open(tmp_, std::ios::binary | std::ios::trunc);
  if (!out_)
    throw MakeError(path_.string(), ": cannot create .mraw file (", std::strerror(errno), ")");
}

MrawWriter::~MrawWriter() {
  if (closed_) return;
  out_.close();
  std::error_code ignored;
  std::filesystem::remove(tmp_, ignored);
}

void MrawWriter::Append(const cv::Mat& frame) {
  if (closed_) throw MakeError(path_.string(), ": Append() after Close()");
  const bool eight = options_.packing == MrawPacking::k8Bit;
  if (frame.cols != options_.width || frame.rows != options_.height || frame.channels() != 1 ||
      frame.depth() != (eight ? CV_8U : CV_16U))
    throw MakeError(path_.string(), ": frame ", num_frames_, " must be ", options_.width, "x",
                    options_.height, " single-channel ", eight ? "CV_8U" : "CV_16U");
  const cv::Mat pixels = frame.isContinuous() ? frame : frame.clone();
  const long long n = static_cast<long long>(options_.width) * options_.height;
  if (!eight) {
    double max_value = 0;
    cv::minMaxLoc(pixels, nullptr, &max_value);
    if (max_value > (1 << options_.effective_bits) - 1)
      throw MakeError(path_.string(), ": frame ", num_frames_, " holds value ", max_value,
                      " beyond ", options_.effective_bits, " bits");
  }
  switch (options_.packing) {
    case MrawPacking::k8Bit:
      buffer_.assign(pixels.data, pixels.data + n);
      break;
    case MrawPacking::k12BitPacked:
      buffer_.resize(static_cast<size_t>(n / 2 * 3));
      Pack12(pixels.ptr<std::uint16_t>(), buffer_.data(), n);
      break;
    case MrawPacking::k16Bit: {
      buffer_.resize(static_cast<size_t>(n * 2));
      const int shift = options_.side == EffectiveBitSide::kHigher ? 16 - options_.effective_bits
                                                                   : 0;
      const std::uint16_t* px = pixels.ptr<std::uint16_t>();
      for (long long i = 0; i < n; ++i) {
        const auto v = static_cast<std::uint16_t>(px[i] << shift);
        buffer_[2 * i] = static_cast<std::uint8_t>(v & 0xFF);  // little-endian on disk
        buffer_[2 * i + 1] = static_cast<std::uint8_t>(v >> 8);
      }
      break;
    }
  }
  out_.write(reinterpret_cast<const char*>(buffer_.data()),
             static_cast<std::streamsize>(buffer_.size()));
  if (!out_) throw MakeError(path_.string(), ": write failed at frame ", num_frames_);
  ++num_frames_;
}

std::filesystem::path MrawWriter::Close() {
  if (closed_) throw MakeError(path_.string(), ": Close() called twice");
  closed_ = true;
  out_.close();
  if (!out_) {
    std::error_code ignored;
    std::filesystem::remove(tmp_, ignored);
    throw MakeError(path_.string(), ": write failed; the file is unchanged");
  }
  ReplaceWithTemporary(tmp_, path_);
  PhotronHeader h;
  h.width = options_.width;
  h.height = options_.height;
  h.total_frames = num_frames_;
  h.start_frame = options_.start_frame;
  h.frame_rate_hz = options_.frame_rate_hz;
  h.shutter_s = options_.shutter_s;
  h.color_bit = options_.packing == MrawPacking::k8Bit          ? 8
                : options_.packing == MrawPacking::k12BitPacked ? 12
                                                                : 16;
  h.effective_bit_depth = options_.effective_bits;
  h.effective_bit_side = options_.side;
  std::filesystem::path header = path_;
  header.replace_extension(options_.header_kind == CihKind::kCihx ? ".cihx" : ".cih");
  WriteTextFileAtomically(header,
                          options_.header_kind == CihKind::kCihx ? FormatCihx(h) : FormatCih(h));
  return header;
}

std::filesystem::path WriteMraw(const std::filesystem::path& mraw_path,
                                const std::vector<cv::Mat>& frames,
                                const MrawWriterOptions& options) {
  MrawWriter writer(mraw_path, options);
  for (const cv::Mat& frame : frames) writer.Append(frame);
  return writer.Close();
}

std::string FormatCihx(const PhotronHeader& h) {
  const char* side = h.effective_bit_side == EffectiveBitSide::kHigher ? "Higher" : "Lower";
  std::ostringstream x;
  x << "<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"yes\"?>\n"
    << "<cih>\n"
    << "  <fileInfo><date></date><time></time></fileInfo>\n"
    << "  <deviceInfo><deviceName>wingbeat</deviceName></deviceInfo>\n"
    << "  <frameInfo>\n"
    << "    <totalFrame>" << h.total_frames << "</totalFrame>\n"
    << "    <recordedFrame>" << h.total_frames << "</recordedFrame>\n"
    << "    <startFrame>" << h.start_frame << "</startFrame>\n"
    << "  </frameInfo>\n"
    << "  <recordInfo>\n";
  if (h.frame_rate_hz > 0)
    x << "    <recordRate>" << FormatNumber(h.frame_rate_hz) << "</recordRate>\n";
  if (h.shutter_s > 0)
    x << "    <shutterSpeed>" << FormatNumber(h.shutter_s) << "</shutterSpeed>\n";
  x << "  </recordInfo>\n"
    << "  <imageDataInfo>\n"
    << "    <resolution><width>" << h.width << "</width><height>" << h.height
    << "</height></resolution>\n"
    << "    <colorInfo><type>Mono</type><bit>" << h.color_bit << "</bit></colorInfo>\n"
    << "    <effectiveBit><depth>" << h.effective_bit_depth << "</depth><side>" << side
    << "</side></effectiveBit>\n"
    << "  </imageDataInfo>\n"
    << "  <imageFileInfo><fileFormat>MRaw</fileFormat></imageFileInfo>\n"
    << "  <basicInfo><comment>written by wingbeat</comment></basicInfo>\n"
    << "</cih>\n";
  return x.str();
}

std::string FormatCih(const PhotronHeader& h) {
  std::ostringstream x;
  x << "#Camera Information Header\n";
  if (h.frame_rate_hz > 0) x << "Record Rate(fps) : " << FormatNumber(h.frame_rate_hz) << "\n";
  if (h.shutter_s > 0) {
    // Photron's own form is 1/N; keep it when N is whole.
    const double denominator = 1.0 / h.shutter_s;
    if (std::abs(denominator - std::round(denominator)) < 1e-6 * denominator)
      x << "Shutter Speed(s) : 1/" << std::llround(denominator) << "\n";
    else
      x << "Shutter Speed(s) : " << FormatNumber(h.shutter_s) << "\n";
  }
  x << "Total Frame : " << h.total_frames << "\n"
    << "Original Total Frame : " << h.total_frames << "\n"
    << "Start Frame : " << h.start_frame << "\n"
    << "Image Width : " << h.width << "\n"
    << "Image Height : " << h.height << "\n"
    << "Color Type : Mono\n"
    << "Color Bit : " << h.color_bit << "\n"
    << "File Format : MRaw\n"
    << "EffectiveBit Depth : " << h.effective_bit_depth << "\n"
    << "EffectiveBit Side : " << (h.effective_bit_side == EffectiveBitSide::kHigher ? "Higher"
                                                                                     : "Lower")
    << "\n";
  return x.str();
}

}  // namespace wingbeat
