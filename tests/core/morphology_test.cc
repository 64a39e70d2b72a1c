// Planform integrals against closed forms, CSV/image/JSON loading, and body consistency checks.

#include "core/morphology.h"

#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "tests/test_support.h"

namespace wingbeat {
namespace {

using test::ScratchDir;

Planform Rectangle(double R, double c, double eta0) {
  return Planform({{0, eta0}, {R, eta0}, {R, eta0 + c}, {0, eta0 + c}});
}

// A semi-ellipse-ish smooth polygon: chord c(ξ) = c0 sqrt(1 − (2ξ/R − 1)²) centred on η = c0/4.
std::vector<Eigen::Vector2d> EllipticOutline(double R, double c0, int n) {
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < n; ++i) {
    const double t = 2 * M_PI * i / n;
    pts.emplace_back(0.5 * R * (1 - std::cos(t)), c0 / 4 + 0.5 * c0 * std::sin(t));
  }
  return pts;
}

TEST(Planform, RectangleIntegralsAreExact) {
  const Planform p = Rectangle(0.6, 0.2, -0.05);
  EXPECT_NEAR(p.WingLength(), 0.6, 1e-15);
  EXPECT_NEAR(p.Area(), 0.12, 1e-15);
  EXPECT_NEAR(p.MeanChord(), 0.2, 1e-15);
  EXPECT_NEAR(p.RadiusOfGyration(), 0.6 / std::sqrt(3.0), 1e-12);  // √(R²/3)
}

TEST(Planform, EllipseMatchesClosedForm) {
  const double R = 0.61, c0 = 0.3;
  const Planform p(EllipticOutline(R, c0, 2000));
  EXPECT_NEAR(p.Area(), M_PI * R * c0 / 4, 1e-5);
  // For an ellipse centred at R/2 with semi-axis a = R/2: ∫ ξ² dA / S = (R/2)² + a²/4.
  EXPECT_NEAR(p.RadiusOfGyration(), std::sqrt(R * R / 4 + R * R / 16), 1e-5);
  double lo, hi;
  ASSERT_TRUE(p.ChordAt(R / 2, &lo, &hi));
  EXPECT_NEAR(hi - lo, c0, 1e-4);
  EXPECT_FALSE(p.ChordAt(R * 1.01, &lo, &hi));
}

TEST(Planform, ClockwiseInputIsReorientedAndClosedVertexDropped) {
  const Planform p({{0, 0}, {0, 0.2}, {0.6, 0.2}, {0.6, 0}, {0, 0}});
  EXPECT_EQ(p.outline().size(), 4u);
  EXPECT_NEAR(p.Area(), 0.12, 1e-15);
}

TEST(Planform, RejectsBadPolygons) {
  EXPECT_THROW(Planform({{0, 0}, {1, 0}}), Error);
  EXPECT_THROW(Planform({{0, 0}, {1, 0}, {2, 0}}), Error);                     // zero area
  EXPECT_THROW(Planform({{0, 0}, {1, 1}, {1, 0}, {0, 2}}), Error);             // bow tie
  EXPECT_THROW(Planform({{-0.2, 0}, {1, 0}, {1, 1}, {-0.2, 1}}), Error);       // behind base
  EXPECT_THROW(Planform({{0, 0}, {NAN, 0}, {1, 1}}), Error);
  try {
    Planform({{0, 0}, {1, 1}, {1, 0}, {0, 2}}, "wing.csv");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("wing.csv"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("crosses itself"), std::string::npos);
  }
}

// Coordinates are mm: a wing length R outside 0.01-100 mm is a broken file or another unit (at
// 1e300 the area overflowed to inf and r2 to NaN), an error naming the file.
TEST(Planform, RejectsAbsurdGeometryNamingTheFile) {
  ScratchDir dir("planform_huge");
  {
    std::ofstream f(dir / "huge.csv");
    f << "xi_mm,eta_mm\n0,0\n1e300,0\n1e300,1e300\n";
  }
  try {
    Planform::FromCsv(dir / "huge.csv");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("huge.csv: vertex 1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("0.01-100 mm"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Planform({{0, 0}, {101, 0}, {101, 1}, {0, 1}}), Error);
  EXPECT_THROW(Planform({{0, 0}, {0.005, 0}, {0.005, 0.002}, {0, 0.002}}), Error);
  EXPECT_NO_THROW(Planform({{0, 0}, {99, 0}, {99, 10}, {0, 10}}));
}

TEST(Planform, CsvRoundTripWithHeaderAndComments) {
  ScratchDir dir("planform_csv");
  {
    std::ofstream f(dir / "p.csv");
    f << "xi_mm,eta_mm\n# a comment\n0,0\n0.6,0\r\n0.6,0.2\n0,0.2\n";
  }
  const Planform p = Planform::FromCsv(dir / "p.csv");
  EXPECT_NEAR(p.Area(), 0.12, 1e-15);
  p.WriteCsv(dir / "q.csv");
  const Planform q = Planform::FromCsv(dir / "q.csv");
  ASSERT_EQ(q.outline().size(), p.outline().size());
  for (size_t i = 0; i < p.outline().size(); ++i)
    EXPECT_LT((q.outline()[i] - p.outline()[i]).norm(), 1e-9);
}

TEST(Planform, CsvErrorsNameFileAndLine) {
  ScratchDir dir("planform_bad");
  {
    std::ofstream f(dir / "bad.csv");
    f << "0,0\n0.6,zero\n";
  }
  try {
    Planform::FromCsv(dir / "bad.csv");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv:2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Planform::FromCsv(dir / "missing.csv"), Error);
}

TEST(Planform, FromMicroscopeImageRecoversShapeAndScale) {
  // Draw a known wing (dark on bright) rotated in the image, then extract it back.
  const double R = 0.61, c0 = 0.28, mm_per_px = 0.002;  // 2 µm per pixel
  const std::vector<Eigen::Vector2d> truth = EllipticOutline(R, c0, 400);
  const double angle = 0.5;
  const Eigen::Vector2d base(120, 330);
  const Eigen::Vector2d u(std::cos(angle), -std::sin(angle));  // base→tip, up-right in image
  const Eigen::Vector2d right(-u.y(), u.x());
  cv::Mat img(600, 600, CV_8U, cv::Scalar(230));
  std::vector<cv::Point> poly;
  for (const auto& p : truth) {
    // Trailing edge (η > 0) to the left of base→tip here.
    const Eigen::Vector2d px = base + (p.x() * u - p.y() * right) / mm_per_px;
    poly.emplace_back(cvRound(px.x() * 16), cvRound(px.y() * 16));
  }
  cv::fillPoly(img, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(60), cv::LINE_AA, 4);
  ScratchDir dir("planform_img");
  cv::imwrite((dir / "wing.png").string(), img);

  PlanformImageOptions opt;
  opt.mm_per_pixel = mm_per_px;
  opt.base_px = base;
  opt.tip_px = base + u * 100;
  const Planform p = PlanformFromImage(dir / "wing.png", opt);  // trailing side auto
  const Planform t(truth);
  EXPECT_NEAR(p.WingLength(), t.WingLength(), 2 * mm_per_px);
  EXPECT_NEAR(p.Area() / t.Area(), 1.0, 0.02);
  EXPECT_NEAR(p.RadiusOfGyration() / t.RadiusOfGyration(), 1.0, 0.01);
  double lo, hi;
  ASSERT_TRUE(p.ChordAt(R / 2, &lo, &hi));
  EXPECT_NEAR(0.5 * (lo + hi), c0 / 4, 3 * mm_per_px);  // auto side put the bulk at η > 0

  opt.mm_per_pixel = 0;
  EXPECT_THROW(PlanformFromImage(dir / "wing.png", opt), Error);
  opt.mm_per_pixel = mm_per_px;
  EXPECT_THROW(PlanformFromImage(dir / "nothing.png", opt), Error);
}

nlohmann::json ValidMorphologyJson() {
  return {{"name", "test"},
          {"wing", {{"planform_xi_eta_mm", {{0, 0}, {0.6, 0}, {0.6, 0.2}, {0, 0.2}}}}},
          {"body",
           {{"head_b", {-0.3, 0, 0.02}},
            {"abdomen_tip_b", {0.4, 0, 0.02}},
            {"left_hinge_b", {0, -0.105, 0}},
            {"right_hinge_b", {0, 0.105, 0}},
            {"ellipsoids",
             {{{"name", "thorax"}, {"center_b", {0, 0, -0.05}}, {"semi_axes_mm", {0.15, 0.1, 0.1}}}}}}}};
}

TEST(Planform, MembraneInsideTheHairBrimFromAMicroscopeImage) {
  // A membrane (an ellipse, grey 70) with a brim of marginal hairs (dark lines 1 px wide every
  // 3 px along its edge beyond 0.15 R, 24 µm long) on a bright slide. The planform must take
  // the hair tips in; the membrane (an opening wider than a hair) must come back as the ellipse.
  const double R = 0.55, c0 = 0.26, mm_per_px = 0.002, hair_mm = 0.024;
  const std::vector<Eigen::Vector2d> membrane = EllipticOutline(R, c0, 600);
  const Eigen::Vector2d base(60, 300), u(1, 0), right(0, 1);  // trailing edge down (η > 0)
  auto to_px = [&](const Eigen::Vector2d& p) -> Eigen::Vector2d {
    return base + (p.x() * u + p.y() * right) / mm_per_px;
  };
  cv::Mat img(600, 420, CV_8U, cv::Scalar(225));
  std::vector<cv::Point> poly;
  for (const auto& p : membrane) {
    const Eigen::Vector2d px = to_px(p);
    poly.emplace_back(cvRound(px.x() * 16), cvRound(px.y() * 16));
  }
  double along = 0;
  for (size_t i = 0; i < membrane.size(); ++i) {
    const Eigen::Vector2d a = membrane[i], b = membrane[(i + 1) % membrane.size()];
    along += (b - a).norm();
    if (along < 3 * mm_per_px || a.x() < 0.15 * R) continue;
    along = 0;
    const Eigen::Vector2d t = (b - a).normalized();
    Eigen::Vector2d out(t.y(), -t.x());
    if (out.dot(a - Eigen::Vector2d(R / 2, c0 / 4)) < 0) out = -out;  // away from the centre
    const Eigen::Vector2d p0 = to_px(a), p1 = to_px(a + hair_mm * (out + 0.3 * u).normalized());
    cv::line(img, cv::Point(cvRound(p0.x() * 16), cvRound(p0.y() * 16)),
             cv::Point(cvRound(p1.x() * 16), cvRound(p1.y() * 16)), cv::Scalar(50), 1,
             cv::LINE_AA, 4);
  }
  cv::fillPoly(img, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(70), cv::LINE_AA, 4);
  ScratchDir dir("membrane_img");
  cv::imwrite((dir / "wing.png").string(), img);

  PlanformImageOptions opt;
  opt.mm_per_pixel = mm_per_px;
  opt.base_px = base;
  opt.tip_px = base + 100 * u;
  opt.hair_opening_px = 5;  // hairs 1 px wide; the membrane is 130 px across
  const WingImageOutlines w = WingOutlinesFromImage(dir / "wing.png", opt);
  const Planform truth(membrane);
  // The brim adds ≈ 2 × 24 µm of chord over most of the span.
  EXPECT_GT(w.planform.Area() / truth.Area(), 1.15);  // measured 1.21
  EXPECT_NEAR(w.planform.WingLength(), R + 0.9 * hair_mm, 0.15 * hair_mm);
  EXPECT_NEAR(w.membrane.Area() / truth.Area(), 1.0, 0.02);  // measured 1.006
  EXPECT_NEAR(w.membrane.WingLength(), R, 2 * mm_per_px);
  double lo, hi, tlo, thi;
  ASSERT_TRUE(w.membrane.ChordAt(R / 2, &lo, &hi));
  ASSERT_TRUE(truth.ChordAt(R / 2, &tlo, &thi));
  EXPECT_NEAR(lo, tlo, 1.5 * mm_per_px);
  EXPECT_NEAR(hi, thi, 1.5 * mm_per_px);
  // The same frame as the planform: PlanformFromImage gives it, and the two make a valid
  // morphology (every membrane vertex inside the planform).
  EXPECT_EQ(PlanformFromImage(dir / "wing.png", opt).outline(), w.planform.outline());
  nlohmann::json j = ValidMorphologyJson();
  auto to_json = [](const Planform& f) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& q : f.outline()) a.push_back({q.x(), q.y()});
    return a;
  };
  j["wing"]["planform_xi_eta_mm"] = to_json(w.planform);
  j["wing"]["membrane_xi_eta_mm"] = to_json(w.membrane);
  EXPECT_NO_THROW(Morphology::FromJson(j, "test"));

  // An opening wider than the membrane, or one narrower than a hair, says so.
  opt.hair_opening_px = 151;
  EXPECT_THROW(WingOutlinesFromImage(dir / "wing.png", opt), Error);
  opt.hair_opening_px = -1;
  EXPECT_THROW(WingOutlinesFromImage(dir / "wing.png", opt), Error);
  cv::Mat bare(600, 420, CV_8U, cv::Scalar(225));
  cv::fillPoly(bare, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(70), cv::LINE_AA, 4);
  cv::imwrite((dir / "bare.png").string(), bare);
  opt.hair_opening_px = 5;
  try {
    WingOutlinesFromImage(dir / "bare.png", opt);
    FAIL() << "a wing without hairs has no brim to remove";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("removes nothing"), std::string::npos) << e.what();
  }
}

