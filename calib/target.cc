#include "calib/target.h"

#include <cmath>
#include <utility>

#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "calib/board_frame.h"
#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat {

std::vector<Eigen::Vector3d> TargetSpec::ModelPoints() const {
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(NumPoints());
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      if (type == TargetType::kCirclesAsymmetric)
        pts.emplace_back((2 * c + r % 2) * pitch_mm, r * pitch_mm, 0.0);
      else
        pts.emplace_back(c * pitch_mm, r * pitch_mm, 0.0);
    }
  return pts;
}

std::vector<std::vector<int>> TargetSpec::Symmetries() const {
  std::vector<std::vector<int>> out;
  const int n = NumPoints();
  if (type == TargetType::kCirclesAsymmetric) {
    // The staggered grid: identity and (for odd rows) the 180° turn.
    std::vector<int> id(n), rev(n);
    for (int i = 0; i < n; ++i) id[i] = i, rev[i] = n - 1 - i;
    out.push_back(id);
    if (rows % 2 == 1) out.push_back(rev);
    return out;
  }
  const bool square = rows == cols;
  for (int transpose = 0; transpose < (square ? 2 : 1); ++transpose)
    for (int flip_r = 0; flip_r < 2; ++flip_r)
      for (int flip_c = 0; flip_c < 2; ++flip_c) {
        std::vector<int> perm(n);
        for (int r = 0; r < rows; ++r)
          for (int c = 0; c < cols; ++c) {
            int rr = transpose ? c : r, cc = transpose ? r : c;
            if (flip_r) rr = rows - 1 - rr;
            if (flip_c) cc = cols - 1 - cc;
            perm[r * cols + c] = rr * cols + cc;
          }
        out.push_back(perm);
      }
  return out;
}

std::vector<TargetSpec::Neighbour> TargetSpec::NeighbourPairs() const {
  std::vector<Neighbour> out;
  const bool asym = type == TargetType::kCirclesAsymmetric;
  const double dx = asym ? 2 * pitch_mm : pitch_mm;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const int i = r * cols + c;
      if (c + 1 < cols) out.push_back({i, i + 1, dx});
      if (!asym && r + 1 < rows) out.push_back({i, i + cols, pitch_mm});
    }
  return out;
}

std::string TargetSpec::TypeName() const {
  switch (type) {
    case TargetType::kChessboard: return "chessboard";
    case TargetType::kCirclesSymmetric: return "circles_symmetric";
    case TargetType::kCirclesAsymmetric: return "circles_asymmetric";
  }
  return "?";
}

TargetSpec TargetSpec::FromJson(const nlohmann::json& j, const std::string& origin) {
  TargetSpec t;
  const std::string type = RequireString(j, "type", origin);
  if (type == "chessboard") t.type = TargetType::kChessboard;
  else if (type == "circles_symmetric") t.type = TargetType::kCirclesSymmetric;
  else if (type == "circles_asymmetric") t.type = TargetType::kCirclesAsymmetric;
  else
    throw MakeError(origin, ": target type '", type,
                    "' unknown (chessboard, circles_symmetric, circles_asymmetric)");
  const double rows = RequireNumber(j, "rows", origin), cols = RequireNumber(j, "cols", origin);
  t.pitch_mm = RequireNumber(j, "pitch_mm", origin);
  if (rows < 2 || cols < 2 || rows != std::floor(rows) || cols != std::floor(cols))
    throw MakeError(origin, ": target rows and cols must be integers >= 2");
  if (!(t.pitch_mm > 0)) throw MakeError(origin, ": target pitch_mm must be positive");
  t.rows = static_cast<int>(rows);
  t.cols = static_cast<int>(cols);
  return t;
}

nlohmann::json TargetSpec::ToJson() const {
  return {{"type", TypeName()}, {"rows", rows}, {"cols", cols}, {"pitch_mm", pitch_mm}};
}

std::vector<Eigen::Vector2d> NormaliseTargetOrder(const std::vector<Eigen::Vector2d>& points,
                                                  const TargetSpec& spec) {
  const auto syms = spec.Symmetries();
  const int n = spec.NumPoints();
  int best = 0;
  bool have = false;
  Eigen::Vector2d best_origin;
  for (size_t k = 0; k < syms.size(); ++k) {
    const auto& perm = syms[k];
    // Image directions of the target's x (along a row) and y (down the columns) axes.
    const Eigen::Vector2d o = points[perm[0]];
    const Eigen::Vector2d ex = points[perm[spec.cols - 1]] - o;
    const Eigen::Vector2d ey = points[perm[n - spec.cols]] - o;
    const double cross = ex.x() * ey.y() - ex.y() * ey.x();
    if (cross <= 0) continue;  // target +z would point toward the camera
    const bool better = !have || o.y() < best_origin.y() - 1e-9 ||
                        (std::abs(o.y() - best_origin.y()) <= 1e-9 && o.x() < best_origin.x());
    if (better) best = static_cast<int>(k), best_origin = o, have = true;
  }
  std::vector<Eigen::Vector2d> out(n);
  for (int i = 0; i < n; ++i) out[i] = points[syms[best][i]];
  return out;
}

