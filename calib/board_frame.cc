#include "calib/board_frame.h"

#include <algorithm>
#include <cmath>

namespace wingbeat {

const char* const kFrameRuleBoardColours = "board colours (§1a)";
const char* const kFrameRuleImageSymmetric = "image rule (board symmetric under a half turn)";

bool LabelsFromColoursPossible(const TargetSpec& spec) {
  return spec.type == TargetType::kChessboard && (spec.cols % 2) != (spec.rows % 2);
}

bool HalfTurnSymmetric(const TargetSpec& spec) {
  if (spec.type == TargetType::kChessboard) return (spec.cols % 2) == (spec.rows % 2);
  return spec.Symmetries().size() > 1;
}

namespace {

// A detection's inner-corner grid, interpolated (and extrapolated) bilinearly in corner
// coordinates: (x, y) = (column, row) of the inner corners.
class CornerGrid {
 public:
  CornerGrid(const std::vector<Eigen::Vector2d>& points, const TargetSpec& spec)
      : points_(points), cols_(spec.cols), rows_(spec.rows) {}
  Eigen::Vector2d At(double x, double y) const {
    const int c0 = std::clamp(static_cast<int>(std::floor(x)), 0, cols_ - 2);
    const int r0 = std::clamp(static_cast<int>(std::floor(y)), 0, rows_ - 2);
    const double t = x - c0, s = y - r0;
    return (1 - t) * (1 - s) * P(c0, r0) + t * (1 - s) * P(c0 + 1, r0) +
           (1 - t) * s * P(c0, r0 + 1) + t * s * P(c0 + 1, r0 + 1);
  }

