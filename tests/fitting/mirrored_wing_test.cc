// The merge's mirrored starts (pass_merge.h, MirroredWing): one wing replaced by the mirror
// image of the other. With the body level (no roll) the insect frame's X–Z plane is the body's
// plane of symmetry, so the mirrored wing's span, chord and normal must be the reflections of
// the other wing's across the plane spanned by the body axis and the vertical, and its base the
// other hinge; the body and the source wing must not move.

#include <cmath>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "core/conventions.h"
#include "fitting/pass_merge.h"

namespace wingbeat {
namespace {

using fitting::ModelParameters;

TEST(MirroredWing, IsTheOtherWingReflectedAcrossTheBodysPlaneOfSymmetry) {
  const Eigen::Vector3d up(0, 0, 1);
  BodyAngles<double> body{DegToRad(30), DegToRad(50), 0};  // yaw, body angle, no roll
  const Eigen::Quaterniond qb(WorldFromBodyRotation<double>(body, up));
  FrameKinematics f;
  f.world_from_body = Rigid3d(qb, Eigen::Vector3d(0.1, -0.2, 0.3));
  f.wings[0].phi = DegToRad(40);
  f.wings[0].theta = DegToRad(12);
  f.wings[0].psi = DegToRad(125);
  f.wings[0].d_max_mm = 0.04;
  f.wings[1].phi = DegToRad(-70);
  f.wings[1].theta = DegToRad(-20);
  f.wings[1].psi = DegToRad(60);
  f.wings[1].d_max_mm = -0.01;
  const double beta = DegToRad(25);
  const ModelParameters p = ModelParameters::FromFrame(f, beta, up);

  for (int to : {0, 1}) {
    const ModelParameters m = fitting::MirroredWing(p, to, beta, up);
    const int from = 1 - to;
    EXPECT_EQ(m.body_rotation, p.body_rotation);
    EXPECT_EQ(m.body_translation, p.body_translation);
    EXPECT_EQ(m.wing_rotation[from], p.wing_rotation[from]);
    EXPECT_EQ(m.wing_bend[to], p.wing_bend[from]);
    // Reflection across the plane through the body axis x_b and the vertical: its normal is
    // the body's lateral axis y_b (level body).
    const Eigen::Vector3d y_b = qb * Eigen::Vector3d::UnitY();
    const Eigen::Matrix3d mirror = Eigen::Matrix3d::Identity() - 2 * y_b * y_b.transpose();
    const Eigen::Matrix3d r_from = p.WorldFromWing(from), r_to = m.WorldFromWing(to);
    for (int col : {0, 1})  // chord, span
      EXPECT_LT((r_to.col(col) - mirror * r_from.col(col)).norm(), 1e-9) << "to " << to << " col " << col;
    // The normal column is chord × span, so the reflection flips it (the bending sign of each
    // side, WingSign, makes d_m mean the same on both).
    EXPECT_LT((r_to.col(2) + mirror * r_from.col(2)).norm(), 1e-9) << "to " << to;
  }
}

}  // namespace
}  // namespace wingbeat
