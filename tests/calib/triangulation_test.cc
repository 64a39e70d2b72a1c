// Triangulation from two and three cameras, and the DLTdv points files.

#include "calib/triangulation.h"

#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "calib/point_files.h"
#include "core/error.h"
#include "tests/calib/synthetic_rig.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

TEST(Triangulation, ExactAndNoisy) {
  const auto s = test::MakeSyntheticRig(1, 0, 1);
  const Eigen::Vector3d x(0.4, -0.3, 0.2);
  std::vector<PointObservation> obs;
  for (const auto& c : s.cameras) obs.push_back({&c, c.Project(x)});
  // Two cameras, linear only: exact up to the (non-linear) distortion inversion.
  const std::vector<PointObservation> two(obs.begin(), obs.begin() + 2);
  EXPECT_LT((TriangulateLinear(two) - x).norm(), 1e-7);
  const TriangulatedPoint t3 = TriangulatePoint(obs);
  EXPECT_LT((t3.point_W - x).norm(), 1e-8);
  EXPECT_LT(t3.rms_px, 1e-6);
  EXPECT_EQ(t3.num_views, 3);
  // Noisy: 0.2 px per coordinate at ~125 px/mm gives a few µm; the residual is of that order.
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0, 0.2);
  double ss = 0;
  for (int k = 0; k < 200; ++k) {
    auto noisy = obs;
    for (auto& o : noisy) o.pixel += Eigen::Vector2d(g(rng), g(rng));
    ss += (TriangulatePoint(noisy).point_W - x).squaredNorm();
  }
  EXPECT_LT(1000 * std::sqrt(ss / 200), 3.0);  // µm
  EXPECT_THROW(TriangulateLinear({obs[0]}), Error);
}

TEST(Triangulation, ResidualIsRmsOverCameras) {
  const auto s = test::MakeSyntheticRig(1, 0, 1);
  const Eigen::Vector3d x(0.1, 0.1, 0.1);
  std::vector<PointObservation> obs;
  for (const auto& c : s.cameras) obs.push_back({&c, c.Project(x)});
  obs[0].pixel.x() += 3;
  obs[1].pixel.y() += 4;
  EXPECT_NEAR(ReprojectionRms(obs, x), std::sqrt((9.0 + 16.0) / 3.0), 1e-9);
}

TEST(PointFiles, XyptsToXyzpts) {
  test::ScratchDir dir("xy");
  const auto s = test::MakeSyntheticRig(1, 0, 1);
  CameraRig rig;
  rig.cameras = s.cameras;
  const Eigen::Vector3d p1(0.2, 0.1, 0), p2(-0.3, 0.4, 0.5);
  {
    std::ofstream f(dir / "xypts.csv");
    f << "pt1_cam1_X,pt1_cam1_Y,pt1_cam2_X,pt1_cam2_Y,pt1_cam3_X,pt1_cam3_Y,"
         "pt2_cam1_X,pt2_cam1_Y,pt2_cam2_X,pt2_cam2_Y,pt2_cam3_X,pt2_cam3_Y\n";
    f.precision(12);
    for (int row = 0; row < 2; ++row) {
      for (int p = 0; p < 2; ++p)
        for (int c = 0; c < 3; ++c) {
          const Eigen::Vector2d d =
              OpenCvToDltPixel(s.cameras[c].Project(p ? p2 : p1), s.cameras[c].height, DltImageOrigin::kDltdv);
          if (row == 1 && p == 1 && c > 0) f << ",NaN,NaN";  // pt2 only in cam1 in row 2
          else f << (p || c ? "," : "") << d.x() << "," << d.y();
        }
      f << "\n";
    }
  }
  const XyPoints xy = ReadXyPoints(dir / "xypts.csv");
  EXPECT_EQ(xy.num_points, 2);
  EXPECT_EQ(xy.num_cameras, 3);
  const auto frames = TriangulateXyPoints(xy, rig, DltImageOrigin::kDltdv);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_LT((frames[0].points[0] - p1).norm(), 1e-6);
  EXPECT_LT((frames[0].points[1] - p2).norm(), 1e-6);
  EXPECT_LT(frames[0].residual_px[0], 1e-4);
  EXPECT_TRUE(std::isnan(frames[1].points[1].x()));
  WriteXyzPoints(dir / "xyzpts.csv", frames, 2);
  std::ifstream in(dir / "xyzpts.csv");
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "pt1_X,pt1_Y,pt1_Z,pt1_res,pt2_X,pt2_Y,pt2_Z,pt2_res");

  std::ofstream(dir / "bad.csv") << "pt1_cam1_X,pt1_cam1_Y,pt1_cam2_X,pt1_cam2_Y\n1,2,x,4\n";
  EXPECT_THROW(ReadXyPoints(dir / "bad.csv"), Error);
}

}  // namespace
}  // namespace wingbeat
