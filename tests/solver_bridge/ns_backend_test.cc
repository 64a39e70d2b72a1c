// The "ns" aero backend (solver_bridge/ns_backend.h) on the sample's analysed kinematics, on a
// tiny grid for a fraction of a wingbeat (seconds): finite forces, mirror symmetry of the two
// wings for mirror-symmetric kinematics, the physical-unit conversion (ρU²c̄², ρU³c̄², linear in
// ρ at fixed Re), the AeroResult structure the QS backend fills, the grid warning, bad input.
// PETSc is initialised by the backend itself (once per process).

#include <cmath>
#include <cstdlib>

#include <gtest/gtest.h>

#include "core/analysis.h"
#include "core/error.h"
#include "core/morphology.h"
#include "core/truth_io.h"
#include "solver_bridge/aero.h"
#include "solver_bridge/ns_backend.h"
#include "synth/kinematics_model.h"
#include "tests/solver_bridge/sample_analysis.h"
#include "tests/test_support.h"

namespace wingbeat::aero {
namespace {

using test::SampleAnalysis;

// The sample's case made exactly mirror-symmetric about the x–z plane: the left wing takes the
// right wing's angles and bending, the body has no sideways motion, roll or yaw.
AeroCase SymmetricSampleCase() {
  AeroCase c = CaseFromAnalysis(SampleAnalysis());
  const KinematicsFn base = c.kinematics;
  c.kinematics = [base](double t) {
    KinematicState s = base(t);
    s.wings[1] = s.wings[0];
    s.body.position_mm.y() = 0;
    s.body.velocity_mm_s.y() = 0;
    Eigen::Vector3d xb = s.body.lab_from_body.col(0);
    xb.y() = 0;
    xb.normalize();
    const Eigen::Vector3d yb = Eigen::Vector3d::UnitY();
    s.body.lab_from_body.col(0) = xb;
    s.body.lab_from_body.col(1) = yb;
    s.body.lab_from_body.col(2) = xb.cross(yb);
    return s;
  };
  c.body_velocity_mm_s.y() = 0;
  return c;
}

// h = c̄/2, far field 2 c̄, 8 % of a wingbeat: ~10 steps on a few thousand cells.
NsOptions Tiny() {
  NsOptions o;
  o.h = 0.5;
  o.far = 2;
  o.ratio = 1.5;
  o.margin = 0.5;
  o.cycles = 0.08;
  o.samples_per_cycle = 100;
  return o;
}

TEST(NsBackend, SampleRunsWithFiniteMirrorSymmetricForcesAndUnitsScaleWithRho) {
  const AeroCase c = SymmetricSampleCase();
  NsRunInfo info;
  const AeroResult r = RunNs(c, Tiny(), Progress(), &info);
  std::printf("ns tiny: %s, %d steps, %.1f s; mean vertical R %.4f L %.4f uN, power %.4f uW\n",
              info.grid.c_str(), info.steps, r.seconds, r.wings[0].vertical_uN(),
              r.wings[1].vertical_uN(), r.wings_sum.power_uW);
  ASSERT_GT(info.steps, 3);
  ASSERT_EQ(r.history.t_s.size(), 8u);  // 0.08 × 100 samples
  EXPECT_EQ(r.backend, "ns");
  // Finite, and not all zero: the wings push on the air.
  double fmax = 0;
  for (const auto& part : {r.history.wings[0], r.history.wings[1], r.history.body, r.history.total})
    for (const ForceSample& f : part) {
      ASSERT_TRUE(f.force_uN.allFinite() && f.pressure_uN.allFinite() &&
                  f.viscous_uN.allFinite() && std::isfinite(f.power_uW));
      fmax = std::max(fmax, f.force_uN.norm());
    }
  ASSERT_GT(fmax, 1e-3);  // µN; the weight is ~0.2 µN
  // Mirror symmetry about y = 0 (symmetric grid, kinematics and body): F_L = (Fx, −Fy, Fz),
  // equal power. Tolerance 1e-3 of the peak force: the iterative solves (rtol 1e-7–1e-8) and
  // the level-set classification are the only asymmetry.
  for (size_t i = 0; i < r.history.t_s.size(); ++i) {
    const ForceSample &a = r.history.wings[0][i], &b = r.history.wings[1][i];
    EXPECT_NEAR(a.force_uN.x(), b.force_uN.x(), 1e-3 * fmax) << i;
    EXPECT_NEAR(a.force_uN.y(), -b.force_uN.y(), 1e-3 * fmax) << i;
    EXPECT_NEAR(a.force_uN.z(), b.force_uN.z(), 1e-3 * fmax) << i;
    EXPECT_NEAR(a.power_uW, b.power_uW, 1e-3 * std::abs(a.power_uW) + 1e-6) << i;
    // Parts add up: total = pressure + viscous (per wing, as the QS result).
    EXPECT_LT((a.force_uN - a.pressure_uN - a.viscous_uN).norm(), 1e-9 * fmax + 1e-12);
    // Total = wings + body.
    const Eigen::Vector3d sum = a.force_uN + b.force_uN + r.history.body[i].force_uN;
    EXPECT_LT((r.history.total[i].force_uN - sum).norm(), 1e-9 * fmax + 1e-12);
  }
  // Physical units: the solver's unit force ρU²c̄² and power ρU³c̄², in µN / µW.
  const double U = c.reference_velocity_m_s, cm = 1e-3 * c.mean_chord_mm;
  EXPECT_NEAR(info.force_unit_uN, 1e6 * c.rho_kg_m3 * U * U * cm * cm, 1e-12 * info.force_unit_uN);
  EXPECT_NEAR(info.power_unit_uW, info.force_unit_uN * U, 1e-12 * info.power_unit_uW);
  // The QS result's scales and reference numbers are filled the same way.
  EXPECT_DOUBLE_EQ(r.force_scale_uN, c.ForceScaleUN());
  EXPECT_DOUBLE_EQ(r.power_scale_uW, c.PowerScaleUW());
  EXPECT_DOUBLE_EQ(r.reynolds, c.reynolds);
  EXPECT_DOUBLE_EQ(r.frequency_hz, c.frequency_hz);
  EXPECT_NEAR(r.table.vertical_uN, r.wings_sum.vertical_uN(), 1e-12);
  EXPECT_NEAR(r.table.P_m_uW, r.wings_sum.power_uW, 1e-12);
  double vs = 0;
  for (const Phase& p : r.phases) vs += p.vertical_share;
  EXPECT_NEAR(vs, 1.0, 1e-9);
  // The clap: without contact the sample's surfaces would cross the midplane by ≈ 0.14 c̄
  // during t/T 0.42–0.54; with it the mirror-image wings' closest points are the gap apart.
  EXPECT_GT(info.wing_crossing_max, 0.1);
  EXPECT_LT(info.wing_crossing_max, 0.2);
  EXPECT_GT(info.wing_crossing_t_over_T[0], 0.35);
  EXPECT_LT(info.wing_crossing_t_over_T[1], 0.6);
  EXPECT_NEAR(info.wing_gap_min, c.clap_gap_c, 1e-6);
  // The coarse grid is flagged.
  bool warned = false;
  for (const auto& w : r.warnings) warned |= w.find("cells per mean chord") != std::string::npos;
  EXPECT_TRUE(warned);

  // Same flow (Re fixed by ν, not ρ) with twice the density: every force and power doubles.
  AeroCase c2 = c;
  c2.rho_kg_m3 *= 2;
  const AeroResult r2 = RunNs(c2, Tiny(), Progress());
  ASSERT_EQ(r2.history.t_s.size(), r.history.t_s.size());
  for (size_t i = 0; i < r.history.t_s.size(); ++i) {
    EXPECT_LT((r2.history.total[i].force_uN - 2 * r.history.total[i].force_uN).norm(),
              1e-6 * fmax);
    EXPECT_NEAR(r2.history.wings[0][i].power_uW, 2 * r.history.wings[0][i].power_uW,
                1e-6 * std::abs(r.history.wings[0][i].power_uW) + 1e-9);
  }
}

// The steady revolving case (§4.3) immerses the right wing only: the left's forces are zero,
// the right's finite, and there is no gap between wings to report.
// With a fore/hindwing boundary (§6b) the wings' forces are split per part: resolved, the
// hindwing's share finite and a real fraction of the wing's (not 0, not all), and mirror
// symmetric like the wings themselves. The split's identity (the parts add up to the plate's
// force) is NsSharpPlate.ForcesSplitIntoThePlatesParts.
TEST(NsBackend, ForcesArePerPartWithAHindwingBoundary) {
  AeroCase c = SymmetricSampleCase();
  c.morphology.hindwing_boundary = synth::DefaultHindwingBoundary(c.morphology.wing);
  const AeroResult r = RunNs(c, Tiny(), Progress());
  EXPECT_TRUE(r.parts_resolved);
  double hind = 0, whole = 0, fmax = 0;
  for (const ForceSample& f : r.history.wings[0]) fmax = std::max(fmax, f.force_uN.norm());
  for (size_t i = 0; i < r.history.t_s.size(); ++i) {
    const ForceSample &a = r.history.wings[0][i], &b = r.history.wings[1][i];
    ASSERT_TRUE(a.hindwing_force_uN.allFinite() && std::isfinite(a.hindwing_power_uW));
    EXPECT_NEAR(a.hindwing_force_uN.x(), b.hindwing_force_uN.x(), 1e-3 * fmax) << i;
    EXPECT_NEAR(a.hindwing_force_uN.y(), -b.hindwing_force_uN.y(), 1e-3 * fmax) << i;
    EXPECT_NEAR(a.hindwing_force_uN.z(), b.hindwing_force_uN.z(), 1e-3 * fmax) << i;
    hind += a.hindwing_force_uN.norm();
    whole += a.force_uN.norm();
  }
  EXPECT_GT(hind, 0.05 * whole);
  EXPECT_LT(hind, 0.95 * whole);
  // The slab model does not split its forcing: the parts are not reported.
  NsOptions slab = Tiny();
  slab.plate_model = "slab";
  slab.cycles = 0.02;
  EXPECT_FALSE(RunNs(c, slab, Progress()).parts_resolved);
}

TEST(NsBackend, RevolvingCaseImmersesOneWing) {
  const AeroCase c = SymmetricSampleCase();
  const AeroCase rv = RevolvingCase(c, InstantAtR2(c, Side::kRight, 0.12 * c.Period()));
  NsOptions o = Tiny();
  o.include_body = false;
  NsRunInfo info;
  const AeroResult r = RunNs(rv, o, Progress(), &info);
  ASSERT_FALSE(r.history.t_s.empty());
  double fmax = 0;
  for (size_t i = 0; i < r.history.t_s.size(); ++i) {
    ASSERT_TRUE(r.history.wings[0][i].force_uN.allFinite());
    fmax = std::max(fmax, r.history.wings[0][i].force_uN.norm());
    EXPECT_EQ(r.history.wings[1][i].force_uN.norm(), 0.0) << i;
    EXPECT_EQ(r.history.wings[1][i].power_uW, 0.0) << i;
    EXPECT_LT((r.history.total[i].force_uN - r.history.wings[0][i].force_uN).norm(), 1e-12);
  }
  EXPECT_GT(fmax, 1e-3);
  EXPECT_TRUE(std::isnan(info.wing_gap_min));
}

// The outflow below the insect is run in mirrored coordinates (z → −z, ns_backend.h); early in
// the stroke the far boundary hardly matters, so the closed box (no mirroring) must give nearly
// the same forces: a wrong sign in the mapping would flip the vertical force.
TEST(NsBackend, MirroredOutflowRunMatchesTheClosedBoxEarlyOn) {
  const AeroCase c = SymmetricSampleCase();
  NsOptions o = Tiny();
  o.include_body = false;
  const AeroResult a = RunNs(c, o, Progress());
  o.outflow_below = false;
  const AeroResult b = RunNs(c, o, Progress());
  ASSERT_EQ(a.history.t_s.size(), b.history.t_s.size());
  const Eigen::Vector3d fa = a.wings_sum.force_uN, fb = b.wings_sum.force_uN;
  std::printf("outflow below %.4f %.4f %.4f, closed box %.4f %.4f %.4f uN\n", fa.x(), fa.y(),
              fa.z(), fb.x(), fb.y(), fb.z());
  EXPECT_LT((fa - fb).norm(), 0.02 * fb.norm());  // measured 0.03 % apart
  EXPECT_NEAR(a.wings_sum.power_uW, b.wings_sum.power_uW, 0.02 * std::abs(b.wings_sum.power_uW));
}

// Grid sequencing (NsOptions::warm_cycles): the first wingbeat on a 2× coarser grid, the
// second on the run's own grid, continued from the coarser one's flow at t = T (its clock, the
// wings' phase and the cycle bookkeeping carry over).
TEST(NsBackend, WarmCyclesRunOnACoarserGridAndHandOverTheFlow) {
  const AeroCase c = SymmetricSampleCase();
  NsOptions o = Tiny();
  o.include_body = false;
  o.cycles = 2;
  o.warm_cycles = 1;
  NsRunInfo info;
  const AeroResult r = RunNs(c, o, Progress(), &info);
  EXPECT_EQ(info.warm_cycles, 1);
  EXPECT_DOUBLE_EQ(info.warm_h, 2 * o.h);
  EXPECT_LT(8 * info.warm_cells, 2 * info.cells);  // ~1/8 of the cells (rounded boxes)
  EXPECT_GT(info.warm_steps, 10);
  ASSERT_EQ(info.cycle_vertical_uN.size(), 2u);
  for (double v : info.cycle_vertical_uN) EXPECT_TRUE(std::isfinite(v));
  // The analysed wingbeat is the second, on this grid.
  ASSERT_EQ(r.history.t_over_T.size(), size_t(o.samples_per_cycle));
  EXPECT_NEAR(r.history.t_s.front(), c.Period(), 1e-9 * c.Period());
  for (const ForceSample& f : r.history.total) ASSERT_TRUE(f.force_uN.allFinite());
  EXPECT_GT(r.wings_sum.force_uN.norm(), 1e-3);
  // One wingbeat on the final grid is no periodicity check: said so.
  bool warned = false;
  for (const std::string& w : r.warnings)
    warned |= w.find("one wingbeat on the final grid") != std::string::npos;
  EXPECT_TRUE(warned);
  // Bad options are named.
  o.warm_cycles = 2;
  EXPECT_THROW(RunNs(c, o, Progress()), Error);
}

TEST(NsBackend, PresetsAndTheCellsPerChordThreshold) {
  AeroOptions a;
  a.preset = Preset::kQuick;
  EXPECT_NEAR(NsPresetOptions(a).h, 1.0 / 3, 1e-12);
  EXPECT_GE(NsPresetOptions(a).far, 20.0);  // far field ≥ 20 c̄ for every preset
  a.preset = Preset::kFine;
  a.cycles = 7;
  EXPECT_LT(NsPresetOptions(a).h, 1.0 / 8);
  EXPECT_EQ(NsPresetOptions(a).cycles, 7);
  EXPECT_EQ(NsPresetOptions(a).warm_cycles, 3);  // the fine preset's, two left on its grid
  a.cycles = 3;
  EXPECT_EQ(NsPresetOptions(a).warm_cycles, 1);
  a.cycles = 1;  // one wingbeat from rest (grid studies)
  EXPECT_EQ(NsPresetOptions(a).warm_cycles, 0);
  a.warm_cycles = 0;
  a.cycles = 7;
  EXPECT_EQ(NsPresetOptions(a).warm_cycles, 0);
  a.warm_cycles = -1;
  a.preset = Preset::kQuick;
  a.cycles = 0;
  EXPECT_EQ(NsPresetOptions(a).warm_cycles, 0);  // quick: from rest
  a.preset = Preset::kFine;
  a.cycles = 7;
  EXPECT_GE(NsPresetOptions(a).far, 20.0);
  // A grid study's overrides.
  a.cells_per_chord = 7;
  a.stretch_ratio = 1.1;
  a.cfl = 0.3;
  EXPECT_NEAR(NsPresetOptions(a).h, 1.0 / 7, 1e-12);
  EXPECT_EQ(NsPresetOptions(a).ratio, 1.1);
  EXPECT_EQ(NsPresetOptions(a).cfl, 0.3);
  // ≥ 8 cells per chord at low Re; 3 cells across δ ≈ 5 c̄/√Re (0.6 √Re) at high Re.
  EXPECT_DOUBLE_EQ(NsMinCellsPerChord(10), 8.0);
  EXPECT_NEAR(NsMinCellsPerChord(10000), 60.0, 1e-9);
}

TEST(NsBackend, BadInputIsAClearError) {
  auto expect_error = [](const AeroCase& c, const NsOptions& o, const char* needle) {
    try {
      RunNs(c, o, Progress());
      ADD_FAILURE() << "expected an error containing '" << needle << "'";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error(AeroCase{}, Tiny(), "no kinematics");
  AeroCase c = SymmetricSampleCase();
  c.origin = "kin.json";
  AeroCase bad = c;
  bad.frequency_hz = 0;
  expect_error(bad, Tiny(), "frequency_hz");
  bad = c;
  bad.clap_gap_c = std::nan("");
  expect_error(bad, Tiny(), "clap_gap_c");
  NsOptions o = Tiny();
  o.h = 0;
  expect_error(c, o, "h > 0");
  // Kinematics that go NaN for the left wing: the mesh check names the wing and the case.
  AeroCase nan_case = c;
  const KinematicsFn base = c.kinematics;
  nan_case.kinematics = [base](double t) {
    KinematicState s = base(t);
    s.wings[1].psi = std::nan("");
    return s;
  };
  expect_error(nan_case, Tiny(), "left wing");
  expect_error(nan_case, Tiny(), "kin.json");
  // Through the registry.
  EXPECT_THROW(MakeAeroBackend("ns")->Run(AeroCase{}, AeroOptions{}, Progress()), Error);
}

}  // namespace
}  // namespace wingbeat::aero
