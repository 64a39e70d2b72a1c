// The seed's numbers as a plausibility band on the sample (an E. formosa-like synthetic
// recording, Re ≈ 10), quasi-steady backend with the low-Re coefficients. These are checks on
// the physics (seed §4.2, §5, §6), not tuned targets: weight ≈ 0.2 µN (eq. 4.1), specific power
// 2.43 W/N, rowing the larger share of the vertical force, normal hovering clearly weaker.
// Also the CLI end to end: analyse → aero prints the Table-1 row and writes its files.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/analysis.h"
#include "core/morphology.h"
#include "core/truth_io.h"
#include "solver_bridge/aero.h"
#include "tests/test_support.h"

namespace wingbeat::aero {
namespace {

TEST(AeroPlausibility, SampleAgainstTheSeedsBands) {
  const auto dir = test::SourceDir() / "sample_frames";
  const AnalysisResult a = Analyse(LoadKinematicsOrTruth(dir / "truth" / "truth.json"),
                                   Morphology::Load(dir / "morphology.json"), AnalysisOptions{});
  const AeroCase c = CaseFromAnalysis(a);
  auto qs = MakeAeroBackend("quasi-steady");
  AeroOptions o;
  o.preset = Preset::kStandard;
  const AeroResult r = qs->Run(c, o, Progress());
  // Mean vertical force within ±30% of the weight it must carry.
  EXPECT_NEAR(r.table.vertical_uN, c.weight_estimate_uN, 0.3 * c.weight_estimate_uN);
  // Specific power within a factor 1.5 of 2.4 W/N.
  EXPECT_GT(r.table.specific_power_W_N, 2.4 / 1.5);
  EXPECT_LT(r.table.specific_power_W_N, 2.4 * 1.5);
  // Rowing: the larger share of the vertical force.
  ASSERT_EQ(r.phases[0].name, "rowing");
  for (size_t k = 1; k < r.phases.size(); ++k)
    EXPECT_GT(r.phases[0].vertical_share, r.phases[k].vertical_share);
  EXPECT_GT(r.phases[0].vertical_share, 0.5);
  // Normal hovering (α_m = 45°, same Φ, n, Re): clearly less vertical force.
  const AeroResult h = qs->Run(NormalHoveringCase(c, 45), o, Progress());
  EXPECT_LT(h.table.vertical_uN, 0.85 * r.table.vertical_uN);
  EXPECT_GT(h.table.vertical_uN, 0);
  // Periodic kinematics: the QS cycles agree.
  EXPECT_LT(r.cycle_change, 1e-3);
}

// `wingbeat analyse` of the sample's truth into `out`.
test::CommandResult AnalyseSampleTruth(const std::string& out) {
  const auto dir = test::SourceDir() / "sample_frames";
  return test::RunCli("analyse '" + (dir / "truth" / "truth.json").string() + "' --recording '" +
                      (dir / "recording.json").string() + "' -o '" + out + "'");
}

TEST(AeroCli, AnalyseThenAeroPrintsTheTableRow) {
  test::ScratchDir tmp("aero_cli");
  const std::string an = (tmp / "an").string();
  auto res = AnalyseSampleTruth(an);
  ASSERT_EQ(res.exit_code, 0) << res.output;
  const std::string out = (tmp / "aero").string();
  res = test::RunCli("aero '" + an + "/kinematics.json' --preset quick --quiet -o '" + out + "'");
  ASSERT_EQ(res.exit_code, 0) << res.output;
  EXPECT_NE(res.output.find("F_w uN"), std::string::npos) << res.output;
  EXPECT_NE(res.output.find("rowing"), std::string::npos);
  EXPECT_NE(res.output.find("normal-hovering"), std::string::npos);
  for (const char* f : {"aero.json", "aero_history.csv", "plots/aero_forces.png",
                        "plots/aero_power.svg", "plots/aero_force_vectors.png",
                        "normal_hovering_35_history.csv", "normal_hovering_55_history.csv",
                        "steady_0.12_history.csv"})
    EXPECT_TRUE(std::filesystem::exists(tmp / "aero" / f)) << f;
  // Each counterfactual's parts add up to its vertical force, and its history's mean is it.
  {
    const nlohmann::json j = nlohmann::json::parse(std::ifstream(tmp / "aero" / "aero.json"));
    ASSERT_EQ(j.at("normal_hovering").size(), 3u);
    for (const auto& h : j.at("normal_hovering")) {
      const double v = h.at("vertical_uN").get<double>();
      EXPECT_GT(v, 0);
      EXPECT_NEAR(h.at("pressure_vertical_uN").get<double>() +
                      h.at("viscous_vertical_uN").get<double>(), v, 1e-9 + 1e-9 * v);
      std::ifstream csv(tmp / "aero" / h.at("history_csv").get<std::string>());
      std::string line;
      std::getline(csv, line);
      std::vector<std::string> head;
      for (std::stringstream ss(line); std::getline(ss, line, ',');) head.push_back(line);
      auto column = [&](const char* name) {
        return size_t(std::find(head.begin(), head.end(), name) - head.begin());
      };
      const size_t right = column("right_vertical_uN"), left = column("left_vertical_uN");
      ASSERT_LT(std::max(right, left), head.size());
      double sum = 0;
      int rows = 0;
      while (std::getline(csv, line)) {
        std::vector<std::string> cells;
        for (std::stringstream ss(line); std::getline(ss, line, ',');) cells.push_back(line);
        ASSERT_EQ(cells.size(), head.size());
        sum += std::stod(cells[right]) + std::stod(cells[left]);
        ++rows;
      }
      ASSERT_GT(rows, 10);
      EXPECT_NEAR(sum / rows, v, 1e-3 * v);  // the wings' cycle mean (CSV rounding)
    }
    for (const auto& s : j.at("steady_comparison"))
      EXPECT_NEAR(s.at("steady_force_range_last_revolution").get<double>(), 0, 1e-6);
  }
  // No overwrite without --force; ns backend: bad input is a clear error; Re far off the
  // coefficients: warning.
  res = test::RunCli("aero '" + an + "/kinematics.json' --quiet -o '" + out + "'");
  EXPECT_NE(res.exit_code, 0);
  EXPECT_NE(res.output.find("--force"), std::string::npos) << res.output;
  res = test::RunCli("aero '" + an + "/kinematics.json' --backend ns --rho 0 --quiet -o '" +
                     out + "' --force");
  EXPECT_NE(res.exit_code, 0);
  EXPECT_NE(res.output.find("--rho: the air density (kg/m^3) must be a finite number in"),
            std::string::npos) << res.output;
  res = test::RunCli("aero '" + an + "/kinematics.json' --quiet --no-plots --nu 1e-3 "
                     "--normal-hovering none --steady-at none -o '" + out + "' --force");
  EXPECT_EQ(res.exit_code, 0) << res.output;
  EXPECT_NE(res.output.find("warning: Re ="), std::string::npos) << res.output;
  res = test::RunCli("aero '" + an + "/kinematics.json' --backend ns --steady-at 0.12 "
                     "--steady-revolutions 1 --quiet -o '" + out + "' --force");
  EXPECT_NE(res.exit_code, 0);
  EXPECT_NE(res.output.find("--steady-revolutions"), std::string::npos) << res.output;
  res = test::RunCli("aero '" + an + "/kinematics.json' --preset huge -o '" + out + "' --force");
  EXPECT_NE(res.exit_code, 0);
  EXPECT_NE(res.output.find("--preset"), std::string::npos) << res.output;
}

// An NS run reports the quasi-steady model on the same case beside its own row: the same
// numbers as a quasi-steady run of that kinematics, and their ratio.
TEST(AeroCli, NsRunReportsTheQuasiSteadyComparison) {
  test::ScratchDir tmp("aero_cli_qs");
  const std::string an = (tmp / "an").string();
  auto res = AnalyseSampleTruth(an);
  ASSERT_EQ(res.exit_code, 0) << res.output;
  const std::string ns_out = (tmp / "ns").string(), qs_out = (tmp / "qs").string();
  // A grid of 1.5 cells per chord: seconds, and enough for the bookkeeping checked here.
  res = test::RunCli("aero '" + an + "/kinematics.json' --backend ns --cycles 1 "
                     "--cells-per-chord 1.5 --no-plots --quiet -o '" + ns_out + "'");
  ASSERT_EQ(res.exit_code, 0) << res.output;
  EXPECT_NE(res.output.find("recorded (qs)"), std::string::npos) << res.output;
  EXPECT_NE(res.output.find("qs / ns"), std::string::npos) << res.output;
  res = test::RunCli("aero '" + an + "/kinematics.json' --no-plots --quiet "
                     "--normal-hovering none --steady-at none -o '" + qs_out + "'");
  ASSERT_EQ(res.exit_code, 0) << res.output;
  const nlohmann::json jn = nlohmann::json::parse(std::ifstream(tmp / "ns" / "aero.json"));
  const nlohmann::json jq = nlohmann::json::parse(std::ifstream(tmp / "qs" / "aero.json"));
  ASSERT_EQ(jn.at("backend"), "ns");
  const nlohmann::json& cmp = jn.at("quasi_steady_comparison");
  for (const char* k : {"F_w_uN", "F_wh_uN", "D_b_uN", "P_m_uW", "vertical_uN"})
    EXPECT_NEAR(cmp.at("table1").at(k).get<double>(), jq.at("table1").at(k).get<double>(),
                1e-9)
        << k;
  const double ns_v = jn.at("table1").at("vertical_uN").get<double>();
  const double ns_p = jn.at("table1").at("P_m_uW").get<double>();
  ASSERT_GT(ns_v, 0);
  EXPECT_NEAR(cmp.at("vertical_ratio_qs_over_ns").get<double>(),
              jq.at("table1").at("vertical_uN").get<double>() / ns_v, 1e-9);
  EXPECT_NEAR(cmp.at("power_ratio_qs_over_ns").get<double>(),
              jq.at("table1").at("P_m_uW").get<double>() / ns_p, 1e-9);
  EXPECT_EQ(cmp.at("coefficients"), jq.at("coefficients"));
  // Both report the flat-plate added-mass estimate per phase (the NS run as a part of its
  // force): the same kinematics give the same estimate (40 strips against the quick QS's 20).
  ASSERT_EQ(jn.at("phases").size(), jq.at("phases").size());
  double am_max = 0;
  for (size_t k = 0; k < jq.at("phases").size(); ++k)
    am_max = std::max(am_max, std::abs(jq.at("phases")[k].at("mean_added_mass_vertical_uN").get<double>()));
  ASSERT_GT(am_max, 1e-3);  // the rowing's start and the fling accelerate the wings
  for (size_t k = 0; k < jq.at("phases").size(); ++k)
    EXPECT_NEAR(jn.at("phases")[k].at("mean_added_mass_vertical_uN").get<double>(),
                jq.at("phases")[k].at("mean_added_mass_vertical_uN").get<double>(), 0.03 * am_max)
        << jq.at("phases")[k].at("name");
  EXPECT_NE(res.output.find("added mass uN"), std::string::npos) << res.output;
  // --no-qs-comparison leaves it out.
  res = test::RunCli("aero '" + an + "/kinematics.json' --backend ns --cycles 1 "
                     "--cells-per-chord 1.5 --no-plots --no-qs-comparison --quiet --force -o '" +
                     ns_out + "'");
  ASSERT_EQ(res.exit_code, 0) << res.output;
  EXPECT_EQ(res.output.find("qs / ns"), std::string::npos) << res.output;
  EXPECT_FALSE(nlohmann::json::parse(std::ifstream(tmp / "ns" / "aero.json"))
                   .contains("quasi_steady_comparison"));
}

// Under mpirun every rank runs the NS solver on its part of the grid and rank 0 alone prints
// and writes: the same Table-1 row as one process (the Krylov solves stop at a relative
// tolerance, so the last digits may differ), one report, one aero.json.
TEST(AeroCli, TwoMpiRanksGiveTheOneProcessResult) {
  test::ScratchDir tmp("aero_cli_mpi");
  const std::string an = (tmp / "an").string();
  auto res = AnalyseSampleTruth(an);
  ASSERT_EQ(res.exit_code, 0) << res.output;
  const std::string args = "aero '" + an + "/kinematics.json' --backend ns --cycles 1 "
                           "--cells-per-chord 1.5 --no-plots --no-qs-comparison --quiet -o ";
  res = test::RunCli(args + "'" + (tmp / "one").string() + "'");
  ASSERT_EQ(res.exit_code, 0) << res.output;
  res = test::RunCommand("OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 '" +
                         std::string(WINGBEAT_MPIEXEC) + "' -n 2 --oversubscribe '" +
                         WINGBEAT_CLI + "' " + args + "'" + (tmp / "two").string() + "'");
  ASSERT_EQ(res.exit_code, 0) << res.output;
  size_t rows = 0;
  for (size_t at = res.output.find("recorded (ns)"); at != std::string::npos;
       at = res.output.find("recorded (ns)", at + 1))
    ++rows;
  EXPECT_EQ(rows, 1u) << res.output;
  const nlohmann::json a = nlohmann::json::parse(std::ifstream(tmp / "one" / "aero.json"));
  const nlohmann::json b = nlohmann::json::parse(std::ifstream(tmp / "two" / "aero.json"));
  for (const char* k : {"F_w_uN", "F_wh_uN", "D_b_uN", "P_m_uW", "vertical_uN"}) {
    const double x = a.at("table1").at(k).get<double>(), y = b.at("table1").at(k).get<double>();
    EXPECT_NEAR(y, x, 1e-4 * std::abs(x) + 1e-9) << k;
  }
  EXPECT_GT(a.at("table1").at("vertical_uN").get<double>(), 0);
}

}  // namespace
}  // namespace wingbeat::aero
