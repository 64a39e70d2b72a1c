#pragma once
// Planar calibration targets (chessboards, circle grids on glass) and their detection.
//
// Target frame (docs/formats.md): origin at the first corner/circle, x along cols, y along rows,
// z = x × y, in mm. Point i of a detection is model point i: row = i / cols, col = i % cols.
//
// Ordering rule (the 180° ambiguity). A non-square board looks the same after a 180° rotation
// about its normal, and the glass can be seen from either side, so OpenCV's ordering is only
// defined up to the board's symmetry group (identity, reversal = 180° about z, and for a board
// seen from the other side the two mirrors; plus the 90° turns when rows == cols). Detect()
// normalises OpenCV's order in two steps:
// - the image rule: of the orderings that keep the target's +z pointing away from the camera,
//   take the one whose origin is highest in the image (smallest v, ties: smallest u);
// - the board's colours (calib/board_frame.h, CONVENTIONS.md §1a), for a chessboard with
//   exactly one of cols, rows even: origin at the inner corner touching a dark corner square,
//   +z toward the camera. They replace the image rule's labels where they can be read.
// That makes one camera's labels well defined; the calibration then re-labels the other
// cameras' views of the same pose by rig consistency (calib/calibrate.h: the anchor camera of a
// pose, the first camera in manifest order seeing it, keeps its labels; others take the
// symmetry element that agrees with the rig).

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <opencv2/core.hpp>

namespace wingbeat {

enum class TargetType { kChessboard, kCirclesSymmetric, kCirclesAsymmetric };

struct TargetSpec {
  TargetType type = TargetType::kChessboard;
  int rows = 0;        // inner corners (chessboard) or circles along y
  int cols = 0;        // inner corners (chessboard) or circles along x
  double pitch_mm = 0; // corner / circle spacing (asymmetric grid: see ModelPoints)

  int NumPoints() const { return rows * cols; }
  // Model points in the target frame (z = 0), in detection order. For the asymmetric grid,
  // row r is offset by pitch/2 when r is odd and rows are pitch/2 apart (OpenCV's layout with
  // `pitch_mm` the distance between neighbouring circles in one row).
  std::vector<Eigen::Vector3d> ModelPoints() const;
  // Index permutations mapping the grid onto itself (the symmetry group); [0] is the identity.
  // perm[k][i] = the model index that detection index i gets under element k.
  std::vector<std::vector<int>> Symmetries() const;
  // Pairs of neighbouring model points and their true distance (mm): horizontal and vertical
  // neighbours for grids/chessboards, neighbours within a row for the asymmetric grid.
  struct Neighbour {
    int a, b;
    double distance_mm;
  };
  std::vector<Neighbour> NeighbourPairs() const;

  std::string TypeName() const;
  static TargetSpec FromJson(const nlohmann::json& j, const std::string& origin);
  nlohmann::json ToJson() const;
};

struct DetectionOptions {
  bool subpixel = true;        // cornerSubPix for chessboards
  int subpix_window = 5;       // half window (px)
  double min_blob_area = 10;   // circle grid blob detector (px²)
  double max_blob_area = 1e6;
};

struct TargetDetection {
  std::vector<Eigen::Vector2d> points;  // image points in model order
  bool labels_from_colours = false;     // labelled by the board's colours, else by the image rule
};

// Detects the target in a single-channel 8/16-bit or colour image. Returns the image points in
// model order (see the ordering rule above), or nullopt if the full pattern was not found.
std::optional<TargetDetection> DetectTargetLabelled(const cv::Mat& image, const TargetSpec& spec,
                                                    const DetectionOptions& options = {});
// The same, points only.
std::optional<std::vector<Eigen::Vector2d>> DetectTarget(const cv::Mat& image,
                                                         const TargetSpec& spec,
                                                         const DetectionOptions& options = {});

// Applies the image rule above to an ordered detection (used by DetectTarget; exposed for tests).
std::vector<Eigen::Vector2d> NormaliseTargetOrder(const std::vector<Eigen::Vector2d>& points,
                                                  const TargetSpec& spec);

}  // namespace wingbeat
