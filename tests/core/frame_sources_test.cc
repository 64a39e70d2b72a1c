// Image sequences and video files: every frame carries its own index (a block-coded binary
// number plus a pixel-level texture), so a reader returning the wrong frame, or the right frame
// with shuffled pixels, fails.

#include <algorithm>
#include <fstream>
#include <numeric>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "core/frame_sources.h"
#include "core/image_sequence_source.h"
#include "core/video_source.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

constexpr int kWidth = 128, kHeight = 96, kBlock = 16, kIndexBits = 16;

// Bit b of `index` lights block b (row-major 16x16 px blocks); the texture varies per pixel and
// per frame so exact comparisons catch pixel-order and off-by-one-frame errors.
cv::Mat IndexedFrame(int index, int max_value, int type, int width = kWidth,
                     int height = kHeight) {
  cv::Mat m(height, width, type);
  const int blocks_per_row = width / kBlock;
  const int texture = max_value / 16 + 1;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const int bit = (y / kBlock) * blocks_per_row + x / kBlock;
      const bool on = bit < kIndexBits && ((index >> bit) & 1);
      const int v =
          (on ? max_value * 3 / 4 : max_value / 8) + (x * 7 + y * 13 + index * 3) % texture;
      if (type == CV_8U) m.at<uchar>(y, x) = static_cast<uchar>(v);
      else m.at<ushort>(y, x) = static_cast<ushort>(v);
    }
  return m;
}

int DecodeIndex(const cv::Mat& frame, int max_value) {
  const int blocks_per_row = frame.cols / kBlock;
  int index = 0;
  for (int bit = 0; bit < kIndexBits; ++bit) {
    const cv::Rect centre((bit % blocks_per_row) * kBlock + 4, (bit / blocks_per_row) * kBlock + 4,
                          kBlock - 8, kBlock - 8);
    if (cv::mean(frame(centre))[0] > max_value / 2.0) index |= 1 << bit;
  }
  return index;
}

bool Identical(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

std::vector<int> Shuffled(int n, unsigned seed = 7) {
  std::vector<int> order(static_cast<size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), std::mt19937(seed));
  return order;
}

void WriteSequence(const std::filesystem::path& folder, const std::string& ext, int n,
                   int max_value, int type, int first_number = 0) {
  std::filesystem::create_directories(folder);
  for (int i = 0; i < n; ++i) {
    char name[64];
    std::snprintf(name, sizeof(name), "frame_%06d.%s", first_number + i, ext.c_str());
    ASSERT_TRUE(cv::imwrite((folder / name).string(), IndexedFrame(i, max_value, type)));
  }
}

void ExpectFrameExact(FrameSource& source, int max_value, int type) {
  for (int i : Shuffled(source.NumFrames())) {
    const cv::Mat frame = source.Read(i);
    ASSERT_EQ(DecodeIndex(frame, max_value), i);
    ASSERT_TRUE(Identical(frame, IndexedFrame(i, max_value, type))) << "frame " << i;
  }
}

template <typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(NumberedFileName, FormatsLikePrintfAndRejectsOtherFields) {
  EXPECT_EQ(NumberedFileName("frame_%06d.png", "t").Format(42), "frame_000042.png");
  EXPECT_EQ(NumberedFileName("f%d.tif", "t").Format(7), "f7.tif");
  EXPECT_EQ(NumberedFileName("100%%_%4d.bmp", "t").Format(7), "100%_   7.bmp");
  EXPECT_THROW(NumberedFileName("frame_%s.png", "t"), Error);
  EXPECT_THROW(NumberedFileName("frame.png", "t"), Error);
  EXPECT_THROW(NumberedFileName("%d_%d.png", "t"), Error);
}

TEST(ImageSequence, Png8BitFrameExactInRandomOrder) {
  test::ScratchDir dir("seq8");
  WriteSequence(dir / "cam", "png", 25, 255, CV_8U);
  ImageSequenceSource source({dir / "cam", "frame_%06d.png", 0, std::nullopt});
  EXPECT_EQ(source.NumFrames(), 25);
  EXPECT_EQ(source.Info().width, kWidth);
  EXPECT_EQ(source.Info().height, kHeight);
  EXPECT_EQ(source.Info().bit_depth, 8);
  EXPECT_EQ(source.Info().kind, "image_sequence");
  ExpectFrameExact(source, 255, CV_8U);
}

