// The "ns" aero backend (see ns_backend.h for the frame, units and grid).

#include "solver_bridge/ns_backend.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <utility>

#include <petscsys.h>

#include "core/error.h"
#include "core/geometry.h"
#include "solver_bridge/ns/field_sampler.h"
#include "solver_bridge/ns/immersed_boundary.h"
#include "solver_bridge/ns/motion.h"
#include "solver_bridge/ns/plate.h"
#include "solver_bridge/ns/solver.h"

namespace wingbeat::aero {
namespace {

// PETSc initialised by this backend (the CLI's aero command and bridge tests do not), finalised
// at process exit. PETSc cannot be initialised again after a PetscFinalize.
class PetscOwner {
 public:
  PetscOwner() {
    if (PetscInitializeNoArguments() != 0) throw Error("aero --backend ns: PETSc failed to initialise");
  }
  ~PetscOwner() { PetscFinalize(); }
};

Side SideOf(int w) { return w == 0 ? Side::kRight : Side::kLeft; }
const char* WingName(int w) { return w == 0 ? "right wing" : "left wing"; }

}  // namespace

void EnsurePetsc() {
  PetscBool init = PETSC_FALSE, fin = PETSC_FALSE;
  PetscInitialized(&init);
  PetscFinalized(&fin);
  if (init) return;
  if (fin) throw Error("aero --backend ns: PETSc was already finalised in this process");
  static PetscOwner owner;
}

bool NsIsRootRank() {
  EnsurePetsc();
  int rank = 0;
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
  return rank == 0;
}

NsOptions NsPresetOptions(const AeroOptions& o) {
  NsOptions n;
  switch (o.preset) {
    case Preset::kQuick: n.h = 1.0 / 3, n.ratio = 1.3, n.cycles = 3, n.samples_per_cycle = 200; break;
    case Preset::kStandard:
      n.h = 1.0 / 6, n.ratio = 1.2, n.warm_cycles = 3, n.cycles = 5, n.samples_per_cycle = 400;
      break;
    case Preset::kFine:
      n.h = 1.0 / 10, n.ratio = 1.15, n.warm_cycles = 3, n.cycles = 5, n.samples_per_cycle = 800;
      break;
  }
  if (o.cycles > 0) {
    n.cycles = o.cycles;
    n.warm_cycles = std::max(0, std::min(n.warm_cycles, o.cycles - 2));
  }
  if (o.warm_cycles >= 0) n.warm_cycles = o.warm_cycles;
  if (o.samples_per_cycle > 0) n.samples_per_cycle = o.samples_per_cycle;
  if (o.cells_per_chord > 0) n.h = 1.0 / o.cells_per_chord;
  if (o.stretch_ratio >= 1) n.ratio = o.stretch_ratio;
  if (o.cfl > 0) n.cfl = o.cfl;
  n.include_body = o.include_body;
  n.plate_model = o.plate_model;
  return n;
}

double NsMinCellsPerChord(double reynolds) {
  return std::max(8.0, 0.6 * std::sqrt(std::max(reynolds, 0.0)));
}

AeroResult RunNs(const AeroCase& c, const NsOptions& o, const Progress& progress,
                 NsRunInfo* info_out) {
  const auto start = std::chrono::steady_clock::now();
  const std::string who = "aero --backend ns: case '" + c.name + "'" +
                          (c.origin.empty() ? std::string() : " (" + c.origin + ")");
  // Bad input first: the case's scales and the options.
  if (!c.kinematics) throw MakeError(who, ": no kinematics");
  if (!(c.frequency_hz > 0) || !std::isfinite(c.frequency_hz))
    throw MakeError(who, ": frequency_hz must be positive, got ", c.frequency_hz);
  if (!(c.mean_chord_mm > 0) || !(c.wing_length_mm > 0) || !(c.r2_mm > 0))
    throw MakeError(who, ": mean_chord_mm, wing_length_mm and r2_mm must be positive (got ",
                    c.mean_chord_mm, ", ", c.wing_length_mm, ", ", c.r2_mm, ")");
  if (!(c.reference_velocity_m_s > 0) || !(c.reference_time_s > 0) || !(c.reynolds > 0))
    throw MakeError(who, ": reference_velocity_m_s, reference_time_s and reynolds must be "
                    "positive (got ", c.reference_velocity_m_s, ", ", c.reference_time_s, ", ",
                    c.reynolds, ")");
  if (!(c.rho_kg_m3 > 0)) throw MakeError(who, ": rho_kg_m3 must be positive, got ", c.rho_kg_m3);
  if (!(c.clap_gap_c < 0.5))  // NaN fails too; negative is "no contact"
    throw MakeError(who, ": clap_gap_c must be below 0.5 mean chords (negative: no contact), got ",
                    c.clap_gap_c);
  if (!(o.h > 0) || !(o.far >= 0) || !(o.ratio >= 1) || !(o.cfl > 0) || !(o.cycles > 0) ||
      !(o.margin >= 0))
    throw MakeError(who, ": options need h > 0, far >= 0, ratio >= 1, cfl > 0, cycles > 0, "
                    "margin >= 0 (got h ", o.h, ", far ", o.far, ", ratio ", o.ratio, ", cfl ",
                    o.cfl, ", cycles ", o.cycles, ", margin ", o.margin, ")");
  EnsurePetsc();

  const double L = c.LengthScaleMm();     // mm per unit length
  const double Umm = c.VelocityScaleMmS();  // mm/s per unit velocity
  const double tref = c.reference_time_s;   // s per unit time
  const double T = c.Period(), Tstar = T / tref;
  // Force and power units of the solver: ρU²c̄² (N → µN), ρU³c̄² (W → µW).
  const double U = c.reference_velocity_m_s, cm = 1e-3 * L;
  const double Fu = 1e6 * c.rho_kg_m3 * U * U * cm * cm;
  const double Pu = 1e6 * c.rho_kg_m3 * U * U * U * cm * cm;

  // The frame moving with the body is inertial only for a constant, non-rotating body motion.
  const KinematicState s0 = c.At(0);
  const Eigen::Vector3d p0 = s0.body.position_mm, V = s0.body.velocity_mm_s;
  for (int i = 1; i <= 8; ++i) {
    const KinematicState s = c.At(T * i / 8);
    if ((s.body.velocity_mm_s - V).norm() > 1e-9 * (1 + V.norm()) ||
        (s.body.lab_from_body - s0.body.lab_from_body).norm() > 1e-9)
      throw MakeError(who, ": the body's velocity or attitude changes over the cycle; the NS "
                      "backend runs in the body's translating frame and needs them constant");
  }
  // Solver coordinates x_s = S x, S = diag(1, 1, −1) with an outflow below (the wings' jet
  // goes down, and the solver's outflow faces are on the high side of an axis): the equations
  // are mirror-invariant, forces map back with S, powers (dot products) are unchanged.
  const Eigen::Matrix3d S =
      Eigen::Vector3d(1, 1, o.outflow_below ? -1 : 1).asDiagonal().toDenseMatrix();
  const Eigen::Vector3d Vstar = S * V / Umm;

  AeroResult r = ResultFor(c, "ns", "none (Navier-Stokes)");
  const bool with_body = o.include_body && !c.morphology.body.ellipsoids.empty();
  if (o.include_body && c.morphology.body.ellipsoids.empty())
    r.warnings.push_back("morphology.body.ellipsoids: none; body drag D_b = 0");

  // Wing meshes: about two triangles per cell width along span and chord.
  double max_chord = 0;
  for (int i = 0; i <= 40; ++i) {
    double lo = 0, hi = 0;
    if (c.morphology.wing.ChordAt(c.wing_length_mm * (i + 0.5) / 41, &lo, &hi))
      max_chord = std::max(max_chord, hi - lo);
  }
  if (!(max_chord > 0)) throw MakeError(who, ": morphology.wing: no chord found");
  const int span_n = o.span_cells > 0 ? o.span_cells
                                      : std::max(8, int(std::ceil(2 * c.wing_length_mm / L / o.h)));
  const int chord_n = o.chord_cells > 0 ? o.chord_cells
                                        : std::max(3, int(std::ceil(2 * max_chord / L / o.h)));

  // Wing mesh in the moving frame, dimensionless: x' = (x − (p(t) − p0)) / c̄, u' = (u − V) / U.
  auto fill = [&c, p0, V, L, Umm, tref, span_n, chord_n, S](int w, double tstar,
                                                             ns::PlateMesh& m) {
    const double t = tstar * tref;
    const SurfaceMeshL s = c.WingSurface(SideOf(w), t, span_n, chord_n);
    const Eigen::Vector3d disp = c.At(t).body.position_mm - p0;
    m.vertices.resize(s.points_mm.size());
    m.velocities.resize(s.points_mm.size());
    for (size_t k = 0; k < s.points_mm.size(); ++k) {
      m.vertices[k] = S * (s.points_mm[k] - disp) / L;
      m.velocities[k] = S * (s.velocities_mm_s[k] - V) / Umm;
    }
    m.triangles.resize(s.triangles.size());
    for (size_t k = 0; k < s.triangles.size(); ++k)
      m.triangles[k] = Eigen::Vector3i(s.triangles[k][0], s.triangles[k][1], s.triangles[k][2]);
    m.thickness = 0;
  };

  // Stroke envelope (wings over one cycle, body) and the fastest wing point.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  double umax = Vstar.norm();
  ns::PlateMesh probe;
  // The wings taken part, in plate order (the solver's bodies: these plates, then the body's
  // ellipsoids).
  std::vector<int> plate_wings;
  for (int w = 0; w < 2; ++w)
    if (c.HasWing(SideOf(w))) plate_wings.push_back(w);
  if (plate_wings.empty()) throw MakeError(who, ": no wing takes part");
  for (int i = 0; i < 64; ++i)
    for (int w : plate_wings) {
      fill(w, Tstar * i / 64, probe);
      for (size_t k = 0; k < probe.vertices.size(); ++k) {
        if (!probe.vertices[k].allFinite() || !probe.velocities[k].allFinite())
          throw MakeError(who, ": ", WingName(w), " at t/T = ", double(i) / 64,
                          ": the wing mesh is not finite (vertex ", k, ")");
        lo = lo.cwiseMin(probe.vertices[k]);
        hi = hi.cwiseMax(probe.vertices[k]);
        umax = std::max(umax, probe.velocities[k].norm());
      }
    }
  // The wings' closest approach over the cycle (the clap): the smallest vertex-to-vertex
  // distance of the two meshes at 200 instants (a gap below h is not resolved by the grid);
  // and how far the surfaces would have crossed the midplane without the clap's contact.
  double gap_min = plate_wings.size() == 2 ? 1e300 : NAN, gap_t = 0, cross_max = 0,
         cross_t0 = -1, cross_t1 = -1;
  if (plate_wings.size() == 2) {
    ns::PlateMesh right, left;
    for (int i = 0; i < 200; ++i) {
      const double depth = std::max(c.WingCrossingDepthMm(Side::kRight, T * i / 200, span_n, chord_n),
                                    c.WingCrossingDepthMm(Side::kLeft, T * i / 200, span_n, chord_n)) / L;
      if (depth > 0) {
        cross_max = std::max(cross_max, depth);
        if (cross_t0 < 0) cross_t0 = i / 200.0;
        cross_t1 = i / 200.0;
      }
      fill(0, Tstar * i / 200, right);
      fill(1, Tstar * i / 200, left);
      double d2 = 1e300;
      for (const Eigen::Vector3d& a : right.vertices)
        for (const Eigen::Vector3d& b : left.vertices) d2 = std::min(d2, (a - b).squaredNorm());
      if (std::sqrt(d2) < gap_min) gap_min = std::sqrt(d2), gap_t = i / 200.0;
    }
  }
  std::vector<EllipsoidL> ells;
  if (with_body) ells = c.BodyEllipsoids(0);
  for (EllipsoidL& e : ells) {  // into solver coordinates (S R S is a proper rotation)
    e.center_mm = S * e.center_mm;
    e.lab_from_ellipsoid = S * e.lab_from_ellipsoid * S;
  }
  for (const EllipsoidL& e : ells) {
    // Axis-aligned half extent of a rotated ellipsoid: Σ_j |R_ij| a_j.
    const Eigen::Vector3d ext = e.lab_from_ellipsoid.cwiseAbs() * e.semi_axes_mm / L;
    lo = lo.cwiseMin(e.center_mm / L - ext);
    hi = hi.cwiseMax(e.center_mm / L + ext);
  }
  lo.array() -= o.margin;
  hi.array() += o.margin;
  // y symmetric about the midplane (a mirror-symmetric grid for mirror-symmetric kinematics);
  // every near-field width a multiple of h. An odd number of cells across y puts cell centres
  // (u, w, p) on y = 0 and no v-face there (the immersed boundary splits a point tied between
  // the overlapping wings at the clap half and half, so a midplane v-row would be symmetric
  // too; the odd count keeps the midplane points out of the v-rows altogether).
  const double ymax = std::max(-lo.y(), hi.y());
  lo.y() = -ymax;
  hi.y() = ymax;
  // The air at −V on the far-field faces; an outflow face below the insect (solver z high).
  std::array<std::array<ns::BoundaryCondition, 2>, 3> bc;
  for (auto& axis_bc : bc)
    for (ns::BoundaryCondition& b : axis_bc) {
      b.type = ns::BcType::kDirichlet;
      b.velocity = -Vstar;
    }
  if (o.outflow_below) bc[2][1].type = ns::BcType::kOutflow;
  auto make_grid = [&](double h) {
    Eigen::Vector3d l = lo, u = hi;
    std::array<ns::Axis, 3> axes;
    for (int d = 0; d < 3; ++d) {
      const double mid = 0.5 * (l[d] + u[d]);
      double n = std::ceil((u[d] - l[d]) / h - 1e-9);
      if (d == 1 && std::fmod(n, 2.0) == 0) n += 1;
      l[d] = mid - 0.5 * h * n;
      u[d] = mid + 0.5 * h * n;
      axes[d] = ns::Axis::Stretched(l[d] - o.far, u[d] + o.far, l[d], u[d], h, o.ratio,
                                    ns::kMgCellMultiple);
    }
    return std::make_unique<ns::Grid>(PETSC_COMM_WORLD, axes, bc);
  };

  // Adaptive time step (CFL near o.cfl; the clap and fling squeeze the air between the wings
  // faster than any wing point moves), started from dt = cfl h / u_max of the wing points. The
  // forces are resampled (linear interpolation between steps) at `samples` per wingbeat.
  const double t_end = o.cycles * Tstar;
  const int full_cycles = int(std::floor(o.cycles + 1e-9));
  const int samples = std::max(8, o.samples_per_cycle);
  if (o.warm_cycles < 0 || (o.warm_cycles > 0 && !(o.warm_coarsening > 1)) ||
      (o.warm_cycles > 0 && o.warm_cycles >= full_cycles))
    throw MakeError(who, ": warm_cycles (", o.warm_cycles, ") must be 0, or fewer than the ",
                    full_cycles, " full wingbeats run with warm_coarsening > 1 (got ",
                    o.warm_coarsening, ")");

  const double cells_per_chord = 1.0 / o.h;
  if (cells_per_chord < NsMinCellsPerChord(c.reynolds)) {
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "ns grid: %.1f cells per mean chord is too coarse for Re = %.1f (needs >= %.0f: "
                  "3 cells across the boundary layer 5 c/sqrt(Re), and the wings' force still "
                  "changes ~3%% from c/6 to c/8); forces are indicative only, use a finer preset",
                  cells_per_chord, c.reynolds, NsMinCellsPerChord(c.reynolds));
    r.warnings.push_back(buf);
  }

