// wingbeat info: what a recording holds — cameras, frame ranges, the synchronized range and the
// files the later stages need — so a manifest can be checked before any long job.

#include <cstdio>
#include <filesystem>
#include <string>

#include "app/cli/commands.h"
#include "core/recording.h"

namespace wingbeat::cli {
namespace {

// Later stages need these files; before they exist say which command makes them.
void PrintFile(const char* label, const RecordingManifest& m, const std::string& relative,
               const char* when_missing) {
  if (relative.empty()) {
    std::printf("%-12s (not set)%s\n", label, when_missing);
    return;
  }
  const std::filesystem::path path = m.Resolve(relative);
  const bool exists = std::filesystem::exists(path);
  std::printf("%-12s %s (%s%s)\n", label, path.string().c_str(), exists ? "exists" : "missing",
              exists ? "" : when_missing);
}

void PrintInfo(const Recording& r) {
  const RecordingManifest& m = r.Manifest();
  std::printf("recording    %s\n", r.Name().c_str());
  std::printf("manifest     %s\n", m.manifest_path.string().c_str());
  std::fputs(r.Describe().c_str(), stdout);
  // A DLT file stands in for the calibration; only when neither is given is one missing.
  if (!m.calibration.empty() || m.dlt.empty())
    PrintFile("calibration", m, m.calibration, " — run wingbeat calibrate");
  if (!m.dlt.empty()) PrintFile("dlt", m, m.dlt, "");
  PrintFile("morphology", m, m.morphology, " — run wingbeat morphology");
  if (!m.truth.empty()) PrintFile("truth", m, m.truth, "");
  std::printf("gravity_W    [%.4f, %.4f, %.4f]\n", m.gravity_W.x(), m.gravity_W.y(),
              m.gravity_W.z());
  std::printf("viscosity    %.4g m^2/s (air, kinematic)\n", m.air_kinematic_viscosity_m2_s);
}

}  // namespace

void AddInfoCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "info",
      "Print what a recording holds: each camera's source, frames, size, bit depth, frame\n"
      "rate, shutter, offset, start frame and (Phantom .cine) trigger time, the synchronized\n"
      "frame range, and whether the calibration and morphology files exist.");
  auto manifest = std::make_shared<std::string>();
  cmd->add_option("recording", *manifest, "recording.json (the recording manifest)")
      ->required();
  cmd->callback([manifest] { PrintInfo(Recording::Open(*manifest)); });
}

}  // namespace wingbeat::cli
