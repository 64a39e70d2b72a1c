// Photron .mraw + .cihx/.cih: every layout (8, 12 packed, 16 lower/higher) read back frame-exact
// in random order through both header kinds, the 12-bit packing against hand-computed bytes,
// and each malformed input failing with a message that names what is wrong.

#include <algorithm>
#include <fstream>
#include <numeric>
#include <random>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/photron.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

using test::ErrorOf;

constexpr int kWidth = 96, kHeight = 64;

// Values fill the effective range and vary per pixel and frame; frame i's first pixel is i.
cv::Mat IndexedFrame(int index, int bits, int width = kWidth, int height = kHeight) {
  const int type = bits <= 8 ? CV_8U : CV_16U;
  const int max_value = (1 << bits) - 1;
  cv::Mat m(height, width, type);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const int v = (y == 0 && x == 0) ? index : (x * 131 + y * 977 + index * 37) % (max_value + 1);
      if (type == CV_8U) m.at<uchar>(y, x) = static_cast<uchar>(v);
      else m.at<ushort>(y, x) = static_cast<ushort>(v);
    }
  // Both extremes present, so a wrong shift or mask cannot pass.
  if (type == CV_16U) {
    m.at<ushort>(0, 1) = static_cast<ushort>(max_value);
  } else {
    m.at<uchar>(0, 1) = static_cast<uchar>(max_value);
  }
  return m;
}

bool Identical(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

std::vector<std::uint8_t> FileBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

std::string ReadText(const std::filesystem::path& path) {
  const auto bytes = FileBytes(path);
  return {bytes.begin(), bytes.end()};
}

// Real .cihx files start with a binary block before the XML: NULs, high bytes and stray '<'.
void PrependBinaryPrefix(const std::filesystem::path& cihx) {
  std::string prefix = "CIHX";
  for (int i = 0; i < 300; ++i) prefix += static_cast<char>((i * 89 + 3) % 256);
  prefix += "<ci\x01<cih\x02";
  WriteText(cihx, prefix + ReadText(cihx));
}

MrawWriterOptions Options(MrawPacking packing, int bits, EffectiveBitSide side, CihKind kind) {
  MrawWriterOptions o;
  o.width = kWidth;
  o.height = kHeight;
  o.packing = packing;
  o.effective_bits = bits;
  o.side = side;
  o.frame_rate_hz = 20000;
  o.shutter_s = 1.0 / 50000;
  o.start_frame = -120;
  o.header_kind = kind;
  return o;
}

std::filesystem::path WriteIndexed(const std::filesystem::path& mraw, const MrawWriterOptions& o,
                                   int n) {
  std::vector<cv::Mat> frames;
  for (int i = 0; i < n; ++i) frames.push_back(IndexedFrame(i, o.effective_bits));
  return WriteMraw(mraw, frames, o);
}

TEST(Pack12, MatchesHandComputedBytes) {
  // p0 = b0<<4 | b1>>4, p1 = (b1&0xF)<<8 | b2.
  const std::uint16_t pixels[4] = {0xABC, 0x123, 0x000, 0xFFF};
  const std::uint8_t expected[6] = {0xAB, 0xC1, 0x23, 0x00, 0x0F, 0xFF};
  std::uint8_t packed[6] = {};
  Pack12(pixels, packed, 4);
  EXPECT_TRUE(std::equal(packed, packed + 6, expected));
  std::uint16_t unpacked[4] = {};
  Unpack12(expected, unpacked, 4);
  EXPECT_TRUE(std::equal(unpacked, unpacked + 4, pixels));
}

TEST(MrawWriter, WritesTheDocumentedBytes) {
  test::ScratchDir dir("mrawbytes");
  cv::Mat frame(1, 2, CV_16U);
  frame.at<ushort>(0, 0) = 0xABC;
  frame.at<ushort>(0, 1) = 0x123;
  auto o = Options(MrawPacking::k12BitPacked, 12, EffectiveBitSide::kLower, CihKind::kCih);
  o.width = 2;
  o.height = 1;
  WriteMraw(dir / "p.mraw", {frame}, o);
  EXPECT_EQ(FileBytes(dir / "p.mraw"), (std::vector<std::uint8_t>{0xAB, 0xC1, 0x23}));

  o.packing = MrawPacking::k16Bit;
  o.side = EffectiveBitSide::kHigher;
  WriteMraw(dir / "h.mraw", {frame}, o);  // 12 bits in the high end, little-endian
  EXPECT_EQ(FileBytes(dir / "h.mraw"), (std::vector<std::uint8_t>{0xC0, 0xAB, 0x30, 0x12}));
  o.side = EffectiveBitSide::kLower;
  WriteMraw(dir / "l.mraw", {frame}, o);
  EXPECT_EQ(FileBytes(dir / "l.mraw"), (std::vector<std::uint8_t>{0xBC, 0x0A, 0x23, 0x01}));
  MrawSource higher(dir / "h.mraw");
  EXPECT_TRUE(Identical(higher.Read(0), frame));
}

struct LayoutCase {
  const char* name;
  MrawPacking packing;
  int bits;
  EffectiveBitSide side;
  CihKind header;
};

void PrintTo(const LayoutCase& c, std::ostream* os) { *os << c.name; }

class MrawFrameExact : public ::testing::TestWithParam<LayoutCase> {};

TEST_P(MrawFrameExact, RandomOrderReadsAndHeaderFields) {
  const LayoutCase c = GetParam();
  test::ScratchDir dir("mraw");
  constexpr int kFrames = 40;
  const auto o = Options(c.packing, c.bits, c.side, c.header);
  const std::filesystem::path header = WriteIndexed(dir / "cam.mraw", o, kFrames);
  EXPECT_EQ(header.extension(), c.header == CihKind::kCihx ? ".cihx" : ".cih");
  if (c.header == CihKind::kCihx) PrependBinaryPrefix(header);

  MrawSource source(dir / "cam.mraw");  // header found by stem
  const FrameSourceInfo& info = source.Info();
  EXPECT_EQ(info.kind, "mraw");
  EXPECT_EQ(info.num_frames, kFrames);
  EXPECT_EQ(info.width, kWidth);
  EXPECT_EQ(info.height, kHeight);
  EXPECT_EQ(info.bit_depth, c.bits);
  EXPECT_DOUBLE_EQ(info.frame_rate_hz, 20000);
  EXPECT_NEAR(info.shutter_s, 2e-5, 1e-12);
  EXPECT_EQ(info.start_frame, -120);

  std::vector<int> order(kFrames);
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), std::mt19937(11));
  for (int i : order) {
    const cv::Mat frame = source.Read(i);
    ASSERT_EQ(frame.depth() == CV_8U ? frame.at<uchar>(0, 0) : frame.at<ushort>(0, 0), i);
    ASSERT_TRUE(Identical(frame, IndexedFrame(i, c.bits))) << "frame " << i;
    double max_value = 0;
    cv::minMaxLoc(frame, nullptr, &max_value);
    ASSERT_EQ(max_value, (1 << c.bits) - 1);
  }
  EXPECT_THROW(source.Read(kFrames), Error);
  EXPECT_THROW(source.Read(-1), Error);
}

