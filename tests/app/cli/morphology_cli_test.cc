// `wingbeat morphology --wing-image`: a new planform does not keep the template's membrane
// (it belongs to the template's planform), and --hair-opening on a wing without a brim of
// hairs is an error naming the image. The membrane's extraction itself is tested in
// tests/core/morphology_test.cc (Planform.MembraneInsideTheHairBrimFromAMicroscopeImage).
// --hindwing-boundary writes wing.hindwing_boundary_xi_eta_mm into a copy of a morphology and
// refuses a boundary off the planform, naming the field.

#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/test_support.h"

namespace wingbeat {
namespace {

TEST(MorphologyCommand, ANewPlanformDropsTheTemplatesMembraneAndABrimlessWingHasNone) {
  test::ScratchDir dir("cli_morphology");
  // A hairless wing, 2 µm per pixel: an ellipse 0.5 mm long, 0.2 mm wide.
  cv::Mat img(300, 400, CV_8U, cv::Scalar(225));
  cv::ellipse(img, cv::Point(175, 150), cv::Size(125, 50), 0, 0, 360, cv::Scalar(70), cv::FILLED,
              cv::LINE_AA);
  const auto image = dir / "wing.png";
  ASSERT_TRUE(cv::imwrite(image.string(), img));
  const std::string templ = (test::SourceDir() / "sample_frames" / "morphology.json").string();
  {
    nlohmann::json t;
    std::ifstream(templ) >> t;
    ASSERT_TRUE(t["wing"].contains("membrane_xi_eta_mm")) << "the sample's morphology has one";
  }
  const std::string common = "morphology --wing-image " + image.string() +
                             " --mm-per-px 0.002 --base 50 150 --tip 300 150 --template " + templ;

  const auto out = dir / "new.json";
  const auto r = test::RunCli(common + " -o " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("membrane_xi_eta_mm is not kept"), std::string::npos) << r.output;
  nlohmann::json m;
  std::ifstream(out) >> m;
  EXPECT_FALSE(m["wing"].contains("membrane_xi_eta_mm"));
  EXPECT_GE(m["wing"]["planform_xi_eta_mm"].size(), 3u);
  const auto printed = test::RunCli("morphology " + out.string());
  ASSERT_EQ(printed.exit_code, 0) << printed.output;
  EXPECT_NE(printed.output.find("wing length R      0.5"), std::string::npos) << printed.output;

  // No hairs: an opening wider than nothing removes nothing, and says so.
  const auto r2 = test::RunCli(common + " --hair-opening 5 -o " + (dir / "new2.json").string());
  EXPECT_NE(r2.exit_code, 0) << r2.output;
  EXPECT_NE(r2.output.find("wing.png: an opening of 5 px removes nothing"), std::string::npos)
      << r2.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "new2.json"));
}

TEST(MorphologyCommand, HindwingBoundaryIsWrittenToACopyAndABadOneIsRefused) {
  test::ScratchDir dir("cli_morphology_hindwing");
  const std::string sample = (test::SourceDir() / "sample_frames" / "morphology.json").string();
  const auto out = dir / "folded.json";
  const auto r = test::RunCli("morphology " + sample + " --hindwing-boundary 0.05,0.06,0.6,0.09 -o " +
                              out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("hindwing boundary  (0.0500, 0.0600) - (0.6000, 0.0900)"),
            std::string::npos)
      << r.output;
  nlohmann::json m, original;
  std::ifstream(out) >> m;
  std::ifstream(sample) >> original;
  ASSERT_TRUE(m["wing"].contains("hindwing_boundary_xi_eta_mm"));
  EXPECT_EQ(m["wing"]["hindwing_boundary_xi_eta_mm"], nlohmann::json({{0.05, 0.06}, {0.6, 0.09}}));
  EXPECT_EQ(m["wing"]["planform_xi_eta_mm"], original["wing"]["planform_xi_eta_mm"]);
  EXPECT_FALSE(original["wing"].contains("hindwing_boundary_xi_eta_mm"));  // the source stays

  // Not over the saved file without --force; beyond the tip (R = 0.61 mm) an error.
  const auto again = test::RunCli("morphology " + sample + " --hindwing-boundary 0,0.06,0.6,0.09 -o " +
                                  out.string());
  EXPECT_NE(again.exit_code, 0) << again.output;
  const auto bad_out = dir / "bad.json";
  const auto bad = test::RunCli("morphology " + sample + " --hindwing-boundary 0,0.06,0.9,0.09 -o " +
                                bad_out.string());
  EXPECT_NE(bad.exit_code, 0) << bad.output;
  EXPECT_NE(bad.output.find("wing.hindwing_boundary_xi_eta_mm"), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find("outside the planform's span"), std::string::npos) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(bad_out));
  const auto three = test::RunCli("morphology " + sample + " --hindwing-boundary 0,0.06,0.6 -o " +
                                  bad_out.string());
  EXPECT_NE(three.exit_code, 0) << three.output;
  EXPECT_FALSE(std::filesystem::exists(bad_out));
}

}  // namespace
}  // namespace wingbeat
