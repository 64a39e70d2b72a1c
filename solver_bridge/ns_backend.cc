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

namespace {

// Force of body b at solver time τ in `hist`: linear between the steps around it (before the
// first step: the first step's value).
ns::BodyForce ForceAt(const std::vector<ns::StepRecord>& hist, size_t b, double tau) {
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
  f.part1_total = (1 - w) * a.part1_total + w * z.part1_total;
  f.part1_power = (1 - w) * a.part1_power + w * z.part1_power;
  return f;
}

// One NS aero run: the steps of RunNs, in order, with the state they hand each other.
class NsRun {
 public:
  NsRun(const AeroCase& c, const NsOptions& o, const Progress& progress)
      : c_(c), o_(o), progress_(progress),
        who_("aero --backend ns: case '" + c.name + "'" +
             (c.origin.empty() ? std::string() : " (" + c.origin + ")")) {}

  AeroResult Run(NsRunInfo* info_out) {
    const auto start = std::chrono::steady_clock::now();
    CheckInputs();
    EnsurePetsc();
    SetScales();
    CheckFrameIsInertial();
    SetUpResult();
    SizeWingMeshes();
    FindStrokeEnvelope();
    MeasureClap();
    AddBodyToEnvelope();
    SetNearBox();
    SetBoundaryConditions();
    SetSchedule();
    WarnIfCoarse();
    RunWarmCycles();
    RunFinalGrid();
    ResampleAnalysedWingbeat();
    CheckPeriodicity();
    r_.cycles_run = full_cycles_;
    Summarise(c_, &r_);
    r_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    FillInfo();
    if (info_out) *info_out = info_;
    return r_;
  }

 private:
  void CheckInputs() const;
  void SetScales();
  void CheckFrameIsInertial() const;
  void SetUpResult();
  void SizeWingMeshes();
  void FillWingMesh(int w, double tstar, ns::PlateMesh& m) const;
  void FindStrokeEnvelope();
  void MeasureClap();
  void AddBodyToEnvelope();
  void SetNearBox();
  void SetBoundaryConditions();
  void SetSchedule();
  void WarnIfCoarse();
  std::unique_ptr<ns::Grid> MakeGrid(double h) const;
  std::unique_ptr<ns::Solver> MakeSolver(const ns::Grid& grid, double h,
                                         const ns::FieldSampler* warm) const;
  void March(ns::Solver& solver, double t_to, double h, bool record_dt);
  void AddCycleMeans(const std::vector<ns::StepRecord>& hist, int k0, int k1);
  void RunWarmCycles();
  void RunFinalGrid();
  ns::BodyForce WingForceAt(int w, double tau) const;
  ForceSample WingSample(int w, const ns::BodyForce& f, double t) const;
  ForceSample BodySample(double tau) const;
  void ResampleAnalysedWingbeat();
  void CheckPeriodicity();
  void FillInfo();

