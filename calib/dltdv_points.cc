#include "calib/dltdv_points.h"

#include <cmath>
#include <sstream>

#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat {

Eigen::Vector2d DltdvImagePoint(const Camera& camera, const Eigen::Vector3d& point_W,
                                DltImageOrigin origin) {
  const Eigen::Vector2d missing = Eigen::Vector2d::Constant(NAN);
  if (!point_W.allFinite() || !(camera.Depth(point_W) > 0)) return missing;
  const Eigen::Vector2d px = camera.Project(point_W);
  // Inside the image: pixel centres 0..W−1, so the image spans [−0.5, W − 0.5].
  if (!px.allFinite() || px.x() < -0.5 || px.y() < -0.5 || px.x() > camera.width - 0.5 ||
      px.y() > camera.height - 0.5)
    return missing;
  return OpenCvToDltPixel(px, camera.height, origin);
}

void WriteDltdvXyPts(const TrackedPoints& points, const CameraRig& rig,
                     const std::filesystem::path& path, DltImageOrigin origin) {
  if (rig.cameras.empty()) throw MakeError(path.string(), ": the rig has no cameras");
  for (const Camera& c : rig.cameras)
    if (c.width <= 0 || c.height <= 0)
      throw MakeError("camera '", c.name, "': image size unknown, cannot write DLTdv pixels");
  const int nc = static_cast<int>(rig.cameras.size());
  std::ostringstream out;
  bool first = true;
  for (int p = 0; p < kNumTrackedPoints; ++p)
    for (int c = 0; c < nc; ++c) {
      out << (first ? "" : ",") << "pt" << p + 1 << "_cam" << c + 1 << "_X,pt" << p + 1 << "_cam"
          << c + 1 << "_Y";
      first = false;
    }
  out << "\n";
  for (const auto& row : points.points_W) {
    first = true;
    for (int p = 0; p < kNumTrackedPoints; ++p)
      for (int c = 0; c < nc; ++c) {
        const Eigen::Vector2d uv = DltdvImagePoint(rig.cameras[c], row[p], origin);
        out << (first ? "" : ",") << CsvNumber(uv.x()) << "," << CsvNumber(uv.y());
        first = false;
      }
    out << "\n";
  }
  WriteTextFileAtomically(path, out.str());
}

}  // namespace wingbeat
