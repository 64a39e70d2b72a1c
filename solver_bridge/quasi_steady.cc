// The quasi-steady blade-element backend. Each wing is cut into spanwise strips (ξ, width dξ,
// chord c(ξ) from the planform, pitch axis at η = 0, leading edge at η_min); per strip, with
// the velocity v of its mid-chord point (lab frame, so flapping, bending and the body's
// translation all enter; the air is at rest), the local span tangent s = unit(e_r + d'(ξ) e_w),
// the normal n = unit(e_c × s) and v⊥ = v − (v·s) s, V = |v⊥|:
//   translational   dF_t = ½ ρ V² c dξ (C_L(α) L̂ − C_D(α) v̂⊥),  α = acos(|v̂⊥·e_c|) ∈ [0, 90°],
//                   L̂ ⟂ v⊥ and s, on the side opposite to the normal velocity v⊥·n;
//   rotational      dF_r = −π ρ V c w₃₄ dξ n, w₃₄ = n·(v(¾ chord) − v(pitch axis)), i.e.
//                   C_rot ρ V ω c² with C_rot = π(¾ − x̂₀) (Sane & Dickinson 2002);
//   added mass      dF_a = −(π/4) ρ c² dξ (d/dt (v·n)) n (flat-plate estimate, Sane & Dickinson
//                   2002 / Ellington 1984; the normal acceleration of the mid-chord point).
// Pressure part = the normal components (all of dF_r, dF_a and dF_t·n n); viscous part = the
// tangential rest of dF_t (a zero-thickness plate: pressure acts normal, shear tangential).
// Power spent by the wing: P = −Σ dF · v (forces applied at mid-chord; no pitching moment).
// The hindwing fold (§6b): the linked wing is one plate, as above, with its hindwing as it is
// unfolded; the fold replaces the hindwing's own share by that of the hindwing as its own
// plate at γ, F = F_wing(γ = 0) − F_hind(0) + F_hind(γ), so γ = 0 is exactly the unfolded
// wing. The hindwing plate spans [η_b, η_max] with its pitch axis on the boundary, its span
// tangent and chord those of the folded surface, s = unit(∂x/∂ξ), ĉ = unit(x(η_max) − x(η_b)),
// n = unit(ĉ × s). Its share F_hind(γ) is the hindwing part reported; the forewing's the rest.
// Body: drag of the equivalent-volume sphere moving at the body velocity, White (1991):
//   C_D = 24/Re + 6/(1 + √Re) + 0.4.

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>

#include "core/error.h"
#include "core/geometry.h"
#include "solver_bridge/aero.h"
#include "solver_bridge/ns_backend.h"

namespace wingbeat::aero {
namespace {

struct Strip {
  double xi = 0, dxi = 0, lo = 0, hi = 0;  // mm
  bool hindwing = false;                   // the folded part behind the boundary (§6b)
  double axis = 0;                         // η of the pitch axis: 0, or the boundary's
  double Chord() const { return hi - lo; }
};

struct Frame {  // one wing at one instant
  Eigen::Vector3d base;
  WingAxes<double> ax;
  double dm = 0;
  HindwingFold<double> fold;
};

Frame FrameOf(const AeroCase& c, Side side, const KinematicState& s) {
  return {c.WingBaseAt(side, s), c.WingAxesAt(side, s), s.Wing(side).dm,
          c.morphology.Fold(s.Wing(side).gamma)};
}

Eigen::Vector3d Point(const AeroCase& c, const Frame& f, double xi, double eta) {
  return WingSurfacePoint<double>(f.base, f.ax, xi, eta, c.wing_length_mm, f.dm, f.fold);
}

// Spanwise strips at the midpoints of `strips_n` equal widths over the whole chord; with
// `hindwing_only`, the part of each behind the fore/hindwing boundary (§6b), none without one.
std::vector<Strip> MakeStrips(const AeroCase& c, int strips_n, bool hindwing_only = false) {
  const double R = c.wing_length_mm;
  const auto& hb = c.morphology.hindwing_boundary;
  std::vector<Strip> strips;
  if (hindwing_only && !hb) return strips;
  for (int j = 0; j < strips_n; ++j) {
    Strip s;
    s.xi = R * (j + 0.5) / strips_n;
    s.dxi = R / strips_n;
    if (!c.morphology.wing.ChordAt(s.xi, &s.lo, &s.hi) || !(s.hi > s.lo)) continue;
    if (hindwing_only) {
      const double eb = hb->EtaAt(s.xi);
      s.lo = std::clamp(eb, s.lo, s.hi);
      s.hindwing = true;
      s.axis = s.lo;
      if (!(s.hi > s.lo)) continue;
    }
    strips.push_back(s);
  }
  return strips;
}

// A plate's span tangent s, normal n = unit(ĉ × s) and chord direction ĉ in frame f. The
// forewing: s = unit(e_r + d'(ξ) e_w), ĉ = e_c; the folded hindwing: from its surface.
struct PlateAxes {
  Eigen::Vector3d s, n, chord;
};
PlateAxes AxesOf(const AeroCase& c, const Frame& f, const Strip& st) {
  const double e = 1e-6 * c.wing_length_mm;
  if (!st.hindwing) {
    const double slope = (BendingDisplacement(st.xi + e, c.wing_length_mm, f.dm) -
                          BendingDisplacement(st.xi - e, c.wing_length_mm, f.dm)) /
                         (2 * e);
    const Eigen::Vector3d s = (f.ax.e_r + slope * f.ax.e_w).normalized();
    return {s, f.ax.e_c.cross(s).normalized(), f.ax.e_c};
  }
  const double mid = 0.5 * (st.lo + st.hi);
  const Eigen::Vector3d s = (Point(c, f, st.xi + e, mid) - Point(c, f, st.xi - e, mid)).normalized();
  const Eigen::Vector3d chord = (Point(c, f, st.xi, st.hi) - Point(c, f, st.xi, st.lo)).normalized();
  return {s, chord.cross(s).normalized(), chord};
}

class QuasiSteadyBackend : public AeroBackend {
 public:
  std::string Name() const override { return "quasi-steady"; }