TEST(Morphology, JsonRoundTrip) {
  ScratchDir dir("morph");
  const Morphology m = Morphology::FromJson(ValidMorphologyJson(), "m.json");
  EXPECT_NEAR(m.body.HingeDistance(), 0.21, 1e-12);
  m.Save(dir / "m.json");
  const Morphology back = Morphology::Load(dir / "m.json");
  EXPECT_NEAR(back.wing.Area(), m.wing.Area(), 1e-15);
  ASSERT_EQ(back.body.ellipsoids.size(), 1u);
  EXPECT_EQ(back.body.ellipsoids[0].name, "thorax");
  EXPECT_LT((back.body.ellipsoids[0].semi_axes - Eigen::Vector3d(0.15, 0.1, 0.1)).norm(), 1e-15);
}

// The membrane inside the hair brim is optional; when given it is kept, and one reaching
// beyond the planform (the hairs' tips) is an error naming the vertex.
TEST(Morphology, MembraneOutlineIsOptionalAndMustLieInsideThePlanform) {
  ScratchDir dir("morph_membrane");
  EXPECT_FALSE(Morphology::FromJson(ValidMorphologyJson(), "m.json").HasMembrane());
  auto j = ValidMorphologyJson();
  j["wing"]["membrane_xi_eta_mm"] = {{0, 0.02}, {0.55, 0.02}, {0.55, 0.15}, {0, 0.15}};
  const Morphology m = Morphology::FromJson(j, "m.json");
  ASSERT_TRUE(m.HasMembrane());
  EXPECT_NEAR(m.membrane.Area(), 0.55 * 0.13, 1e-12);
  m.Save(dir / "m.json");
  const Morphology back = Morphology::Load(dir / "m.json");
  ASSERT_TRUE(back.HasMembrane());
  EXPECT_NEAR(back.membrane.Area(), m.membrane.Area(), 1e-15);
  j["wing"]["membrane_xi_eta_mm"][2] = {0.55, 0.25};  // past the trailing edge (η 0.2)
  try {
    Morphology::FromJson(j, "m.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("membrane_xi_eta_mm[2]"), std::string::npos) << e.what();
  }
}

// The §6b boundary is optional (no fold without it); when given it round-trips, folds the
// hindwing through Morphology::Fold, and a bad one is an error naming the field.
TEST(Morphology, HindwingBoundaryIsOptionalValidatedAndRoundTrips) {
  ScratchDir dir("morph_hindwing");
  const Morphology plain = Morphology::FromJson(ValidMorphologyJson(), "m.json");
  EXPECT_FALSE(plain.hindwing_boundary.has_value());
  EXPECT_FALSE(plain.Fold(1.0).has_boundary);
  auto j = ValidMorphologyJson();
  j["wing"]["hindwing_boundary_xi_eta_mm"] = {{0.0, 0.08}, {0.6, 0.1}};
  const Morphology m = Morphology::FromJson(j, "m.json");
  ASSERT_TRUE(m.hindwing_boundary.has_value());
  m.Save(dir / "m.json");
  const Morphology back = Morphology::Load(dir / "m.json");
  ASSERT_TRUE(back.hindwing_boundary.has_value());
  EXPECT_LT((back.hindwing_boundary->a - Eigen::Vector2d(0.0, 0.08)).norm(), 1e-15);
  EXPECT_LT((back.hindwing_boundary->b - Eigen::Vector2d(0.6, 0.1)).norm(), 1e-15);
  const HindwingFold<double> fold = back.Fold(DegToRad(90));
  EXPECT_TRUE(fold.has_boundary);
  EXPECT_NEAR(FoldedWingCoordinates(fold, 0.3, 0.19).z(),
              HindwingDistance(fold.a, fold.b, 0.3, 0.19), 1e-12);  // γ = 90°: straight up
  EXPECT_NEAR(FoldedWingCoordinates(fold, 0.3, 0.05).z(), 0.0, 1e-15);  // the forewing stays

  const std::vector<std::pair<nlohmann::json, std::string>> bad = {
      {{{0.0, 0.08}, {0.7, 0.1}}, "outside the planform's span"},  // R = 0.6
      {{{0.2, 0.08}, {0.2, 0.08}}, "must differ"},
      {{{0.2, 0.0}, {0.2, 0.2}}, "same ξ"},
      {{{0.0, 0.08}}, "two [ξ, η] pairs"},
      {{{0.0, "x"}, {0.6, 0.1}}, "two [ξ, η] pairs"},
  };
  for (const auto& [value, message] : bad) {
    auto k = ValidMorphologyJson();
    k["wing"]["hindwing_boundary_xi_eta_mm"] = value;
    try {
      Morphology::FromJson(k, "m.json");
      ADD_FAILURE() << value.dump();
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("m.json: wing.hindwing_boundary_xi_eta_mm"), std::string::npos) << what;
      EXPECT_NE(what.find(message), std::string::npos) << what;
    }
  }
  HindwingBoundary nan_point{{NAN, 0.1}, {0.5, 0.1}};
  EXPECT_THROW(nan_point.Check(m.wing, "m.json"), Error);
}

TEST(Morphology, RejectsBodyInconsistentWithFrameDefinition) {
  auto j = ValidMorphologyJson();
  j["body"]["left_hinge_b"] = {0.0, -0.105, 0.01};  // hinge line tilted out of the x_b–y_b plane
  EXPECT_THROW(Morphology::FromJson(j, "m.json"), Error);
  j = ValidMorphologyJson();
  j["body"]["abdomen_tip_b"] = {-0.4, 0, 0.02};  // A − H must point along +x_b (backward)
  EXPECT_THROW(Morphology::FromJson(j, "m.json"), Error);
  j = ValidMorphologyJson();
  j["body"].erase("head_b");
  try {
    Morphology::FromJson(j, "m.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("head_b"), std::string::npos) << e.what();
  }
  j = ValidMorphologyJson();
  j["wing"]["planform_xi_eta_mm"][1] = "x";
  EXPECT_THROW(Morphology::FromJson(j, "m.json"), Error);
}

}  // namespace
}  // namespace wingbeat
