// The quasi-steady backend against closed forms: a wing revolving at constant α and ω
// (force = ½ ρ C ∫ (ωr)² c dr, power = ½ ρ C_D ω³ ∫ r³ c dr), the physical-unit scales, lift ⟂
// velocity, and the registry's errors.

#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_io.h"
#include "core/geometry.h"
#include "solver_bridge/aero.h"
#include "tests/test_support.h"

namespace wingbeat::aero {
namespace {

// A rectangular wing R × c (pitch axis at η = 0, leading edge at η = −0.1 mm) revolving about
// its base at constant ω, θ = 0, β = 0, angle of attack α, no bending, no body translation.
AeroCase RevolvingRectangle(double R, double c, double omega, double alpha) {
  AeroCase k;
  k.name = "test-revolving";
  k.morphology.wing = Planform({{0, -0.1}, {R, -0.1}, {R, c - 0.1}, {0, c - 0.1}}, "test");
  k.rho_kg_m3 = 1.2;
  k.nu_m2_s = 1.5e-5;
  k.wing_length_mm = R;
  k.area_mm2 = R * c;
  k.mean_chord_mm = c;
  k.r2_mm = k.morphology.wing.RadiusOfGyration();
  k.frequency_hz = omega / (2 * kPi);
  k.reference_velocity_m_s = 1e-3 * omega * k.r2_mm;
  k.reynolds = 1e-3 * k.reference_velocity_m_s * c / k.nu_m2_s;
  const double psi = kPi - alpha;  // moving backward (φ decreasing): α = 180° − ψ
  k.kinematics = [omega, psi](double t) {
    KinematicState s;
    s.t = t;
    for (WingState& w : s.wings) {
      w.phi = -omega * t;
      w.phi_d = -omega;
      w.psi = psi;
    }
    return s;
  };
  return k;
}

TEST(QuasiSteady, RevolvingWingMatchesTheBladeElementIntegral) {
  const double R = 1.0, c = 0.3, omega = 2000, alpha = DegToRad(40);
  const AeroCase k = RevolvingRectangle(R, c, omega, alpha);
  AeroOptions o;
  o.preset = Preset::kFine;  // 80 strips: midpoint rule error 1/(4·80²) on ∫ r² dr
  o.cycles = 1;
  o.samples_per_cycle = 16;
  o.coefficients = "dickinson";
  o.include_body = false;
  const AeroResult r = MakeAeroBackend("quasi-steady")->Run(k, o, Progress());
  const ForceCoefficients cf = ForceCoefficients::Dickinson1999();
  // ½ ρ ω² c ∫₀^R r² dr in µN (lengths in m), and ½ ρ ω³ c ∫ r³ dr in µW.
  const double q = 0.5 * 1.2 * omega * omega * (1e-3 * c) * std::pow(1e-3 * R, 3) / 3 * 1e6;
  const double qp = 0.5 * 1.2 * std::pow(omega, 3) * (1e-3 * c) * std::pow(1e-3 * R, 4) / 4 * 1e6;
  for (const ForceSample& f : r.history.wings[0]) {
    EXPECT_NEAR(f.Vertical(), cf.CL(alpha) * q, 2e-4 * cf.CL(alpha) * q);  // lift is up
    EXPECT_NEAR(f.force_uN.head<2>().norm(), cf.CD(alpha) * q, 2e-4 * cf.CD(alpha) * q);
    EXPECT_NEAR(f.power_uW, cf.CD(alpha) * qp, 5e-4 * cf.CD(alpha) * qp);
    // Steady revolution: no rotational or added-mass force.
    EXPECT_LT(f.added_mass_uN.norm(), 1e-6 * q);
    EXPECT_NEAR(f.alpha_r2_deg, 40.0, 1e-6);
  }
  // Both wings mirror each other: equal vertical force.
  EXPECT_NEAR(r.wings[0].vertical_uN(), r.wings[1].vertical_uN(), 1e-9);
  // Phase shares of any case partition the cycle.
  double vs = 0, ps = 0;
  for (const Phase& p : r.phases) {
    vs += p.vertical_share;
    ps += p.power_share;
  }
  EXPECT_NEAR(vs, 1.0, 1e-12);
  EXPECT_NEAR(ps, 1.0, 1e-12);
}

// The flat-plate added mass (the QS term, which the NS backend reports beside its force) of a
// rectangle R × c flapping broadside (α = 90°: the normal along the motion) with
// φ = A sin ωt: d(v·n)/dt = φ̈ r at every strip (n turns with the wing, v·ṅ = 0), so
//   |F_a| = (π/4) ρ c² |φ̈| ∫₀^R r dr = (π/4) ρ c² |φ̈| R²/2   (midpoint strips: exact),
// along the normal, against the acceleration.
// A revolving rectangle with a fore/hindwing boundary along the span (η = 0.1 mm) and its
// hindwing folded by a constant γ: the forewing's share is that of a plate at α with chord
// 0.2 mm, the hindwing's (0.1 mm) that of its own plate at the angle α_h between its folded
// chord cos γ e_c + sin γ e_w and the motion; the revolution's velocity at every point is ω ξ
// normal to the span. Each part's force is then ½ ρ C(α) ω² c ∫ r² dr with
// |C| = √(C_L² + C_D²), and its power ½ ρ C_D ω³ c ∫ r³ dr. Unfolded, the wing is the wing
// without a boundary.
TEST(QuasiSteady, FoldedHindwingIsItsOwnPlateAtItsOwnAngleOfAttack) {
  const double R = 1.0, c = 0.3, omega = 2000, alpha = DegToRad(40), gamma = DegToRad(30);
  AeroCase k = RevolvingRectangle(R, c, omega, alpha);
  HindwingBoundary hb;
  hb.a = Eigen::Vector2d(0, 0.1);
  hb.b = Eigen::Vector2d(R, 0.1);
  k.morphology.hindwing_boundary = hb;
  const KinematicsFn base = k.kinematics;
  k.kinematics = [base, gamma](double t) {
    KinematicState s = base(t);
    for (WingState& w : s.wings) w.gamma = gamma;
    return s;
  };
  AeroOptions o;
  o.preset = Preset::kFine;
  o.cycles = 1;
  o.samples_per_cycle = 8;
  o.coefficients = "dickinson";
  o.include_body = false;
  const AeroResult r = MakeAeroBackend("quasi-steady")->Run(k, o, Progress());
  ASSERT_TRUE(r.parts_resolved);
  const ForceCoefficients cf = ForceCoefficients::Dickinson1999();
  const KinematicState s0 = k.At(0);
  const WingAxes<double> ax =
      WingAxesInInsect(s0.wings[0].phi, 0.0, s0.wings[0].psi, 0.0, Side::kRight);
  const Eigen::Vector3d chord_h = std::cos(gamma) * ax.e_c + std::sin(gamma) * ax.e_w;
  const double alpha_h = std::acos(std::abs(chord_h.dot(ax.e_phi)));
  EXPECT_GT(std::abs(RadToDeg(alpha_h - alpha)), 20.0);  // the fold turned it
  auto magnitude = [&cf](double a) { return std::hypot(cf.CL(a), cf.CD(a)); };
  auto q = [&](double chord) {  // ½ ρ ω² c ∫₀^R r² dr, µN
    return 0.5 * 1.2 * omega * omega * (1e-3 * chord) * std::pow(1e-3 * R, 3) / 3 * 1e6;
  };
  auto qp = [&](double chord) {  // ½ ρ ω³ c ∫₀^R r³ dr, µW
    return 0.5 * 1.2 * std::pow(omega, 3) * (1e-3 * chord) * std::pow(1e-3 * R, 4) / 4 * 1e6;
  };
  for (const ForceSample& f : r.history.wings[0]) {
    const double hind = magnitude(alpha_h) * q(0.1), fore = magnitude(alpha) * q(0.2);
    EXPECT_NEAR(f.hindwing_force_uN.norm(), hind, 1e-3 * hind);
    EXPECT_NEAR((f.force_uN - f.hindwing_force_uN).norm(), fore, 1e-3 * fore);
    EXPECT_NEAR(f.hindwing_power_uW, cf.CD(alpha_h) * qp(0.1), 1e-3 * cf.CD(alpha_h) * qp(0.1));
  }
  const nlohmann::json j = r.ToJson();
  ASSERT_TRUE(j.contains("mean_parts"));
  // Unfolded (γ = 0) the linked wing is the wing without a boundary.
  AeroCase flat = k;
  flat.kinematics = base;
  AeroCase plain = flat;
  plain.morphology.hindwing_boundary.reset();
  const AeroResult rf = MakeAeroBackend("quasi-steady")->Run(flat, o, Progress());
  const AeroResult rp = MakeAeroBackend("quasi-steady")->Run(plain, o, Progress());
  EXPECT_LT((rf.wings_sum.force_uN - rp.wings_sum.force_uN).norm(),
            1e-9 * rp.wings_sum.force_uN.norm());
  EXPECT_NEAR(rf.wings_sum.power_uW, rp.wings_sum.power_uW, 1e-9 * rp.wings_sum.power_uW);
  EXPECT_FALSE(rp.parts_resolved);
  EXPECT_NEAR(j["mean_parts"]["right"]["hindwing"]["power_uW"].get<double>(),
              r.wings[0].hindwing_power_uW, 1e-12);
}

TEST(QuasiSteady, AddedMassOfABroadsideFlappingPlateIsTheFlatPlateValue) {
  const double R = 1.0, c = 0.3, omega = 2000, amp = 1.0;
  AeroCase k = RevolvingRectangle(R, c, omega, DegToRad(90));
  k.kinematics = [omega, amp](double t) {
    KinematicState s;
    s.t = t;
    for (WingState& w : s.wings) {
      w.phi = amp * std::sin(omega * t);
      w.phi_d = amp * omega * std::cos(omega * t);
      w.psi = kPi / 2;
    }
    return s;
  };
  for (double u : {0.1, 0.2, 0.3, 0.6, 0.85}) {
    const double t = u * k.Period();
    const double phi_dd = -amp * omega * omega * std::sin(omega * t);
    const double expect = 0.25 * kPi * k.rho_kg_m3 * std::pow(1e-3 * c, 2) * std::abs(phi_dd) *
                          std::pow(1e-3 * R, 2) / 2 * 1e6;  // µN
    const Eigen::Vector3d f = FlatPlateAddedMassUN(k, Side::kRight, t, 20);
    EXPECT_NEAR(f.norm(), expect, 1e-4 * expect) << "t/T " << u;
    // Horizontal (θ = 0, the plate stands vertical), against the acceleration of the wing.
    EXPECT_LT(std::abs(f.z()), 1e-9 * expect);
    const Eigen::Vector3d a = k.WingPointVelocity(Side::kRight, t + 1e-7 * k.Period(), 0.5 * R, 0) -
                              k.WingPointVelocity(Side::kRight, t - 1e-7 * k.Period(), 0.5 * R, 0);
    EXPECT_LT(f.dot(a), 0) << "t/T " << u;
  }
}

TEST(QuasiSteady, LiftIsPerpendicularAndDragAntiparallelToTheVelocityAtR2) {
  const AeroCase k = RevolvingRectangle(1.0, 0.3, 1500, DegToRad(25));
  AeroOptions o;
  o.cycles = 1;
  o.samples_per_cycle = 8;
  o.coefficients = "low-re";
  const AeroResult r = MakeAeroBackend("qs")->Run(k, o, Progress());
  for (const ForceSample& f : r.history.wings[0]) {
    const Eigen::Vector3d u = f.velocity_r2_mm_s.normalized();
    EXPECT_NEAR(-f.force_uN.dot(u), f.drag_uN, 1e-12);
    EXPECT_GT(f.drag_uN, 0);
    const Eigen::Vector3d lift = f.force_uN + f.drag_uN * u;
    EXPECT_NEAR(lift.dot(u), 0, 1e-12);
    EXPECT_NEAR(std::abs(f.lift_uN), lift.norm(), 1e-12);
    // Pressure ⟂ plate, viscous ∥ plate: the split adds up.
    EXPECT_LT((f.pressure_uN + f.viscous_uN - f.force_uN).norm(), 1e-12);
  }
}

TEST(QuasiSteady, PhysicalUnitScales) {
  AeroCase k;
  k.rho_kg_m3 = 1.2;
  k.reference_velocity_m_s = 1.0;
  k.area_mm2 = 1.0;
  // ½ ρ U² S = ½ · 1.2 · 1 · 1e-6 N = 0.6 µN; times U = 1 m/s: 0.6 µW.
  EXPECT_DOUBLE_EQ(k.ForceScaleUN(), 0.6);
  EXPECT_DOUBLE_EQ(k.PowerScaleUW(), 0.6);
  k.reference_velocity_m_s = 2.0;
  k.area_mm2 = 0.14;
  EXPECT_NEAR(k.ForceScaleUN(), 0.5 * 1.2 * 4 * 0.14, 1e-15);
  EXPECT_NEAR(k.PowerScaleUW(), 0.5 * 1.2 * 8 * 0.14, 1e-15);
}

TEST(QuasiSteady, CoefficientSets) {
  const ForceCoefficients d = ForceCoefficients::Dickinson1999();
  // Dickinson et al. 1999 at α = 45°: C_L = 0.225 + 1.58 sin(2.13·45 − 7.2) ≈ 1.80.
  EXPECT_NEAR(d.CL(DegToRad(45)), 0.225 + 1.58 * std::sin(DegToRad(2.13 * 45 - 7.20)), 1e-12);
  EXPECT_NEAR(d.CD(DegToRad(90)), 1.92 - 1.55 * std::cos(DegToRad(2.04 * 90 - 9.82)), 1e-12);
  // The low-Re set is the fit to our revolving-plate CFD at the sample's Re (the samples are
  // in benchmarks/): it must reproduce every sample to within 0.03.
  const ForceCoefficients l = ForceCoefficients::LowRe();
  const nlohmann::json cfd = ReadJsonFile(test::SourceDir() / "benchmarks" /
                                          "qs_coefficients_re10.5_ar2.66.json");
  ASSERT_EQ(cfd["samples"].size(), 7u);
  for (const auto& x : cfd["samples"]) {
    const double a = DegToRad(x["alpha_deg"].get<double>());
    EXPECT_NEAR(l.CL(a), x["CL"].get<double>(), 0.03) << x.dump();
    EXPECT_NEAR(l.CD(a), x["CD"].get<double>(), 0.03) << x.dump();
  }
  EXPECT_EQ(ForceCoefficients::Select("auto", 10).name, l.name);
  EXPECT_EQ(ForceCoefficients::Select("auto", 150).name, d.name);
  EXPECT_THROW(ForceCoefficients::Select("no-such-set", 10), Error);
}

// A result with a non-finite number or a negative mean power is refused, naming it; so is a
// coefficient file whose drag goes negative.
TEST(QuasiSteady, NonPhysicalResultsAndCoefficientsAreRefusedByName) {
  AeroOptions o;
  o.cycles = 1;
  o.samples_per_cycle = 16;
  o.coefficients = "dickinson";
  o.include_body = false;
  const AeroResult good =
      MakeAeroBackend("quasi-steady")->Run(RevolvingRectangle(1.0, 0.3, 2000, DegToRad(40)), o,
                                           Progress());
  EXPECT_NO_THROW(good.CheckPhysical());
  auto expect_refused = [](const AeroResult& r, const std::string& expect) {
    try {
      r.CheckPhysical();
      ADD_FAILURE() << "accepted a result without '" << expect << "'";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(expect), std::string::npos) << e.what();
    }
  };
  AeroResult r = good;
  r.table.P_m_uW = -good.table.P_m_uW;
  expect_refused(r, "the mean mechanical power P_m is -");
  r = good;
  r.table.vertical_uN = std::nan("");
  expect_refused(r, "Table-1 vertical force is nan");
  r = good;
  r.history.total[3].power_uW = std::numeric_limits<double>::infinity();
  expect_refused(r, "the force or power at t/T = ");

  test::ScratchDir dir("qs_negative_drag");
  WriteJsonFile(dir / "c.json", {{"CL", {0, 1, 2, 0}}, {"CD", {0.5, 1, 2, 0}}});
  try {
    ForceCoefficients::Load(dir / "c.json");
    FAIL() << "accepted a negative drag coefficient";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("field 'CD' gives C_D = -0.5 at alpha = 0 deg"),
              std::string::npos)
        << e.what();
  }
}

TEST(QuasiSteady, RegistryErrors) {
  EXPECT_THROW(MakeAeroBackend("lattice"), Error);
  auto ns = MakeAeroBackend("ns");
  try {
    ns->Run(AeroCase{}, AeroOptions{}, Progress());
    FAIL() << "ns should reject an empty case";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no kinematics"), std::string::npos) << e.what();
  }
  EXPECT_THROW(PresetFromName("medium"), Error);
}

}  // namespace
}  // namespace wingbeat::aero