  AeroResult Run(const AeroCase& c, const AeroOptions& o, const Progress& progress) override {
    const auto start = std::chrono::steady_clock::now();
    const ForceCoefficients coef = ForceCoefficients::Select(o.coefficients, c.reynolds);
    const int strips_n = o.preset == Preset::kQuick ? 20 : o.preset == Preset::kStandard ? 40 : 80;
    const int samples = o.samples_per_cycle > 0 ? o.samples_per_cycle
                        : o.preset == Preset::kQuick ? 200
                        : o.preset == Preset::kStandard ? 400 : 800;
    const int cycles = o.cycles > 0 ? o.cycles : 2;
    const double T = c.Period(), R = c.wing_length_mm;
    if (!(T > 0) || !(R > 0)) throw MakeError("aero: case '", c.name, "': no period or wing length");

    const std::vector<Strip> strips = MakeStrips(c, strips_n);
    if (strips.empty()) throw MakeError("aero: ", c.origin, ": morphology.wing: no chord found");
    const std::vector<Strip> hindwing_strips = MakeStrips(c, strips_n, true);

    AeroResult r = ResultFor(c, Name(), coef.name);
    r.cycles_run = cycles;
    r.parts_resolved = c.morphology.hindwing_boundary.has_value();
    if (o.include_body && c.morphology.body.ellipsoids.empty())
      r.warnings.push_back("morphology.body.ellipsoids: none; body drag D_b = 0");

    const double h = 1e-5 * T, H = 1e-3 * T;
    const double rho = c.rho_kg_m3;
    std::vector<Eigen::Vector3d> prev_mean;
    Eigen::Vector3d last_mean = Eigen::Vector3d::Zero(), before_mean = Eigen::Vector3d::Zero();
    for (int cyc = 0; cyc < cycles; ++cyc) {
      const bool analysed = cyc == cycles - 1;
      // Earlier cycles only feed the cycle-to-cycle change: fewer samples suffice.
      const int ns = analysed ? samples : std::max(50, samples / 4);
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (int i = 0; i < ns; ++i) {
        if (progress.StopRequested()) throw Error("aero: stopped");
        const double t = cyc * T + T * i / ns;
        ForceSample wing_f[2];
        for (int w = 0; w < 2; ++w) {
          const Side side = w == 0 ? Side::kRight : Side::kLeft;
          if (c.HasWing(side))
            wing_f[w] = WingForces(c, coef, side, strips, hindwing_strips, t, h, H, rho);
        }
        mean += (wing_f[0].force_uN + wing_f[1].force_uN) / ns;
        if (analysed) {
          ForceSample body = o.include_body ? BodyForce(c, t) : ForceSample{};
          ForceSample total;
          for (const ForceSample* f : {&wing_f[0], &wing_f[1], &body}) {
            total.force_uN += f->force_uN;
            total.pressure_uN += f->pressure_uN;
            total.viscous_uN += f->viscous_uN;
            total.added_mass_uN += f->added_mass_uN;
            total.power_uW += f->power_uW;
          }
          total.lift_uN = wing_f[0].lift_uN + wing_f[1].lift_uN;
          total.drag_uN = wing_f[0].drag_uN + wing_f[1].drag_uN;
          r.history.t_s.push_back(t);
          r.history.t_over_T.push_back(double(i) / ns);
          r.history.wings[0].push_back(wing_f[0]);
          r.history.wings[1].push_back(wing_f[1]);
          r.history.body.push_back(body);
          r.history.total.push_back(total);
        }
        progress.Report(long(cyc) * samples + i + 1, long(cycles) * samples, "quasi-steady");
      }
      before_mean = last_mean;
      last_mean = mean;
    }
    r.cycle_change =
        cycles >= 2 && last_mean.norm() > 0 ? (last_mean - before_mean).norm() / last_mean.norm()
                                            : 0.0;
    Summarise(c, &r);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
  }

