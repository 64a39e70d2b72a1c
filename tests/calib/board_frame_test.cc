// The target frame from the board's colours (calib/board_frame.h, CONVENTIONS.md §1a), on
// rendered chessboards: detection labels, and the calibrated world against the truth.

#include "calib/board_frame.h"

#include <algorithm>
#include <map>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "calib/calibrate.h"
#include "tests/calib/render_chessboard.h"
#include "tests/calib/synthetic_rig.h"

namespace wingbeat {
namespace {

using test::SyntheticRig;
using test::SyntheticRigOptions;

// 11 × 8 squares: 10 × 7 inner corners of 0.30 mm, square (0, 0) dark.
SyntheticRigOptions ElevenByEight() {
  SyntheticRigOptions o;
  o.num_poses = 10;
  o.noise_px = 0;
  o.seed = 4;
  o.cols = 10;
  o.rows = 7;
  o.pitch_mm = 0.30;
  return o;
}

// Renders every view of the rig and detects the board in it, as DetectCalibrationImages does.
CalibrationInput RenderAndDetect(const SyntheticRig& s) {
  CalibrationInput in = s.input;
  in.observations.clear();
  in.status.assign(in.cameras.size(),
                   std::vector<ViewStatus>(in.poses.size(), ViewStatus::kMissing));
  for (const auto& o : s.clean) {
    const cv::Mat img =
        test::RenderChessboard(s.cameras[o.camera], s.target, s.world_from_target[o.pose], 2);
    const auto d = DetectTargetLabelled(img, s.target);
    in.status[o.camera][o.pose] = d ? ViewStatus::kDetected : ViewStatus::kNotFound;
    if (!d) continue;
    TargetObservation ob{o.camera, o.pose, d->points, {}};
    ob.labels_from_colours = d->labels_from_colours;
    in.observations.push_back(ob);
  }
  return in;
}

// The same, kept per rig (a rig is a function of its options) for the tests that share one.
CalibrationInput DetectRendered(const SyntheticRig& s, const SyntheticRigOptions& o) {
  static std::map<std::string, CalibrationInput> cache;
  const std::string key = std::to_string(o.back_camera) + "/" +
                          std::to_string(o.cameras_upside_down) + "/" + std::to_string(o.cols) +
                          "x" + std::to_string(o.rows) + "/" + std::to_string(o.pitch_mm) + "/" +
                          std::to_string(o.num_poses) + "/" + std::to_string(o.seed);
  auto it = cache.find(key);
  if (it == cache.end()) it = cache.emplace(key, RenderAndDetect(s)).first;
  return it->second;
}

// Largest distance (px) between the calibrated and the true cameras' images of points given in
// the expected world: the reference board's corners and points 1 mm off it. `truth_from_expected`
// maps the expected world into the truth's. A wrong frame (another corner, turned over) moves
// them by hundreds of pixels; a right one leaves the calibration error, well under a pixel.
double WorldErrorPx(const CameraRig& rig, const SyntheticRig& s,
                    const Rigid3d& truth_from_expected = Rigid3d()) {
  std::vector<Eigen::Vector3d> pts = s.target.ModelPoints();
  for (const Eigen::Vector3d& d : {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 1, 0),
                                   Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 0, -1)})
    pts.push_back(pts[0] + d);
  double worst = 0;
  for (size_t c = 0; c < s.cameras.size(); ++c)
    for (const auto& x : pts)
      worst = std::max(
          worst,
          (rig.cameras[c].Project(x) - s.cameras[c].Project(truth_from_expected * x)).norm());
  return worst;
}

bool HasWarning(const CalibrationResult& r, const std::string& part) {
  for (const auto& w : r.warnings)
    if (w.find(part) != std::string::npos) return true;
  return false;
}

// The image of the centre of square (a, b) (CONVENTIONS.md §1a numbering) of the board in pose 0.
double SquareGrey(const cv::Mat& img, const Camera& cam, const TargetSpec& t, int a, int b) {
  const Eigen::Vector2d px =
      cam.Project(Eigen::Vector3d((a - 0.5) * t.pitch_mm, (b - 0.5) * t.pitch_mm, 0));
  return img.at<unsigned char>(static_cast<int>(std::lround(px.y())),
                               static_cast<int>(std::lround(px.x())));
}