  const AeroCase& c_;
  const NsOptions& o_;
  const Progress& progress_;
  const std::string who_;
  // Scales: mm per unit length, mm/s per unit velocity, s per unit time; the period in s and
  // in solver time; force and power units ρU²c̄² (µN) and ρU³c̄² (µW).
  double L_ = 0, Umm_ = 0, tref_ = 0, T_ = 0, Tstar_ = 0, Fu_ = 0, Pu_ = 0;
  Eigen::Vector3d p0_, V_, Vstar_;
  Eigen::Matrix3d S_;  // lab → solver coordinates: diag(1, 1, −1) with an outflow below
  AeroResult r_;
  bool with_body_ = false;
  int span_n_ = 0, chord_n_ = 0;
  std::vector<int> plate_wings_;  // the wings taken part, in plate order
  std::vector<EllipsoidL> ells_;  // the body's ellipsoids in solver coordinates
  Eigen::Vector3d lo_, hi_;       // the near box
  double umax_ = 0;               // the fastest wing point
  std::array<std::array<ns::BoundaryCondition, 2>, 3> bc_;
  double t_end_ = 0, cells_per_chord_ = 0;
  int full_cycles_ = 0, samples_ = 0;
  double max_cfl_ = 0, min_dt_ = 1e300, max_dt_ = 0;
  std::vector<double> cycle_ke_, cycle_p_;
  std::vector<Eigen::Vector3d> cycle_mean_;
  std::unique_ptr<ns::FieldSampler> warm_sampler_;
  std::unique_ptr<ns::Grid> grid_;
  std::unique_ptr<ns::Solver> solver_;
  NsRunInfo info_;
};

// Bad input first: the case's scales and the options.
void NsRun::CheckInputs() const {
  if (!c_.kinematics) throw MakeError(who_, ": no kinematics");
  if (!(c_.frequency_hz > 0) || !std::isfinite(c_.frequency_hz))
    throw MakeError(who_, ": frequency_hz must be positive, got ", c_.frequency_hz);
  if (!(c_.mean_chord_mm > 0) || !(c_.wing_length_mm > 0) || !(c_.r2_mm > 0))
    throw MakeError(who_, ": mean_chord_mm, wing_length_mm and r2_mm must be positive (got ",
                    c_.mean_chord_mm, ", ", c_.wing_length_mm, ", ", c_.r2_mm, ")");
  if (!(c_.reference_velocity_m_s > 0) || !(c_.reference_time_s > 0) || !(c_.reynolds > 0))
    throw MakeError(who_, ": reference_velocity_m_s, reference_time_s and reynolds must be "
                    "positive (got ", c_.reference_velocity_m_s, ", ", c_.reference_time_s, ", ",
                    c_.reynolds, ")");
  if (!(c_.rho_kg_m3 > 0)) throw MakeError(who_, ": rho_kg_m3 must be positive, got ", c_.rho_kg_m3);
  if (!(c_.clap_gap_c < 0.5))  // NaN fails too; negative is "no contact"
    throw MakeError(who_, ": clap_gap_c must be below 0.5 mean chords (negative: no contact), got ",
                    c_.clap_gap_c);
  const NsOptions& o = o_;
  if (!(o.h > 0) || !(o.far >= 0) || !(o.ratio >= 1) || !(o.cfl > 0) || !(o.cycles > 0) ||
      !(o.margin >= 0))
    throw MakeError(who_, ": options need h > 0, far >= 0, ratio >= 1, cfl > 0, cycles > 0, "
                    "margin >= 0 (got h ", o.h, ", far ", o.far, ", ratio ", o.ratio, ", cfl ",
                    o.cfl, ", cycles ", o.cycles, ", margin ", o.margin, ")");
}

void NsRun::SetScales() {
  L_ = c_.LengthScaleMm();
  Umm_ = c_.VelocityScaleMmS();
  tref_ = c_.reference_time_s;
  T_ = c_.Period();
  Tstar_ = T_ / tref_;
  const double U = c_.reference_velocity_m_s, cm = 1e-3 * L_;
  Fu_ = 1e6 * c_.rho_kg_m3 * U * U * cm * cm;
  Pu_ = 1e6 * c_.rho_kg_m3 * U * U * U * cm * cm;
}

// The frame moving with the body is inertial only for a constant, non-rotating body motion.
// Solver coordinates x_s = S x, S = diag(1, 1, −1) with an outflow below (the wings' jet goes
// down, and the solver's outflow faces are on the high side of an axis): the equations are
// mirror-invariant, forces map back with S, powers (dot products) are unchanged.
void NsRun::CheckFrameIsInertial() const {
  const KinematicState s0 = c_.At(0);
  const Eigen::Vector3d V = s0.body.velocity_mm_s;
  for (int i = 1; i <= 8; ++i) {
    const KinematicState s = c_.At(T_ * i / 8);
    if ((s.body.velocity_mm_s - V).norm() > 1e-9 * (1 + V.norm()) ||
        (s.body.lab_from_body - s0.body.lab_from_body).norm() > 1e-9)
      throw MakeError(who_, ": the body's velocity or attitude changes over the cycle; the NS "
                      "backend runs in the body's translating frame and needs them constant");
  }
}

void NsRun::SetUpResult() {
  const KinematicState s0 = c_.At(0);
  p0_ = s0.body.position_mm;
  V_ = s0.body.velocity_mm_s;
  S_ = Eigen::Vector3d(1, 1, o_.outflow_below ? -1 : 1).asDiagonal().toDenseMatrix();
  Vstar_ = S_ * V_ / Umm_;
  r_ = ResultFor(c_, "ns", "none (Navier-Stokes)");
  // The sharp plates' forcing splits by the triangles' parts (plate.h); the slab's does not.
  r_.parts_resolved = c_.morphology.hindwing_boundary.has_value() &&
                      ns::ParsePlateModel(o_.plate_model) == ns::PlateModel::kSharp;
  with_body_ = o_.include_body && !c_.morphology.body.ellipsoids.empty();
  if (o_.include_body && c_.morphology.body.ellipsoids.empty())
    r_.warnings.push_back("morphology.body.ellipsoids: none; body drag D_b = 0");
}

// Wing meshes: about two triangles per cell width along span and chord.
void NsRun::SizeWingMeshes() {
  double max_chord = 0;
  for (int i = 0; i <= 40; ++i) {
    double lo = 0, hi = 0;
    if (c_.morphology.wing.ChordAt(c_.wing_length_mm * (i + 0.5) / 41, &lo, &hi))
      max_chord = std::max(max_chord, hi - lo);
  }
  if (!(max_chord > 0)) throw MakeError(who_, ": morphology.wing: no chord found");
  span_n_ = o_.span_cells > 0 ? o_.span_cells
                              : std::max(8, int(std::ceil(2 * c_.wing_length_mm / L_ / o_.h)));
  chord_n_ = o_.chord_cells > 0 ? o_.chord_cells
                                : std::max(3, int(std::ceil(2 * max_chord / L_ / o_.h)));
}

// Wing mesh in the moving frame, dimensionless: x' = (x − (p(t) − p0)) / c̄, u' = (u − V) / U.
void NsRun::FillWingMesh(int w, double tstar, ns::PlateMesh& m) const {
  const double t = tstar * tref_;
  const SurfaceMeshL s = c_.WingSurface(SideOf(w), t, span_n_, chord_n_);
  const Eigen::Vector3d disp = c_.At(t).body.position_mm - p0_;
  m.vertices.resize(s.points_mm.size());
  m.velocities.resize(s.points_mm.size());
  for (size_t k = 0; k < s.points_mm.size(); ++k) {
    m.vertices[k] = S_ * (s.points_mm[k] - disp) / L_;
    m.velocities[k] = S_ * (s.velocities_mm_s[k] - V_) / Umm_;
  }
  m.triangles.resize(s.triangles.size());
  for (size_t k = 0; k < s.triangles.size(); ++k)
    m.triangles[k] = Eigen::Vector3i(s.triangles[k][0], s.triangles[k][1], s.triangles[k][2]);
  m.part = s.triangle_hindwing;
  m.thickness = 0;
}

// Stroke envelope of the wings over one cycle and the fastest wing point.
void NsRun::FindStrokeEnvelope() {
  lo_ = Eigen::Vector3d::Constant(1e300);
  hi_ = -lo_;
  umax_ = Vstar_.norm();
  for (int w = 0; w < 2; ++w)
    if (c_.HasWing(SideOf(w))) plate_wings_.push_back(w);
  if (plate_wings_.empty()) throw MakeError(who_, ": no wing takes part");
  ns::PlateMesh probe;
  for (int i = 0; i < 64; ++i)
    for (int w : plate_wings_) {
      FillWingMesh(w, Tstar_ * i / 64, probe);
      for (size_t k = 0; k < probe.vertices.size(); ++k) {
        if (!probe.vertices[k].allFinite() || !probe.velocities[k].allFinite())
          throw MakeError(who_, ": ", WingName(w), " at t/T = ", double(i) / 64,
                          ": the wing mesh is not finite (vertex ", k, ")");
        lo_ = lo_.cwiseMin(probe.vertices[k]);
        hi_ = hi_.cwiseMax(probe.vertices[k]);
        umax_ = std::max(umax_, probe.velocities[k].norm());
      }
    }
}

// The wings' closest approach over the cycle (the clap): the smallest vertex-to-vertex
// distance of the two meshes at 200 instants (a gap below h is not resolved by the grid); and
// how far the surfaces would have crossed the midplane without the clap's contact.
void NsRun::MeasureClap() {
  info_.wing_gap_min = plate_wings_.size() == 2 ? 1e300 : NAN;
  info_.wing_gap_t_over_T = 0;
  info_.wing_crossing_max = 0;
  info_.wing_crossing_t_over_T = {-1, -1};
  if (plate_wings_.size() != 2) return;
  ns::PlateMesh right, left;
  for (int i = 0; i < 200; ++i) {
    const double depth =
        std::max(c_.WingCrossingDepthMm(Side::kRight, T_ * i / 200, span_n_, chord_n_),
                 c_.WingCrossingDepthMm(Side::kLeft, T_ * i / 200, span_n_, chord_n_)) / L_;
    if (depth > 0) {
      info_.wing_crossing_max = std::max(info_.wing_crossing_max, depth);
      if (info_.wing_crossing_t_over_T[0] < 0) info_.wing_crossing_t_over_T[0] = i / 200.0;
      info_.wing_crossing_t_over_T[1] = i / 200.0;
    }
    FillWingMesh(0, Tstar_ * i / 200, right);
    FillWingMesh(1, Tstar_ * i / 200, left);
    double d2 = 1e300;
    for (const Eigen::Vector3d& a : right.vertices)
      for (const Eigen::Vector3d& b : left.vertices) d2 = std::min(d2, (a - b).squaredNorm());
    if (std::sqrt(d2) < info_.wing_gap_min)
      info_.wing_gap_min = std::sqrt(d2), info_.wing_gap_t_over_T = i / 200.0;
  }
}

// The body's ellipsoids into solver coordinates (S R S is a proper rotation), and into the
// envelope by their axis-aligned half extents Σ_j |R_ij| a_j.
void NsRun::AddBodyToEnvelope() {
  if (with_body_) ells_ = c_.BodyEllipsoids(0);
  for (EllipsoidL& e : ells_) {
    e.center_mm = S_ * e.center_mm;
    e.lab_from_ellipsoid = S_ * e.lab_from_ellipsoid * S_;
  }
  for (const EllipsoidL& e : ells_) {
    const Eigen::Vector3d ext = e.lab_from_ellipsoid.cwiseAbs() * e.semi_axes_mm / L_;
    lo_ = lo_.cwiseMin(e.center_mm / L_ - ext);
    hi_ = hi_.cwiseMax(e.center_mm / L_ + ext);
  }
}

// The envelope plus a margin, y symmetric about the midplane (a mirror-symmetric grid for
// mirror-symmetric kinematics).
void NsRun::SetNearBox() {
  lo_.array() -= o_.margin;
  hi_.array() += o_.margin;
  const double ymax = std::max(-lo_.y(), hi_.y());
  lo_.y() = -ymax;
  hi_.y() = ymax;
}

// The air at −V on the far-field faces; an outflow face below the insect (solver z high).
void NsRun::SetBoundaryConditions() {
  for (auto& axis_bc : bc_)
    for (ns::BoundaryCondition& b : axis_bc) {
      b.type = ns::BcType::kDirichlet;
      b.velocity = -Vstar_;
    }
  if (o_.outflow_below) bc_[2][1].type = ns::BcType::kOutflow;
}

// The wingbeats run, the resampling of the forces (`samples` per wingbeat) and the warm cycles.
void NsRun::SetSchedule() {
  t_end_ = o_.cycles * Tstar_;
  full_cycles_ = int(std::floor(o_.cycles + 1e-9));
  samples_ = std::max(8, o_.samples_per_cycle);
  if (o_.warm_cycles < 0 || (o_.warm_cycles > 0 && !(o_.warm_coarsening > 1)) ||
      (o_.warm_cycles > 0 && o_.warm_cycles >= full_cycles_))
    throw MakeError(who_, ": warm_cycles (", o_.warm_cycles, ") must be 0, or fewer than the ",
                    full_cycles_, " full wingbeats run with warm_coarsening > 1 (got ",
                    o_.warm_coarsening, ")");
}

void NsRun::WarnIfCoarse() {
  cells_per_chord_ = 1.0 / o_.h;
  if (cells_per_chord_ >= NsMinCellsPerChord(c_.reynolds)) return;
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "ns grid: %.1f cells per mean chord is too coarse for Re = %.1f (needs >= %.0f: "
                "3 cells across the boundary layer 5 c/sqrt(Re), and the wings' force still "
                "changes ~3%% from c/6 to c/8); forces are indicative only, use a finer preset",
                cells_per_chord_, c_.reynolds, NsMinCellsPerChord(c_.reynolds));
  r_.warnings.push_back(buf);
}