  // A solver on `grid` with the wings and the body; from rest (the air at −V) at t = 0, or from
  // `warm` (a coarser grid's flow, sampled) at its time.
  auto make_solver = [&](const ns::Grid& grid, double h, const ns::FieldSampler* warm) {
    ns::SolverOptions so;
    so.re = c.reynolds;
    so.dt = o.cfl * h / umax;
    so.adaptive_dt = true;
    so.cfl_target = o.cfl;
    so.divergence_limit = std::max(50.0, 20 * umax);
    so.plate_model = ns::ParsePlateModel(o.plate_model);
    auto solver = std::make_unique<ns::Solver>(grid, so);
    for (int w : plate_wings)
      solver->AddPlate(WingName(w), [fill, w](double tstar, ns::PlateMesh& m) { fill(w, tstar, m); });
    for (const EllipsoidL& e : ells) {
      Rigid3d pose(Eigen::Quaterniond(e.lab_from_ellipsoid), Eigen::Vector3d(e.center_mm / L));
      solver->AddBody(std::make_shared<ns::Body>(
          "body " + e.name,
          std::make_shared<ns::Ellipsoid>(e.semi_axes_mm.x() / L, e.semi_axes_mm.y() / L,
                                          e.semi_axes_mm.z() / L),
          std::make_shared<ns::FixedMotion>(pose)));
    }
    if (warm) {
      solver->SetStartTime(warm->time());
      solver->SetInitialVelocity([warm](const Eigen::Vector3d& x) { return warm->Velocity(x); });
      solver->SetPressure([warm](const Eigen::Vector3d& x) { return warm->Pressure(x); });
    } else {
      solver->SetInitialVelocity([Vstar](const Eigen::Vector3d&) -> Eigen::Vector3d { return -Vstar; });
    }
    return solver;
  };