namespace {

cv::Mat ToGray8(const cv::Mat& image) {
  cv::Mat gray = image;
  if (gray.channels() == 3) cv::cvtColor(gray, gray, cv::COLOR_BGR2GRAY);
  else if (gray.channels() == 4) cv::cvtColor(gray, gray, cv::COLOR_BGRA2GRAY);
  if (gray.depth() != CV_8U) {
    double lo = 0, hi = 0;
    cv::minMaxLoc(gray, &lo, &hi);
    cv::Mat g8;
    gray.convertTo(g8, CV_8U, hi > lo ? 255.0 / (hi - lo) : 1.0, hi > lo ? -lo * 255.0 / (hi - lo) : 0);
    gray = g8;
  }
  return gray;
}

}  // namespace

std::optional<std::vector<Eigen::Vector2d>> DetectTarget(const cv::Mat& image,
                                                         const TargetSpec& spec,
                                                         const DetectionOptions& options) {
  auto d = DetectTargetLabelled(image, spec, options);
  if (!d) return std::nullopt;
  return std::move(d->points);
}

std::optional<TargetDetection> DetectTargetLabelled(const cv::Mat& image, const TargetSpec& spec,
                                                    const DetectionOptions& options) {
  if (image.empty()) return std::nullopt;
  const cv::Mat gray = ToGray8(image);
  const cv::Size pattern(spec.cols, spec.rows);
  std::vector<cv::Point2f> pts;
  bool found = false;
  if (spec.type == TargetType::kChessboard) {
    // The classic detector is fast and, refined with cornerSubPix, the more accurate (~0.04 px
    // RMS on rendered boards, against ~0.1 px for SB's own estimate); the sector-based detector
    // is the fallback for boards the classic one misses (also refined).
    found = cv::findChessboardCorners(gray, pattern, pts,
                                      cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
    if (!found)
      found = cv::findChessboardCornersSB(gray, pattern, pts,
                                          cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY);
    if (found && options.subpixel) {
      // Keep the window inside half the smallest corner spacing.
      double spacing = 1e9;
      for (int r = 0; r < spec.rows; ++r)
        for (int c = 0; c < spec.cols; ++c) {
          const int i = r * spec.cols + c;
          if (c + 1 < spec.cols) spacing = std::min<double>(spacing, cv::norm(pts[i + 1] - pts[i]));
          if (r + 1 < spec.rows)
            spacing = std::min<double>(spacing, cv::norm(pts[i + spec.cols] - pts[i]));
        }
      const int win =
          std::max(2, std::min(options.subpix_window, static_cast<int>(spacing / 2.5)));
      cv::cornerSubPix(gray, pts, cv::Size(win, win), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
    }
  } else {
    cv::SimpleBlobDetector::Params p;
    p.filterByColor = true;
    p.blobColor = 0;  // dark dots on a bright (backlit) background
    p.filterByArea = true;
    p.minArea = static_cast<float>(options.min_blob_area);
    p.maxArea = static_cast<float>(options.max_blob_area);
    p.filterByCircularity = true;
    p.minCircularity = 0.6f;
    p.filterByConvexity = true;
    p.minConvexity = 0.8f;
    p.filterByInertia = true;
    p.minInertiaRatio = 0.1f;
    p.minThreshold = 10;
    p.maxThreshold = 240;
    p.thresholdStep = 10;
    auto detector = cv::SimpleBlobDetector::create(p);
    const int flags = spec.type == TargetType::kCirclesSymmetric ? cv::CALIB_CB_SYMMETRIC_GRID
                                                                 : cv::CALIB_CB_ASYMMETRIC_GRID;
    found = cv::findCirclesGrid(gray, pattern, pts, flags, detector);
  }
  if (!found || static_cast<int>(pts.size()) != spec.NumPoints()) return std::nullopt;
  std::vector<Eigen::Vector2d> out;
  out.reserve(pts.size());
  for (const auto& p : pts) out.emplace_back(p.x, p.y);
  TargetDetection det;
  det.points = NormaliseTargetOrder(out, spec);
  if (LabelsFromColoursPossible(spec))
    if (const auto dark = OriginSquareDark(gray, det.points, spec)) {
      det.points = LabelByBoardColours(det.points, spec, *dark);
      det.labels_from_colours = true;
    }
  return det;
}

}  // namespace wingbeat
