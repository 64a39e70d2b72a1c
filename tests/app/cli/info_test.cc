// `wingbeat info` on a generated two-camera recording, and on broken manifests: exit code and
// a message naming the file.

#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/photron.h"
#include "tests/cine_writer.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

class InfoCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    std::filesystem::create_directories(dir_ / "cam1");
    for (int i = 0; i < 12; ++i) {
      char name[32];
      std::snprintf(name, sizeof(name), "img_%04d.png", i + 1);
      ASSERT_TRUE(cv::imwrite((dir_ / "cam1" / name).string(),
                              cv::Mat(40, 60, CV_8U, cv::Scalar(10 + i))));
    }
    MrawWriterOptions o;
    o.width = 60;
    o.height = 40;
    o.packing = MrawPacking::k12BitPacked;
    o.effective_bits = 12;
    o.frame_rate_hz = 8000;
    o.shutter_s = 1.0 / 20000;
    o.start_frame = -500;
    MrawWriter writer(dir_ / "cam2.mraw", o);
    for (int i = 0; i < 15; ++i) writer.Append(cv::Mat(40, 60, CV_16U, cv::Scalar(100 * i)));
    writer.Close();
    std::ofstream(dir_ / "morphology.json") << "{}";
    manifest_ = {
        {"format", "wingbeat-recording"},
        {"name", "EF1"},
        {"cameras",
         {{{"name", "left"},
           {"source",
            {{"type", "image_sequence"},
             {"folder", "cam1"},
             {"pattern", "img_%04d.png"},
             {"first_number", 1}}},
           {"frame_rate_hz", 8000}},
          {{"name", "top"},
           {"source", {{"type", "mraw"}, {"path", "cam2.mraw"}}},
           {"frame_offset", 2}}}},
        {"calibration", "calibration.json"},
        {"morphology", "morphology.json"},
        {"gravity_W", {0, 0, -2}},
        {"air_kinematic_viscosity_m2_s", 1.5e-5}};
  }

  std::string Save() {
    const auto path = dir_ / "recording.json";
    std::ofstream(path) << manifest_.dump(2);
    return path.string();
  }

  test::ScratchDir dir_{"cli_info"};
  nlohmann::json manifest_;
};

TEST_F(InfoCommand, PrintsCamerasRangeAndFiles) {
  const auto r = test::RunCli("info " + Save());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string& out = r.output;
  for (const char* expected :
       {"EF1", "left: image_sequence", "img_%04d.png, 12 frames found", "top: mraw",
        "cam2.mraw", "12-bit packed", "frames 15, 60x40 px, 12 bit, 8000 Hz",
        "shutter 5e-05 s (1/20000)", "frame_offset 2, start frame -500",
        "2 cameras (a full rig has 3)", "synchronized range: frames [0, 12), 12 frames",
        "1.5 ms at 8000 Hz", "calibration.json (missing — run wingbeat calibrate)",
        "morphology.json (exists)", "gravity_W    [0.0000, 0.0000, -1.0000]", "1.5e-05"})
    EXPECT_NE(out.find(expected), std::string::npos) << "missing '" << expected << "' in\n"
                                                     << out;
}

// A third camera filmed with a Phantom: its .cine header's rate, exposure, bit depth, first
// image number and trigger time appear in the listing.
TEST_F(InfoCommand, PrintsAPhantomCineCamera) {
  std::vector<cv::Mat> frames(20, cv::Mat(40, 60, CV_16U, cv::Scalar(300)));
  test::CineWriterOptions o;
  o.stored_bits = 12;
  o.real_bpp = 12;
  o.frame_rate = 8000;
  o.shutter_ns = 25000;
  o.first_image_no = -1200;
  o.trigger_seconds = 1714566896;  // 2024-05-01 12:34:56 UTC
  test::WriteCine(dir_ / "cam3.cine", frames, o);
  manifest_["cameras"].push_back(
      {{"name", "side"}, {"source", {{"type", "cine"}, {"path", "cam3.cine"}}}});
  const auto r = test::RunCli("info " + Save());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* expected :
       {"3 cameras\n", "side: cine", "cam3.cine (12-bit packed)",
        "frames 20, 60x40 px, 12 bit, 8000 Hz, shutter 2.5e-05 s (1/40000)",
        "frame_offset 0, start frame -1200, synchronized frames 0..19",
        "trigger time 2024-05-01T12:34:56.000000Z (UTC)",
        "synchronized range: frames [0, 12), 12 frames"})
    EXPECT_NE(r.output.find(expected), std::string::npos) << "missing '" << expected << "' in\n"
                                                          << r.output;
}

TEST_F(InfoCommand, BrokenManifestFailsNamingTheFile) {
  const std::string path = Save();
  std::ofstream(path) << "{ \"cameras\": [ ";  // cut off mid-write
  const auto r = test::RunCli("info " + path);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("recording.json"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("not valid JSON"), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
}

TEST_F(InfoCommand, MissingSourceFailsNamingCameraAndFile) {
  std::filesystem::remove(dir_ / "cam2.mraw");
  const auto r = test::RunCli("info " + Save());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("'top'"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("cam2.mraw"), std::string::npos) << r.output;
}

TEST_F(InfoCommand, MissingManifestFails) {
  const auto r = test::RunCli("info " + (dir_ / "nothing.json").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("nothing.json"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace wingbeat