TEST(BoardFrame, RendererDrawsTheElevenByEightPattern) {
  const SyntheticRig s = test::MakeSyntheticRig(ElevenByEight());
  const cv::Mat img = test::RenderChessboard(s.cameras[0], s.target, s.world_from_target[0], 2);
  const int c = s.target.cols, r = s.target.rows;
  // Square (0, 0) and the other end of the j = 0 edge dark; both ends of the j = max edge light.
  EXPECT_LT(SquareGrey(img, s.cameras[0], s.target, 0, 0), 60);
  EXPECT_LT(SquareGrey(img, s.cameras[0], s.target, c, 0), 60);
  EXPECT_GT(SquareGrey(img, s.cameras[0], s.target, 0, r), 200);
  EXPECT_GT(SquareGrey(img, s.cameras[0], s.target, c, r), 200);
  EXPECT_TRUE(LabelsFromColoursPossible(s.target));
  EXPECT_FALSE(HalfTurnSymmetric(s.target));
}

// Detects pose 0 in camera `cam` and checks the §1a labels: the detected origin, x end and y end
// are the images of the model corners `origin`, `x_end`, `y_end` (column, row).
void ExpectLabels(const SyntheticRig& s, int cam, std::pair<int, int> origin,
                  std::pair<int, int> x_end, std::pair<int, int> y_end) {
  const TargetSpec& t = s.target;
  const cv::Mat img = test::RenderChessboard(s.cameras[cam], t, s.world_from_target[0], 2);
  const auto d = DetectTargetLabelled(img, t);
  ASSERT_TRUE(d);
  EXPECT_TRUE(d->labels_from_colours);
  auto image_of = [&](std::pair<int, int> cr) {
    return s.cameras[cam].Project(
        Eigen::Vector3d(cr.first * t.pitch_mm, cr.second * t.pitch_mm, 0));
  };
  EXPECT_LT((d->points[0] - image_of(origin)).norm(), 0.3);
  EXPECT_LT((d->points[t.cols - 1] - image_of(x_end)).norm(), 0.3);
  EXPECT_LT((d->points[(t.rows - 1) * t.cols] - image_of(y_end)).norm(), 0.3);
}

TEST(BoardFrame, TestVectorElevenByEightSquares) {
  // CONVENTIONS.md §1a: cameras on the +z side of a board of 11 × 8 squares with square (0, 0)
  // dark: origin at that square's inner corner, x toward the other dark corner, y toward the
  // light edge. Upright and turned by 180° in the images alike.
  const int c = 9, r = 6;  // the last inner corner's column and row
  SyntheticRigOptions o = ElevenByEight();
  for (bool upside_down : {false, true}) {
    o.cameras_upside_down = upside_down;
    const SyntheticRig s = test::MakeSyntheticRig(o);
    SCOPED_TRACE(upside_down ? "cameras upside down" : "cameras upright");
    ExpectLabels(s, 0, {0, 0}, {c, 0}, {0, r});
    ExpectLabels(s, 1, {0, 0}, {c, 0}, {0, r});
  }
  // Seen from the back (through the glass): the other dark corner, z toward that camera.
  o = ElevenByEight();
  o.back_camera = 0;
  const SyntheticRig back = test::MakeSyntheticRig(o);
  ExpectLabels(back, 0, {c, 0}, {0, 0}, {c, r});
  ExpectLabels(back, 1, {0, 0}, {c, 0}, {0, r});
  // A board with the odd count the other way (10 × 9 squares): the dark corners on the i = 0 side.
  o = ElevenByEight();
  o.cols = 9;
  o.rows = 8;
  const SyntheticRig tall = test::MakeSyntheticRig(o);
  ExpectLabels(tall, 0, {0, 0}, {8, 0}, {0, 7});
}