 private:
  const Eigen::Vector2d& P(int c, int r) const { return points_[r * cols_ + c]; }
  const std::vector<Eigen::Vector2d>& points_;
  int cols_, rows_;
};

// Bilinear grey level at (u, v); nullopt outside the image.
std::optional<double> Sample(const cv::Mat& gray8, const Eigen::Vector2d& p) {
  if (!(p.x() >= 0 && p.y() >= 0 && p.x() <= gray8.cols - 1 && p.y() <= gray8.rows - 1))
    return std::nullopt;
  const int u0 = std::min(static_cast<int>(p.x()), gray8.cols - 2);
  const int v0 = std::min(static_cast<int>(p.y()), gray8.rows - 2);
  const double t = p.x() - u0, s = p.y() - v0;
  auto g = [&](int u, int v) { return static_cast<double>(gray8.at<unsigned char>(v, u)); };
  return (1 - t) * (1 - s) * g(u0, v0) + t * (1 - s) * g(u0 + 1, v0) + (1 - t) * s * g(u0, v0 + 1) +
         t * s * g(u0 + 1, v0 + 1);
}

// Mean grey level of square (a, b) over a 3 × 3 pattern around its centre (±0.2 square), or
// NaN where most of it falls outside the image.
double SquareBrightness(const cv::Mat& gray8, const CornerGrid& grid, int a, int b) {
  double sum = 0;
  int n = 0;
  for (double du : {-0.2, 0.0, 0.2})
    for (double dv : {-0.2, 0.0, 0.2})
      if (const auto g = Sample(gray8, grid.At(a - 0.5 + du, b - 0.5 + dv))) sum += *g, ++n;
  return n >= 5 ? sum / n : NAN;
}

}  // namespace

std::optional<bool> OriginSquareDark(const cv::Mat& gray8,
                                     const std::vector<Eigen::Vector2d>& points,
                                     const TargetSpec& spec) {
  if (spec.type != TargetType::kChessboard || gray8.type() != CV_8UC1 ||
      static_cast<int>(points.size()) != spec.NumPoints() || spec.cols < 2 || spec.rows < 2)
    return std::nullopt;
  const CornerGrid grid(points, spec);
  const int na = spec.cols + 1, nb = spec.rows + 1;
  std::vector<double> level(na * nb);
  for (int b = 0; b < nb; ++b)
    for (int a = 0; a < na; ++a) level[b * na + a] = SquareBrightness(gray8, grid, a, b);
  // Each pair of neighbouring squares: one has the colour of square (0, 0) (a + b even).
  int votes = 0, dark_votes = 0;
  double contrast = 0;
  for (int b = 0; b < nb; ++b)
    for (int a = 0; a < na; ++a)
      for (const auto& [a2, b2] : {std::pair{a + 1, b}, std::pair{a, b + 1}}) {
        if (a2 >= na || b2 >= nb) continue;
        const double l1 = level[b * na + a], l2 = level[b2 * na + a2];
        if (std::isnan(l1) || std::isnan(l2)) continue;
        const double other_minus_origin_colour = (a + b) % 2 == 0 ? l2 - l1 : l1 - l2;
        ++votes;
        dark_votes += other_minus_origin_colour > 0;
        contrast += std::abs(other_minus_origin_colour);
      }
  constexpr double kMinContrast = 8;  // grey levels, mean over the pairs
  if (votes == 0 || contrast / votes < kMinContrast) return std::nullopt;
  const double frac = static_cast<double>(dark_votes) / votes;
  if (frac >= 0.8) return true;
  if (frac <= 0.2) return false;
  return std::nullopt;
}

LabelSymmetry ClassifySymmetry(const TargetSpec& spec, const std::vector<int>& perm) {
  auto pos = [&](int i) { return Eigen::Vector2d(i % spec.cols, i / spec.cols); };
  const Eigen::Vector2d o = pos(perm[0]);
  const Eigen::Vector2d ex = pos(perm[1]) - o, ey = pos(perm[spec.cols]) - o;
  LabelSymmetry out;
  out.mirror = ex.x() * ey.y() - ex.y() * ey.x() < 0;
  // The old square touching the new origin diagonally outward: its centre in corner coordinates
  // is o − (ex + ey) / 2, its index that + (½, ½).
  const Eigen::Vector2d square = o - 0.5 * (ex + ey) + Eigen::Vector2d(0.5, 0.5);
  const long parity = std::lround(square.x() + square.y());
  out.keeps_origin_colour = parity % 2 == 0;
  return out;
}

std::vector<Eigen::Vector2d> LabelByBoardColours(const std::vector<Eigen::Vector2d>& points,
                                                 const TargetSpec& spec, bool origin_dark) {
  // z toward the camera: a mirror of the image rule's labels; the origin square dark: the mirror
  // keeps the origin's colour where it is dark and changes it where it is light.
  for (const auto& perm : spec.Symmetries()) {
    const LabelSymmetry s = ClassifySymmetry(spec, perm);
    if (!s.mirror || s.keeps_origin_colour != origin_dark) continue;
    std::vector<Eigen::Vector2d> out(points.size());
    for (size_t i = 0; i < points.size(); ++i) out[i] = points[perm[i]];
    return out;
  }
  return points;  // not a board whose colours fix its labels
}

std::string WorldFrameRule(const TargetSpec& spec, bool reference_labels_from_colours,
                           const std::string& gravity_frame, std::vector<std::string>* warnings) {
  if (LabelsFromColoursPossible(spec) && reference_labels_from_colours)
    return kFrameRuleBoardColours;
  const std::string gravity_note =
      gravity_frame == "target"
          ? "; gravity is stated in the target's frame, so 'down' may come out wrong: state it in "
            "a camera's frame instead"
          : "; gravity is stated in the frame of camera '" + gravity_frame +
                "', so 'down' is right, and only the world's horizontal axes and origin follow "
                "the image rule";
  const std::string image_rule =
      "the world frame follows the image rule (origin at the corner highest in the anchor "
      "camera's image of the reference pose, +z away from that camera), not the board";
  if (LabelsFromColoursPossible(spec)) {
    const std::string lead =
        "the board's colours could not be read in the reference pose's "
        "anchor view: ";
    if (warnings) warnings->push_back(lead + image_rule + gravity_note);
    return "image rule (board colours not read in the reference view)";
  }
  if (!HalfTurnSymmetric(spec)) return "target pattern (no symmetry)";
  const bool chessboard = spec.type == TargetType::kChessboard;
  if (warnings)
    warnings->push_back(
        "the target (" + spec.TypeName() + ", " + std::to_string(spec.cols) + " x " +
        std::to_string(spec.rows) + (chessboard ? " inner corners" : " circles") +
        ") is symmetric under a half turn, so its pattern cannot fix its frame: " + image_rule +
        gravity_note);
  return kFrameRuleImageSymmetric;
}

}  // namespace wingbeat
