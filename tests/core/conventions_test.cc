// docs/conventions.md §8 test vectors and round trips angles -> vectors -> angles.

#include "core/conventions.h"

#include <algorithm>
#include <utility>

#include <gtest/gtest.h>

#include <ceres/jet.h>

namespace wingbeat {
namespace {

struct Vector8 {
  double phi, theta, psi, beta;
  Eigen::Vector3d e_r, e_c, e_w;
};

// Verbatim from docs/conventions.md §8 (right wing, insect frame).
const Vector8 kVectors[] = {
    {0, 0, 0, 0, {0, 1, 0}, {1, 0, 0}, {0, 0, 1}},
    {60, 10, 45, 0, {-0.8529, 0.4924, 0.1736}, {0.2472, 0.6738, -0.6964},
     {0.4599, 0.5510, 0.6964}},
    {-50, -5, 135, 20, {0.6873, 0.6403, -0.3429}, {-0.7124, 0.5021, -0.4903},
     {0.1418, -0.5813, -0.8012}},
    {30, 15, 90, -10, {-0.5206, 0.8365, 0.1710}, {0.0403, 0.2241, -0.9737},
     {0.8529, 0.5000, 0.1504}},
};

TEST(Conventions, TestVectorsOfSection8) {
  for (const auto& v : kVectors) {
    const auto a = WingAxesInInsect(DegToRad(v.phi), DegToRad(v.theta), DegToRad(v.psi),
                                    DegToRad(v.beta), Side::kRight);
    SCOPED_TRACE(::testing::Message() << "phi=" << v.phi << " theta=" << v.theta
                                      << " psi=" << v.psi << " beta=" << v.beta);
    EXPECT_LT((a.e_r - v.e_r).cwiseAbs().maxCoeff(), 1e-4) << a.e_r.transpose();
    EXPECT_LT((a.e_c - v.e_c).cwiseAbs().maxCoeff(), 1e-4) << a.e_c.transpose();
    EXPECT_LT((a.e_w - v.e_w).cwiseAbs().maxCoeff(), 1e-4) << a.e_w.transpose();
  }
}

TEST(Conventions, AxesAreRightHandedOrthonormal) {
  const auto a = WingAxesInInsect(DegToRad(37.0), DegToRad(-12.0), DegToRad(211.0),
                                  DegToRad(25.0), Side::kLeft);
  Eigen::Matrix3d m;
  m << a.e_c, a.e_r, a.e_w;
  EXPECT_LT((m.transpose() * m - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  // The left wing is a mirror image: its (e_c, e_r, e_w) frame is left-handed in X, Y, Z.
  EXPECT_NEAR(m.determinant(), -1.0, 1e-12);
  const auto r = WingAxesInInsect(DegToRad(37.0), DegToRad(-12.0), DegToRad(211.0),
                                  DegToRad(25.0), Side::kRight);
  Eigen::Matrix3d mr;
  mr << r.e_c, r.e_r, r.e_w;
  EXPECT_NEAR(mr.determinant(), 1.0, 1e-12);
}

TEST(Conventions, LeftWingIsMirrorOfRight) {
  const double phi = DegToRad(40), theta = DegToRad(8), psi = DegToRad(70), beta = DegToRad(15);
  const auto r = WingAxesInInsect(phi, theta, psi, beta, Side::kRight);
  const auto l = WingAxesInInsect(phi, theta, psi, beta, Side::kLeft);
  const Eigen::Vector3d mirror(1, -1, 1);
  EXPECT_LT((l.e_r - r.e_r.cwiseProduct(mirror)).norm(), 1e-12);
  EXPECT_LT((l.e_c - r.e_c.cwiseProduct(mirror)).norm(), 1e-12);
  // Anatomically: positive phi moves both wings forward (−X), the left one toward −Y.
  EXPECT_LT(l.e_r.y(), 0);
  EXPECT_LT(l.e_r.x(), 0);
}

TEST(Conventions, PsiZeroIsFlatLeadingEdgeForwardDorsalUp) {
  const auto a = WingAxesInInsect(0.0, 0.0, 0.0, 0.0, Side::kRight);
  EXPECT_NEAR(a.e_c.x(), 1.0, 1e-12);  // chord LE->TE points backward: LE forward
  EXPECT_NEAR(a.e_w.z(), 1.0, 1e-12);  // dorsal side up
  const auto b = WingAxesInInsect(0.0, 0.0, DegToRad(90.0), 0.0, Side::kRight);
  EXPECT_NEAR(b.e_c.z(), -1.0, 1e-12);  // psi = 90: LE up, chord points down
}

TEST(Conventions, RoundTripAnglesVectorsAngles) {
  for (Side side : {Side::kRight, Side::kLeft})
    for (double phi : {-75.0, -20.0, 0.0, 33.0, 80.0})
      for (double theta : {-25.0, 0.0, 12.0, 40.0})
        for (double psi : {-150.0, -45.0, 0.0, 60.0, 100.0, 135.0, 179.0, 250.0, 340.0})
          for (double beta : {-10.0, 0.0, 30.0}) {
            const auto a = WingAxesInInsect(DegToRad(phi), DegToRad(theta), DegToRad(psi),
                                            DegToRad(beta), side);
            const auto back = WingAnglesFromAxesInInsect<double>(a.e_r, a.e_c, DegToRad(beta),
                                                                 side);
            EXPECT_NEAR(RadToDeg(back.phi), phi, 1e-9);
            EXPECT_NEAR(RadToDeg(back.theta), theta, 1e-9);
            // psi is recovered on the branch nearest its neighbour in a series.
            EXPECT_NEAR(RadToDeg(UnwrapNear(back.psi, DegToRad(psi) + 0.3)), psi, 1e-9);
          }
}

TEST(Conventions, UnwrapKeepsPsiContinuous) {
  // A pitch series crossing 180°: atan2's branch cut must not make it jump.
  double prev = DegToRad(170.0);
  for (double psi = 170.0; psi < 260.0; psi += 5.0) {
    const auto a = RightWingAxesInStrokePlane(0.2, 0.1, DegToRad(psi));
    const auto back = RightWingAnglesFromAxesInStrokePlane<double>(a.e_r, a.e_c);
    const double unwrapped = UnwrapNear(back.psi, prev);
    EXPECT_NEAR(RadToDeg(unwrapped), psi, 1e-9);
    prev = unwrapped;
  }
}

TEST(Conventions, BendingVectorsOfSection8) {
  const double expected[] = {0, 0.075, 0.1, 0.075, 0};
  const double xi[] = {0, 0.15, 0.3, 0.65, 1.0};
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(BendingDisplacement(xi[i], 1.0, 0.1), expected[i], 1e-12);
}

TEST(Conventions, BendingHasContinuousSlopeAtKnee) {
  const double R = 0.61, dm = 0.04, h = 1e-7, knee = 0.3 * R;
  const double left = (BendingDisplacement(knee, R, dm) - BendingDisplacement(knee - h, R, dm)) / h;
  const double right = (BendingDisplacement(knee + h, R, dm) - BendingDisplacement(knee, R, dm)) / h;
  EXPECT_NEAR(left, 0.0, 1e-5);
  EXPECT_NEAR(right, 0.0, 1e-5);
}

TEST(Conventions, BentSurfacePointKeepsEndsOnSpanLine) {
  const auto a = WingAxesInInsect(0.3, 0.1, 1.2, 0.2, Side::kRight);
  const Eigen::Vector3d base(0.1, 0.2, 0.3);
  const double R = 0.6;
  // Base and tip lie on the base–tip chord line e_r whatever the bending.
  EXPECT_LT((WingSurfacePoint(base, a, R, 0.0, R, 0.05) - (base + R * a.e_r)).norm(), 1e-12);
  const Eigen::Vector3d mid = WingSurfacePoint(base, a, 0.3 * R, 0.0, R, 0.05);
  EXPECT_NEAR((mid - base).dot(a.e_w), 0.05, 1e-12);  // d_m > 0 bows toward the dorsal side
}

TEST(Conventions, JetsPassThrough) {
  using J = ceres::Jet<double, 1>;
  const J phi(0.4, 0);
  const auto a = WingAxesInInsect<J>(phi, J(0.1), J(0.7), J(0.2), Side::kRight);
  const double h = 1e-7;
  const auto p = WingAxesInInsect(0.4 + h, 0.1, 0.7, 0.2, Side::kRight);
  const auto m = WingAxesInInsect(0.4 - h, 0.1, 0.7, 0.2, Side::kRight);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(a.e_w(i).v[0], (p.e_w(i) - m.e_w(i)) / (2 * h), 1e-6);
  const J d = BendingDisplacement<J>(J(0.1, 0), J(0.6), J(0.05));
  EXPECT_NEAR(d.v[0], (BendingDisplacement(0.1 + h, 0.6, 0.05) -
                       BendingDisplacement(0.1 - h, 0.6, 0.05)) / (2 * h), 1e-6);
}

// §6b: R = 1, boundary a = (0, 0.1), b = (1, 0.1), γ = 90°, d_m = 0, all angles 0.
HindwingFold<double> Section6bFold(double gamma_deg) {
  HindwingFold<double> fold;
  fold.has_boundary = true;
  fold.a = Eigen::Vector2d(0, 0.1);
  fold.b = Eigen::Vector2d(1, 0.1);
  fold.gamma = DegToRad(gamma_deg);
  return fold;
}

TEST(Conventions, FoldTestVectorOfSection6b) {
  const Eigen::Vector3d base(0.3, -0.2, 0.1);
  for (Side side : {Side::kRight, Side::kLeft}) {
    const auto axes = WingAxesInInsect(0.0, 0.0, 0.0, 0.0, side);
    const double y = side == Side::kRight ? 1 : -1;  // the left wing mirrors Y (§5)
    for (bool reversed : {false, true}) {
      HindwingFold<double> fold = Section6bFold(90);
      if (reversed) std::swap(fold.a, fold.b);  // n points toward the trailing edge either way
      const Eigen::Vector3d hind = WingSurfacePoint(base, axes, 0.5, 0.3, 1.0, 0.0, fold);
      const Eigen::Vector3d fore = WingSurfacePoint(base, axes, 0.5, 0.05, 1.0, 0.0, fold);
      EXPECT_LT((hind - (base + Eigen::Vector3d(0.1, 0.5 * y, 0.2))).norm(), 1e-12)
          << SideName(side) << " hindwing " << (hind - base).transpose();
      EXPECT_LT((fore - (base + Eigen::Vector3d(0.05, 0.5 * y, 0))).norm(), 1e-12)
          << SideName(side) << " forewing " << (fore - base).transpose();
    }
  }
}

TEST(Conventions, ZeroFoldIsTheSection6Surface) {
  const Eigen::Vector3d base(0.1, 0.2, 0.3);
  const double R = 0.6, dm = 0.03;
  HindwingFold<double> fold;
  fold.has_boundary = true;
  fold.a = Eigen::Vector2d(0.05, 0.04);
  fold.b = Eigen::Vector2d(0.55, 0.09);
  HindwingFold<double> no_boundary = fold;
  no_boundary.has_boundary = false;
  no_boundary.gamma = DegToRad(80);  // γ without a boundary folds nothing
  for (Side side : {Side::kRight, Side::kLeft}) {
    const auto a = WingAxesInInsect(0.3, 0.1, 1.2, 0.2, side);
    for (double xi = 0; xi <= R; xi += 0.05)
      for (double eta = -0.05; eta <= 0.25; eta += 0.02) {
        const Eigen::Vector3d flat = WingSurfacePoint(base, a, xi, eta, R, dm);
        EXPECT_LT((WingSurfacePoint(base, a, xi, eta, R, dm, fold) - flat).norm(), 1e-12);
        EXPECT_LT((WingSurfacePoint(base, a, xi, eta, R, dm, no_boundary) - flat).norm(), 1e-15);
      }
  }
}

TEST(Conventions, FoldAndBendingTogether) {
  const Eigen::Vector3d base(0, 0, 0);
  const auto flat_axes = WingAxesInInsect(0.0, 0.0, 0.0, 0.0, Side::kRight);
  // The §6b vector with d_m = 0.1: the bending d(0.5) = 0.1 (1 − (0.2/0.7)²) adds along e_w.
  const double d = 0.1 * (1 - (0.2 / 0.7) * (0.2 / 0.7));
  const Eigen::Vector3d hind =
      WingSurfacePoint(base, flat_axes, 0.5, 0.3, 1.0, 0.1, Section6bFold(90));
  EXPECT_LT((hind - Eigen::Vector3d(0.1, 0.5, 0.2 + d)).norm(), 1e-12) << hind.transpose();
  // In general: the folded flat wing plus d(ξ) of the unfolded ξ along e_w; the hindwing keeps
  // its distance s from the boundary and rises at γ from the forewing's plane.
  const auto a = WingAxesInInsect(0.7, -0.2, 2.0, 0.3, Side::kLeft);
  const double R = 1.0, dm = 0.08, gamma = DegToRad(35);
  for (double xi : {0.1, 0.3, 0.55, 0.9})
    for (double eta : {0.0, 0.08, 0.15, 0.3}) {
      const HindwingFold<double> fold = Section6bFold(35);
      const Eigen::Vector3d p = WingSurfacePoint(base, a, xi, eta, R, dm, fold);
      const Eigen::Vector3d unbent = WingSurfacePoint(base, a, xi, eta, R, 0.0, fold);
      EXPECT_LT((p - unbent - BendingDisplacement(xi, R, dm) * a.e_w).norm(), 1e-12);
      const double s = std::max(eta - 0.1, 0.0);
      const Eigen::Vector3d foot = base + xi * a.e_r + 0.1 * a.e_c;
      if (s > 0) {
        EXPECT_NEAR((unbent - foot).norm(), s, 1e-12);
        EXPECT_NEAR((unbent - foot).dot(a.e_w), s * std::sin(gamma), 1e-12);  // dorsal
      }
    }
}

TEST(Conventions, FoldJetsPassThrough) {
  using J = ceres::Jet<double, 1>;
  const auto axes = WingAxesInInsect<J>(J(0.4), J(0.1), J(0.7), J(0.2), Side::kRight);
  HindwingFold<J> fold;
  fold.has_boundary = true;
  fold.a = Vec2<J>(J(0.0), J(0.1));
  fold.b = Vec2<J>(J(1.0), J(0.15));
  fold.gamma = J(0.6, 0);
  const Vec3<J> p =
      WingSurfacePoint<J>(Vec3<J>::Zero(), axes, J(0.5), J(0.3), J(1.0), J(0.05), fold);
  auto at = [&](double gamma) {
    HindwingFold<double> f{true, {0.0, 0.1}, {1.0, 0.15}, gamma};
    const auto ax = WingAxesInInsect(0.4, 0.1, 0.7, 0.2, Side::kRight);
    return WingSurfacePoint<double>(Eigen::Vector3d::Zero(), ax, 0.5, 0.3, 1.0, 0.05, f);
  };
  const double h = 1e-7;
  const Eigen::Vector3d numeric = (at(0.6 + h) - at(0.6 - h)) / (2 * h);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(p(i).v[0], numeric(i), 1e-6);
  EXPECT_GT(numeric.norm(), 0.1);  // the hindwing point does move with γ
}

TEST(Conventions, BodyFrameFromLines) {
  // Insect heading +Y_W (head at +Y, abdomen at -Y): facing +Y with Z up, its right is +X.
  const Eigen::Vector3d H(0, 0.4, 0.1), A(0, -0.5, -0.2), L(-0.1, 0, 0), R(0.1, 0, 0);
  const Rigid3d w = WorldFromBodyFromLines(H, A, L, R);
  const Eigen::Matrix3d r = w.RotationMatrix();
  EXPECT_LT((r.transpose() * r - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
  EXPECT_LT((r.col(0) - (A - H).normalized()).norm(), 1e-12);
  EXPECT_NEAR(r.col(1).dot(R - L), (R - L).norm(), 1e-9);  // R - L is already ⟂ x_b here
  EXPECT_LT(w.translation.norm(), 1e-12);
  // Body angle: abdomen lower than head -> head up positive.
  const auto ang = BodyAnglesFromPose<double>(r, Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(RadToDeg(ang.body_angle), RadToDeg(std::asin(0.3 / std::hypot(0.9, 0.3))), 1e-9);
  EXPECT_NEAR(RadToDeg(ang.yaw), 90.0, 1e-9);  // heading +Y from world X
  // z_b = x_b × y_b is dorsal: close to +Z for this nearly level insect.
  EXPECT_GT(r.col(2).z(), 0.9);
}

TEST(Conventions, BodyAnglesRoundTripWithGeneralGravity) {
  const Eigen::Vector3d up = Eigen::Vector3d(0.2, -0.1, 1.0).normalized();
  for (double yaw : {-170.0, -30.0, 0.0, 95.0})
    for (double chi : {-20.0, 0.0, 45.0, 80.0})
      for (double roll : {-30.0, 0.0, 12.0}) {
        BodyAngles<double> a{DegToRad(yaw), DegToRad(chi), DegToRad(roll)};
        const Eigen::Matrix3d r = WorldFromBodyRotation(a, up);
        EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
        const auto b = BodyAnglesFromPose<double>(r, up);
        EXPECT_NEAR(RadToDeg(b.yaw), yaw, 1e-9);
        EXPECT_NEAR(RadToDeg(b.body_angle), chi, 1e-9);
        EXPECT_NEAR(RadToDeg(b.roll), roll, 1e-9);
      }
}

TEST(Conventions, RollRightSideDownIsPositive) {
  BodyAngles<double> a{0.0, 0.0, DegToRad(20.0)};
  const Eigen::Matrix3d r = WorldFromBodyRotation<double>(a, Eigen::Vector3d::UnitZ());
  EXPECT_LT(r.col(1).z(), 0);  // y_b (to the right) points below the horizon
}

TEST(Conventions, InsectFrameIgnoresYawAndPitch) {
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  BodyAngles<double> a{DegToRad(40.0), DegToRad(50.0), 0.0};
  const Eigen::Matrix3d body = WorldFromBodyRotation(a, up);
  const Eigen::Matrix3d insect = WorldFromInsectRotation<double>(body.col(0), up);
  EXPECT_LT((insect.col(2) - up).norm(), 1e-12);
  EXPECT_NEAR(insect.col(0).dot(up), 0.0, 1e-12);
  EXPECT_GT(insect.col(0).dot(body.col(0)), 0);  // X backward like x_b
  EXPECT_NEAR(insect.determinant(), 1.0, 1e-12);
  // With zero roll, Y is the body's right-hand direction y_b.
  EXPECT_LT((insect.col(1) - body.col(1)).norm(), 1e-12);
}

}  // namespace
}  // namespace wingbeat
