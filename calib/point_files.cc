#include "calib/point_files.h"

#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <regex>
#include <sstream>

#include "calib/triangulation.h"
#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat {
namespace {

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r"), e = cell.find_last_not_of(" \t\r");
    cells.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') cells.push_back("");
  return cells;
}

}  // namespace

XyPoints ReadXyPoints(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw MakeError(path.string(), ": cannot open points file");
  std::string line;
  if (!std::getline(in, line)) throw MakeError(path.string(), ": empty points file");
  const auto header = SplitCsv(line);
  const std::regex re(R"(pt(\d+)_cam(\d+)_([XY]))");
  XyPoints xy;
  for (size_t i = 0; i < header.size(); ++i) {
    std::smatch m;
    if (!std::regex_match(header[i], m, re))
      throw MakeError(path.string(), ": header column ", i + 1, " '", header[i],
                      "' is not ptN_camK_X / ptN_camK_Y (DLTdv xypts layout)");
    xy.num_points = std::max(xy.num_points, std::stoi(m[1]));
    xy.num_cameras = std::max(xy.num_cameras, std::stoi(m[2]));
  }
  if (static_cast<int>(header.size()) != 2 * xy.num_points * xy.num_cameras)
    throw MakeError(path.string(), ": header has ", header.size(), " columns, expected 2 x ",
                    xy.num_points, " points x ", xy.num_cameras, " cameras");
  for (size_t i = 0; i < header.size(); ++i) {
    const int pt = static_cast<int>(i) / (2 * xy.num_cameras);
    const int cam = (static_cast<int>(i) / 2) % xy.num_cameras;
    const std::string want = "pt" + std::to_string(pt + 1) + "_cam" + std::to_string(cam + 1) +
                             (i % 2 ? "_Y" : "_X");
    if (header[i] != want)
      throw MakeError(path.string(), ": header column ", i + 1, " is '", header[i], "', expected '",
                      want, "'");
  }
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto cells = SplitCsv(line);
    if (cells.size() != header.size())
      throw MakeError(path.string(), ": line ", line_no, " has ", cells.size(), " cells, the header ",
                      header.size());
    std::vector<double> row(cells.size());
    for (size_t i = 0; i < cells.size(); ++i) {
      const std::string& s = cells[i];
      if (s.empty() || s == "NaN" || s == "nan" || s == "NAN") {
        row[i] = std::numeric_limits<double>::quiet_NaN();
        continue;
      }
      size_t used = 0;
      try {
        row[i] = std::stod(s, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != s.size())
        throw MakeError(path.string(), ": line ", line_no, ", column ", i + 1, " (", header[i],
                        "): '", s, "' is not a number");
    }
    xy.rows.push_back(std::move(row));
  }
  return xy;
}

std::vector<TriangulatedFrame> TriangulateXyPoints(const XyPoints& xy, const CameraRig& rig,
                                                   DltImageOrigin origin) {
  if (xy.num_cameras > static_cast<int>(rig.cameras.size()))
    throw MakeError("triangulate: the points file has ", xy.num_cameras,
                    " cameras, the calibration ", rig.cameras.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<TriangulatedFrame> out(xy.rows.size());
  for (size_t f = 0; f < xy.rows.size(); ++f) {
    auto& tf = out[f];
    for (int p = 0; p < xy.num_points; ++p) {
      std::vector<PointObservation> obs;
      for (int c = 0; c < xy.num_cameras; ++c) {
        const double u = xy.At(static_cast<int>(f), p, c, 0), v = xy.At(static_cast<int>(f), p, c, 1);
        if (!std::isfinite(u) || !std::isfinite(v)) continue;
        obs.push_back({&rig.cameras[c],
                       DltToOpenCvPixel({u, v}, rig.cameras[c].height, origin)});
      }
      if (obs.size() < 2) {
        tf.points.emplace_back(nan, nan, nan);
        tf.residual_px.push_back(nan);
        continue;
      }
      try {
        const TriangulatedPoint tp = TriangulatePoint(obs);
        tf.points.push_back(tp.point_W);
        tf.residual_px.push_back(tp.rms_px);
      } catch (const Error&) {
        tf.points.emplace_back(nan, nan, nan);
        tf.residual_px.push_back(nan);
      }
    }
  }
  return out;
}

void WriteXyzPoints(const std::filesystem::path& path, const std::vector<TriangulatedFrame>& frames,
                    int num_points) {
  std::ostringstream out;
  for (int p = 0; p < num_points; ++p) {
    const std::string n = "pt" + std::to_string(p + 1);
    out << (p ? "," : "") << n << "_X," << n << "_Y," << n << "_Z," << n << "_res";
  }
  out << "\n" << std::setprecision(10);
  auto put = [&](double v) {
    if (std::isfinite(v)) out << v;
    else out << "NaN";
  };
  for (const auto& f : frames) {
    for (int p = 0; p < num_points; ++p) {
      if (p) out << ",";
      put(f.points[p].x());
      out << ",";
      put(f.points[p].y());
      out << ",";
      put(f.points[p].z());
      out << ",";
      put(f.residual_px[p]);
    }
    out << "\n";
  }
  WriteTextFileAtomically(path, out.str());
}

}  // namespace wingbeat
