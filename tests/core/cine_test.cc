// Phantom .cine: files from the test writer (tests/cine_writer.h) in every supported layout (8,
// 16, 10 packed, 12 packed) read back frame-exact in random order with the header's rate,
// exposure, bit depth, first image number and trigger time; row order (bottom-up, negative
// biHeight, bFlipV); the 10-bit packing against hand-computed bytes; and each damaged or
// unsupported file failing with a message that names the file and what is wrong. FFmpeg's own
// cine demuxer (through OpenCV) reads the same files, a check of the layout independent of ours.

#include <algorithm>
#include <numeric>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "core/frame_sources.h"
#include "core/phantom_cine.h"
#include "tests/cine_writer.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

using test::ErrorOf;

constexpr int kWidth = 24, kHeight = 10, kFrames = 12;

// Values span the `bits` range and differ per pixel, row and frame; frame i's top-left pixel is
// i and its second pixel the maximum, so a wrong shift, mask or row order cannot pass.
cv::Mat IndexedFrame(int index, int bits) {
  const int max_value = (1 << bits) - 1;
  cv::Mat m(kHeight, kWidth, bits <= 8 ? CV_8U : CV_16U);
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) {
      int v = (x * 131 + y * 977 + index * 37) % (max_value + 1);
      if (y == 0 && x == 0) v = index;
      if (y == 0 && x == 1) v = max_value;
      if (m.depth() == CV_8U)
        m.at<uchar>(y, x) = static_cast<uchar>(v);
      else
        m.at<ushort>(y, x) = static_cast<ushort>(v);
    }
  return m;
}

std::vector<cv::Mat> IndexedFrames(int bits, int n = kFrames) {
  std::vector<cv::Mat> frames;
  for (int i = 0; i < n; ++i) frames.push_back(IndexedFrame(i, bits));
  return frames;
}

bool Identical(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

test::CineWriterOptions Options(int stored_bits, int real_bpp) {
  test::CineWriterOptions o;
  o.stored_bits = stored_bits;
  o.real_bpp = static_cast<std::uint32_t>(real_bpp);
  o.frame_rate = 20000;
  o.shutter_us = 41;  // legacy field, superseded by ShutterNs
  o.shutter_ns = 40500;
  o.first_image_no = -150;
  o.trigger_seconds = 1714566896;     // 2024-05-01 12:34:56 UTC
  o.trigger_fractions = 0x80000000u;  // + 0.5 s
  o.annotation_bytes = 24;
  return o;
}

TEST(Unpack10, MatchesHandComputedBytes) {
  // 0x2AB = 10 1010 1011, 0x155 = 01 0101 0101, 0x3FF, 0x001, MSB first:
  // 10101010 11010101 01011111 11111100 00000001
  const std::uint8_t packed[5] = {0xAA, 0xD5, 0x5F, 0xFC, 0x01};
  const std::uint16_t expected[4] = {0x2AB, 0x155, 0x3FF, 0x001};
  std::uint16_t pixels[4] = {};
  Unpack10(packed, pixels, 4);
  EXPECT_TRUE(std::equal(pixels, pixels + 4, expected));
}

TEST(CineWriter, WritesThePublishedPackings) {
  // The test writer packs bit by bit; check it against the same hand-computed bytes.
  cv::Mat row(1, 4, CV_16U);
  const std::uint16_t values[4] = {0x2AB, 0x155, 0x3FF, 0x001};
  for (int x = 0; x < 4; ++x) row.at<ushort>(0, x) = values[x];
  test::CineWriterOptions o;
  o.stored_bits = 10;
  EXPECT_EQ(test::cine_writer::ImageBytes(row, o),
            (std::vector<std::uint8_t>{0xAA, 0xD5, 0x5F, 0xFC, 0x01}));
  o.stored_bits = 12;  // p0 = b0<<4 | b1>>4, p1 = (b1&0xF)<<8 | b2
  EXPECT_EQ(test::cine_writer::ImageBytes(row.colRange(0, 2), o),
            (std::vector<std::uint8_t>{0x2A, 0xB1, 0x55}));
}

struct LayoutCase {
  const char* name;
  int stored_bits;
  int real_bpp;
  int expected_bits;  // what Read() promises
};

void PrintTo(const LayoutCase& c, std::ostream* os) { *os << c.name; }

class CineFrameExact : public ::testing::TestWithParam<LayoutCase> {};

TEST_P(CineFrameExact, RandomOrderReadsAndHeaderFields) {
  const LayoutCase c = GetParam();
  test::ScratchDir dir("cine");
  test::WriteCine(dir / "cam.cine", IndexedFrames(c.expected_bits),
                  Options(c.stored_bits, c.real_bpp));
  CineSource source(dir / "cam.cine");
  const FrameSourceInfo& info = source.Info();
  EXPECT_EQ(info.kind, "cine");
  EXPECT_EQ(info.num_frames, kFrames);
  EXPECT_EQ(info.width, kWidth);
  EXPECT_EQ(info.height, kHeight);
  EXPECT_EQ(info.bit_depth, c.expected_bits);
  EXPECT_DOUBLE_EQ(info.frame_rate_hz, 20000);
  EXPECT_NEAR(info.shutter_s, 40.5e-6, 1e-15);  // ShutterNs, not the rounded Shutter
  EXPECT_EQ(info.start_frame, -150);
  EXPECT_EQ(info.trigger_time, "2024-05-01T12:34:56.500000Z");
  EXPECT_EQ(source.Header().StoredBits(), c.stored_bits);
  EXPECT_EQ(source.Header().total_image_count, kFrames + 10);

  std::vector<int> order(kFrames);
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), std::mt19937(7));
  for (int i : order) {
    const cv::Mat frame = source.Read(i);
    ASSERT_TRUE(Identical(frame, IndexedFrame(i, c.expected_bits))) << "frame " << i;
  }
  EXPECT_NE(ErrorOf([&] { source.Read(kFrames); }).find("frame 12 out of range"),
            std::string::npos);
  EXPECT_THROW(source.Read(-1), Error);
}