TEST(ImageSequence, Png16BitUsesStatedBitDepth) {
  test::ScratchDir dir("seq16");
  WriteSequence(dir / "cam", "png", 12, 4095, CV_16U, 100);
  ImageSequenceSource twelve({dir / "cam", "frame_%06d.png", 100, 12});
  EXPECT_EQ(twelve.Info().bit_depth, 12);
  EXPECT_EQ(twelve.NumFrames(), 12);
  ExpectFrameExact(twelve, 4095, CV_16U);
  ImageSequenceSource unstated({dir / "cam", "frame_%06d.png", 100, std::nullopt});
  EXPECT_EQ(unstated.Info().bit_depth, 16);
}

TEST(ImageSequence, TiffAndBmpFrameExact) {
  test::ScratchDir dir("seqtb");
  WriteSequence(dir / "tif16", "tif", 10, 65535, CV_16U);
  ImageSequenceSource tif16({dir / "tif16", "frame_%06d.tif", 0, std::nullopt});
  ExpectFrameExact(tif16, 65535, CV_16U);
  WriteSequence(dir / "tif8", "tiff", 10, 255, CV_8U);
  ImageSequenceSource tif8({dir / "tif8", "frame_%06d.tiff", 0, std::nullopt});
  ExpectFrameExact(tif8, 255, CV_8U);
  WriteSequence(dir / "bmp", "bmp", 10, 255, CV_8U);
  ImageSequenceSource bmp({dir / "bmp", "frame_%06d.bmp", 0, std::nullopt});
  EXPECT_EQ(bmp.Info().bit_depth, 8);
  ExpectFrameExact(bmp, 255, CV_8U);
}

TEST(ImageSequence, ColourFilesBecomeGrey) {
  test::ScratchDir dir("seqrgb");
  std::filesystem::create_directories(dir / "cam");
  const cv::Mat grey = IndexedFrame(5, 255, CV_8U);
  cv::Mat bgr;
  cv::merge(std::vector<cv::Mat>{grey, grey, grey}, bgr);
  ASSERT_TRUE(cv::imwrite((dir / "cam" / "f0.png").string(), bgr));
  ImageSequenceSource source({dir / "cam", "f%d.png", 0, std::nullopt});
  EXPECT_TRUE(Identical(source.Read(0), grey));
}

// A frame missing in the middle of a sequence would drop the frames after it: an error naming
// the missing file and the one after it. One missing at the end just ends the sequence.
TEST(ImageSequence, GapInTheMiddleIsAnErrorNamingTheMissingFile) {
  test::ScratchDir dir("seqgap");
  WriteSequence(dir / "cam", "png", 15, 255, CV_8U);
  std::filesystem::remove(dir / "cam" / "frame_000010.png");
  const std::string message = ErrorOf([&] {
    ImageSequenceSource source({dir / "cam", "frame_%06d.png", 0, std::nullopt});
  });
  EXPECT_NE(message.find("frame_000010.png is missing"), std::string::npos) << message;
  EXPECT_NE(message.find("frame_000011.png"), std::string::npos) << message;
  for (int k = 11; k < 15; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%06d.png", k);
    std::filesystem::remove(dir / "cam" / name);
  }
  ImageSequenceSource source({dir / "cam", "frame_%06d.png", 0, std::nullopt});
  EXPECT_EQ(source.NumFrames(), 10);
  EXPECT_NE(source.Info().description.find("10 frames found"), std::string::npos);
  EXPECT_THROW(source.Read(10), Error);
}

TEST(ImageSequence, MissingFolderOrNoFramesIsAnError) {
  test::ScratchDir dir("seqmiss");
  const std::string missing = ErrorOf([&] {
    ImageSequenceSource s({dir / "nope", "frame_%06d.png", 0, std::nullopt});
  });
  EXPECT_NE(missing.find((dir / "nope").string()), std::string::npos) << missing;
  EXPECT_NE(missing.find("does not exist"), std::string::npos) << missing;
  std::filesystem::create_directories(dir / "empty");
  const std::string empty = ErrorOf([&] {
    ImageSequenceSource s({dir / "empty", "frame_%06d.png", 0, std::nullopt});
  });
  EXPECT_NE(empty.find("no frames"), std::string::npos) << empty;
  EXPECT_NE(empty.find("frame_000000.png"), std::string::npos) << empty;
}