// Every near-field width a multiple of h. An odd number of cells across y puts cell centres
// (u, w, p) on y = 0 and no v-face there (the immersed boundary splits a point tied between the
// overlapping wings at the clap half and half, so a midplane v-row would be symmetric too; the
// odd count keeps the midplane points out of the v-rows altogether).
std::unique_ptr<ns::Grid> NsRun::MakeGrid(double h) const {
  Eigen::Vector3d l = lo_, u = hi_;
  std::array<ns::Axis, 3> axes;
  for (int d = 0; d < 3; ++d) {
    const double mid = 0.5 * (l[d] + u[d]);
    double n = std::ceil((u[d] - l[d]) / h - 1e-9);
    if (d == 1 && std::fmod(n, 2.0) == 0) n += 1;
    l[d] = mid - 0.5 * h * n;
    u[d] = mid + 0.5 * h * n;
    axes[d] = ns::Axis::Stretched(l[d] - o_.far, u[d] + o_.far, l[d], u[d], h, o_.ratio,
                                  ns::kMgCellMultiple);
  }
  return std::make_unique<ns::Grid>(PETSC_COMM_WORLD, axes, bc_);
}

// A solver on `grid` with the wings and the body; from rest (the air at −V) at t = 0, or from
// `warm` (a coarser grid's flow, sampled) at its time. Adaptive time step (CFL near o.cfl: the
// clap and fling squeeze the air between the wings faster than any wing point moves), started
// from dt = cfl h / u_max of the wing points.
std::unique_ptr<ns::Solver> NsRun::MakeSolver(const ns::Grid& grid, double h,
                                              const ns::FieldSampler* warm) const {
  ns::SolverOptions so;
  so.re = c_.reynolds;
  so.dt = o_.cfl * h / umax_;
  so.adaptive_dt = true;
  so.cfl_target = o_.cfl;
  so.divergence_limit = std::max(50.0, 20 * umax_);
  so.plate_model = ns::ParsePlateModel(o_.plate_model);
  auto solver = std::make_unique<ns::Solver>(grid, so);
  for (int w : plate_wings_)
    solver->AddPlate(WingName(w), [this, w](double tstar, ns::PlateMesh& m) {
      FillWingMesh(w, tstar, m);
    });
  for (const EllipsoidL& e : ells_) {
    Rigid3d pose(Eigen::Quaterniond(e.lab_from_ellipsoid), Eigen::Vector3d(e.center_mm / L_));
    solver->AddBody(std::make_shared<ns::Body>(
        "body " + e.name,
        std::make_shared<ns::Ellipsoid>(e.semi_axes_mm.x() / L_, e.semi_axes_mm.y() / L_,
                                        e.semi_axes_mm.z() / L_),
        std::make_shared<ns::FixedMotion>(pose)));
  }
  if (warm) {
    solver->SetStartTime(warm->time());
    solver->SetInitialVelocity([warm](const Eigen::Vector3d& x) { return warm->Velocity(x); });
    solver->SetPressure([warm](const Eigen::Vector3d& x) { return warm->Pressure(x); });
  } else {
    const Eigen::Vector3d v = Vstar_;
    solver->SetInitialVelocity([v](const Eigen::Vector3d&) -> Eigen::Vector3d { return -v; });
  }
  return solver;
}