  // One wing's blade-element forces at t (also FlatPlateAddedMassUN's added-mass term): the
  // linked wing unfolded, and with a fold the hindwing's share at γ in place of its share at 0.
  static ForceSample WingForces(const AeroCase& c, const ForceCoefficients& coef, Side side,
                                const std::vector<Strip>& strips,
                                const std::vector<Strip>& hindwing_strips, double t, double h,
                                double H, double rho) {
    const Frames flat = FramesAt(c, side, t, h, H, true);
    ForceSample out;
    AddStripForces(c, coef, strips, flat, h, H, rho, &out);
    if (!hindwing_strips.empty()) {
      ForceSample folded, unfolded;
      AddStripForces(c, coef, hindwing_strips, FramesAt(c, side, t, h, H, false), h, H, rho, &folded);
      AddStripForces(c, coef, hindwing_strips, flat, h, H, rho, &unfolded);
      out.force_uN += folded.force_uN - unfolded.force_uN;
      out.pressure_uN += folded.pressure_uN - unfolded.pressure_uN;
      out.viscous_uN += folded.viscous_uN - unfolded.viscous_uN;
      out.added_mass_uN += folded.added_mass_uN - unfolded.added_mass_uN;
      out.power_uW += folded.power_uW - unfolded.power_uW;
      out.hindwing_force_uN = folded.force_uN;
      out.hindwing_power_uW = folded.power_uW;
    }
    // Velocity and angle of attack at r₂ (pitch axis point), lift and drag relative to it.
    const Eigen::Vector3d v2 = Velocity(c, flat, 1, c.r2_mm, 0.0, h);
    out.velocity_r2_mm_s = 1e3 * v2;
    const Eigen::Vector3d e_r = flat[1][1].ax.e_r;
    const Eigen::Vector3d v2p = v2 - v2.dot(e_r) * e_r;
    if (v2p.norm() > 0)
      out.alpha_r2_deg =
          RadToDeg(std::acos(std::min(1.0, std::abs(v2p.dot(flat[1][1].ax.e_c)) / v2p.norm())));
    LiftDrag(v2, &out);
    return out;
  }

  // Frames at t + {−H, 0, +H} and ±h around each (velocities by central differences);
  // `unfolded`: without the hindwing fold.
  using Frames = std::array<std::array<Frame, 3>, 3>;
  static Frames FramesAt(const AeroCase& c, Side side, double t, double h, double H, bool unfolded) {
    Frames f;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        f[a][b] = FrameOf(c, side, c.At(t + (a - 1) * H + (b - 1) * h));
        if (unfolded) f[a][b].fold = HindwingFold<double>::None();
      }
    return f;
  }

  // The velocity (m/s) of point (ξ, η) at the a-th of the three instants.
  static Eigen::Vector3d Velocity(const AeroCase& c, const Frames& f, int a, double xi, double eta,
                                  double h) {
    return 1e-3 * (Point(c, f[a][2], xi, eta) - Point(c, f[a][0], xi, eta)) / (2 * h);
  }