  // March to t_to; check every step's forces.
  double max_cfl = 0, min_dt = 1e300, max_dt = 0;
  std::vector<double> cycle_ke, cycle_p;
  const std::string n_cyc = std::to_string(std::max(1, full_cycles));
  auto march = [&](ns::Solver& solver, double t_to, double h, bool record_dt) {
    while (solver.time() < t_to - 1e-9 * Tstar) {
      const int k = solver.step() + 1;
      if (progress.StopRequested())
        throw MakeError(who, ": stopped at step ", k, " (t/T = ", solver.time() / Tstar, ")");
      try {
        const ns::StepRecord& rec = solver.Step();
        max_cfl = std::max(max_cfl, rec.cfl);
        if (record_dt) {
          min_dt = std::min(min_dt, rec.dt);
          max_dt = std::max(max_dt, rec.dt);
        }
        for (size_t b = 0; b < rec.forces.size(); ++b) {
          const ns::BodyForce& f = rec.forces[b];
          if (!f.total.allFinite() || !f.pressure.allFinite() || !std::isfinite(f.power))
            throw MakeError("non-finite force on ", solver.bodies()[b]->name());
        }
      } catch (const Error& e) {
        throw MakeError(who, ": step ", k, " (t/T = ", solver.time() / Tstar, ", dt = ",
                        solver.dt(), " c/U, h = ", h, " c): ", e.what());
      }
      const double u = solver.time() / Tstar;
      if (int(std::floor(u + 1e-9)) > int(cycle_ke.size()) && int(cycle_ke.size()) < full_cycles) {
        cycle_ke.push_back(solver.KineticEnergy());
        cycle_p.push_back(solver.PressureSpread());
      }
      const int cyc = std::clamp(int(std::floor(u)) + 1, 1, std::max(1, full_cycles));
      progress.Report(std::min(1000L, long(1000 * solver.time() / t_end)), 1000,
                      "ns cycle " + std::to_string(cyc) + "/" + n_cyc +
                          (record_dt ? std::string() : " (coarser grid)"));
    }
  };