// March to t_to, checking every step's forces; the kinetic energy and pressure spread at the
// end of each full cycle.
void NsRun::March(ns::Solver& solver, double t_to, double h, bool record_dt) {
  const std::string n_cyc = std::to_string(std::max(1, full_cycles_));
  while (solver.time() < t_to - 1e-9 * Tstar_) {
    const int k = solver.step() + 1;
    if (progress_.StopRequested())
      throw MakeError(who_, ": stopped at step ", k, " (t/T = ", solver.time() / Tstar_, ")");
    try {
      const ns::StepRecord& rec = solver.Step();
      max_cfl_ = std::max(max_cfl_, rec.cfl);
      if (record_dt) {
        min_dt_ = std::min(min_dt_, rec.dt);
        max_dt_ = std::max(max_dt_, rec.dt);
      }
      for (size_t b = 0; b < rec.forces.size(); ++b) {
        const ns::BodyForce& f = rec.forces[b];
        if (!f.total.allFinite() || !f.pressure.allFinite() || !std::isfinite(f.power))
          throw MakeError("non-finite force on ", solver.bodies()[b]->name());
      }
    } catch (const Error& e) {
      throw MakeError(who_, ": step ", k, " (t/T = ", solver.time() / Tstar_, ", dt = ",
                      solver.dt(), " c/U, h = ", h, " c): ", e.what());
    }
    const double u = solver.time() / Tstar_;
    if (int(std::floor(u + 1e-9)) > int(cycle_ke_.size()) && int(cycle_ke_.size()) < full_cycles_) {
      cycle_ke_.push_back(solver.KineticEnergy());
      cycle_p_.push_back(solver.PressureSpread());
    }
    const int cyc = std::clamp(int(std::floor(u)) + 1, 1, std::max(1, full_cycles_));
    progress_.Report(std::min(1000L, long(1000 * solver.time() / t_end_)), 1000,
                     "ns cycle " + std::to_string(cyc) + "/" + n_cyc +
                         (record_dt ? std::string() : " (coarser grid)"));
  }
}