TEST(BoardFrame, ColourUndecidedOnAFlatImage) {
  const SyntheticRig s = test::MakeSyntheticRig(ElevenByEight());
  ASSERT_EQ(s.clean[0].pose, 0);
  ASSERT_EQ(s.clean[0].camera, 0);
  const cv::Mat flat(640, 1024, CV_8U, cv::Scalar(128));
  EXPECT_FALSE(OriginSquareDark(flat, s.clean[0].points, s.target));
  const cv::Mat img = test::RenderChessboard(s.cameras[0], s.target, s.world_from_target[0], 2);
  EXPECT_EQ(OriginSquareDark(img, s.clean[0].points, s.target), std::optional<bool>(true));
  std::vector<Eigen::Vector2d> reversed(s.clean[0].points.rbegin(), s.clean[0].points.rend());
  EXPECT_EQ(OriginSquareDark(img, reversed, s.target), std::optional<bool>(false));
}

TEST(BoardFrame, SameWorldWithTheBoardTurnedInTheImages) {
  // The same board and rig, the cameras once upright and once rolled by 180°: the board turned
  // in every image. The world is the board's frame both times (the truth's pose 0).
  SyntheticRigOptions o = ElevenByEight();
  for (bool upside_down : {false, true}) {
    o.cameras_upside_down = upside_down;
    const SyntheticRig s = test::MakeSyntheticRig(o);
    const CalibrationResult r = Calibrate(DetectRendered(s, o), CalibrationOptions{});
    SCOPED_TRACE(r.ReportTable());
    EXPECT_EQ(r.world_frame_rule, kFrameRuleBoardColours);
    EXPECT_EQ(r.colour_views, r.detected_views);
    EXPECT_GE(r.detected_views, 20);
    EXPECT_LT(r.adjustment.final_rms_px, 0.1);
    EXPECT_LT(WorldErrorPx(r.rig, s), 1.0);
    EXPECT_FALSE(HasWarning(r, "colours"));
  }
}

TEST(BoardFrame, GravityInTheTargetFrameGivesTheTrueUp) {
  // Gravity stated in the board's frame: the calibrated world's +Z must be the true up.
  SyntheticRigOptions o = ElevenByEight();
  o.cameras_upside_down = true;
  const SyntheticRig s = test::MakeSyntheticRig(o);
  CalibrationInput in = DetectRendered(s, o);
  const Eigen::Vector3d g_target(0.041309, -0.881609, -0.470170);
  in.gravity_frame = "target";
  in.gravity = g_target;
  const CalibrationResult r = Calibrate(in, CalibrationOptions{});
  EXPECT_EQ(r.world_frame_rule, kFrameRuleBoardColours);
  // Up in each camera's image frame (test::ImageFrameRotation: what the images determine).
  for (int c = 0; c < 3; ++c) {
    const Eigen::Vector3d up_cal =
        test::ImageFrameRotation(r.rig.cameras[c]) * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d up_true =
        test::ImageFrameRotation(s.cameras[c]) * (-g_target.normalized());
    EXPECT_LT(RadToDeg(std::acos(std::min(1.0, up_cal.dot(up_true)))), 0.05) << "camera " << c;
  }
}

TEST(BoardFrame, BoardSeenThroughTheGlassByOneCamera) {
  // cam3 sees every pose from the board's back (mirrored): the anchor cam1 decides z, cam3's
  // labels follow the rig and agree with its colours. World = the truth's pose 0.
  SyntheticRigOptions o = ElevenByEight();
  o.back_camera = 2;
  const SyntheticRig s = test::MakeSyntheticRig(o);
  const CalibrationResult r = Calibrate(DetectRendered(s, o), CalibrationOptions{});
  SCOPED_TRACE(r.ReportTable());
  EXPECT_EQ(r.world_frame_rule, kFrameRuleBoardColours);
  EXPECT_EQ(r.colour_views, r.detected_views);
  EXPECT_GE(r.cameras[2].views, 5);
  EXPECT_LT(r.adjustment.final_rms_px, 0.1);
  EXPECT_LT(WorldErrorPx(r.rig, s), 1.0);
  EXPECT_FALSE(HasWarning(r, "colours"));
}

