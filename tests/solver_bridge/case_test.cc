// The aerodynamic case built from the analysis of the sample recording's ground truth: scales,
// wing meshes with bending, periodic kinematics, phases, the counterfactual cases, bad input.

#include <cmath>

#include <gtest/gtest.h>

#include "core/analysis.h"
#include "core/error.h"
#include "core/geometry.h"
#include "core/morphology.h"
#include "core/truth_io.h"
#include "solver_bridge/aero.h"
#include "tests/solver_bridge/sample_analysis.h"
#include "tests/test_support.h"

namespace wingbeat::aero {
namespace {

using test::SampleAnalysis;

const AeroCase& SampleCase() {
  static const AeroCase c = CaseFromAnalysis(SampleAnalysis());
  return c;
}

TEST(AeroCase, ScalesFollowTheAnalysis) {
  const AnalysisResult& a = SampleAnalysis();
  const AeroCase& c = SampleCase();
  // U = 2 Φ n r₂, Re = U c̄ / ν (CONVENTIONS §7), as the analysis computed them.
  EXPECT_NEAR(c.reference_velocity_m_s, a.numbers.reference_velocity_m_s,
              1e-3 * a.numbers.reference_velocity_m_s);
  EXPECT_NEAR(c.reynolds, a.numbers.reynolds, 1e-3 * a.numbers.reynolds);
  EXPECT_NEAR(c.reference_time_s, c.mean_chord_mm * 1e-3 / c.reference_velocity_m_s, 1e-12);
  // The seed's eq. 4.1 weight for an E. formosa-sized insect: about 0.2 µN.
  EXPECT_GT(c.weight_estimate_uN, 0.15);
  EXPECT_LT(c.weight_estimate_uN, 0.26);
}

TEST(AeroCase, KinematicsArePeriodicAndMatchTheSmoothSeries) {
  const AnalysisResult& a = SampleAnalysis();
  const AeroCase& c = SampleCase();
  const double T = c.Period();
  const KinematicState s0 = c.At(0.3 * T), s1 = c.At(1.3 * T);
  for (int w = 0; w < 2; ++w) {
    EXPECT_NEAR(s0.wings[w].phi, s1.wings[w].phi, 1e-9);
    EXPECT_NEAR(s0.wings[w].psi, s1.wings[w].psi, 1e-9);
  }
  // t = 0 is the foremost position: φ there is the cycle's maximum.
  double phi_max = -1e9;
  for (int i = 0; i < 200; ++i) phi_max = std::max(phi_max, c.At(T * i / 200).wings[0].phi);
  EXPECT_NEAR(c.At(0).wings[0].phi, phi_max, DegToRad(0.5));
  EXPECT_NEAR(RadToDeg(phi_max - c.At(T * 0.46).wings[0].phi), a.amplitude_deg.mean, 3.0);
  // The body translates at the analysed mean velocity (slow ascent: J > 0).
  EXPECT_NEAR(c.body_velocity_mm_s.norm(), a.body.velocity_mm_s.norm(), 1e-9);
  EXPECT_GT(c.body_velocity_mm_s.z(), 0);
}

TEST(AeroCase, WingMeshCarriesTheBendingAndItsVelocity) {
  const AeroCase& c = SampleCase();
  const double t = 0.12 * c.Period();
  const KinematicState s = c.At(t);
  const SurfaceMeshL m = c.WingSurface(Side::kRight, t, 10, 4);
  ASSERT_EQ(m.points_mm.size(), 11u * 5u);
  ASSERT_EQ(m.triangles.size(), 10u * 4u * 2u);
  const Eigen::Vector3d base = c.WingBaseAt(Side::kRight, s);
  const WingAxes<double> ax = c.WingAxesAt(Side::kRight, s);
  const double R = c.wing_length_mm, dm = s.wings[0].dm;
  EXPECT_GT(std::abs(dm), 0.02 * R);  // the sample bends during the rowing
  for (size_t i = 0; i < m.points_mm.size(); ++i) {
    const Eigen::Vector3d rel = m.points_mm[i] - base;
    const double xi = m.xi_eta_mm[i].x(), eta = m.xi_eta_mm[i].y();
    // Out-of-plane offset along e_w is the bending d(ξ) of CONVENTIONS §6.
    EXPECT_NEAR(rel.dot(ax.e_w), BendingDisplacement(xi, R, dm), 1e-9);
    EXPECT_NEAR(rel.dot(ax.e_c), eta, 1e-9);
    const Eigen::Vector3d v = c.WingPointVelocity(Side::kRight, t, xi, eta);
    EXPECT_LT((m.velocities_mm_s[i] - v).norm(), 1e-6 * v.norm() + 1e-9);
  }
  // Left wing mirrors the right in L's y (the sample's wings move symmetrically).
  const SurfaceMeshL l = c.WingSurface(Side::kLeft, t, 10, 4);
  for (size_t i = 0; i < m.points_mm.size(); i += 7) {
    EXPECT_NEAR(l.points_mm[i].y(), -m.points_mm[i].y(), 0.02 * R);
    EXPECT_NEAR(l.points_mm[i].z(), m.points_mm[i].z(), 0.02 * R);
  }
}

// The sample's truth (rigid plates with one bending mode) passes the wings through each other
// at the clap; the case's meshes hold them apart as real wings pressed together are.
// With a fore/hindwing boundary the mesh has a row of vertices on it, every other vertex is the
// §6b surface of core (folded by the case's γ), and no triangle has vertices on both sides of
// the fold; its velocities include the fold's rate.
TEST(AeroCase, WingMeshFoldsTheHindwingAboutTheBoundary) {
  AeroCase c = SampleCase();
  c.clap_gap_c = -1;  // no contact: the bare surface
  double lo = 0, hi = 0;
  ASSERT_TRUE(c.morphology.wing.ChordAt(0.5 * c.wing_length_mm, &lo, &hi));
  const double eb = lo + 0.6 * (hi - lo);
  HindwingBoundary hb;
  hb.a = Eigen::Vector2d(0.1 * c.wing_length_mm, eb);
  hb.b = Eigen::Vector2d(0.9 * c.wing_length_mm, eb + 0.02);
  c.morphology.hindwing_boundary = hb;
  const KinematicsFn base = c.kinematics;
  const double rate = 2000;  // rad/s
  c.kinematics = [base, rate](double t) {
    KinematicState k = base(t);
    for (WingState& w : k.wings) w.gamma = DegToRad(60) + rate * t, w.gamma_d = rate;
    return k;
  };
  const double t = 0.6 * c.Period();
  const int span = 12, chord = 6;
  for (Side side : {Side::kRight, Side::kLeft}) {
    const SurfaceMeshL m = c.WingSurface(side, t, span, chord);
    const KinematicState k = c.At(t);
    const HindwingFold<double> fold = c.morphology.Fold(k.Wing(side).gamma);
    std::vector<double> s(m.points_mm.size());
    for (size_t v = 0; v < m.points_mm.size(); ++v) {
      const Eigen::Vector2d& w = m.xi_eta_mm[v];
      const Eigen::Vector3d expect =
          WingSurfacePoint<double>(c.WingBaseAt(side, k), c.WingAxesAt(side, k), w.x(), w.y(),
                                   c.wing_length_mm, k.Wing(side).dm, fold);
      EXPECT_LT((m.points_mm[v] - expect).norm(), 1e-9) << "vertex " << v;
      s[v] = HindwingDistance<double>(hb.a, hb.b, w.x(), w.y());
    }
    // Where the boundary crosses a column's chord, one vertex of the column lies on it.
    std::vector<bool> crosses(size_t(span + 1), false);
    int crossed = 0;
    for (int i = 0; i <= span; ++i) {
      const int first = i * (chord + 1), last = first + chord;
      if (!(s[size_t(first)] < 0 && s[size_t(last)] > 0)) continue;
      crosses[size_t(i)] = true;
      ++crossed;
      int on = 0;
      for (int v = first; v <= last; ++v) on += std::abs(s[size_t(v)]) < 1e-9;
      EXPECT_EQ(on, 1) << "column " << i;
    }
    EXPECT_GE(crossed, span / 2);
    // A triangle straddles the fold only in a cell where the boundary leaves the planform.
    const double sliver = 1e-5 * c.mean_chord_mm;
    for (const auto& tri : m.triangles) {
      const double a = s[tri[0]], b = s[tri[1]], d = s[tri[2]];
      if (!(std::max({a, b, d}) > sliver && std::min({a, b, d}) < -sliver)) continue;
      const int i0 = std::min({tri[0], tri[1], tri[2]}) / (chord + 1);
      EXPECT_FALSE(crosses[size_t(i0)] && crosses[size_t(i0 + 1)]) << "cell of column " << i0;
    }
  }
  // A trailing-edge vertex moves with the fold: its velocity differs from the unfolding wing's
  // by about γ' times its distance from the boundary.
  AeroCase still = c;
  still.kinematics = [base](double tt) {
    KinematicState k = base(tt);
    for (WingState& w : k.wings) w.gamma = DegToRad(60);
    return k;
  };
  const SurfaceMeshL moving = c.WingSurface(Side::kRight, 0.0, span, chord);
  const SurfaceMeshL held = still.WingSurface(Side::kRight, 0.0, span, chord);
  const size_t te = size_t(span / 2 * (chord + 1) + chord);  // mid-span, trailing edge
  const double dist = HindwingDistance<double>(hb.a, hb.b, moving.xi_eta_mm[te].x(),
                                               moving.xi_eta_mm[te].y());
  EXPECT_NEAR((moving.velocities_mm_s[te] - held.velocities_mm_s[te]).norm(), rate * dist,
              0.01 * rate * dist);
}

TEST(AeroCase, WingMeshesDoNotCrossAtTheClap) {
  const AeroCase& c = SampleCase();
  const double T = c.Period(), cbar = c.mean_chord_mm;
  ASSERT_GT(c.clap_gap_c, 0);
  double deepest = 0, t_deepest = 0;
  for (int i = 0; i < 100; ++i) {
    const double d = c.WingCrossingDepthMm(Side::kRight, T * i / 100, 20, 8);
    if (d > deepest) deepest = d, t_deepest = i / 100.0;
  }
  // Without contact the surfaces would cross by ≈ 0.14 c̄ during the clap (t/T ≈ 0.42–0.54),
  // and not at all during the rowing.
  EXPECT_GT(deepest, 0.1 * cbar);
  EXPECT_GT(t_deepest, 0.35);
  EXPECT_LT(t_deepest, 0.6);
  EXPECT_EQ(c.WingCrossingDepthMm(Side::kRight, 0.1 * T, 20, 8), 0.0);
  const double t = t_deepest * T;
  const KinematicState s = c.At(t);
  const Eigen::Vector3d n = s.body.lab_from_body.col(1);  // toward the right wing
  for (Side side : {Side::kRight, Side::kLeft}) {
    const double own = side == Side::kRight ? 1 : -1;
    const SurfaceMeshL m = c.WingSurface(side, t, 20, 8);
    int flattened = 0;
    for (size_t k = 0; k < m.points_mm.size(); ++k) {
      const double d = own * n.dot(m.points_mm[k] - s.body.position_mm);
      EXPECT_GE(d, 0.5 * c.clap_gap_c * cbar - 1e-12);
      if (d < 0.5 * c.clap_gap_c * cbar + 1e-9) {
        ++flattened;
        // Pressed onto the midplane: it moves along it, with the body.
        EXPECT_NEAR(n.dot(m.velocities_mm_s[k] - s.body.velocity_mm_s), 0,
                    1e-4 * m.velocities_mm_s[k].norm() + 1e-6);
      } else {
        // Elsewhere the surface is the wing's own (bent) plate.
        const Eigen::Vector3d x =
            c.WingPoint(side, t, m.xi_eta_mm[k].x(), m.xi_eta_mm[k].y());
        EXPECT_LT((m.points_mm[k] - x).norm(), 1e-12);
      }
    }
    EXPECT_GT(flattened, 5);
  }
  // Off: the free surfaces, crossing.
  AeroCase free = c;
  free.clap_gap_c = -1;
  const SurfaceMeshL r = free.WingSurface(Side::kRight, t, 20, 8);
  double lowest = 1e300;
  for (const Eigen::Vector3d& x : r.points_mm) lowest = std::min(lowest, n.dot(x - s.body.position_mm));
  EXPECT_NEAR(-lowest, deepest, 1e-9);
}

TEST(AeroCase, PhasesComeFromTheKinematics) {
  const AeroCase& c = SampleCase();
  const std::vector<Phase> p = FindPhases(c);
  ASSERT_EQ(p.size(), 4u);
  EXPECT_EQ(p[0].name, "rowing");
  EXPECT_EQ(p[2].name, "fling");
  EXPECT_EQ(p[0].t0_over_T, 0.0);
  EXPECT_EQ(p[3].t1_over_T, 1.0);
  for (size_t k = 0; k + 1 < p.size(); ++k) EXPECT_EQ(p[k].t1_over_T, p[k + 1].t0_over_T);
  for (const Phase& q : p) EXPECT_GT(q.t1_over_T, q.t0_over_T) << q.name;
  // The seed's EF1: rowing t/T ≈ 0–0.2, fling ≈ 0.55–0.7; the sample is built like it.
  EXPECT_GT(p[0].t1_over_T, 0.12);
  EXPECT_LT(p[0].t1_over_T, 0.35);
  EXPECT_GT(p[2].t0_over_T, 0.45);
  EXPECT_LT(p[2].t1_over_T, 0.85);
}

TEST(AeroCase, CounterfactualCasesHaveTheStatedKinematics) {
  const AeroCase& c = SampleCase();
  const AeroCase h = NormalHoveringCase(c, 45);
  EXPECT_EQ(h.beta_rad, 0);
  EXPECT_EQ(h.frequency_hz, c.frequency_hz);
  EXPECT_EQ(h.reynolds, c.reynolds);
  const double T = h.Period();
  // Mid back sweep (t = T/4) and mid forth sweep (3T/4): α at r₂ = α_m, the wing horizontal.
  for (double u : {0.25, 0.75}) {
    const RevolvingSpec s = InstantAtR2(h, Side::kRight, u * T);
    EXPECT_NEAR(RadToDeg(s.alpha_rad), 45.0, 1e-3) << u;
    EXPECT_NEAR(h.At(u * T).wings[0].theta, 0.0, 1e-12);
  }
  // Stroke amplitude Φ kept.
  double lo = 1e9, hi = -1e9;
  for (int i = 0; i < 400; ++i) {
    const double phi = h.At(T * i / 400).wings[0].phi;
    lo = std::min(lo, phi);
    hi = std::max(hi, phi);
  }
  EXPECT_NEAR(hi - lo, c.amplitude_rad, 1e-4);
  // Symmetric about the lateral axis, so the horizontal wings never reach each other (the
  // recorded mean φ, −35°, would take them past −90°, through each other behind the body).
  EXPECT_NEAR(hi + lo, 0.0, 1e-4);
  for (int i = 0; i < 64; ++i)
    EXPECT_EQ(h.WingCrossingDepthMm(Side::kRight, T * i / 64), 0.0) << i;
  AeroCase wide = c;
  wide.amplitude_rad = DegToRad(185);
  EXPECT_THROW(NormalHoveringCase(wide, 45), Error);
  // The steady revolving case reproduces the instant's speed and angle of attack at r₂.
  const RevolvingSpec inst = InstantAtR2(c, Side::kRight, 0.12 * c.Period());
  const AeroCase rv = RevolvingCase(c, inst);
  const RevolvingSpec back = InstantAtR2(rv, Side::kRight, 0.3 * rv.Period());
  EXPECT_NEAR(back.speed_r2_m_s, inst.speed_r2_m_s, 1e-6 * inst.speed_r2_m_s);
  EXPECT_NEAR(back.alpha_rad, inst.alpha_rad, 1e-6);
  // It revolves one wing: two mirror images turning a full revolution would pass through each
  // other at φ = ±90°. The lone wing crosses the midplane freely (no clap contact): half a
  // revolution on, its mesh is the plain bent plate.
  EXPECT_TRUE(rv.HasWing(Side::kRight));
  EXPECT_FALSE(rv.HasWing(Side::kLeft));
  const double t_half = 0.5 * rv.Period();
  EXPECT_GT(rv.WingCrossingDepthMm(Side::kRight, t_half), 0.5 * rv.wing_length_mm);
  const SurfaceMeshL m = rv.WingSurface(Side::kRight, t_half);
  for (size_t k = 0; k < m.points_mm.size(); ++k)
    EXPECT_LT((m.points_mm[k] - rv.WingPoint(Side::kRight, t_half, m.xi_eta_mm[k].x(),
                                             m.xi_eta_mm[k].y())).norm(), 1e-9) << k;
  AeroOptions qo;
  qo.cycles = 1;
  qo.samples_per_cycle = 8;
  qo.include_body = false;
  const AeroResult qr = MakeAeroBackend("qs")->Run(rv, qo, Progress());
  for (size_t i = 0; i < qr.history.t_s.size(); ++i) {
    EXPECT_GT(qr.history.wings[0][i].force_uN.norm(), 0) << i;
    EXPECT_EQ(qr.history.wings[1][i].force_uN.norm(), 0) << i;
  }
  EXPECT_THROW(NormalHoveringCase(c, 95), Error);
}

TEST(AeroCase, BadInputIsNamed) {
  AnalysisResult a = SampleAnalysis();
  a.morphology.wing = Planform();
  try {
    CaseFromAnalysis(a);
    FAIL() << "no morphology accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("morphology.wing"), std::string::npos) << e.what();
  }
  AnalysisResult b = SampleAnalysis();
  b.wings[1].wingbeats.clear();
  EXPECT_THROW(CaseFromAnalysis(b), Error);
  // Many gaps: the case still builds (the smooth series bridge them) and says so.
  AnalysisResult g = SampleAnalysis();
  for (size_t i = 0; i < g.valid.size(); i += 3) g.valid[i] = false;
  const AeroCase cg = CaseFromAnalysis(g);
  ASSERT_FALSE(cg.warnings.empty());
  EXPECT_NE(cg.warnings[0].find("gaps"), std::string::npos);
}

}  // namespace
}  // namespace wingbeat::aero
