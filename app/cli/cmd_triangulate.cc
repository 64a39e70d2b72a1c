// wingbeat triangulate: DLTdv xypts.csv -> xyzpts.csv with a calibrated rig (or DLT file).

#include <cstdio>
#include <filesystem>
#include <memory>

#include "app/cli/commands.h"
#include "calib/dlt.h"
#include "calib/point_files.h"
#include "core/error.h"
#include "core/output_files.h"

namespace wingbeat::cli {

void AddTriangulateCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "triangulate",
      "Triangulate 2-D points (DLTdv xypts.csv: pt1_cam1_X,pt1_cam1_Y,...; NaN where missing)\n"
      "into xyzpts.csv (pt1_X,pt1_Y,pt1_Z,pt1_res: mm, RMS reprojection residual px).");
  struct Opts {
    std::string calibration, dlt, points, output, origin = "dltdv";
    std::vector<int> image_size;
    bool force = false;
  };
  auto o = std::make_shared<Opts>();
  cmd->add_option("--calibration", o->calibration, "calibration.json (camera k = column camk)");
  cmd->add_option("--dlt", o->dlt, "DLT coefficients file instead of --calibration");
  cmd->add_option("--image-size", o->image_size, "with --dlt: W H of every camera's image")
      ->expected(2);
  cmd->add_option("--points", o->points, "xypts.csv")->required();
  cmd->add_option("-o,--output", o->output, "xyzpts.csv to write")->required();
  cmd->add_option("--pixel-origin", o->origin,
                  "image coordinates of the points file: dltdv (x = u+1, y = H-v; DLTdv's "
                  "bottom-left), bottom-left-0, top-left (wingbeat/OpenCV pixels)")
      ->capture_default_str();
  cmd->add_flag("--force", o->force, "overwrite the output");
  cmd->callback([o] {
    CheckOutputFile(o->output, o->force);
    if (o->calibration.empty() == o->dlt.empty())
      throw Error("triangulate: give exactly one of --calibration and --dlt");
    const DltImageOrigin origin = DltImageOriginFromString(o->origin);
    CameraRig rig;
    if (!o->calibration.empty()) {
      rig = CameraRig::Load(o->calibration);
    } else {
      if (o->image_size.size() != 2) throw Error("triangulate: --dlt needs --image-size W H");
      const auto coeffs = ReadDltFile(o->dlt);
      for (size_t c = 0; c < coeffs.size(); ++c)
        rig.cameras.push_back(CameraFromDlt("cam" + std::to_string(c + 1), o->image_size[0],
                                            o->image_size[1], coeffs[c], origin));
    }
    const XyPoints xy = ReadXyPoints(o->points);
    const auto frames = TriangulateXyPoints(xy, rig, origin);
    const std::filesystem::path out(o->output);
    if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
    WriteXyzPoints(out, frames, xy.num_points);
    std::printf("triangulated %d points x %zu frames -> %s\n", xy.num_points, frames.size(),
                o->output.c_str());
  });
}

}  // namespace wingbeat::cli
