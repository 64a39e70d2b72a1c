// The body pose's one-σ uncertainties: a covariance of the world-frame rotation vector along
// the body's long axis is roll alone, one about its lateral axis is body angle alone, and the
// translation's variances are the position's; they survive fits.json (null where unknown).

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/conventions.h"
#include "core/kinematic_series.h"
#include "fitting/frame_fitter.h"

namespace wingbeat {
namespace {

fitting::FrameFitResult BodyAt(const Eigen::Matrix3d& world_from_body) {
  fitting::FrameFitResult r;
  const Eigen::Quaterniond q(world_from_body);
  r.parameters.body_rotation = {q.x(), q.y(), q.z(), q.w()};
  r.parameters.body_translation = {0.1, -0.2, 0.3};
  return r;
}

// Head up 50°, heading 30° (x_b points backward and down, CONVENTIONS §2).
Eigen::Matrix3d Pose() {
  return (Eigen::AngleAxisd(DegToRad(30), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(DegToRad(-50), Eigen::Vector3d::UnitY()))
      .toRotationMatrix();
}

TEST(BodyUncertainty, RotationAboutTheLongAxisIsRollAlone) {
  const Eigen::Matrix3d pose = Pose();
  fitting::FrameFitResult r = BodyAt(pose);
  const double s_roll = DegToRad(2.0), s_pitch = DegToRad(0.3);
  const Eigen::Vector3d x_b = pose.col(0), y_b = pose.col(1);
  r.body_covariance.setZero();
  r.body_covariance.topLeftCorner<3, 3>() =
      s_roll * s_roll * x_b * x_b.transpose() + s_pitch * s_pitch * y_b * y_b.transpose();
  r.body_covariance.bottomRightCorner<3, 3>() =
      Eigen::Vector3d(1e-6, 4e-6, 9e-6).asDiagonal();  // σ 1, 2, 3 µm
  FrameKinematics f;
  fitting::SetStandardDeviations(r, 0.0, Eigen::Vector3d::UnitZ(), &f);
  EXPECT_NEAR(RadToDeg(f.body_sd.roll), 2.0, 1e-4);
  EXPECT_NEAR(RadToDeg(f.body_sd.body_angle), 0.3, 1e-4);
  // A turn about y_b tilts the long axis in the vertical plane through it: no yaw.
  EXPECT_LT(RadToDeg(f.body_sd.yaw), 1e-4);
  EXPECT_NEAR(f.body_sd.translation_mm.x(), 0.001, 1e-12);
  EXPECT_NEAR(f.body_sd.translation_mm.y(), 0.002, 1e-12);
  EXPECT_NEAR(f.body_sd.translation_mm.z(), 0.003, 1e-12);
}

TEST(BodyUncertainty, UnknownCovarianceLeavesNaN) {
  const fitting::FrameFitResult r = BodyAt(Pose());  // covariance NaN by default
  FrameKinematics f;
  fitting::SetStandardDeviations(r, 0.0, Eigen::Vector3d::UnitZ(), &f);
  EXPECT_TRUE(std::isnan(f.body_sd.roll));
  EXPECT_TRUE(std::isnan(f.body_sd.translation_mm.x()));
}

TEST(BodyUncertainty, SurvivesTheResultsFile) {
  KinematicSeries s;
  s.source = "fit";
  s.frame_rate_hz = 10000;
  s.wing_length_mm = 0.6;
  FrameKinematics known, unknown;
  known.frame = 0;
  known.valid = true;
  known.world_from_body = Rigid3d(Eigen::Quaterniond(Pose()), Eigen::Vector3d(0.1, 0.2, 0.3));
  known.body_sd.translation_mm = {0.001, 0.002, 0.003};
  known.body_sd.yaw = DegToRad(0.6);
  known.body_sd.body_angle = DegToRad(0.3);
  known.body_sd.roll = DegToRad(1.7);
  unknown = known;
  unknown.frame = 1;
  unknown.body_sd = BodyUncertainty();
  s.frames = {known, unknown};
  const nlohmann::json j = s.ToJson();
  EXPECT_TRUE(j["frames"][1]["body"]["sd"]["roll_deg"].is_null());
  const KinematicSeries back = KinematicSeries::FromJson(j, "fits.json");
  ASSERT_EQ(back.frames.size(), 2u);
  const BodyUncertainty& b = back.frames[0].body_sd;
  EXPECT_NEAR(b.translation_mm.z(), 0.003, 1e-12);
  EXPECT_NEAR(RadToDeg(b.yaw), 0.6, 1e-9);
  EXPECT_NEAR(RadToDeg(b.body_angle), 0.3, 1e-9);
  EXPECT_NEAR(RadToDeg(b.roll), 1.7, 1e-9);
  EXPECT_TRUE(std::isnan(back.frames[1].body_sd.roll));
  EXPECT_TRUE(std::isnan(back.frames[1].body_sd.translation_mm.y()));

  // fits.csv: the σ columns after the cost, NaN where unknown.
  const std::filesystem::path csv =
      std::filesystem::temp_directory_path() / ("wingbeat_body_sd_" + std::to_string(::getpid()) + ".csv");
  s.SaveCsv(csv);
  std::ifstream in(csv);
  std::string header, row0, row1;
  std::getline(in, header);
  std::getline(in, row0);
  std::getline(in, row1);
  std::filesystem::remove(csv);
  auto column = [](const std::string& line, int index) {
    std::stringstream ss(line);
    std::string cell;
    for (int k = 0; k <= index && std::getline(ss, cell, ','); ++k) {
    }
    return cell;
  };
  int roll_col = -1, k = 0;
  std::stringstream hs(header);
  for (std::string name; std::getline(hs, name, ','); ++k)
    if (name == "sd_roll_deg") roll_col = k;
  ASSERT_GE(roll_col, 0) << header;
  EXPECT_NEAR(std::stod(column(row0, roll_col)), 1.7, 1e-9);
  EXPECT_EQ(column(row1, roll_col), "NaN");
}

}  // namespace
}  // namespace wingbeat