TEST(BoardFrame, AnchorCameraSeeingTheBackDecidesZ) {
  // The anchor cam1 sees the back: z points toward cam1, so the world is the truth's pose 0
  // with its origin at the other dark corner (column 9, row 0), x and z reversed.
  SyntheticRigOptions o = ElevenByEight();
  o.back_camera = 0;
  const SyntheticRig s = test::MakeSyntheticRig(o);
  const CalibrationResult r = Calibrate(DetectRendered(s, o), CalibrationOptions{});
  SCOPED_TRACE(r.ReportTable());
  EXPECT_EQ(r.world_frame_rule, kFrameRuleBoardColours);
  const Rigid3d truth_from_expected(
      Eigen::Quaterniond(Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitY())),
      Eigen::Vector3d(9 * 0.30, 0, 0));
  EXPECT_LT(WorldErrorPx(r.rig, s, truth_from_expected), 1.0);
}

TEST(BoardFrame, UnreadOrContradictoryColoursWarn) {
  // Corners given without images: no colours read, so the image rule labels the world, and says so.
  SyntheticRigOptions o = ElevenByEight();
  o.noise_px = 0.05;
  test::SyntheticRig s = test::MakeSyntheticRig(o);
  test::UsePosesForCalibration(s, o.num_poses);
  const CalibrationResult r = Calibrate(s.input, CalibrationOptions{});
  EXPECT_EQ(r.world_frame_rule, "image rule (board colours not read in the reference view)");
  EXPECT_TRUE(HasWarning(r, "could not be read")) << r.ReportTable();
  // All views labelled by colours (the truth's labels are the §1a ones here), but cam2 reports
  // its views turned by 180°, a labelling with the origin on a light square: the rig undoes it,
  // and a warning names the contradiction.
  for (auto& ob : s.input.observations) {
    ob.labels_from_colours = true;
    if (ob.camera == 1) std::reverse(ob.points.begin(), ob.points.end());
  }
  const CalibrationResult r2 = Calibrate(s.input, CalibrationOptions{});
  EXPECT_EQ(r2.world_frame_rule, kFrameRuleBoardColours);
  EXPECT_TRUE(HasWarning(r2, "camera 'cam2' reads the board's colours differently"))
      << r2.ReportTable();
  // (cam3 against cam2 where cam2 anchors a pose, but never against cam1.)
  EXPECT_FALSE(
      HasWarning(r2, "camera 'cam3' reads the board's colours differently from camera 'cam1'"));
  EXPECT_LT(WorldErrorPx(r2.rig, s), 1.0);
}

TEST(BoardFrame, SymmetricBoardWarns) {
  // 9 × 7 squares (8 × 6 inner corners): symmetric under a half turn; the image rule labels it.
  test::SyntheticRig s = test::MakeSyntheticRig(10, 0.1, 2);
  test::UsePosesForCalibration(s, 10);
  const CalibrationResult r = Calibrate(s.input, CalibrationOptions{});
  EXPECT_EQ(r.world_frame_rule, kFrameRuleImageSymmetric);
  EXPECT_EQ(r.colour_views, 0);
  EXPECT_TRUE(HasWarning(r, "symmetric under a half turn")) << r.ReportTable();
  EXPECT_TRUE(HasWarning(r, "state it in a camera's frame"));
  EXPECT_EQ(r.ReportJson()["world_frame_rule"], kFrameRuleImageSymmetric);
  EXPECT_NE(r.ReportTable().find(kFrameRuleImageSymmetric), std::string::npos);
  // Gravity stated in a camera's frame: still the warning, without the recommendation.
  s.input.gravity_frame = "cam2";
  const CalibrationResult r2 = Calibrate(s.input, CalibrationOptions{});
  EXPECT_TRUE(HasWarning(r2, "symmetric under a half turn"));
  EXPECT_FALSE(HasWarning(r2, "state it in a camera's frame"));
}

}  // namespace
}  // namespace wingbeat
