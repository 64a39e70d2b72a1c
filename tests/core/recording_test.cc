// Recording: a three-camera rig (PNG sequence, 12-bit packed .mraw, FFV1 video) with frame
// offsets; synchronized frame k must be each camera's frame k + offset, and every inconsistency
// between the manifest and the files must fail naming the camera and field.

#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "core/photron.h"
#include "core/recording.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

constexpr int kWidth = 64, kHeight = 48;

// Pixel (0,0) holds the camera's own frame index; the rest is texture.
cv::Mat IndexedFrame(int index, int type) {
  cv::Mat m(kHeight, kWidth, type);
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) {
      const int v = (x * 3 + y * 5 + index) % 200 + 20;
      if (type == CV_8U) m.at<uchar>(y, x) = static_cast<uchar>(v);
      else m.at<ushort>(y, x) = static_cast<ushort>(v * 16);
    }
  if (type == CV_8U) m.at<uchar>(0, 0) = static_cast<uchar>(index);
  else m.at<ushort>(0, 0) = static_cast<ushort>(index);
  return m;
}

int OwnIndex(const cv::Mat& m) {
  return m.depth() == CV_8U ? m.at<uchar>(0, 0) : m.at<ushort>(0, 0);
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

// cam1: 30 PNG frames, offset 0; cam2: 35 mraw frames, offset 3; cam3: 32 FFV1 frames, offset
// -2. Synchronized ranges: [0,29], [-3,31], [2,33] -> common [2, 30).
class RigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::filesystem::create_directories(dir_ / "cam1");
    for (int i = 0; i < 30; ++i) {
      char name[32];
      std::snprintf(name, sizeof(name), "frame_%06d.png", i);
      ASSERT_TRUE(cv::imwrite((dir_ / "cam1" / name).string(), IndexedFrame(i, CV_8U)));
    }
    MrawWriterOptions o;
    o.width = kWidth;
    o.height = kHeight;
    o.packing = MrawPacking::k12BitPacked;
    o.effective_bits = 12;
    o.frame_rate_hz = 1000;
    o.shutter_s = 1e-4;
    o.start_frame = -10;
    MrawWriter writer(dir_ / "cam2.mraw", o);
    for (int i = 0; i < 35; ++i) writer.Append(IndexedFrame(i, CV_16U));
    writer.Close();
    cv::VideoWriter video((dir_ / "cam3.mkv").string(), cv::CAP_FFMPEG,
                          cv::VideoWriter::fourcc('F', 'F', 'V', '1'), 1000.0,
                          cv::Size(kWidth, kHeight), {cv::VIDEOWRITER_PROP_IS_COLOR, 0});
    ASSERT_TRUE(video.isOpened());
    for (int i = 0; i < 32; ++i) video.write(IndexedFrame(i, CV_8U));
    video.release();

    manifest_ = {
        {"format", "wingbeat-recording"},
        {"version", 1},
        {"name", "rig"},
        {"cameras",
         {{{"name", "cam1"},
           {"source",
            {{"type", "image_sequence"}, {"folder", "cam1"}, {"pattern", "frame_%06d.png"}}},
           {"frame_offset", 0},
           {"frame_rate_hz", 1000},
           {"bit_depth", 8}},
          {{"name", "cam2"},
           {"source", {{"type", "mraw"}, {"path", "cam2.mraw"}}},
           {"frame_offset", 3},
           {"bit_depth", 12}},
          {{"name", "cam3"},
           {"source", {{"type", "video"}, {"path", "cam3.mkv"}}},
           {"frame_offset", -2}}}},
        {"calibration", "calibration.json"}};
  }

  std::filesystem::path Save() {
    const auto path = dir_ / "recording.json";
    std::ofstream(path) << manifest_.dump(2);
    return path;
  }

  test::ScratchDir dir_{"recording"};
  nlohmann::json manifest_;
};

TEST_F(RigTest, SynchronizedFramesAreEachCamerasFramePlusOffset) {
  Recording r = Recording::Open(Save());
  ASSERT_EQ(r.NumCameras(), 3);
  EXPECT_EQ(r.Name(), "rig");
  EXPECT_EQ(r.SyncBegin(), 2);
  EXPECT_EQ(r.SyncEnd(), 30);
  EXPECT_DOUBLE_EQ(r.FrameRateHz(), 1000);
  EXPECT_NEAR(r.SyncDurationS(), 0.028, 1e-12);
  EXPECT_EQ(r.camera(1).source.kind, "mraw");
  EXPECT_EQ(r.camera(1).bit_depth, 12);
  EXPECT_DOUBLE_EQ(r.camera(1).shutter_s, 1e-4);
  EXPECT_EQ(r.camera(1).source.start_frame, -10);
  EXPECT_EQ(r.camera(2).source.kind, "video");
  const int offsets[3] = {0, 3, -2};
  for (int k : {29, 2, 17, 3, 28, 10, 2}) {
    const std::vector<cv::Mat> frames = r.ReadAll(k);
    ASSERT_EQ(frames.size(), 3u);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(OwnIndex(frames[c]), k + offsets[c]) << "camera " << c;
  }
  const std::string text = r.Describe();
  EXPECT_NE(text.find("[2, 30)"), std::string::npos) << text;
  EXPECT_NE(text.find("28 frames"), std::string::npos) << text;
}

