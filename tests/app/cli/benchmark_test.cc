// `wingbeat benchmark --quick` end to end: renders, calibrates, fits, analyses and scores two
// dev recordings, printing a row per recording and finite pooled figures.

#include <cmath>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/test_support.h"

namespace wingbeat {
namespace {

TEST(CliBenchmark, QuickRunScoresEachRecordingAndPoolsThem) {
  test::ScratchDir dir("cli_benchmark");
  const test::CommandResult r =
      test::RunCli("benchmark --quick -o '" + (dir / "out").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("dev set, 2 recordings of 1 wingbeats"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("pooled over"), std::string::npos) << r.output;
  std::ifstream in(dir / "out" / "benchmark.json");
  ASSERT_TRUE(in) << r.output;
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j.at("recordings").size(), 2u);
  for (const auto& row : j.at("recordings")) {
    EXPECT_EQ(row.at("failure"), "") << row.dump();
    EXPECT_TRUE(row.at("rms_phi_deg").is_number()) << row.dump();
    EXPECT_GT(row.at("fit_frames_per_s").get<double>(), 0);
    // Its row in the table: the seed and its numbers.
    const std::string seed = std::to_string(row.at("seed").get<int>());
    EXPECT_NE(r.output.find("\n  " + seed + " "), std::string::npos) << r.output;
  }
  const nlohmann::json& p = j.at("pooled");
  for (const char* k : {"rms_phi_deg", "rms_theta_deg", "rms_psi_deg", "rms_dm_over_R", "rms_body_roll_deg"}) {
    ASSERT_TRUE(p.at(k).is_number()) << k << " " << p.dump();
    const double v = p.at(k).get<double>();
    EXPECT_TRUE(std::isfinite(v) && v >= 0) << k;
  }
  EXPECT_GT(p.at("frames_compared").get<int>(), 20);
  EXPECT_TRUE(std::filesystem::exists(dir / "out" / "dev_1095" / "errors.csv"));
  EXPECT_FALSE(std::filesystem::exists(dir / "out" / "dev_1095" / "cam1"));  // frames removed
}

TEST(CliBenchmark, ListsTheTestSetsConditionsWithoutRunning) {
  const test::CommandResult r = test::RunCli("benchmark --set test --list");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (int seed = 2000; seed < 2016; ++seed)
    EXPECT_NE(r.output.find("  " + std::to_string(seed) + "   "), std::string::npos) << seed;
  EXPECT_EQ(r.output.find("  2016 "), std::string::npos);
  EXPECT_NE(r.output.find("LED"), std::string::npos);
}

TEST(CliBenchmark, RejectsSeedsOutsideTheSet) {
  test::ScratchDir dir("cli_benchmark_bad");
  const test::CommandResult r =
      test::RunCli("benchmark --set test --seeds 1000 -o '" + (dir / "out").string() + "'");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("not in the test set"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace wingbeat