TEST(ImageSequence, FrameOfDifferentSizeNamesFileAndBothSizes) {
  test::ScratchDir dir("seqsize");
  WriteSequence(dir / "cam", "png", 6, 255, CV_8U);
  ASSERT_TRUE(cv::imwrite((dir / "cam" / "frame_000004.png").string(),
                          IndexedFrame(4, 255, CV_8U, 160, 96)));
  ImageSequenceSource source({dir / "cam", "frame_%06d.png", 0, std::nullopt});
  EXPECT_NO_THROW(source.Read(3));
  const std::string message = ErrorOf([&] { source.Read(4); });
  EXPECT_NE(message.find("frame_000004.png"), std::string::npos) << message;
  EXPECT_NE(message.find("160x96"), std::string::npos) << message;
  EXPECT_NE(message.find("128x96"), std::string::npos) << message;
}

TEST(ImageSequence, ValuesBeyondStatedBitDepthNameTheFile) {
  test::ScratchDir dir("seqbits");
  WriteSequence(dir / "cam", "png", 3, 4095, CV_16U);
  ASSERT_TRUE(cv::imwrite((dir / "cam" / "frame_000002.png").string(),
                          IndexedFrame(2, 16000, CV_16U)));
  ImageSequenceSource source({dir / "cam", "frame_%06d.png", 0, 12});
  EXPECT_NO_THROW(source.Read(1));
  const std::string message = ErrorOf([&] { source.Read(2); });
  EXPECT_NE(message.find("frame_000002.png"), std::string::npos) << message;
  EXPECT_NE(message.find("bit_depth 12"), std::string::npos) << message;
}

struct VideoCase {
  const char* fourcc;
  const char* file;
  bool lossless;
};

void PrintTo(const VideoCase& c, std::ostream* os) { *os << c.file; }

class VideoFrameExact : public ::testing::TestWithParam<VideoCase> {};

TEST_P(VideoFrameExact, RandomOrderReadsReturnTheRightFrame) {
  const VideoCase c = GetParam();
  test::ScratchDir dir("video");
  const std::filesystem::path path = dir / c.file;
  constexpr int kFrames = 90;  // several FFmpeg GOPs for inter codecs, beyond the seek check
  {
    cv::VideoWriter writer(path.string(), cv::CAP_FFMPEG,
                           cv::VideoWriter::fourcc(c.fourcc[0], c.fourcc[1], c.fourcc[2],
                                                   c.fourcc[3]),
                           250.0, cv::Size(kWidth, kHeight), {cv::VIDEOWRITER_PROP_IS_COLOR, 0});
    if (!writer.isOpened()) GTEST_SKIP() << c.fourcc << " encoder not available";
    for (int i = 0; i < kFrames; ++i) writer.write(IndexedFrame(i, 255, CV_8U));
  }
  VideoSource source(path);
  EXPECT_EQ(source.NumFrames(), kFrames);
  EXPECT_EQ(source.Info().width, kWidth);
  EXPECT_EQ(source.Info().height, kHeight);
  EXPECT_EQ(source.Info().bit_depth, 8);
  EXPECT_NEAR(source.PlaybackRateHz(), 250.0, 0.01);
  EXPECT_EQ(source.Info().frame_rate_hz, 0);  // playback rate is not the capture rate
  EXPECT_TRUE(source.SeekingIsExact());
  // Shuffled, then backwards, then forwards with small skips.
  std::vector<int> order = Shuffled(kFrames, 3);
  for (int i = kFrames - 1; i >= 0; i -= 7) order.push_back(i);
  for (int i = 0; i < kFrames; i += 3) order.push_back(i);
  for (int i : order) {
    const cv::Mat frame = source.Read(i);
    ASSERT_EQ(frame.type(), CV_8U);
    ASSERT_EQ(DecodeIndex(frame, 255), i) << c.file;
    if (c.lossless) {
      ASSERT_TRUE(Identical(frame, IndexedFrame(i, 255, CV_8U))) << "frame " << i;
    }
  }
  EXPECT_THROW(source.Read(kFrames), Error);
}

