#pragma once
// The target frame from the physical board (CONVENTIONS.md §1a): a chessboard's colours fix its
// labels, so the world frame follows the board, not where it sits in an image.
//
// Squares. A chessboard of cols × rows inner corners has (cols + 1) × (rows + 1) squares; square
// (a, b), a = 0..cols along x, b = 0..rows along y, lies between inner-corner columns a − 1 and a
// and rows b − 1 and b (−1 and cols/rows being the board's edges). Square (0, 0) touches inner
// corner 0 diagonally outward; squares alternate, so square (a, b) has the colour of square
// (0, 0) exactly when a + b is even.
//
// The rule (§1a). Where exactly one of cols, rows is even (one square count odd, e.g. 11 × 8
// squares), the two dark corner squares lie at the two ends of one side: the labels put the
// origin at the inner corner touching a dark corner square, x along the cols side, y along the
// rows side, and of the two such labellings (opposite z) the one whose z points toward the camera.
// A chessboard of that kind seen from its back (through the glass) keeps its colours and is
// labelled by the same rule, so each view's labels are the §1a labels of that camera; the
// calibration keeps the anchor camera's and relabels the others by the rig (calib/calibrate.h).
// Boards with both counts odd or both even are symmetric under a half turn: their colours cannot
// fix the labels, and the image rule of calib/target.h applies.

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "calib/target.h"

namespace wingbeat {

// Whether the target's colours fix its labels: a chessboard with exactly one of cols, rows even.
bool LabelsFromColoursPossible(const TargetSpec& spec);

// Whether the target maps onto itself, colours included, under a half turn about its normal.
bool HalfTurnSymmetric(const TargetSpec& spec);

// The colour of square (0, 0) of a chessboard detection (points in the detection's model order)
// in an 8-bit grey image: true = dark, false = light, nullopt = undecided. Every square is
// sampled near its centre (border squares extrapolated half a square outward from the inner
// corners, samples outside the image skipped); neighbouring squares vote by which of the two is
// darker, so shading across the board cancels. Undecided where fewer than 80% of the votes agree
// or the squares differ by less than a few grey levels.
std::optional<bool> OriginSquareDark(const cv::Mat& gray8,
                                     const std::vector<Eigen::Vector2d>& points,
                                     const TargetSpec& spec);

// How a symmetry element (TargetSpec::Symmetries) acts on the labels: whether it reverses their
// handedness (turns z over) and whether the new square (0, 0) has the colour of the old one.
struct LabelSymmetry {
  bool mirror = false;
  bool keeps_origin_colour = true;
};
LabelSymmetry ClassifySymmetry(const TargetSpec& spec, const std::vector<int>& perm);

// The §1a labels of a detection given in the image rule's labels (target +z away from the camera,
// calib/target.h) whose square (0, 0) has the colour `origin_dark`: origin at a dark corner square,
// z toward the camera. Requires LabelsFromColoursPossible(spec).
std::vector<Eigen::Vector2d> LabelByBoardColours(const std::vector<Eigen::Vector2d>& points,
                                                 const TargetSpec& spec, bool origin_dark);

// The report's statement of which rule fixed the world frame, from the target and whether the
// reference pose's anchor view was labelled by its colours; appends the warnings that go with
// the image rule (the recommendation to state gravity in a camera's frame where it is stated in
// the target's).
std::string WorldFrameRule(const TargetSpec& spec, bool reference_labels_from_colours,
                           const std::string& gravity_frame, std::vector<std::string>* warnings);

// The report's names of the two rules: "board colours (§1a)" and "image rule (board symmetric
// under a half turn)".
extern const char* const kFrameRuleBoardColours;
extern const char* const kFrameRuleImageSymmetric;

}  // namespace wingbeat
