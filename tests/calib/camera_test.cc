// Camera model: projection, inverse (pixel -> ray), JSON round trip.

#include "calib/camera.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace wingbeat {
namespace {

Camera TestCamera() {
  Camera c = Camera::Pinhole("cam1", 1024, 640, 25000, 530, 300,
                             LookAt({0, -200, 20}, {0, 0, 0}, {0, 0, 1}));
  c.intrinsics[kFy] = 25010;
  c.intrinsics[kK1] = 2.0;
  c.intrinsics[kK2] = -30;
  c.intrinsics[kP1] = 1e-3;
  c.intrinsics[kP2] = -2e-3;
  c.intrinsics[kK3] = 100;
  return c;
}

TEST(Camera, ProjectMatchesFormula) {
  const Camera c = Camera::Pinhole("c", 100, 100, 1000, 50, 40, Rigid3d());
  const Eigen::Vector2d p = c.Project({1, 2, 10});
  EXPECT_NEAR(p.x(), 1000 * 0.1 + 50, 1e-12);
  EXPECT_NEAR(p.y(), 1000 * 0.2 + 40, 1e-12);
}

TEST(Camera, PixelRayInvertsProjection) {
  const Camera c = TestCamera();
  for (double u : {5.0, 300.0, 512.0, 1000.0})
    for (double v : {3.0, 320.0, 630.0}) {
      Eigen::Vector3d o, d;
      c.PixelRay({u, v}, &o, &d);
      EXPECT_NEAR(d.norm(), 1.0, 1e-12);
      const Eigen::Vector2d back = c.Project(o + 200 * d);
      EXPECT_NEAR(back.x(), u, 1e-6);
      EXPECT_NEAR(back.y(), v, 1e-6);
    }
  // The ray through the projection of a point passes through that point.
  const Eigen::Vector3d x(0.3, -0.5, 0.7);
  Eigen::Vector3d o, d;
  c.PixelRay(c.Project(x), &o, &d);
  EXPECT_LT((x - o).cross(d).norm(), 1e-9);
}

TEST(Camera, JsonRoundTrip) {
  CameraRig rig;
  rig.cameras.push_back(TestCamera());
  const CameraRig back = CameraRig::FromJson(rig.ToJson(), "test");
  EXPECT_EQ(back.cameras[0].intrinsics, rig.cameras[0].intrinsics);
  EXPECT_LT((back.cameras[0].Project({0.1, 0.2, 0.3}) - rig.cameras[0].Project({0.1, 0.2, 0.3})).norm(),
            1e-9);
}

}  // namespace
}  // namespace wingbeat
