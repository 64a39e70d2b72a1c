// A kinematics file's frames: an angle beyond any angle (1e308 deg) is named as such, not read
// as missing; a frame rate <= 0 and duplicate or reversed frames are errors naming them; the
// fold γ round-trips in JSON and CSV, and a file without it reads as γ = 0.

#include "core/kinematic_series.h"

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

nlohmann::json ThreeFrames() {
  KinematicSeries s;
  s.source = "fit";
  s.frame_rate_hz = 10000;
  s.wing_length_mm = 0.6;
  for (int k = 0; k < 3; ++k) {
    FrameKinematics f;
    f.frame = k;
    f.time_s = k / 10000.0;
    f.valid = true;
    for (auto& w : f.wings) {
      w.valid = true;
      w.phi = 0.1 * k;
      w.theta = 0.05;
      w.psi = 0.2;
      w.d_max_mm = 0.01;
      w.gamma = DegToRad(30.0 * k);
    }
    s.frames.push_back(f);
  }
  return s.ToJson();
}

std::string ErrorOf(const nlohmann::json& j) {
  try {
    KinematicSeries::FromJson(j, "fits.json");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(KinematicSeriesFile, NamesAnAbsurdAngleTheFrameRateAndDisorderedFrames) {
  nlohmann::json j = ThreeFrames();
  EXPECT_EQ(ErrorOf(j), "");
  j["frames"][1]["wings"]["right"]["phi_deg"] = 1e308;
  EXPECT_NE(ErrorOf(j).find("frames[1].wings.right: field 'phi_deg' of frame 1 is not a finite "
                            "angle (1e+308)"),
            std::string::npos) << ErrorOf(j);
  for (double rate : {0.0, -10000.0}) {
    j = ThreeFrames();
    j["frame_rate_hz"] = rate;
    EXPECT_NE(ErrorOf(j).find("field 'frame_rate_hz' must be positive"), std::string::npos)
        << ErrorOf(j);
  }
  j = ThreeFrames();
  j["frames"][2] = j["frames"][1];
  EXPECT_NE(ErrorOf(j).find("frames[2]: frame 1 repeats frame 1"), std::string::npos)
      << ErrorOf(j);
  j = ThreeFrames();
  std::swap(j["frames"][1], j["frames"][2]);
  EXPECT_NE(ErrorOf(j).find("frames[2]: frame 1 comes after frame 2"), std::string::npos)
      << ErrorOf(j);
}

TEST(KinematicSeriesFile, FoldAngleRoundTripsAndIsZeroWhereAFileLacksIt) {
  nlohmann::json j = ThreeFrames();
  EXPECT_DOUBLE_EQ(j["frames"][2]["wings"]["left"]["gamma_deg"].get<double>(), 60.0);
  const KinematicSeries s = KinematicSeries::FromJson(j, "fits.json");
  EXPECT_NEAR(RadToDeg(s.frames[2].Wing(Side::kLeft).gamma), 60.0, 1e-12);
  EXPECT_TRUE(std::isnan(s.frames[2].Wing(Side::kLeft).sd_gamma));  // unknown stays unknown
  test::ScratchDir dir("series_gamma");
  s.SaveCsv(dir / "fits.csv");
  std::ifstream csv(dir / "fits.csv");
  std::string header, row0, row1, row2;
  std::getline(csv, header);
  std::getline(csv, row0);
  std::getline(csv, row1);
  std::getline(csv, row2);
  EXPECT_NE(header.find(",right_gamma_deg,right_sd_gamma_deg,left_gamma_deg,left_sd_gamma_deg"),
            std::string::npos)
      << header;
  EXPECT_NE(row2.find(",60,NaN,60,NaN"), std::string::npos) << row2;
  for (auto& f : j["frames"])
    for (const char* side : {"right", "left"}) f["wings"][side].erase("gamma_deg");
  const KinematicSeries old = KinematicSeries::FromJson(j, "old.json");
  for (const auto& f : old.frames)
    for (const auto& w : f.wings) EXPECT_EQ(w.gamma, 0.0);
  j["frames"][1]["wings"]["right"]["gamma_deg"] = nullptr;  // valid but missing: an error
  EXPECT_NE(ErrorOf(j).find("frames[1].wings.right: marked valid but"), std::string::npos)
      << ErrorOf(j);
}

}  // namespace
}  // namespace wingbeat