// Cycle k's mean force of the wings (vector, µN) and of the body (vertical) from `hist`.
void NsRun::AddCycleMeans(const std::vector<ns::StepRecord>& hist, int k0, int k1) {
  const size_t nplates = plate_wings_.size(), nbodies = nplates + ells_.size();
  for (int k = k0; k < k1; ++k) {
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    double body_z = 0;
    for (int i = 0; i < samples_; ++i) {
      const double tau = Tstar_ * (k + double(i) / samples_);
      for (size_t b = 0; b < nbodies; ++b) {
        const Eigen::Vector3d f = Fu_ * S_ * ForceAt(hist, b, tau).total / samples_;
        if (b < nplates) m += f;
        else body_z += f.z();
      }
    }
    cycle_mean_.push_back(m);
    info_.cycle_vertical_uN.push_back(m.z());
    info_.cycle_body_vertical_uN.push_back(body_z);
  }
}

// Grid sequencing: the first warm_cycles wingbeats on a grid warm_coarsening × coarser. What
// takes wingbeats to build up (the wake, the downwash the wings work in) is large-scale and
// carried over; the flow near the wings re-forms on the final grid within a wingbeat.
void NsRun::RunWarmCycles() {
  if (o_.warm_cycles <= 0) return;
  const auto warm_start = std::chrono::steady_clock::now();
  const double hw = o_.h * o_.warm_coarsening;
  auto warm_grid = MakeGrid(hw);
  auto warm_solver = MakeSolver(*warm_grid, hw, nullptr);
  March(*warm_solver, o_.warm_cycles * Tstar_, hw, false);
  AddCycleMeans(warm_solver->history(), 0, o_.warm_cycles);
  info_.warm_cycles = o_.warm_cycles;
  info_.warm_h = hw;
  info_.warm_cells = warm_grid->CellCount();
  info_.warm_steps = warm_solver->step();
  warm_sampler_ = std::make_unique<ns::FieldSampler>(*warm_solver);
  info_.warm_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - warm_start).count();
}