INSTANTIATE_TEST_SUITE_P(
    Layouts, MrawFrameExact,
    ::testing::Values(
        LayoutCase{"bit8_cihx", MrawPacking::k8Bit, 8, EffectiveBitSide::kLower, CihKind::kCihx},
        LayoutCase{"bit8_cih", MrawPacking::k8Bit, 8, EffectiveBitSide::kLower, CihKind::kCih},
        LayoutCase{"packed12_cihx", MrawPacking::k12BitPacked, 12, EffectiveBitSide::kLower,
                   CihKind::kCihx},
        LayoutCase{"packed12_cih", MrawPacking::k12BitPacked, 12, EffectiveBitSide::kLower,
                   CihKind::kCih},
        LayoutCase{"bit16_lower12_cihx", MrawPacking::k16Bit, 12, EffectiveBitSide::kLower,
                   CihKind::kCihx},
        LayoutCase{"bit16_lower12_cih", MrawPacking::k16Bit, 12, EffectiveBitSide::kLower,
                   CihKind::kCih},
        LayoutCase{"bit16_higher12_cihx", MrawPacking::k16Bit, 12, EffectiveBitSide::kHigher,
                   CihKind::kCihx},
        LayoutCase{"bit16_higher12_cih", MrawPacking::k16Bit, 12, EffectiveBitSide::kHigher,
                   CihKind::kCih},
        LayoutCase{"bit16_full_cih", MrawPacking::k16Bit, 16, EffectiveBitSide::kLower,
                   CihKind::kCih}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(PhotronHeader, ParsesAPhotronStyleCih) {
  const std::string cih =
      "#Camera Information Header\r\n"
      "Date : 2024/05/01\r\n"
      "Time : 10:11:12\r\n"
      "Record Rate(fps) : 10000\r\n"
      "Shutter Speed(s) : 1/20000\r\n"
      "Total Frame : 5457\r\n"
      "Start Frame : -4000\r\n"
      "Image Width : 896\r\n"
      "Image Height : 488\r\n"
      "Color Type : Mono\r\n"
      "Color Bit : 12\r\n"
      "File Format : MRaw\r\n"
      "EffectiveBit Depth : 12\r\n"
      "EffectiveBit Side : Higher\r\n";
  const PhotronHeader h = PhotronHeader::ParseCih(cih, "x.cih");
  EXPECT_EQ(h.total_frames, 5457);
  EXPECT_EQ(h.start_frame, -4000);
  EXPECT_EQ(h.width, 896);
  EXPECT_EQ(h.height, 488);
  EXPECT_EQ(h.color_bit, 12);
  EXPECT_EQ(h.Packing(), MrawPacking::k12BitPacked);
  EXPECT_EQ(h.FrameBytes(), 896 * 488 * 3 / 2);
  EXPECT_DOUBLE_EQ(h.frame_rate_hz, 10000);
  EXPECT_DOUBLE_EQ(h.shutter_s, 5e-5);
  EXPECT_EQ(h.effective_bit_side, EffectiveBitSide::kHigher);
}

TEST(PhotronHeader, CihxShutterAsDenominatorOrSeconds) {
  auto xml = [](const std::string& shutter) {
    return "\x01\x02<cih><frameInfo><totalFrame>3</totalFrame></frameInfo><recordInfo>"
           "<recordRate>5000</recordRate><shutterSpeed>" + shutter +
           "</shutterSpeed></recordInfo><imageDataInfo><resolution><width>4</width>"
           "<height>2</height></resolution><colorInfo><bit>16</bit></colorInfo>"
           "<effectiveBit><depth>12</depth><side>Lower</side></effectiveBit>"
           "</imageDataInfo></cih>";
  };
  EXPECT_NEAR(PhotronHeader::ParseCihx(xml("10000"), "x").shutter_s, 1e-4, 1e-15);
  EXPECT_NEAR(PhotronHeader::ParseCihx(xml("0.0001"), "x").shutter_s, 1e-4, 1e-15);
  EXPECT_NEAR(PhotronHeader::ParseCihx(xml("1/10000"), "x").shutter_s, 1e-4, 1e-15);
  EXPECT_EQ(PhotronHeader::ParseCihx(xml("1"), "x").effective_bit_depth, 12);
}

TEST(MrawSource, ExplicitHeaderAndCihxPreferredOverCih) {
  test::ScratchDir dir("mrawhdr");
  auto o = Options(MrawPacking::k8Bit, 8, EffectiveBitSide::kLower, CihKind::kCih);
  WriteIndexed(dir / "a.mraw", o, 3);
  std::filesystem::rename(dir / "a.cih", dir / "elsewhere.cih");
  EXPECT_THROW(MrawSource(dir / "a.mraw"), Error);
  MrawSource named(dir / "a.mraw", dir / "elsewhere.cih");
  EXPECT_EQ(named.NumFrames(), 3);
  // A .cihx next to it wins over the .cih: give them different frame rates to tell.
  std::filesystem::copy(dir / "elsewhere.cih", dir / "a.cih");
  o.header_kind = CihKind::kCihx;
  o.frame_rate_hz = 7000;
  WriteIndexed(dir / "a.mraw", o, 3);
  EXPECT_DOUBLE_EQ(MrawSource(dir / "a.mraw").Info().frame_rate_hz, 7000);
}

TEST(MrawSource, MissingFileOrHeaderNamesIt) {
  test::ScratchDir dir("mrawmiss");
  const std::string no_file = ErrorOf([&] { MrawSource s(dir / "none.mraw"); });
  EXPECT_NE(no_file.find("none.mraw"), std::string::npos) << no_file;
  EXPECT_NE(no_file.find("not found"), std::string::npos) << no_file;
  WriteText(dir / "lonely.mraw", std::string(16, '\0'));
  const std::string no_header = ErrorOf([&] { MrawSource s(dir / "lonely.mraw"); });
  EXPECT_NE(no_header.find("lonely.cihx"), std::string::npos) << no_header;
  EXPECT_NE(no_header.find("no Photron header"), std::string::npos) << no_header;
}

TEST(MrawSource, TruncatedFileStatesBothSizes) {
  test::ScratchDir dir("mrawtrunc");
  const auto o = Options(MrawPacking::k12BitPacked, 12, EffectiveBitSide::kLower, CihKind::kCihx);
  WriteIndexed(dir / "cam.mraw", o, 10);
  const long long frame_bytes = kWidth * kHeight * 3 / 2;
  std::filesystem::resize_file(dir / "cam.mraw", 9 * frame_bytes + 100);
  const std::string message = ErrorOf([&] { MrawSource s(dir / "cam.mraw"); });
  EXPECT_NE(message.find("cam.mraw"), std::string::npos) << message;
  EXPECT_NE(message.find(std::to_string(9 * frame_bytes + 100) + " bytes"), std::string::npos)
      << message;
  EXPECT_NE(message.find(std::to_string(10 * frame_bytes) + " bytes"), std::string::npos)
      << message;
  EXPECT_NE(message.find("truncated"), std::string::npos) << message;
}

TEST(MrawSource, UnknownBitDepthIsRejected) {
  test::ScratchDir dir("mrawbits");
  const auto o = Options(MrawPacking::k16Bit, 12, EffectiveBitSide::kLower, CihKind::kCih);
  WriteIndexed(dir / "cam.mraw", o, 2);
  std::string cih = ReadText(dir / "cam.cih");
  const size_t at = cih.find("Color Bit : 16");
  ASSERT_NE(at, std::string::npos);
  cih.replace(at, 14, "Color Bit : 10");
  WriteText(dir / "cam.cih", cih);
  const std::string message = ErrorOf([&] { MrawSource s(dir / "cam.mraw"); });
  EXPECT_NE(message.find("cam.cih"), std::string::npos) << message;
  EXPECT_NE(message.find("unsupported bit depth 10"), std::string::npos) << message;
}

TEST(MrawSource, NonNumericHeaderFieldIsNamed) {
  test::ScratchDir dir("mrawnan");
  auto o = Options(MrawPacking::k8Bit, 8, EffectiveBitSide::kLower, CihKind::kCih);
  WriteIndexed(dir / "cam.mraw", o, 2);
  std::string cih = ReadText(dir / "cam.cih");
  cih.replace(cih.find("Image Width : 96"), 16, "Image Width : 9six");
  WriteText(dir / "cam.cih", cih);
  const std::string message = ErrorOf([&] { MrawSource s(dir / "cam.mraw"); });
  EXPECT_NE(message.find("'Image Width'"), std::string::npos) << message;
  EXPECT_NE(message.find("9six"), std::string::npos) << message;

  o.header_kind = CihKind::kCihx;
  WriteIndexed(dir / "x.mraw", o, 2);
  std::string cihx = ReadText(dir / "x.cihx");
  cihx.replace(cihx.find("<recordRate>20000</recordRate>"), 30, "<recordRate>fast</recordRate>");
  WriteText(dir / "x.cihx", cihx);
  const std::string xmessage = ErrorOf([&] { MrawSource s(dir / "x.mraw"); });
  EXPECT_NE(xmessage.find("'recordInfo/recordRate'"), std::string::npos) << xmessage;
  EXPECT_NE(xmessage.find("x.cihx"), std::string::npos) << xmessage;
}

TEST(MrawSource, SizeTimesBitsMustBeWholeBytes) {
  const std::string cih =
      "Total Frame : 1\nImage Width : 3\nImage Height : 3\nColor Bit : 12\n";
  const std::string message = ErrorOf([&] { PhotronHeader::ParseCih(cih, "odd.cih"); });
  EXPECT_NE(message.find("odd.cih"), std::string::npos) << message;
  EXPECT_NE(message.find("3 x 3 x 12"), std::string::npos) << message;
}

TEST(MrawSource, MissingRequiredCihxFieldIsNamed) {
  const std::string message = ErrorOf([&] {
    PhotronHeader::ParseCihx("<cih><frameInfo><totalFrame>2</totalFrame></frameInfo></cih>",
                             "h.cihx");
  });
  EXPECT_NE(message.find("'imageDataInfo/resolution/width'"), std::string::npos) << message;
}

TEST(MrawWriter, RejectsValuesBeyondEffectiveBitsAndWrongFrames) {
  test::ScratchDir dir("mrawwr");
  MrawWriter writer(dir / "w.mraw",
                    Options(MrawPacking::k16Bit, 12, EffectiveBitSide::kHigher, CihKind::kCih));
  EXPECT_THROW(writer.Append(IndexedFrame(0, 13)), Error);
  EXPECT_THROW(writer.Append(IndexedFrame(0, 12, kWidth + 2)), Error);
  EXPECT_THROW(writer.Append(cv::Mat(kHeight, kWidth, CV_8U, cv::Scalar(1))), Error);
  writer.Append(IndexedFrame(0, 12));
  EXPECT_EQ(writer.Close().filename(), "w.cih");
  EXPECT_EQ(MrawSource(dir / "w.mraw").NumFrames(), 1);
  auto bad = Options(MrawPacking::k12BitPacked, 10, EffectiveBitSide::kLower, CihKind::kCih);
  EXPECT_THROW(bad.Check(), Error);
}

}  // namespace
}  // namespace wingbeat