INSTANTIATE_TEST_SUITE_P(Codecs, VideoFrameExact,
                         ::testing::Values(VideoCase{"FFV1", "ffv1.mkv", true},
                                           VideoCase{"FFV1", "ffv1.avi", true},
                                           VideoCase{"MJPG", "mjpg.avi", false},
                                           // Inter-coded: seeks must land past keyframes.
                                           VideoCase{"mp4v", "mpeg4.mp4", false},
                                           VideoCase{"avc1", "h264.mp4", false}),
                         [](const auto& info) {
                           std::string name = info.param.file;
                           std::replace(name.begin(), name.end(), '.', '_');
                           return name;
                         });

// At 10 kHz the writer's time stamps collide in a 1 ms time base: the container's frame count
// and seeks are wrong, yet every frame is stored. Reads must still be frame-exact.
TEST(VideoSource, InexactSeekingFallsBackToDecodingForward) {
  test::ScratchDir dir("vidfallback");
  const std::filesystem::path path = dir / "fast.mkv";
  constexpr int kFrames = 60;
  {
    cv::VideoWriter writer(path.string(), cv::CAP_FFMPEG,
                           cv::VideoWriter::fourcc('F', 'F', 'V', '1'), 10000.0,
                           cv::Size(kWidth, kHeight), {cv::VIDEOWRITER_PROP_IS_COLOR, 0});
    if (!writer.isOpened()) GTEST_SKIP() << "FFV1 encoder not available";
    for (int i = 0; i < kFrames; ++i) writer.write(IndexedFrame(i, 255, CV_8U));
  }
  VideoSource source(path);
  EXPECT_EQ(source.NumFrames(), kFrames);
  EXPECT_FALSE(source.SeekingIsExact());
  EXPECT_NE(source.Info().description.find("seeking inexact"), std::string::npos);
  for (int i : Shuffled(kFrames, 5)) {
    const cv::Mat frame = source.Read(i);
    ASSERT_TRUE(Identical(frame, IndexedFrame(i, 255, CV_8U))) << "frame " << i;
  }
}

TEST(VideoSource, MissingOrUndecodableFileIsAnError) {
  test::ScratchDir dir("vidbad");
  const std::string missing = ErrorOf([&] { VideoSource s(dir / "none.avi"); });
  EXPECT_NE(missing.find("none.avi"), std::string::npos) << missing;
  std::ofstream(dir / "junk.avi") << "this is not a video";
  const std::string junk = ErrorOf([&] { VideoSource s(dir / "junk.avi"); });
  EXPECT_NE(junk.find("junk.avi"), std::string::npos) << junk;
}

TEST(OpenFrameSource, ResolvesPathsAgainstTheManifest) {
  test::ScratchDir dir("factory");
  WriteSequence(dir / "rec" / "cam1", "png", 4, 255, CV_8U);
  RecordingManifest manifest;
  manifest.manifest_path = dir / "rec" / "recording.json";
  FrameSourceSpec spec;
  spec.type = "image_sequence";
  spec.folder = "cam1";
  spec.pattern = "frame_%06d.png";
  auto source = OpenFrameSource(spec, manifest);
  EXPECT_EQ(source->NumFrames(), 4);
  EXPECT_EQ(DecodeIndex(source->Read(3), 255), 3);
  spec.type = "film";
  EXPECT_THROW(OpenFrameSource(spec, manifest), Error);
}

TEST(ToUnitFloat, ScalesByBitDepth) {
  cv::Mat twelve(1, 2, CV_16U);
  twelve.at<ushort>(0, 0) = 0;
  twelve.at<ushort>(0, 1) = 4095;
  const cv::Mat unit = ToUnitFloat(twelve, 12);
  EXPECT_EQ(unit.type(), CV_32F);
  EXPECT_FLOAT_EQ(unit.at<float>(0, 0), 0.f);
  EXPECT_FLOAT_EQ(unit.at<float>(0, 1), 1.f);
  EXPECT_FLOAT_EQ(ToUnitFloat(cv::Mat(1, 1, CV_8U, cv::Scalar(51)), 8).at<float>(0, 0), 0.2f);
  EXPECT_THROW(ToUnitFloat(twelve, 17), Error);
  EXPECT_THROW(ToUnitFloat(cv::Mat(1, 1, CV_8U), 12), Error);
}

}  // namespace
}  // namespace wingbeat