  // Force of body b at solver time τ in `hist`: linear between the steps around it (before the
  // first step: the first step's value).
  auto at_in = [](const std::vector<ns::StepRecord>& hist, size_t b, double tau) {
    auto it = std::lower_bound(hist.begin(), hist.end(), tau,
                               [](const ns::StepRecord& r, double x) { return r.time < x; });
    if (it == hist.begin()) return it->forces[b];
    if (it == hist.end()) return hist.back().forces[b];
    const ns::StepRecord& r1 = *it;
    const ns::StepRecord& r0 = *(it - 1);
    const double w = (tau - r0.time) / (r1.time - r0.time);
    ns::BodyForce f;
    const ns::BodyForce &a = r0.forces[b], &z = r1.forces[b];
    f.total = (1 - w) * a.total + w * z.total;
    f.pressure = (1 - w) * a.pressure + w * z.pressure;
    f.viscous = (1 - w) * a.viscous + w * z.viscous;
    f.power = (1 - w) * a.power + w * z.power;
    return f;
  };
  const size_t nplates = plate_wings.size(), nbodies = nplates + ells.size();
  // Cycle k's mean force of the wings (vector, µN) and of the body (vertical) from `hist`.
  NsRunInfo info;
  std::vector<Eigen::Vector3d> cycle_mean;
  auto add_cycle_means = [&](const std::vector<ns::StepRecord>& hist, int k0, int k1) {
    for (int k = k0; k < k1; ++k) {
      Eigen::Vector3d m = Eigen::Vector3d::Zero();
      double body_z = 0;
      for (int i = 0; i < samples; ++i) {
        const double tau = Tstar * (k + double(i) / samples);
        for (size_t b = 0; b < nbodies; ++b) {
          const Eigen::Vector3d f = Fu * S * at_in(hist, b, tau).total / samples;
          if (b < nplates) m += f;
          else body_z += f.z();
        }
      }
      cycle_mean.push_back(m);
      info.cycle_vertical_uN.push_back(m.z());
      info.cycle_body_vertical_uN.push_back(body_z);
    }
  };

