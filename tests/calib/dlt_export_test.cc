// DLT coefficients out: fitted to the full camera model over the common volume, residuals
// reported, and a round trip through `wingbeat triangulate --dlt`.

#include "calib/dlt_export.h"

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/calib/synthetic_rig.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

CameraRig RigOf(const std::vector<Camera>& cameras, bool distortion) {
  CameraRig rig;
  rig.cameras = cameras;
  if (!distortion)
    for (Camera& c : rig.cameras) c.intrinsics[kK1] = 0;
  return rig;
}

TEST(DltExport, ExactWithoutDistortionAndResidualsStatedWithIt) {
  const test::SyntheticRig s = test::MakeSyntheticRig(4, 0.0);
  const DltExport pinhole = ExportDlt(RigOf(s.cameras, false), DltImageOrigin::kDltdv);
  ASSERT_EQ(pinhole.cameras.size(), 3u);
  EXPECT_GT(pinhole.half_extent_mm, 0.5);  // the macro rig sees a few mm
  for (const auto& c : pinhole.cameras) {
    EXPECT_LT(c.max_px, 1e-4) << c.name;
    EXPECT_LE(c.rms_px, c.max_px + 1e-12);
  }
  const DltExport distorted = ExportDlt(RigOf(s.cameras, true), DltImageOrigin::kDltdv);
  for (const auto& c : distorted.cameras) {
    EXPECT_GT(c.max_px, 1e-4) << c.name << ": k1 must show in the residual";
    EXPECT_GT(c.max_px, c.rms_px);
  }
  // The volume's centre is where the axes meet: near the board the cameras look at.
  EXPECT_LT((pinhole.center_W - Eigen::Vector3d(0.875, 0.625, 0)).norm(), 0.5);
}

TEST(DltExport, RefusesCamerasThatShareOneAxis) {
  test::SyntheticRig s = test::MakeSyntheticRig(4, 0.0);
  CameraRig rig = RigOf({s.cameras[0], s.cameras[0]}, false);
  EXPECT_THROW(ExportDlt(rig, DltImageOrigin::kDltdv), Error);
}

std::vector<double> LastRowNumbers(const std::filesystem::path& csv) {
  std::ifstream in(csv);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  std::vector<double> v;
  std::stringstream ss(last);
  std::string cell;
  while (std::getline(ss, cell, ',')) v.push_back(std::stod(cell));
  return v;
}

// calibration.json → export --format dlt → triangulate --dlt gives back the 3-D points that
// the true cameras imaged, within the DLT's own approximation error.
TEST(DltExport, RoundTripThroughTriangulateDlt) {
  const test::SyntheticRig s = test::MakeSyntheticRig(4, 0.0);
  const CameraRig rig = RigOf(s.cameras, true);
  test::ScratchDir dir("dlt_export");
  rig.Save(dir / "calibration.json");
  const auto exported = test::RunCli("export --format dlt --calibration '" +
                                     (dir / "calibration.json").string() + "' -o '" +
                                     (dir / "out").string() + "'");
  ASSERT_EQ(exported.exit_code, 0) << exported.output;
  EXPECT_NE(exported.output.find("rms"), std::string::npos) << exported.output;
  EXPECT_NE(exported.output.find("max"), std::string::npos) << exported.output;

  const std::vector<Eigen::Vector3d> points = {{0.875, 0.625, 0.0}, {1.2, 0.3, 0.4},
                                               {0.5, 0.9, -0.3}};
  std::ofstream xy(dir / "xypts.csv");
  for (size_t p = 0; p < points.size(); ++p)
    for (int c = 0; c < 3; ++c)
      xy << (p + c ? "," : "") << "pt" << p + 1 << "_cam" << c + 1 << "_X,pt" << p + 1 << "_cam"
         << c + 1 << "_Y";
  xy << "\n";
  xy.precision(12);
  for (size_t p = 0; p < points.size(); ++p)
    for (int c = 0; c < 3; ++c) {
      const Camera& cam = rig.cameras[c];
      const Eigen::Vector2d d =
          OpenCvToDltPixel(cam.Project(points[p]), cam.height, DltImageOrigin::kDltdv);
      xy << (p + c ? "," : "") << d.x() << "," << d.y();
    }
  xy << "\n";
  xy.close();
  const auto tri = test::RunCli(
      "triangulate --dlt '" + (dir / "out" / "dltCoefs.csv").string() + "' --image-size " +
      std::to_string(rig.cameras[0].width) + " " + std::to_string(rig.cameras[0].height) +
      " --points '" + (dir / "xypts.csv").string() + "' -o '" + (dir / "xyz.csv").string() + "'");
  ASSERT_EQ(tri.exit_code, 0) << tri.output;
  const std::vector<double> xyz = LastRowNumbers(dir / "xyz.csv");
  ASSERT_EQ(xyz.size(), 4 * points.size());
  for (size_t p = 0; p < points.size(); ++p)
    EXPECT_LT((Eigen::Vector3d(xyz[4 * p], xyz[4 * p + 1], xyz[4 * p + 2]) - points[p]).norm(),
              2e-3)
        << "point " << p + 1;  // mm: the DLT's distortion residual at f ≈ 24 000 px
  // Nothing is overwritten without --force.
  const auto again = test::RunCli("export --format dlt --calibration '" +
                                  (dir / "calibration.json").string() + "' -o '" +
                                  (dir / "out").string() + "'");
  EXPECT_NE(again.exit_code, 0);
  EXPECT_NE(again.output.find("dltCoefs.csv"), std::string::npos) << again.output;
}

}  // namespace
}  // namespace wingbeat
