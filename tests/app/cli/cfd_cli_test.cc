// `wingbeat cfd` on the command line: a tiny sphere run prints its drag row, restarts from its
// checkpoint and writes its flow field; mistyped options and impossible grids are clear errors,
// not silently ignored.

#include <filesystem>
#include <fstream>
#include <string>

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

// The drag row of `cfd sphere` output (the line starting with the Reynolds number).
std::string DragRow(const std::string& output) {
  const auto at = output.find("\n 10.00 ");
  if (at == std::string::npos) return "";
  return output.substr(at + 1, output.find('\n', at + 1) - at - 1);
}

TEST(CfdCli, RestartFromACheckpointContinuesTheRunAndWritesTheField) {
  test::ScratchDir tmp("cfd_cli_restart");
  const std::string ck = (tmp / "state.bin").string(), vtk = (tmp / "flow.vtk").string();
  const std::string base = "cfd sphere --re 10 --grid 3 --far 2 --cfl 0.5 ";
  const auto straight = test::RunCli(base + "--t-end 1");
  ASSERT_EQ(straight.exit_code, 0) << straight.output;
  auto res = test::RunCli(base + "--t-end 0.5 --checkpoint '" + ck + "' --checkpoint-every 2");
  ASSERT_EQ(res.exit_code, 0) << res.output;
  ASSERT_TRUE(std::filesystem::exists(ck));
  const auto resumed = test::RunCli(base + "--t-end 1 --restart '" + ck + "' --vtk '" + vtk + "'");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  // The drag at t = 1 is the same whether or not the run stopped at t = 0.5 (up to the
  // columns of wall seconds at the end of the row).
  const std::string a = DragRow(straight.output), b = DragRow(resumed.output);
  ASSERT_FALSE(a.empty()) << straight.output;
  EXPECT_EQ(a.substr(0, 40), b.substr(0, 40)) << a << "\n" << b;
  EXPECT_NE(DragRow(res.output).substr(0, 40), a.substr(0, 40));  // t = 0.5 differs
  std::ifstream f(vtk);
  std::string first;
  std::getline(f, first);
  EXPECT_EQ(first, "# vtk DataFile Version 3.0");
  res = test::RunCli(base + "--checkpoint-every 3");
  EXPECT_NE(res.exit_code, 0);
  EXPECT_NE(res.output.find("go together"), std::string::npos) << res.output;
  res = test::RunCli(base + "--restart '" + (tmp / "missing.bin").string() + "'");
  EXPECT_NE(res.exit_code, 0);
  EXPECT_NE(res.output.find("missing.bin: no such checkpoint"), std::string::npos) << res.output;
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
