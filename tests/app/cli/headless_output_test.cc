// What a headless command prints into a log: progress as one plain line per 10 % of a stage
// (no carriage-return redraws), and no Qt warnings when XDG_RUNTIME_DIR is not set.

#include <map>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "tests/test_support.h"

namespace wingbeat {
namespace {

TEST(HeadlessOutput, ProgressOffATerminalIsOneLinePerTenthOfAStage) {
  test::ScratchDir dir("headless_progress");
  // stderr goes to a pipe here: not a terminal.
  const test::CommandResult r = test::RunCli("synth '" + (dir / "rec").string() +
                                             "' --preset hover --frames 12 --size 448x352 "
                                             "--poses 3");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find('\r'), std::string::npos) << "a bar was drawn into a pipe";
  std::map<std::string, int> lines_per_stage;
  std::istringstream in(r.output);
  for (std::string line; std::getline(in, line);) {
    const size_t colon = line.find(": ");
    if (colon == std::string::npos || line.find("% (") == std::string::npos) continue;
    ++lines_per_stage[line.substr(0, colon)];
  }
  ASSERT_FALSE(lines_per_stage.empty()) << r.output;
  for (const auto& [stage, count] : lines_per_stage) EXPECT_LE(count, 11) << stage;
}

TEST(HeadlessOutput, PlotsWithoutARuntimeFolderPrintNoQtWarning) {
  test::ScratchDir dir("headless_qt");
  const std::string truth = (test::SourceDir() / "sample_frames" / "truth" / "truth.json").string();
  const std::string rec = (test::SourceDir() / "sample_frames" / "recording.json").string();
  const test::CommandResult r =
      test::RunCommand("env -u XDG_RUNTIME_DIR " + std::string(WINGBEAT_CLI) + " analyse '" +
                       truth + "' --recording '" + rec + "' -o '" + (dir / "a").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find("QStandardPaths"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("XDG_RUNTIME_DIR"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace wingbeat