INSTANTIATE_TEST_SUITE_P(Layouts, CineFrameExact,
                         ::testing::Values(LayoutCase{"bit8", 8, 8, 8},
                                           LayoutCase{"bit16_real12", 16, 12, 12},
                                           LayoutCase{"bit16_full", 16, 16, 16},
                                           LayoutCase{"packed10", 10, 10, 10},
                                           LayoutCase{"packed12", 12, 12, 12}),
                         [](const auto& info) { return std::string(info.param.name); });

// Row order: every combination of the bitmap's sign and bFlipV gives the image upright, and
// images stored out of order are found through the offset table.
TEST(CineSource, RowOrderAndOffsetTable) {
  test::ScratchDir dir("cine_rows");
  const auto frames = IndexedFrames(8, 5);
  for (int bits : {8, 12})
    for (bool negative : {false, true})
      for (bool flip : {false, true}) {
        auto o = Options(bits, bits);
        o.negative_height = negative;
        o.flip_vertical = flip;
        o.images_in_reverse = true;
        test::WriteCine(dir / "c.cine", bits == 8 ? frames : IndexedFrames(12, 5), o);
        CineSource source(dir / "c.cine");
        for (int i : {3, 0, 4})
          ASSERT_TRUE(Identical(source.Read(i), IndexedFrame(i, bits)))
              << bits << " bit, negative " << negative << ", flip " << flip << ", frame " << i;
      }
}

