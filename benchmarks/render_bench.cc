// Three-camera frames per second that the renderer draws at the rig's 896 x 488 with its
// default motion blur, the E. formosa preset centred in the cameras' common view. One
// benchmark iteration is one frame of all three cameras.

#include <benchmark/benchmark.h>
#include <Eigen/Core>

#include "synth/insect_renderer.h"
#include "synth/presets.h"

namespace wingbeat::synth {
namespace {

void BM_RenderThreeCameras(benchmark::State& state) {
  const Preset p = MakePreset("encarsia");
  const CameraRig rig = PresetRig(RigOptions());
  KinematicsModel k = p.kinematics;
  CentreTrajectory(&k, Eigen::Vector3d::Zero(), 0, 0.02);
  const InsectRenderer renderer(p.morphology, p.appearance, ImagingOptions());
  int frame = 0;
  for (auto _ : state) {
    for (int c = 0; c < 3; ++c)
      benchmark::DoNotOptimize(renderer.RenderFrame(rig.cameras[c], k, frame * 1e-4, frame));
    ++frame;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RenderThreeCameras)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace wingbeat::synth

BENCHMARK_MAIN();