void NsRun::RunFinalGrid() {
  grid_ = MakeGrid(o_.h);
  solver_ = MakeSolver(*grid_, o_.h, warm_sampler_.get());
  warm_sampler_.reset();
  March(*solver_, t_end_, o_.h, true);
}

// Wing w's force at τ: its plate's, or zero for a wing that takes no part.
ns::BodyForce NsRun::WingForceAt(int w, double tau) const {
  for (size_t b = 0; b < plate_wings_.size(); ++b)
    if (plate_wings_[b] == w) return ForceAt(solver_->history(), b, tau);
  return ns::BodyForce{};
}

// One wing's ForceSample (solver units → µN, µW; power in L: P = P' − V·F).
ForceSample NsRun::WingSample(int w, const ns::BodyForce& f, double t) const {
  ForceSample s;
  if (!c_.HasWing(SideOf(w))) return s;
  s.force_uN = Fu_ * S_ * f.total;
  s.pressure_uN = Fu_ * S_ * f.pressure;
  s.viscous_uN = Fu_ * S_ * f.viscous;
  s.power_uW = Pu_ * (f.power - Vstar_.dot(f.total));
  s.hindwing_force_uN = Fu_ * S_ * f.part1_total;
  s.hindwing_power_uW = Pu_ * (f.part1_power - Vstar_.dot(f.part1_total));
  const Side side = SideOf(w);
  const KinematicState ks = c_.At(t);
  const WingAxes<double> ax = c_.WingAxesAt(side, ks);
  const Eigen::Vector3d v2 = c_.WingPointVelocity(side, t, c_.r2_mm, 0.0);
  s.velocity_r2_mm_s = v2;
  s.added_mass_uN = FlatPlateAddedMassUN(c_, side, t);
  const Eigen::Vector3d v2p = v2 - v2.dot(ax.e_r) * ax.e_r;
  if (v2p.norm() > 0)
    s.alpha_r2_deg = RadToDeg(std::acos(std::min(1.0, std::abs(v2p.dot(ax.e_c)) / v2p.norm())));
  LiftDrag(v2, &s);
  return s;
}

