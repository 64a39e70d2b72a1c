// AlignRigWorlds: the same cameras calibrated in two worlds related by a known rigid motion
// (a half turn about the vertical and a shift, as a bundle adjustment's board world is from
// the renderer's); the transform comes back from triangulated points.

#include <gtest/gtest.h>

#include "calib/rig_alignment.h"
#include "core/error.h"
#include "tests/calib/synthetic_rig.h"

namespace wingbeat {
namespace {

TEST(RigAlignment, RecoversAKnownWorldChange) {
  const test::SyntheticRig s = test::MakeSyntheticRig(2, 0.0, 3);
  CameraRig from;
  from.cameras = s.cameras;
  const Rigid3d to_from_from(
      Eigen::Quaterniond(Eigen::AngleAxisd(3.0, Eigen::Vector3d(0.05, -0.02, 1).normalized())),
      Eigen::Vector3d(0.8, -1.1, 0.3));
  CameraRig to = from;
  for (Camera& c : to.cameras) c.cam_from_world = c.cam_from_world * to_from_from.Inverse();
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 12; ++i)
    points.emplace_back(0.9 + 0.3 * std::cos(i), 0.6 + 0.25 * std::sin(2 * i), 0.2 * std::cos(3 * i));
  const RigAlignment a = AlignRigWorlds(from, to, points);
  EXPECT_EQ(a.points, 12);
  EXPECT_LT(a.rms_mm, 1e-6);
  EXPECT_LT(a.to_from_from.rotation.angularDistance(to_from_from.rotation), 1e-7);
  EXPECT_LT((a.to_from_from.translation - to_from_from.translation).norm(), 1e-6);
}

TEST(RigAlignment, RefusesTooFewPointsAndMismatchedRigs) {
  const test::SyntheticRig s = test::MakeSyntheticRig(2, 0.0, 3);
  CameraRig rig;
  rig.cameras = s.cameras;
  EXPECT_THROW(AlignRigWorlds(rig, rig, {Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX()}),
               Error);
  CameraRig one = rig;
  one.cameras.resize(1);
  EXPECT_THROW(AlignRigWorlds(rig, one, {Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX(),
                                           Eigen::Vector3d::UnitY()}),
               Error);
}

}  // namespace
}  // namespace wingbeat
