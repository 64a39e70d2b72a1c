// wingbeat synth: render a synthetic three-camera recording with exact ground truth (frames,
// calibration-target images, morphology, truth) from a preset insect.

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include "app/cli/commands.h"
#include "app/cli/progress_bar.h"
#include "app/cli/validators.h"
#include "core/error.h"
#include "synth/random_scenario.h"
#include "synth/synth_recording.h"

namespace wingbeat::cli {
namespace {

void ParseSize(const std::string& s, int* w, int* h) {
  const auto x = s.find_first_of("xX");
  try {
    if (x == std::string::npos) throw std::invalid_argument(s);
    size_t end = 0;
    *w = std::stoi(s.substr(0, x), &end);
    if (end != x) throw std::invalid_argument(s);
    *h = std::stoi(s.substr(x + 1), &end);
    if (end != s.size() - x - 1) throw std::invalid_argument(s);
  } catch (const std::exception&) {
    throw MakeError("synth: expected WxH (e.g. 896x488), got '", s, "'");
  }
}

// Removes only what `synth` writes, so --force never deletes unrelated files (e.g. a README).
void RemoveOurOutputs(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  for (const char* name : {"cam1", "cam2", "cam3", "calibration", "truth"}) fs::remove_all(dir / name);
  for (const char* name : {"recording.json", "morphology.json"}) fs::remove(dir / name);
}

}  // namespace

namespace {

struct SynthOpts {
  std::string out, preset = "encarsia", size = "896x488", target = "chessboard";
  std::string kinematics, morphology, grid = "8x6";
  double pitch = 0.25;
  int frames = 0, bits = 8, poses = 15, blur_samples = 6, png = 3;
  double wingbeats = 6.5, fps = 10000, noise = 1.0, shutter_us = 20, blur = 0.8, rig_turn = 0, rig_tilt = 0;
  double fling_fold = 0;
  std::optional<double> start_phase;
  std::optional<unsigned long long> scenario;
  unsigned long long seed = 1;
  std::vector<int> offsets = {0, 0, 0};
  std::vector<std::string> leave_out;
  bool force = false, no_calibration = false, quiet = false;
};

// What is rendered: the preset, the frames, the imaging, the rig.
void AddSceneOptions(CLI::App* cmd, SynthOpts* o) {
  cmd->add_option("out_dir", o->out, "output folder (created; must be empty unless --force)")
      ->required();
  cmd->add_option("--preset", o->preset, "encarsia | hover")
      ->check(CLI::IsMember({"encarsia", "hover"}))
      ->capture_default_str();
  auto* frames = cmd->add_option("--frames", o->frames, "number of synchronized frames")
                     ->check(IntIn(1, 1000000, "the number of frames"));
  cmd->add_option("--wingbeats", o->wingbeats, "length in wingbeats (when --frames is not given)")
      ->excludes(frames)
      ->check(FiniteIn(0.01, 10000, "the number of wingbeats"))
      ->capture_default_str();
  cmd->add_option("--start-phase", o->start_phase,
                  "wingbeat phase at t = 0 (0 = foremost position; -0.2 starts before one)");
  cmd->add_option("--size", o->size, "image size WxH (8 um/px at the insect)")->capture_default_str();
  cmd->add_option("--fps", o->fps, "frame rate (Hz)")
      ->check(FiniteIn(1, 1e7, "the frame rate"))
      ->capture_default_str();
  cmd->add_option("--bits", o->bits, "bit depth: 8 or 12 (12 = 16-bit PNG, 0..4095)")
      ->check(CLI::IsMember({8, 12}))
      ->capture_default_str();
  cmd->add_option("--noise", o->noise, "noise scale: 0 = noise-free, 1 = realistic shot + read noise")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--shutter-us", o->shutter_us, "exposure time (us; at most the frame interval)")
      ->check(FiniteIn(0, 1e7, "the exposure time"))
      ->capture_default_str();
  cmd->add_option("--motion-blur-samples", o->blur_samples, "sub-instants per exposure")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cmd->add_option("--blur", o->blur, "optical blur sigma (px)")
      ->check(FiniteIn(0, 50, "the blur sigma"))
      ->capture_default_str();
  cmd->add_option("--rig-turn", o->rig_turn, "turn the camera rig about the vertical (deg)")
      ->check(FiniteIn(-360, 360, "the rig turn"))
      ->capture_default_str();
  cmd->add_option("--rig-tilt", o->rig_tilt, "tilt the camera rig about the world X axis (deg)")
      ->check(FiniteIn(-90, 90, "the rig tilt"))
      ->capture_default_str();
  cmd->add_option("--frame-offsets", o->offsets, "manifest frame_offset of cam1 cam2 cam3")
      ->expected(3)
      ->delimiter(',');
}

// The calibration target's images.
void AddTargetOptions(CLI::App* cmd, SynthOpts* o) {
  cmd->add_option("--target", o->target,
                  "calibration target: chessboard | circles_symmetric | circles_asymmetric")
      ->capture_default_str();
  cmd->add_option("--target-grid", o->grid, "target grid COLSxROWS (inner corners or circles)")
      ->capture_default_str();
  cmd->add_option("--pitch-mm", o->pitch, "target pitch (mm)")
      ->check(FiniteIn(0.001, 100, "the target pitch"))
      ->capture_default_str();
  cmd->add_option("--poses", o->poses, "calibration-target poses")
      ->check(IntIn(1, 1000, "the number of poses"))
      ->capture_default_str();
}

// Replaced or left-out parts, the fold, the scenario, the files.
void AddOtherOptions(CLI::App* cmd, SynthOpts* o) {
  cmd->add_flag("--no-calibration", o->no_calibration, "do not render calibration images");
  cmd->add_option("--kinematics", o->kinematics, "kinematics JSON replacing the preset's");
  cmd->add_option("--fling-fold", o->fling_fold,
                  "fold the hindwing about its leading edge during the fling, up to this angle "
                  "gamma (deg) at the fling's start and back to 0 in the early forth sweep "
                  "(Cheng & Sun); adds a fore/hindwing boundary to a morphology without one; "
                  "0 = no fold")
      ->check(FiniteIn(0, 90, "the fling fold"));
  cmd->add_option("--morphology", o->morphology, "morphology.json replacing the preset's");
  cmd->add_option("--leave-out", o->leave_out,
                  "parts of the insect not drawn (ablation): appendages, hairs, vein")
      ->delimiter(',')
      ->check(CLI::IsMember({"appendages", "hairs", "vein"}));
  cmd->add_option("--png-compression", o->png, "PNG compression level 0-9")
      ->check(IntIn(0, 9, "the PNG compression level"))
      ->capture_default_str();
  cmd->add_option("--scenario", o->scenario,
                  "render the randomized conditions of this seed (wingbeat benchmark's; uses only "
                  "--size, --frames or --wingbeats, --poses and --no-calibration besides)");
  cmd->add_option("--seed", o->seed, "random seed (noise, flicker, target poses)")->capture_default_str();
  cmd->add_flag("--force", o->force, "write into a non-empty out_dir (replaces earlier synth output)");
  cmd->add_flag("-q,--quiet", o->quiet, "no progress bar");
}

// The output folder may exist only empty, or with --force (then earlier synth output goes).
void PrepareOutputFolder(const SynthOpts& o) {
  namespace fs = std::filesystem;
  const fs::path dir = o.out;
  if (fs::exists(dir) && !fs::is_directory(dir))
    throw MakeError(dir.string(), ": exists and is not a folder");
  if (o.shutter_us * 1e-6 > 1.0 / o.fps)
    throw MakeError("synth: --shutter-us ", o.shutter_us, " is longer than the frame interval ",
                    1e6 / o.fps, " us");
  if (fs::exists(dir) && !fs::is_empty(dir)) {
    if (!o.force)
      throw MakeError(dir.string(), ": folder is not empty; pass --force to overwrite");
    RemoveOurOutputs(dir);
  }
}

synth::SynthRecordingOptions RecordingOptions(const SynthOpts& o) {
  synth::SynthRecordingOptions opt;
  opt.preset = o.preset;
  opt.kinematics_json = o.kinematics;
  opt.morphology_json = o.morphology;
  opt.frames = o.frames;
  opt.wingbeats = o.wingbeats;
  opt.start_phase = o.start_phase;
  opt.fling_fold_deg = o.fling_fold;
  opt.frame_rate_hz = o.fps;
  ParseSize(o.size, &opt.width, &opt.height);
  opt.imaging.bit_depth = o.bits;
  opt.imaging.noise_scale = o.noise;
  opt.imaging.shutter_s = o.shutter_us * 1e-6;
  opt.imaging.motion_blur_samples = o.blur_samples;
  opt.imaging.blur_sigma_px = o.blur;
  opt.rig_turn_deg = o.rig_turn;
  opt.rig_tilt_deg = o.rig_tilt;
  opt.frame_offsets = o.offsets;
  opt.target.type = synth::TargetTypeFromName(o.target);
  ParseSize(o.grid, &opt.target.cols, &opt.target.rows);
  opt.target.pitch_mm = o.pitch;
  opt.target_poses.num_poses = o.poses;
  opt.calibration_images = !o.no_calibration;
  opt.png_compression = o.png;
  opt.seed = o.seed;
  opt.leave_out = o.leave_out;
  if (o.scenario) {
    synth::ScenarioDrawOptions draw;
    ParseSize(o.size, &draw.width, &draw.height);
    draw.wingbeats = o.wingbeats;
    draw.target_poses = o.poses;
    const synth::RandomScenario sc = synth::DrawScenario(*o.scenario, draw);
    opt = sc.recording;
    opt.frames = o.frames;
    opt.calibration_images = !o.no_calibration;
    if (!o.quiet) std::printf("scenario %llu: %s\n", *o.scenario, sc.values.Summary().c_str());
  }
  return opt;
}

void RunSynth(const SynthOpts& o) {
  namespace fs = std::filesystem;
  PrepareOutputFolder(o);
  const fs::path dir = o.out;
  const synth::SynthRecordingOptions opt = RecordingOptions(o);
  ProgressBar bar(!o.quiet);
  const auto start = std::chrono::steady_clock::now();
  synth::WriteSynthRecording(dir, opt, bar.MakeProgress());
  bar.Finish();
  const double s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!o.quiet)
    std::printf("wrote %s (%s, %s, %.1f s)\n", (dir / "recording.json").c_str(),
                o.scenario ? ("scenario " + std::to_string(*o.scenario)).c_str()
                            : ("preset " + o.preset).c_str(),
                o.size.c_str(), s);
}

}  // namespace

void AddSynthCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "synth",
      "Render a synthetic recording with exact ground truth: three camera image sequences,\n"
      "calibration-target images, morphology.json, recording.json and truth/ (true cameras and\n"
      "per-frame kinematics). Presets: encarsia (rowing, clap and fling; Cheng & Sun) and\n"
      "hover (the same wasp with normal hovering kinematics).");
  auto o = std::make_shared<SynthOpts>();
  AddSceneOptions(cmd, o.get());
  AddTargetOptions(cmd, o.get());
  AddOtherOptions(cmd, o.get());
  cmd->callback([o] { RunSynth(*o); });
}

}  // namespace wingbeat::cli
