// wingbeat export: an analysis (kinematics.json from 'wingbeat analyse') in another form:
//   json   re-written kinematics.json (read back and written again: the round trip)
//   csv    kinematics.csv (per frame) and curves.csv (mean ± s.d. over t/T)
//   dltdv  xyzpts.csv and xypts.csv (wing tips, wing bases, head, abdomen tip) for DLTdv
//   cfd    kinematics_cfd.csv / .json: the smooth series resampled at --dt with derivatives

#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "app/cli/commands.h"
#include "app/cli/validators.h"
#include "calib/dlt_export.h"
#include "calib/dltdv_points.h"
#include "calib/rig_loader.h"
#include "core/analysis.h"
#include "core/analysis_io.h"
#include "core/error.h"
#include "core/output_files.h"
#include "core/recording_manifest.h"

namespace wingbeat::cli {
namespace {

namespace fs = std::filesystem;

struct ExportOpts {
  std::string input, format, output, calibration, recording, dlt_origin = "dltdv";
  std::optional<double> dt, t0, t1;
  bool force = false;
};

void CheckWritable(const std::vector<fs::path>& files, bool force) {
  CheckOutputFiles(files, force);
}

CameraRig FindRig(const ExportOpts& o, const AnalysisResult& r) {
  if (!o.calibration.empty()) return CameraRig::Load(o.calibration);
  fs::path manifest = o.recording;
  if (manifest.empty() && !r.fits.recording.empty()) {
    manifest = r.fits.recording;
    std::error_code ec;
    if (manifest.is_relative() && !fs::exists(manifest, ec))
      manifest = fs::path(o.input).parent_path() / manifest;
  }
  if (manifest.empty() || !fs::exists(manifest))
    throw MakeError("export: xypts.csv needs the cameras: give --calibration C.json or "
                    "--recording REC.json (",
                    o.input, " names no recording that exists)");
  const RecordingManifest m = RecordingManifest::Load(manifest);
  if (!m.calibration.empty() && !fs::exists(m.Resolve(m.calibration)))
    throw MakeError("export: ", m.Resolve(m.calibration).string(),
                    " (named by ", manifest.string(), ") does not exist: run 'wingbeat calibrate' "
                    "or give --calibration C.json");
  return LoadRigForRecording(m, {}, DltImageOriginFromString(o.dlt_origin));
}

// The rig's DLT coefficients (DLTdv's *_dltCoefs.csv): needs only the calibration.
void RunDlt(const ExportOpts& o) {
  if (o.calibration.empty())
    throw Error("export --format dlt: give the cameras with --calibration C.json");
  const fs::path file = fs::path(o.output) / "dltCoefs.csv";
  CheckWritable({file}, o.force);
  const DltExport dlt =
      ExportDlt(CameraRig::Load(o.calibration), DltImageOriginFromString(o.dlt_origin));
  fs::create_directories(o.output);
  std::printf("%s", WriteDltExport(dlt, file).c_str());
}

void Run(const ExportOpts& o) {
  if (o.format == "dlt") return RunDlt(o);
  if (o.input.empty())
    throw MakeError("export --format ", o.format, ": give the kinematics.json to export");
  const AnalysisResult r = AnalysisResult::Load(o.input);
  if (const std::string note = r.ConventionsNote(fs::path(o.input).string()); !note.empty())
    std::fprintf(stderr, "note: %s\n", note.c_str());
  const fs::path out = o.output;
  if (o.format == "json") {
    CheckWritable({out / "kinematics.json"}, o.force);
    fs::create_directories(out);
    r.Save(out / "kinematics.json");
    std::printf("wrote %s\n", (out / "kinematics.json").string().c_str());
  } else if (o.format == "csv") {
    CheckWritable({out / "kinematics.csv", out / "curves.csv"}, o.force);
    fs::create_directories(out);
    WriteFramesCsv(r, out / "kinematics.csv");
    WriteCurvesCsv(r, out / "curves.csv");
    std::printf("wrote %s and %s\n", (out / "kinematics.csv").string().c_str(),
                (out / "curves.csv").string().c_str());
  } else if (o.format == "dltdv") {
    CheckWritable({out / "xyzpts.csv", out / "xypts.csv"}, o.force);
    const CameraRig rig = FindRig(o, r);
    const TrackedPoints points = ComputeTrackedPoints(r.fits, r.morphology);
    fs::create_directories(out);
    WriteDltdvXyzPts(points, out / "xyzpts.csv");
    WriteDltdvXyPts(points, rig, out / "xypts.csv", DltImageOriginFromString(o.dlt_origin));
    std::printf("wrote %s and %s: %zu frames (%d to %d), %d points, %zu cameras\n",
                (out / "xyzpts.csv").string().c_str(), (out / "xypts.csv").string().c_str(),
                points.frame.size(), points.frame.empty() ? 0 : points.frame.front(),
                points.frame.empty() ? 0 : points.frame.back(), kNumTrackedPoints,
                rig.cameras.size());
    for (int p = 0; p < kNumTrackedPoints; ++p) std::printf("  pt%d = %s\n", p + 1, TrackedPointName(p));
  } else if (o.format == "cfd") {
    CheckWritable({out / "kinematics_cfd.csv", out / "kinematics_cfd.json"}, o.force);
    const double dt = o.dt ? *o.dt : (r.fits.frame_rate_hz > 0 ? 1.0 / r.fits.frame_rate_hz : 0);
    const ResampledKinematics k =
        ResampleSmooth(r, dt, o.t0 ? *o.t0 : r.SpanBegin(), o.t1 ? *o.t1 : r.SpanEnd());
    fs::create_directories(out);
    k.SaveCsv(out / "kinematics_cfd.csv");
    k.SaveJson(out / "kinematics_cfd.json");
    std::printf("wrote %s and %s: %zu samples, dt = %.6g s, t = %.6f to %.6f s\n",
                (out / "kinematics_cfd.csv").string().c_str(),
                (out / "kinematics_cfd.json").string().c_str(), k.time_s.size(), dt,
                k.time_s.front(), k.time_s.back());
  } else {
    throw MakeError("export: --format must be csv, json, dltdv, cfd or dlt, not '", o.format,
                    "'");
  }
}

}  // namespace

void AddExportCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "export",
      "Export an analysis (kinematics.json from 'wingbeat analyse') into folder OUT:\n"
      "  json   kinematics.json (read back and re-written)\n"
      "  csv    kinematics.csv (per frame, raw + smooth + derivatives), curves.csv (over t/T)\n"
      "  dltdv  xyzpts.csv and xypts.csv for DLTdv: pt1 right wing tip, pt2 left wing tip,\n"
      "         pt3 right wing base, pt4 left wing base, pt5 head, pt6 abdomen tip; NaN where\n"
      "         missing (xypts needs --calibration or --recording)\n"
      "  cfd    kinematics_cfd.csv/.json: smooth angles with 1st/2nd derivatives and body\n"
      "         motion, resampled every --dt seconds (default: the frame interval)\n"
      "  dlt    dltCoefs.csv: the 11 DLT coefficients per camera (DLTdv, easyWand) fitted to\n"
      "         --calibration's cameras over the volume they all see; no kinematics needed");
  auto o = std::make_shared<ExportOpts>();
  cmd->add_option("kinematics", o->input,
                  "kinematics.json written by 'wingbeat analyse' (not for --format dlt)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--format", o->format, "csv, json, dltdv, cfd or dlt")->required();
  cmd->add_option("-o,--output", o->output, "output folder")->required();
  cmd->add_option("--dt", o->dt, "cfd: sample interval (s)")
      ->check(FinitePositive("the sample interval"));
  cmd->add_option("--t0", o->t0, "cfd: first time (s; default: start of the analysed span)")
      ->check(FiniteIn(-1e6, 1e6, "the first time"));
  cmd->add_option("--t1", o->t1, "cfd: last time (s; default: end of the analysed span)")
      ->check(FiniteIn(-1e6, 1e6, "the last time"));
  cmd->add_option("--calibration", o->calibration, "dltdv, dlt: calibration.json of the cameras");
  cmd->add_option("--recording", o->recording, "dltdv: recording.json (its calibration or DLT)");
  cmd->add_option("--dlt-origin", o->dlt_origin,
                  "dltdv, dlt: image origin: dltdv (default), bottom-left-0, top-left")
      ->capture_default_str();
  cmd->add_flag("--force", o->force, "overwrite existing outputs");
  cmd->callback([o] { Run(*o); });
}

}  // namespace wingbeat::cli