// FFmpeg's cine demuxer, an implementation of the layout independent of ours, sees the same
// frame rate and, in its 8-bit view, the same upright pixels: unpacked bottom-up rows, 10-bit
// packed top-down rows, bFlipV, images out of order with annotation blocks of several sizes.
// (FFmpeg does not read 12-bit packed cines.)
TEST(CineSource, AgreesWithFfmpegsCineDemuxer) {
  test::ScratchDir dir("cine_ffmpeg");
  for (int bits : {8, 16, 10})
    for (bool flip : {false, true}) {
      auto o = Options(bits, bits);
      o.flip_vertical = flip;
      o.images_in_reverse = true;
      const auto path = dir / ("c" + std::to_string(bits) + (flip ? "f" : "") + ".cine");
      test::WriteCine(path, IndexedFrames(bits, 4), o);
      cv::VideoCapture capture(path.string(), cv::CAP_FFMPEG);
      if (!capture.isOpened()) GTEST_SKIP() << "OpenCV's FFmpeg cannot open " << path;
      EXPECT_DOUBLE_EQ(capture.get(cv::CAP_PROP_FPS), 20000);
      CineSource source(path);
      for (int i = 0; i < 4; ++i) {
        cv::Mat theirs, ours;
        ASSERT_TRUE(capture.read(theirs)) << path << " frame " << i;
        cv::extractChannel(theirs, theirs, 0);
        source.Read(i).convertTo(ours, CV_8U, 1.0 / (1 << (bits - 8)));
        // Exact for 8 bits; the 8-bit views of deeper data may round differently by 1.
        EXPECT_LE(cv::norm(theirs, ours, cv::NORM_INF), bits == 8 ? 0 : 1)
            << path << " frame " << i;
      }
    }
}

TEST(CineSource, OlderFieldsAndSaturation) {
  test::ScratchDir dir("cine_old");
  auto o = Options(16, 12);
  o.shutter_ns = 0;  // only the microsecond Shutter
  auto frames = IndexedFrames(12, 2);
  frames[1].at<ushort>(3, 3) = 5000;  // beyond RealBPP: saturates rather than wraps
  test::WriteCine(dir / "c.cine", frames, o);
  CineSource source(dir / "c.cine");
  EXPECT_NEAR(source.Info().shutter_s, 41e-6, 1e-15);
  EXPECT_EQ(source.Read(1).at<ushort>(3, 3), 4095);
  EXPECT_TRUE(Identical(source.Read(0), frames[0]));
}

TEST(OpenFrameSource, OpensACineFromTheManifest) {
  test::ScratchDir dir("cine_manifest");
  test::WriteCine(dir / "cam.cine", IndexedFrames(8, 3), Options(8, 8));
  RecordingManifest manifest;
  manifest.manifest_path = dir / "recording.json";
  FrameSourceSpec spec;
  spec.type = "cine";
  spec.path = "cam.cine";
  const auto source = OpenFrameSource(spec, manifest);
  EXPECT_EQ(source->Info().kind, "cine");
  EXPECT_TRUE(Identical(source->Read(2), IndexedFrame(2, 8)));
}

// Damaged and unsupported files: each fails on opening (or reading) with the file's name and
// the field at fault.
class CineErrors : public ::testing::Test {
 protected:
  std::vector<std::uint8_t> Good(int stored_bits = 8) {
    return test::BuildCine(IndexedFrames(stored_bits == 8 ? 8 : 12, 4),
                           Options(stored_bits, stored_bits == 8 ? 8 : 12));
  }
  std::string OpenError(const std::vector<std::uint8_t>& bytes) {
    test::WriteBytes(path_, bytes);
    const std::string message = ErrorOf([&] { CineSource source(path_); });
    EXPECT_NE(message.find(path_.string()), std::string::npos) << message;
    return message;
  }
  static void Put32(std::vector<std::uint8_t>& b, std::size_t at, std::uint32_t v) {
    test::cine_writer::Put32(b, at, v);
  }

  test::ScratchDir dir_{"cine_errors"};
  std::filesystem::path path_ = dir_ / "bad.cine";
};

TEST_F(CineErrors, BadMagic) {
  auto b = Good();
  b[0] = 'X';
  EXPECT_NE(OpenError(b).find("not a Phantom cine file"), std::string::npos);
  EXPECT_NE(OpenError({}).find("empty file"), std::string::npos);
}

TEST_F(CineErrors, TruncatedFile) {
  auto b = Good();
  b.resize(b.size() - 7);  // the last image loses its end
  EXPECT_NE(OpenError(b).find("image 3 pixels"), std::string::npos) << OpenError(b);
  EXPECT_NE(OpenError(b).find("past the end"), std::string::npos);
  b.resize(test::kCineSetupAt + 300);  // cut inside the setup
  EXPECT_NE(OpenError(b).find("SETUP"), std::string::npos) << OpenError(b);
  b.resize(30);
  EXPECT_NE(OpenError(b).find("not a Phantom cine file"), std::string::npos);
}