// The body's ellipsoids together, as one ForceSample; its drag along −V.
ForceSample NsRun::BodySample(double tau) const {
  ForceSample s;
  const size_t nplates = plate_wings_.size(), nbodies = nplates + ells_.size();
  for (size_t b = nplates; b < nbodies; ++b) {
    const ns::BodyForce f = ForceAt(solver_->history(), b, tau);
    s.force_uN += Fu_ * S_ * f.total;
    s.pressure_uN += Fu_ * S_ * f.pressure;
    s.viscous_uN += Fu_ * S_ * f.viscous;
    s.power_uW += Pu_ * (f.power - Vstar_.dot(f.total));
  }
  const double vn = V_.norm();
  s.drag_uN = vn > 0 ? -s.force_uN.dot(V_) / vn : 0.0;
  return s;
}

// The analysed window: the last full wingbeat [(C−1)T, CT) at t/T = i/samples, or the whole
// run when it is shorter than one wingbeat.
void NsRun::ResampleAnalysedWingbeat() {
  const double t_start = full_cycles_ >= 1 ? (full_cycles_ - 1) * Tstar_ : 0.0;
  const int count = full_cycles_ >= 1 ? samples_
                                      : std::max(2, int(std::lround(o_.cycles * samples_)));
  for (int i = 0; i < count; ++i) {
    const double tau = full_cycles_ >= 1 ? t_start + Tstar_ * i / samples_
                                         : t_end_ * (i + 1) / count;  // skip the start t = 0
    const double t = tau * tref_;
    ForceSample wf[2] = {WingSample(0, WingForceAt(0, tau), t), WingSample(1, WingForceAt(1, tau), t)};
    const ForceSample body = BodySample(tau);
    ForceSample total;
    for (const ForceSample* f : {&std::as_const(wf[0]), &std::as_const(wf[1]), &body}) {
      total.force_uN += f->force_uN;
      total.pressure_uN += f->pressure_uN;
      total.viscous_uN += f->viscous_uN;
      total.power_uW += f->power_uW;
    }
    total.lift_uN = wf[0].lift_uN + wf[1].lift_uN;
    total.drag_uN = wf[0].drag_uN + wf[1].drag_uN;
    r_.history.t_s.push_back(t);
    r_.history.t_over_T.push_back((tau - t_start) / Tstar_);
    r_.history.wings[0].push_back(wf[0]);
    r_.history.wings[1].push_back(wf[1]);
    r_.history.body.push_back(body);
    r_.history.total.push_back(total);
  }
}

