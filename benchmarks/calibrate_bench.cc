// Calibration speed: 3 cameras x 20 target poses (the synthetic macro rig of the tests).
//   BM_CalibrateObservations: initialisation + bundle adjustment + covariance + report, from
//     detected corners (σ = 0.15 px).
//   BM_CalibrateFromImages: the whole `wingbeat calibrate` job on rendered 1024x640 images
//     (reading, detection, calibration).

#include <filesystem>
#include <unistd.h>

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "calib/calibrate.h"
#include "core/json_io.h"
#include "tests/calib/render_chessboard.h"
#include "tests/calib/synthetic_rig.h"

namespace {

using namespace wingbeat;

void BM_CalibrateObservations(benchmark::State& state) {
  test::SyntheticRig s = test::MakeSyntheticRig(20, 0.15, 7);
  test::UsePosesForCalibration(s, 20);
  for (auto _ : state) {
    const CalibrationResult r = Calibrate(s.input, CalibrationOptions{});
    benchmark::DoNotOptimize(r.adjustment.final_rms_px);
    state.counters["rms_px"] = r.adjustment.final_rms_px;
  }
  state.counters["views"] = static_cast<double>(s.input.observations.size());
}
BENCHMARK(BM_CalibrateObservations)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_CalibrateFromImages(benchmark::State& state) {
  test::SyntheticRig s = test::MakeSyntheticRig(20, 0.0, 7);
  const auto dir = std::filesystem::temp_directory_path() /
                   ("wingbeat_calib_bench_" + std::to_string(getpid()));
  nlohmann::json cams = nlohmann::json::array(), poses = nlohmann::json::array();
  for (const auto& c : s.input.cameras) {
    std::filesystem::create_directories(dir / c.folder);
    cams.push_back({{"name", c.name}, {"folder", c.folder}, {"nominal_focal_px", c.nominal_focal_px}});
  }
  for (const auto& o : s.clean)
    cv::imwrite((dir / s.input.cameras[o.camera].folder / (s.input.poses[o.pose] + ".png")).string(),
                test::RenderChessboard(s.cameras[o.camera], s.target, s.world_from_target[o.pose], 2));
  for (const auto& p : s.input.poses) poses.push_back(p + ".png");
  WriteJsonFile(dir / "calibration_images.json",
                {{"format", "wingbeat-calibration-images"},
                 {"target", s.target.ToJson()},
                 {"cameras", cams},
                 {"poses", poses}});
  for (auto _ : state) {
    const CalibrationOptions opt;
    const CalibrationInput in = DetectCalibrationImages(dir / "calibration_images.json", opt);
    const CalibrationResult r = Calibrate(in, opt);
    state.counters["rms_px"] = r.adjustment.final_rms_px;
    state.counters["views"] = static_cast<double>(r.observations.size());
  }
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_CalibrateFromImages)->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