  // The strips' translational, rotational and added-mass forces and their power, added to out.
  static void AddStripForces(const AeroCase& c, const ForceCoefficients& coef,
                             const std::vector<Strip>& strips, const Frames& f, double h, double H,
                             double rho, ForceSample* out) {
    auto vel = [&](int a, double xi, double eta) { return Velocity(c, f, a, xi, eta, h); };
    for (const Strip& st : strips) {
      const double chord = 1e-3 * st.Chord(), dxi = 1e-3 * st.dxi;  // m
      const double mid = 0.5 * (st.lo + st.hi);
      const PlateAxes axes = AxesOf(c, f[1][1], st);
      const Eigen::Vector3d &s = axes.s, &n = axes.n, &e_c = axes.chord;
      const Eigen::Vector3d v = vel(1, st.xi, mid);
      const Eigen::Vector3d v_perp = v - v.dot(s) * s;
      const double V = v_perp.norm();
      Eigen::Vector3d f_t = Eigen::Vector3d::Zero(), f_r = Eigen::Vector3d::Zero();
      if (V > 1e-12) {
        const Eigen::Vector3d u = v_perp / V;
        const double alpha = std::acos(std::min(1.0, std::abs(u.dot(e_c))));
        Eigen::Vector3d lift_dir = s.cross(u).normalized();
        if (lift_dir.dot(n) * v_perp.dot(n) > 0) lift_dir = -lift_dir;
        const double q = 0.5 * rho * V * V * chord * dxi;
        f_t = q * (coef.CL(alpha) * lift_dir - coef.CD(alpha) * u);
        if (coef.c_rot < 0) {
          const double eta34 = st.lo + 0.75 * st.Chord();
          const double w34 = n.dot(vel(1, st.xi, eta34) - vel(1, st.xi, st.axis));
          f_r = -kPi * rho * V * chord * w34 * dxi * n;
        } else {
          const double omega = n.dot(vel(1, st.xi, st.hi) - vel(1, st.xi, st.lo)) / chord;
          f_r = -coef.c_rot * rho * V * chord * chord * omega * dxi * n;
        }
      }
      // Added mass: −(π/4) ρ c² dξ d(v·n)/dt n, the derivative over ±H.
      const double vn_m = AxesOf(c, f[0][1], st).n.dot(vel(0, st.xi, mid));
      const double vn_p = AxesOf(c, f[2][1], st).n.dot(vel(2, st.xi, mid));
      const Eigen::Vector3d f_a = -0.25 * kPi * rho * chord * chord * dxi *
                                  ((vn_p - vn_m) / (2 * H)) * n;
      const Eigen::Vector3d f_tn = f_t.dot(n) * n;
      const Eigen::Vector3d total = f_t + f_r + f_a;
      out->force_uN += 1e6 * total;
      out->pressure_uN += 1e6 * (f_tn + f_r + f_a);
      out->viscous_uN += 1e6 * (f_t - f_tn);
      out->added_mass_uN += 1e6 * f_a;
      out->power_uW -= 1e6 * total.dot(v);
    }
  }

  static ForceSample BodyForce(const AeroCase& c, double t) {
    ForceSample out;
    double volume = 0;  // mm³
    for (const Ellipsoid& e : c.morphology.body.ellipsoids)
      volume += 4.0 / 3.0 * kPi * e.semi_axes.prod();
    const Eigen::Vector3d v = 1e-3 * c.At(t).body.velocity_mm_s;  // m/s
    const double speed = v.norm();
    if (volume <= 0 || speed <= 0) return out;
    const double d = 1e-3 * std::cbrt(6 * volume / kPi);  // m
    const double re = speed * d / c.nu_m2_s;
    const double cd = 24 / re + 6 / (1 + std::sqrt(re)) + 0.4;
    const Eigen::Vector3d f = -0.5 * c.rho_kg_m3 * speed * speed * 0.25 * kPi * d * d * cd *
                              (v / speed);
    out.force_uN = 1e6 * f;
    out.pressure_uN = out.force_uN / 3;  // Stokes: one third pressure, two thirds friction
    out.viscous_uN = 2 * out.force_uN / 3;
    out.drag_uN = 1e6 * f.norm();
    out.power_uW = -1e6 * f.dot(v);
    return out;
  }
};

class NsBackend : public AeroBackend {
 public:
  std::string Name() const override { return "ns"; }
  // The bundled Navier-Stokes solver with the preset's grid (solver_bridge/ns_backend.h).
  AeroResult Run(const AeroCase& c, const AeroOptions& o, const Progress& progress) override {
    return RunNs(c, NsPresetOptions(o), progress);
  }
};

}  // namespace

std::unique_ptr<AeroBackend> MakeAeroBackend(const std::string& name) {
  if (name == "quasi-steady" || name == "qs") return std::make_unique<QuasiSteadyBackend>();
  if (name == "ns") return std::make_unique<NsBackend>();
  throw MakeError("aero: unknown backend '", name, "' (available: quasi-steady, ns)");
}

std::vector<std::string> AeroBackendNames() { return {"quasi-steady", "ns"}; }

Eigen::Vector3d FlatPlateAddedMassUN(const AeroCase& c, Side side, double t, int strips_n) {
  const double T = c.Period();
  const std::vector<Strip> strips = MakeStrips(c, strips_n);
  // The translational and rotational terms need coefficients; only the added mass is kept.
  const ForceCoefficients any = ForceCoefficients::LowRe();
  return QuasiSteadyBackend::WingForces(c, any, side, strips, MakeStrips(c, strips_n, true), t,
                                        1e-5 * T, 1e-3 * T, c.rho_kg_m3)
      .added_mass_uN;
}

}  // namespace wingbeat::aero