// Cycle-to-cycle change: cycle means of the wings' force (resampled, every full cycle; the
// warm cycles' from the coarser grid's run).
void NsRun::CheckPeriodicity() {
  AddCycleMeans(solver_->history(), o_.warm_cycles, full_cycles_);
  if (full_cycles_ < 2) {
    r_.warnings.push_back("ns: fewer than two full wingbeats run: the analysed window is the "
                          "start-up, not a periodic cycle");
    return;
  }
  const Eigen::Vector3d &a = cycle_mean_[size_t(full_cycles_ - 1)],
                        &b = cycle_mean_[size_t(full_cycles_ - 2)];
  r_.cycle_change = a.norm() > 0 ? (a - b).norm() / a.norm() : 0.0;
  info_.vertical_change = a.z() != 0 ? std::abs(a.z() - b.z()) / std::abs(a.z()) : 0.0;
  if (info_.vertical_change > 0.05) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "ns: the mean vertical force changed by %.1f%% between the last two cycles "
                  "(not yet periodic; run more --cycles)",
                  100 * info_.vertical_change);
    r_.warnings.push_back(buf);
  }
  if (full_cycles_ - o_.warm_cycles < 2)
    r_.warnings.push_back("ns: one wingbeat on the final grid: its cycle change is against the "
                          "coarser grid's last wingbeat, not a periodicity check");
}

void NsRun::FillInfo() {
  info_.cycle_end_kinetic_energy = cycle_ke_;
  info_.cycle_end_pressure_spread = cycle_p_;
  info_.grid = grid_->Describe();
  info_.cells = grid_->CellCount();
  info_.steps = solver_->step();
  info_.steps_per_cycle = int(std::lround(solver_->step() / (o_.cycles - o_.warm_cycles)));
  info_.h = o_.h;
  info_.dt_min = min_dt_;
  info_.dt_max = max_dt_;
  info_.cells_per_chord = cells_per_chord_;
  info_.far = o_.far;
  info_.force_unit_uN = Fu_;
  info_.power_unit_uW = Pu_;
  info_.max_cfl = max_cfl_;
}

}  // namespace

AeroResult RunNs(const AeroCase& c, const NsOptions& o, const Progress& progress,
                 NsRunInfo* info_out) {
  return NsRun(c, o, progress).Run(info_out);
}

}  // namespace wingbeat::aero
