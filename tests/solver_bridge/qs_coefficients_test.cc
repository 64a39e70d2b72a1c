// Quasi-steady coefficients from revolving-plate CFD (solver_bridge/qs_coefficients.h): the fit
// recovers known curves, bad samples and options are clear errors, the JSON round-trips through
// ForceCoefficients::Load, and a coarse CFD sweep has the physics a flat plate must show
// (no lift at 0° and 90°, drag rising with α).

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>
#include <petscsys.h>

#include "core/error.h"
#include "core/geometry.h"
#include "solver_bridge/ns_backend.h"
#include "solver_bridge/qs_coefficients.h"

namespace wingbeat::aero {
namespace {

std::vector<RevolvingPlateSample> SamplesOf(const ForceCoefficients& k, double step_deg) {
  std::vector<RevolvingPlateSample> s;
  for (double a = 0; a <= 90 + 1e-9; a += step_deg) {
    RevolvingPlateSample x;
    x.alpha_deg = a;
    x.cl = k.CL(DegToRad(a));
    x.cd = k.CD(DegToRad(a));
    s.push_back(x);
  }
  return s;
}

double MaxCurveError(const ForceCoefficients& a, const ForceCoefficients& b) {
  double e = 0;
  for (double deg = 0; deg <= 90; deg += 1) {
    const double r = DegToRad(deg);
    e = std::max({e, std::abs(a.CL(r) - b.CL(r)), std::abs(a.CD(r) - b.CD(r))});
  }
  return e;
}

TEST(QsCoefficients, FitRecoversDickinsonAndSin2AlphaCurvesFromSevenAngles) {
  for (const ForceCoefficients& truth : {ForceCoefficients::Dickinson1999(),
                                         ForceCoefficients::LowRe()}) {
    const CoefficientFit fit = FitForceCoefficients(SamplesOf(truth, 15), "test");
    EXPECT_LT(MaxCurveError(fit.coefficients, truth), 0.01) << truth.name;
    EXPECT_LT(fit.rms_cl, 1e-3) << truth.name;
    EXPECT_LT(fit.rms_cd, 1e-3) << truth.name;
    EXPECT_EQ(fit.coefficients.name, "test");
  }
  // Noise of 0.02 on every sample: the curves stay within 0.03 of the truth.
  auto noisy = SamplesOf(ForceCoefficients::Dickinson1999(), 15);
  for (size_t k = 0; k < noisy.size(); ++k) {
    noisy[k].cl += (k % 2 ? 0.02 : -0.02);
    noisy[k].cd += (k % 3 ? -0.02 : 0.02);
  }
  const CoefficientFit fit = FitForceCoefficients(noisy, "noisy");
  EXPECT_LT(MaxCurveError(fit.coefficients, ForceCoefficients::Dickinson1999()), 0.03);
  EXPECT_GT(fit.rms_cl, 0.005);  // the residual shows the noise
}

TEST(QsCoefficients, BadSamplesAndOptionsAreClearErrors) {
  auto s = SamplesOf(ForceCoefficients::Dickinson1999(), 15);
  EXPECT_THROW(FitForceCoefficients({s.begin(), s.begin() + 3}, "x"), Error);  // 3 samples
  std::vector<RevolvingPlateSample> narrow(5);
  for (int k = 0; k < 5; ++k) narrow[k].alpha_deg = 30 + 5 * k;  // spans 20°
  EXPECT_THROW(FitForceCoefficients(narrow, "x"), Error);
  s[2].cd = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(FitForceCoefficients(s, "x"), Error);

  RevolvingPlateOptions o;
  EXPECT_NO_THROW(o.Check());
  o.reynolds = -1;
  try {
    o.Check();
    FAIL() << "negative Re accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("reynolds"), std::string::npos) << e.what();
  }
  o = RevolvingPlateOptions();
  o.alphas_deg = {0, 100};
  EXPECT_THROW(o.Check(), Error);
  o = RevolvingPlateOptions();
  o.mean_from = o.travel;
  EXPECT_THROW(o.Check(), Error);
}

TEST(QsCoefficients, JsonRoundTripsThroughTheQsBackendsLoader) {
  const CoefficientFit fit =
      FitForceCoefficients(SamplesOf(ForceCoefficients::Dickinson1999(), 15), "round-trip");
  const auto path = std::filesystem::temp_directory_path() / "wb_qs_coefficients_test.json";
  std::ofstream(path) << CoefficientsJson(fit.coefficients).dump(2);
  const ForceCoefficients back = ForceCoefficients::Select(path.string(), 10);
  EXPECT_EQ(back.name, "round-trip");
  EXPECT_LT(MaxCurveError(back, fit.coefficients), 1e-9);
  std::filesystem::remove(path);
}

// A coarse sweep (4 cells per chord, aspect ratio 2): symmetry and monotonicity are grid-
// independent properties of a flat plate, so they hold on any grid that runs.
TEST(QsCoefficients, CoarseRevolvingPlateSweepHasFlatPlatePhysics) {
  EnsurePetsc();
  RevolvingPlateOptions o;
  o.reynolds = 10;
  o.aspect = 2;
  o.cells_per_chord = 4;
  o.far = 2;
  o.travel = 2.5;
  o.mean_from = 1.5;
  o.alphas_deg = {0, 45, 90};
  const auto s = RevolvingPlateSamples(PETSC_COMM_WORLD, o);
  ASSERT_EQ(s.size(), 3u);
  const double cl45 = s[1].cl;
  EXPECT_GT(cl45, 0.3);
  EXPECT_LT(std::abs(s[0].cl), 0.05 * cl45);
  EXPECT_LT(std::abs(s[2].cl), 0.05 * cl45);
  EXPECT_GT(s[0].cd, 0);
  EXPECT_GT(s[1].cd, s[0].cd * 1.1);
  EXPECT_GT(s[2].cd, s[1].cd * 1.1);
  // At 45° a flat plate's force is normal to it: lift ≈ drag − (skin friction), C_L < C_D.
  EXPECT_LT(cl45, s[1].cd);
}

}  // namespace
}  // namespace wingbeat::aero