TEST_F(RigTest, ReadOutsideTheCommonRangeNamesCameraAndFrame) {
  Recording r = Recording::Open(Save());
  const std::string message = ErrorOf([&] { r.Read(2, 30); });
  EXPECT_NE(message.find("cam3"), std::string::npos) << message;
  EXPECT_NE(message.find("frame 30"), std::string::npos) << message;
  EXPECT_THROW(r.Read(0, 1), Error);
  EXPECT_THROW(r.Read(3, 5), Error);
}

TEST_F(RigTest, FrameRangesThatDoNotOverlapListEachCamera) {
  manifest_["cameras"][1]["frame_offset"] = 40;  // cam2 -> synchronized -40..-6
  const std::string message = ErrorOf([&] { Recording::Open(Save()); });
  EXPECT_NE(message.find("do not overlap"), std::string::npos) << message;
  EXPECT_NE(message.find("recording.json"), std::string::npos) << message;
  EXPECT_NE(message.find("cam1 has frames 0..29"), std::string::npos) << message;
  EXPECT_NE(message.find("cam2 has frames 0..34 with frame_offset 40"), std::string::npos)
      << message;
  EXPECT_NE(message.find("-40..-6"), std::string::npos) << message;
  EXPECT_NE(message.find("cam3"), std::string::npos) << message;
}

TEST_F(RigTest, ManifestDisagreeingWithTheSourceNamesCameraAndField) {
  manifest_["cameras"][1]["frame_rate_hz"] = 2000;  // header says 1000
  std::string message = ErrorOf([&] { Recording::Open(Save()); });
  EXPECT_NE(message.find("cam2"), std::string::npos) << message;
  EXPECT_NE(message.find("frame_rate_hz"), std::string::npos) << message;

  manifest_["cameras"][1].erase("frame_rate_hz");
  manifest_["cameras"][1]["bit_depth"] = 16;  // header says 12
  message = ErrorOf([&] { Recording::Open(Save()); });
  EXPECT_NE(message.find("cam2"), std::string::npos) << message;
  EXPECT_NE(message.find("bit_depth"), std::string::npos) << message;

  manifest_["cameras"][1]["bit_depth"] = 12;
  manifest_["cameras"][1]["shutter_s"] = 5e-4;  // header says 1e-4
  message = ErrorOf([&] { Recording::Open(Save()); });
  EXPECT_NE(message.find("cam2"), std::string::npos) << message;
  EXPECT_NE(message.find("shutter_s"), std::string::npos) << message;
}

TEST_F(RigTest, CamerasAtDifferentRatesAreRejected) {
  manifest_["cameras"][0]["frame_rate_hz"] = 2000;
  const std::string message = ErrorOf([&] { Recording::Open(Save()); });
  EXPECT_NE(message.find("different frame rates"), std::string::npos) << message;
}

TEST_F(RigTest, ManifestFieldOfTheWrongTypeNamesFileAndField) {
  manifest_["cameras"][2]["frame_offset"] = "minus two";
  const std::string message = ErrorOf([&] { Recording::Open(Save()); });
  EXPECT_NE(message.find("recording.json"), std::string::npos) << message;
  EXPECT_NE(message.find("frame_offset"), std::string::npos) << message;
}

// frame_offset must be an integer in range (1e20 wrapped to -2147483648, 1.5 was truncated),
// camera names unique, and the exposure no longer than the frame interval.
TEST_F(RigTest, OffsetsNamesAndShutterAreChecked) {
  for (const nlohmann::json& bad : {nlohmann::json(1e20), nlohmann::json(1.5)}) {
    manifest_["cameras"][2]["frame_offset"] = bad;
    const std::string message = ErrorOf([&] { Recording::Open(Save()); });
    EXPECT_NE(message.find("cameras[2]: field 'frame_offset' must be an integer"),
              std::string::npos) << message;
  }
  manifest_["cameras"][2]["frame_offset"] = -2;
  manifest_["cameras"][2]["name"] = "cam1";
  std::string message = ErrorOf([&] { Recording::Open(Save()); });
  EXPECT_NE(message.find("camera name 'cam1' is used twice"), std::string::npos) << message;
  manifest_["cameras"][2]["name"] = "cam3";
  manifest_["cameras"][0]["shutter_s"] = 1.0;  // at 1000 Hz
  message = ErrorOf([&] { Recording::Open(Save()); });
  EXPECT_NE(message.find("cameras[0]: field 'shutter_s' 1 s is longer than the frame interval"),
            std::string::npos) << message;
  manifest_["cameras"][0]["shutter_s"] = 5e-4;
  EXPECT_NO_THROW(Recording::Open(Save()));
}

TEST_F(RigTest, MissingSourceFileNamesCameraAndFile) {
  std::filesystem::remove(dir_ / "cam3.mkv");
  const std::string message = ErrorOf([&] { Recording::Open(Save()); });
  EXPECT_NE(message.find("cam3"), std::string::npos) << message;
  EXPECT_NE(message.find("cam3.mkv"), std::string::npos) << message;
}

TEST_F(RigTest, OneCameraIsAcceptedAndSaysSo) {
  manifest_["cameras"].erase(2);
  manifest_["cameras"].erase(1);
  Recording r = Recording::Open(Save());
  EXPECT_EQ(r.NumCameras(), 1);
  EXPECT_EQ(r.SyncBegin(), 0);
  EXPECT_EQ(r.SyncEnd(), 30);
  EXPECT_NE(r.Describe().find("1 camera (a full rig has 3)"), std::string::npos);
}

}  // namespace
}  // namespace wingbeat
