// wingbeat calibrate: detect the target in calibration images, calibrate the rig, write
// calibration.json and a report beside it.

#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

#include "app/cli/commands.h"
#include "app/cli/progress_bar.h"
#include "app/cli/validators.h"
#include "calib/calibrate.h"
#include "calib/dlt_export.h"
#include "core/error.h"
#include "core/output_files.h"
#include "core/json_io.h"

namespace wingbeat::cli {

void AddCalibrateCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "calibrate",
      "Calibrate the three-camera rig from target images (docs/formats.md, calibration/).\n"
      "Writes the calibration (world = the reference target pose, gravity -Z) and\n"
      "<output>_report.json beside it, and prints a per-pose / per-camera table. The\n"
      "reference pose is labelled by the board's colours where they fix it (a chessboard\n"
      "with one odd square count: origin at a dark corner square, z toward the first camera\n"
      "that sees it), else by its place in the image; the report says which.");
  struct Opts {
    std::string manifest, output, dlt_out, dlt_origin = "dltdv";
    bool fix_distortion = false, force = false, quiet = false;
    std::optional<int> reference_pose;
    double focal_sigma = 0.02;
  };
  auto o = std::make_shared<Opts>();
  cmd->add_option("images", o->manifest, "calibration_images.json")->required();
  cmd->add_option("-o,--output", o->output, "calibration.json to write")->required();
  cmd->add_flag("--fix-distortion", o->fix_distortion, "hold lens distortion at zero");
  cmd->add_option("--reference-pose", o->reference_pose,
                  "index of the pose that defines the world frame (default: first seen by all)")
      ->check(IntIn(0, 1000000, "the reference pose index"));
  cmd->add_option("--focal-prior-sigma", o->focal_sigma,
                  "sigma of the prior on f around nominal_focal_px, relative (0 = none)")
      ->check(FiniteIn(0, 10, "the focal prior's sigma"));
  cmd->add_option("--dlt-out", o->dlt_out,
                  "also write the cameras as DLTdv/easyWand DLT coefficients (*_dltCoefs.csv)");
  cmd->add_option("--dlt-origin", o->dlt_origin,
                  "image origin of --dlt-out: dltdv (default), bottom-left-0, top-left")
      ->capture_default_str();
  cmd->add_flag("--force", o->force, "overwrite existing output files");
  cmd->add_flag("-q,--quiet", o->quiet, "no progress bar");
  cmd->callback([o] {
    const std::filesystem::path out(o->output);
    std::filesystem::path report = out;
    report.replace_filename(out.stem().string() + "_report.json");
    std::vector<std::filesystem::path> outputs = {out, report};
    if (!o->dlt_out.empty()) outputs.emplace_back(o->dlt_out);
    CheckOutputFiles(outputs, o->force);
    const DltImageOrigin dlt_origin = DltImageOriginFromString(o->dlt_origin);
    CalibrationOptions opt;
    opt.fix_distortion = o->fix_distortion;
    opt.reference_pose = o->reference_pose.value_or(-1);
    opt.focal_prior_sigma_rel = o->focal_sigma;
    opt.Check();
    CalibrationResult result;
    {
      ProgressBar bar(!o->quiet);
      const CalibrationInput input = DetectCalibrationImages(o->manifest, opt, bar.MakeProgress());
      bar.Finish();
      result = Calibrate(input, opt, bar.MakeProgress());
    }
    std::printf("%s", result.ReportTable().c_str());
    if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
    result.rig.Save(out);
    WriteJsonFile(report, result.ReportJson());
    std::printf("wrote %s and %s\n", out.string().c_str(), report.string().c_str());
    if (!o->dlt_out.empty())
      std::printf("%s", WriteDltExport(ExportDlt(result.rig, dlt_origin), o->dlt_out).c_str());
  });
}

}  // namespace wingbeat::cli
