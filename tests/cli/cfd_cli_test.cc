// `wingbeat cfd` on the command line: a tiny sphere run prints its drag row; mistyped options
// and impossible grids are clear errors, not silently ignored.

#include <gtest/gtest.h>

#include "tests/test_support.h"

namespace wingbeat {
namespace {

TEST(CfdCli, TinySphereRunPrintsTheDragRow) {
  // 3 cells per diameter, 2 D to the far field, a few steps: seconds, not a validation.
  const auto res = test::RunCli("cfd sphere --re 10 --grid 3 --far 2 --t-end 0.5");
  ASSERT_EQ(res.exit_code, 0) << res.output;
  EXPECT_NE(res.output.find("C_D"), std::string::npos) << res.output;
  EXPECT_NE(res.output.find("blockage"), std::string::npos) << res.output;
}

TEST(CfdCli, RejectsUnknownDoubleDashOptionsAndTooCoarseGrids) {
  auto res = test::RunCli("cfd sphere --re 10 --grid 3 --csv drag.csv");
  EXPECT_NE(res.exit_code, 0);
  EXPECT_NE(res.output.find("unknown option '--csv'"), std::string::npos) << res.output;
  res = test::RunCli("cfd sphere --re 10 --grid 1");
  EXPECT_NE(res.exit_code, 0);
  EXPECT_NE(res.output.find("--grid must be at least 2"), std::string::npos) << res.output;
  res = test::RunCli("cfd validate --quick --bogus");
  EXPECT_NE(res.exit_code, 0);
  EXPECT_NE(res.output.find("unknown option '--bogus'"), std::string::npos) << res.output;
}

}  // namespace
}  // namespace wingbeat