  // Grid sequencing: the first warm_cycles wingbeats on a grid warm_coarsening × coarser. What
  // takes wingbeats to build up (the wake, the downwash the wings work in) is large-scale and
  // carried over; the flow near the wings re-forms on the final grid within a wingbeat.
  const int warm_cycles = o.warm_cycles;
  std::unique_ptr<ns::FieldSampler> warm_sampler;
  if (warm_cycles > 0) {
    const auto warm_start = std::chrono::steady_clock::now();
    const double hw = o.h * o.warm_coarsening;
    auto warm_grid = make_grid(hw);
    auto warm_solver = make_solver(*warm_grid, hw, nullptr);
    march(*warm_solver, warm_cycles * Tstar, hw, false);
    add_cycle_means(warm_solver->history(), 0, warm_cycles);
    info.warm_cycles = warm_cycles;
    info.warm_h = hw;
    info.warm_cells = warm_grid->CellCount();
    info.warm_steps = warm_solver->step();
    warm_sampler = std::make_unique<ns::FieldSampler>(*warm_solver);
    info.warm_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - warm_start).count();
  }
  auto grid_ptr = make_grid(o.h);
  const ns::Grid& grid = *grid_ptr;
  auto solver_ptr = make_solver(grid, o.h, warm_sampler.get());
  warm_sampler.reset();
  ns::Solver& solver = *solver_ptr;
  march(solver, t_end, o.h, true);

  const auto& hist = solver.history();
  auto at = [&](size_t b, double tau) { return at_in(hist, b, tau); };
  // Wing w's force at τ: its plate's, or zero for a wing that takes no part.
  auto wing_at = [&](int w, double tau) {
    for (size_t b = 0; b < nplates; ++b)
      if (plate_wings[b] == w) return at(b, tau);
    return ns::BodyForce{};
  };

  // One ForceSample per part (solver units → µN, µW; power in L: P = P' − V·F).
  auto wing_sample = [&](int w, const ns::BodyForce& f, double t) {
    ForceSample s;
    if (!c.HasWing(SideOf(w))) return s;
    s.force_uN = Fu * S * f.total;
    s.pressure_uN = Fu * S * f.pressure;
    s.viscous_uN = Fu * S * f.viscous;
    s.power_uW = Pu * (f.power - Vstar.dot(f.total));
    const Side side = SideOf(w);
    const KinematicState ks = c.At(t);
    const WingAxes<double> ax = c.WingAxesAt(side, ks);
    const Eigen::Vector3d v2 = c.WingPointVelocity(side, t, c.r2_mm, 0.0);
    s.velocity_r2_mm_s = v2;
    s.added_mass_uN = FlatPlateAddedMassUN(c, side, t);
    const Eigen::Vector3d v2p = v2 - v2.dot(ax.e_r) * ax.e_r;
    if (v2p.norm() > 0)
      s.alpha_r2_deg = RadToDeg(std::acos(std::min(1.0, std::abs(v2p.dot(ax.e_c)) / v2p.norm())));
    LiftDrag(v2, &s);
    return s;
  };
  auto body_sample = [&](double tau) {
    ForceSample s;
    for (size_t b = nplates; b < nbodies; ++b) {
      const ns::BodyForce f = at(b, tau);
      s.force_uN += Fu * S * f.total;
      s.pressure_uN += Fu * S * f.pressure;
      s.viscous_uN += Fu * S * f.viscous;
      s.power_uW += Pu * (f.power - Vstar.dot(f.total));
    }
    const double vn = V.norm();
    s.drag_uN = vn > 0 ? -s.force_uN.dot(V) / vn : 0.0;
    return s;
  };

  // The analysed window: the last full wingbeat [(C−1)T, CT) at t/T = i/samples, or the whole
  // run when it is shorter than one wingbeat.
  const double t_start = full_cycles >= 1 ? (full_cycles - 1) * Tstar : 0.0;
  const int count = full_cycles >= 1 ? samples
                                     : std::max(2, int(std::lround(o.cycles * samples)));
  for (int i = 0; i < count; ++i) {
    const double tau = full_cycles >= 1 ? t_start + Tstar * i / samples
                                        : t_end * (i + 1) / count;  // skip the start t = 0
    const double t = tau * tref;
    ForceSample wf[2] = {wing_sample(0, wing_at(0, tau), t), wing_sample(1, wing_at(1, tau), t)};
    const ForceSample body = body_sample(tau);
    ForceSample total;
    for (const ForceSample* f : {&std::as_const(wf[0]), &std::as_const(wf[1]), &body}) {
      total.force_uN += f->force_uN;
      total.pressure_uN += f->pressure_uN;
      total.viscous_uN += f->viscous_uN;
      total.power_uW += f->power_uW;
    }
    total.lift_uN = wf[0].lift_uN + wf[1].lift_uN;
    total.drag_uN = wf[0].drag_uN + wf[1].drag_uN;
    r.history.t_s.push_back(t);
    r.history.t_over_T.push_back((tau - t_start) / Tstar);
    r.history.wings[0].push_back(wf[0]);
    r.history.wings[1].push_back(wf[1]);
    r.history.body.push_back(body);
    r.history.total.push_back(total);
  }

  // Cycle-to-cycle change: cycle means of the wings' force (resampled, every full cycle; the
  // warm cycles' from the coarser grid's run).
  add_cycle_means(hist, warm_cycles, full_cycles);
  if (full_cycles >= 2) {
    const Eigen::Vector3d &a = cycle_mean[size_t(full_cycles - 1)],
                          &b = cycle_mean[size_t(full_cycles - 2)];
    r.cycle_change = a.norm() > 0 ? (a - b).norm() / a.norm() : 0.0;
    info.vertical_change = a.z() != 0 ? std::abs(a.z() - b.z()) / std::abs(a.z()) : 0.0;
    if (info.vertical_change > 0.05) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "ns: the mean vertical force changed by %.1f%% between the last two cycles "
                    "(not yet periodic; run more --cycles)",
                    100 * info.vertical_change);
      r.warnings.push_back(buf);
    }
    if (full_cycles - warm_cycles < 2)
      r.warnings.push_back("ns: one wingbeat on the final grid: its cycle change is against the "
                           "coarser grid's last wingbeat, not a periodicity check");
  } else {
    r.warnings.push_back("ns: fewer than two full wingbeats run: the analysed window is the "
                         "start-up, not a periodic cycle");
  }
  r.cycles_run = full_cycles;
  Summarise(c, &r);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  info.cycle_end_kinetic_energy = cycle_ke;
  info.cycle_end_pressure_spread = cycle_p;
  info.grid = grid.Describe();
  info.cells = grid.CellCount();
  info.steps = solver.step();
  info.steps_per_cycle = int(std::lround(solver.step() / (o.cycles - warm_cycles)));
  info.h = o.h;
  info.dt_min = min_dt;
  info.dt_max = max_dt;
  info.cells_per_chord = cells_per_chord;
  info.far = o.far;
  info.force_unit_uN = Fu;
  info.power_unit_uW = Pu;
  info.max_cfl = max_cfl;
  info.wing_gap_min = gap_min;
  info.wing_gap_t_over_T = gap_t;
  info.wing_crossing_max = cross_max;
  info.wing_crossing_t_over_T = {cross_t0, cross_t1};
  if (info_out) *info_out = info;
  return r;
}

}  // namespace wingbeat::aero