TEST_F(CineErrors, OffsetsPastTheEnd) {
  auto b = Good();
  const auto size = static_cast<std::uint32_t>(b.size());
  auto table = b;
  test::cine_writer::Put64(table, test::kCineOffsetsAt + 8 * 2, size + 100);
  EXPECT_NE(OpenError(table).find("image 2 at offset"), std::string::npos) << OpenError(table);
  auto header = b;
  Put32(header, 24, size);  // OffImageHeader
  EXPECT_NE(OpenError(header).find("BITMAPINFOHEADER"), std::string::npos);
  auto setup = b;
  Put32(setup, 28, size - 10);  // OffSetup
  EXPECT_NE(OpenError(setup).find("SETUP at OffSetup"), std::string::npos);
  auto offsets = b;
  Put32(offsets, 32, size - 8);  // OffImageOffsets: the table of 4 cannot fit
  EXPECT_NE(OpenError(offsets).find("image offset table"), std::string::npos);
}

TEST_F(CineErrors, ImageCountMismatch) {
  auto b = Good();
  Put32(b, 12, 2);  // TotalImageCount below ImageCount 4
  EXPECT_NE(OpenError(b).find("ImageCount 4 exceeds TotalImageCount 2"), std::string::npos);
  b = Good();
  Put32(b, 20, 0);
  EXPECT_NE(OpenError(b).find("ImageCount is 0"), std::string::npos);
  b = Good();
  Put32(b, 20, 400);  // more images than the table and file hold
  Put32(b, 12, 400);
  EXPECT_NE(OpenError(b).find("past the end"), std::string::npos) << OpenError(b);
}

TEST_F(CineErrors, WrongImageSizeFailsOnRead) {
  auto b = Good();
  // Image 1's ImageSize (the last field of its annotation block; the writer's block for image 1
  // is 24 + 4 bytes) no longer matches the frame.
  std::size_t at = 0;
  for (int k = 0; k < 8; ++k)
    at |= static_cast<std::size_t>(b[test::kCineOffsetsAt + 8 + k]) << 8 * k;
  Put32(b, at + 28 - 4, 17);
  test::WriteBytes(path_, b);
  CineSource source(path_);
  EXPECT_TRUE(Identical(source.Read(0), IndexedFrame(0, 8)));
  const std::string message = ErrorOf([&] { source.Read(1); });
  EXPECT_NE(message.find(path_.string() + ": image 1 holds 17 bytes, not 240"), std::string::npos)
      << message;
}

TEST_F(CineErrors, UnsupportedCompressionAndColour) {
  auto jpeg = Good();
  jpeg[4] = 1;  // Compression: JPEG
  EXPECT_NE(OpenError(jpeg).find("compression 1 (JPEG) is not supported"), std::string::npos);
  auto cfa = Good();
  cfa[4] = 2;  // uninterpolated colour
  EXPECT_NE(OpenError(cfa).find("(colour CFA) is not supported"), std::string::npos);
  auto rgb = Good();
  rgb[test::kCineBitmapAt + 14] = 24;  // biBitCount 24: interpolated colour
  EXPECT_NE(OpenError(rgb).find("colour cine (24 bits per pixel)"), std::string::npos);
  auto bitmap = Good();
  Put32(bitmap, test::kCineBitmapAt + 16, 2);  // biCompression 2 (BI_RLE4)
  EXPECT_NE(OpenError(bitmap).find("unsupported biCompression 2"), std::string::npos);
  auto no_mark = Good();
  no_mark[test::kCineSetupAt + 140] = 0;
  EXPECT_NE(OpenError(no_mark).find("no \"ST\" mark"), std::string::npos);
  auto padded = Good(12);
  Put32(padded, test::kCineBitmapAt + 20, 999);  // biSizeImage
  EXPECT_NE(OpenError(padded).find("biSizeImage 999"), std::string::npos);
}

}  // namespace
}  // namespace wingbeat
