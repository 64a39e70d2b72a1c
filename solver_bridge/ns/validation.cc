// Validation cases: Taylor-Green decay (order of accuracy) and sphere drag vs White (1991).
#include "solver_bridge/ns/validation.h"

#include <cmath>

#include <Eigen/Geometry>

#include "solver_bridge/ns/solver.h"

namespace wingbeat::ns {

namespace {
std::array<std::array<BoundaryCondition, 2>, 3> AllPeriodic() {
  std::array<std::array<BoundaryCondition, 2>, 3> bc;
  for (auto& a : bc)
    for (auto& s : a) s.type = BcType::kPeriodic;
  return bc;
}
}  // namespace

TaylorGreenResult TaylorGreen(MPI_Comm comm, int n, double re, double t_end, double cfl,
                              bool stretched) {
  const double L = 2 * M_PI, h = L / n;
  std::array<Axis, 3> axes{stretched ? Axis::SmoothPeriodic(0, L, n, 0.3) : Axis::Uniform(0, L, n, true),
                           stretched ? Axis::SmoothPeriodic(0, L, n, 0.3) : Axis::Uniform(0, L, n, true),
                           Axis::Uniform(0, 4 * h, 4, true)};
  Grid grid(comm, axes, AllPeriodic());
  double hmin = std::min(grid.axis(0).MinWidth(), grid.axis(1).MinWidth());
  const int steps = std::max(1, int(std::ceil(t_end / (cfl * hmin))));
  SolverOptions o;
  o.re = re;
  o.dt = t_end / steps;
  o.cfl_max = 2;
  Solver s(grid, o);
  auto exact = [re](const Eigen::Vector3d& x, double t) {
    const double F = std::exp(-2 * t / re);
    return Eigen::Vector3d(std::sin(x[0]) * std::cos(x[1]) * F,
                           -std::cos(x[0]) * std::sin(x[1]) * F, 0);
  };
  s.SetInitialVelocity([&](const Eigen::Vector3d& x) { return exact(x, 0); });
  const double tp = -0.5 * o.dt;  // p lives at t^{n-1/2}
  s.SetPressure([&](const Eigen::Vector3d& x) {
    const double F = std::exp(-2 * tp / re);
    return 0.25 * (std::cos(2 * x[0]) + std::cos(2 * x[1])) * F * F;
  });
  const double t0 = MPI_Wtime();
  for (int k = 0; k < steps; ++k) s.Step();
  TaylorGreenResult r;
  r.n = n;
  r.h = h;
  r.dt = o.dt;
  std::tie(r.l2, r.linf) = s.VelocityError(exact);
  r.seconds = MPI_Wtime() - t0;
  return r;
}

ConvergenceResult TaylorGreenConvergence(MPI_Comm comm, int n0, double re, double t_end,
                                         double cfl, bool stretched) {
  ConvergenceResult c;
  for (int g = 0; g < 3; ++g)
    c.runs.push_back(TaylorGreen(comm, n0 << g, re, t_end, cfl, stretched));
  for (int g = 1; g < 3; ++g) {
    c.l2_order.push_back(std::log2(c.runs[g - 1].l2 / c.runs[g].l2));
    c.linf_order.push_back(std::log2(c.runs[g - 1].linf / c.runs[g].linf));
  }
  return c;
}

double WhiteSphereDrag(double re) { return 24 / re + 6 / (1 + std::sqrt(re)) + 0.4; }

namespace {
// RunFiles on a solver: checkpoints through its options, then restart → run → flow field.
// A restart later than `latest_restart` is refused (a case whose means need earlier steps).
void SetCheckpointing(const RunFiles& files, SolverOptions* o) {
  o->checkpoint_path = files.checkpoint_path;
  o->checkpoint_every = files.checkpoint_every;
}
void RunWithFiles(Solver& s, const RunFiles& files, double t_end, const Progress& progress,
                  double latest_restart = INFINITY) {
  if (!files.restart_path.empty()) {
    s.LoadCheckpoint(files.restart_path);
    if (s.time() > latest_restart + 1e-9)
      throw MakeError(files.restart_path, ": the checkpoint is at t = ", s.time(),
                      ", after t_mean = ", latest_restart, "; the means need the steps from t_mean on");
  }
  s.Run(t_end, progress);
  if (!files.vtk_path.empty()) s.WriteVtk(files.vtk_path);
}

struct SphereSetup {
  std::unique_ptr<Grid> grid;
  std::unique_ptr<Solver> solver;
};
SphereSetup MakeSphere(MPI_Comm comm, double re, double h, double far, double ratio,
                       double cfl, const RunFiles& files = RunFiles()) {
  std::array<Axis, 3> axes{Axis::Stretched(-far, 1.5 * far, -0.75, 1.75, h, ratio, kMgCellMultiple),
                           Axis::Stretched(-far, far, -0.75, 0.75, h, ratio, kMgCellMultiple),
                           Axis::Stretched(-far, far, -0.75, 0.75, h, ratio, kMgCellMultiple)};
  std::array<std::array<BoundaryCondition, 2>, 3> bc;
  for (auto& a : bc)
    for (auto& s : a) s.velocity = Eigen::Vector3d(1, 0, 0);
  bc[0][1].type = BcType::kOutflow;
  SphereSetup st;
  st.grid = std::make_unique<Grid>(comm, axes, bc);
  SolverOptions o;
  o.re = re;
  o.dt = cfl * h;
  o.cfl_max = 2.5 * cfl;
  SetCheckpointing(files, &o);
  st.solver = std::make_unique<Solver>(*st.grid, o);
  st.solver->AddBody(std::make_shared<Body>("sphere", std::make_shared<Sphere>(0.5),
                                            std::make_shared<FixedMotion>()));
  st.solver->SetInitialVelocity([](const Eigen::Vector3d&) { return Eigen::Vector3d(1, 0, 0); });
  return st;
}
}  // namespace

SphereResult SphereDrag(MPI_Comm comm, const SphereCase& c, const Progress& progress) {
  SphereSetup st = MakeSphere(comm, c.re, c.h, c.far, c.ratio, c.cfl, c.files);
  Solver& s = *st.solver;
  const double q = 0.5 * M_PI / 4;  // 1/2 rho U^2 A
  const double t0 = MPI_Wtime();
  RunWithFiles(s, c.files, c.t_end, progress);
  SphereResult r;
  r.re = c.re;
  const auto& hist = s.history();
  if (hist.empty()) throw MakeError("cfd sphere: no time steps were run");
  const BodyForce& f = hist.back().forces[0];
  r.cd = f.total[0] / q;
  r.cd_pressure = f.pressure[0] / q;
  r.cd_pressure_jump = f.pressure_jump[0] / q;
  r.cd_viscous = f.viscous[0] / q;
  // Steadiness: change over the last time unit.
  const double t_back = s.time() - 1.0;
  double cd_back = r.cd;
  for (const StepRecord& h : hist)
    if (h.time <= t_back) cd_back = h.forces[0].total[0] / q;
  r.cd_drift = std::abs(r.cd - cd_back) / std::abs(r.cd);
  r.cd_white = WhiteSphereDrag(c.re);
  r.rel_error = (r.cd - r.cd_white) / r.cd_white;
  const Grid& g = *st.grid;
  r.blockage = (M_PI / 4) / ((g.axis(1).hi() - g.axis(1).lo()) * (g.axis(2).hi() - g.axis(2).lo()));
  r.cells = g.CellCount();
  r.steps = s.step();
  r.seconds = MPI_Wtime() - t0;
  r.grid = g.Describe();
  return r;
}

std::vector<double> SphereDragHistory(MPI_Comm comm, double re, double h, int steps) {
  SphereSetup st = MakeSphere(comm, re, h, 4, 1.25, 0.5);
  std::vector<double> cd;
  for (int k = 0; k < steps; ++k) {
    const StepRecord& r = st.solver->Step();
    cd.push_back(r.forces[0].total[0] / (0.5 * M_PI / 4));
  }
  return cd;
}

namespace {

// Near field of a plate case: the plate's path plus a margin m (a revolving plate sweeps a
// sector, span direction (sin θ, cos θ, 0), θ = Ω t ∈ [0, Ω t_end]).
void PlateNearField(const PlateCase& c, Eigen::Vector3d* nlo, Eigen::Vector3d* nhi) {
  const double R = c.root + c.span, m = 0.75;
  if (!c.revolving) {
    *nlo = Eigen::Vector3d(-m, -0.5 * c.span - 0.5, -m);
    *nhi = Eigen::Vector3d(c.t_end + m, 0.5 * c.span + 0.5, m);
    return;
  }
  *nlo = Eigen::Vector3d(-m, -m, -m);
  *nhi = Eigen::Vector3d(m, m, m);
  const double sweep = c.Omega() * c.t_end;
  for (int k = 0; k <= 64; ++k) {
    const double th = sweep * k / 64;
    const Eigen::Vector3d tip(R * std::sin(th), R * std::cos(th), 0);
    *nlo = nlo->cwiseMin(tip - Eigen::Vector3d(m, m, m));
    *nhi = nhi->cwiseMax(tip + Eigen::Vector3d(m, m, m));
  }
}

// The plate's motion, its leading edge (body X = +c/2) raised by alpha:
// R_y(−α) X = (cos α, 0, sin α). Revolving: ω = −z, the span (+y) moves towards +x, U = 1 at
// r_ref = r0 + 0.75 span; else translating at U = 1 along +x.
std::shared_ptr<const Motion> PlateMotion(const PlateCase& c, Rigid3d* pose0) {
  const double a = c.alpha_deg * M_PI / 180;
  pose0->rotation = Eigen::Quaterniond(Eigen::AngleAxisd(-a, Eigen::Vector3d::UnitY()));
  if (c.revolving) {
    pose0->translation = Eigen::Vector3d(0, c.root, 0);
    return std::make_shared<RevolvingMotion>(*pose0, Eigen::Vector3d::Zero(),
                                             -Eigen::Vector3d::UnitZ(), c.Omega());
  }
  pose0->translation = Eigen::Vector3d(0, -0.5 * c.span, 0);
  return std::make_shared<TranslationMotion>(*pose0, Eigen::Vector3d(1, 0, 0));
}

// Time-weighted means (the step is adaptive) over [t_mean, t_end], and the coefficients on
// q = 1/2 ρ U² S; the drag also in the frame turning with a revolving plate.
void PlateMeans(const Solver& s, const PlateCase& c, const Motion& motion, const Rigid3d& pose0,
                PlateResult* r) {
  const double q = 0.5 * c.span;
  double nmean = 0;
  for (const StepRecord& h : s.history()) {
    r->time.push_back(h.time);
    r->forces.push_back(h.forces[0]);
    if (h.time < c.t_mean - 1e-9) continue;
    const double w = h.dt;
    r->mean_force += w * h.forces[0].total;
    // Undo the motion's turn since t = 0 (identity when translating).
    const Eigen::Quaterniond turn = motion.At(h.time).pose.rotation * pose0.rotation.conjugate();
    r->mean_force_moving += w * (turn.conjugate() * h.forces[0].total);
    r->mean_pressure += w * h.forces[0].pressure;
    r->mean_power += w * h.forces[0].power;
    r->mean_power_surface += w * h.forces[0].power_surface;
    nmean += w;
  }
  if (!(nmean > 0))
    throw MakeError("cfd plate: no steps in the averaging window [", c.t_mean, ", ", c.t_end, "]");
  r->mean_force /= nmean;
  r->mean_force_moving /= nmean;
  r->mean_pressure /= nmean;
  r->mean_power /= nmean;
  r->mean_power_surface /= nmean;
  r->cd = -r->mean_force[0] / q;
  r->cl = r->mean_force[2] / q;
  r->cd_moving = -r->mean_force_moving[0] / q;
  r->cd_pressure = -r->mean_pressure[0] / q;
  r->cl_pressure = r->mean_pressure[2] / q;
}

}  // namespace

PlateResult PlateRun(MPI_Comm comm, const PlateCase& c, const Progress& progress) {
  if (!(c.h > 0) || !(c.span > 0) || !(c.re > 0) || !(c.t_end > 0))
    throw MakeError("cfd plate: h, span, Re and t_end must be positive");
  if (c.revolving && !(c.root >= 0)) throw MakeError("cfd plate: the root offset must be >= 0");
  Eigen::Vector3d nlo, nhi;
  PlateNearField(c, &nlo, &nhi);
  std::array<Axis, 3> axes;  // far field stretched out by `far`
  for (int d = 0; d < 3; ++d)
    axes[d] = Axis::Stretched(nlo[d] - c.far, nhi[d] + c.far, nlo[d], nhi[d], c.h, c.ratio,
                              kMgCellMultiple);
  std::array<std::array<BoundaryCondition, 2>, 3> bc;  // fluid at rest, closed box
  Grid grid(comm, axes, bc);
  SolverOptions o;
  o.re = c.re;
  // Adaptive dt near CFL = cfl (dt ~ h: space and time are refined together). A fixed
  // dt = cfl h does not do: the impulsive start's flow round a sharp edge grows as h^-1/2.
  o.dt = c.cfl * c.h;
  o.adaptive_dt = true;
  o.cfl_target = c.cfl;
  o.plate_model = c.plate_model;
  SetCheckpointing(c.files, &o);
  Solver s(grid, o);
  Rigid3d pose0;
  const std::shared_ptr<const Motion> motion = PlateMotion(c, &pose0);
  const int nc = std::max(2, int(std::ceil(1.0 / c.h))), ns = std::max(2, int(std::ceil(c.span / c.h)));
  auto plate = s.AddPlate("plate", RigidPlateCallback(RectangularPlate(1, c.span, nc, ns,
                                                                       c.thickness), motion));
  const double t0 = MPI_Wtime();
  RunWithFiles(s, c.files, c.t_end, progress, c.t_mean);
  PlateResult r;
  PlateMeans(s, c, *motion, pose0, &r);
  r.t_eff = plate->EffectiveThickness();
  r.s_momentum = s.timings().momentum;
  r.s_poisson = s.timings().poisson;
  r.s_ib = s.timings().ib;
  r.s_forces = s.timings().forces;
  r.cells = grid.CellCount();
  r.steps = s.step();
  r.seconds = MPI_Wtime() - t0;
  r.grid = grid.Describe();
  return r;
}

std::vector<double> PlateForceHistory(MPI_Comm comm, int steps) {
  PlateCase c;
  c.alpha_deg = 45;
  c.span = 1.5;
  c.h = 1.0 / 6;
  c.far = 1.5;
  c.ratio = 1.3;
  c.cfl = 0.5;
  c.t_end = steps * c.cfl * c.h;
  c.t_mean = 0;
  const PlateResult r = PlateRun(comm, c);
  std::vector<double> out;
  for (const BodyForce& f : r.forces) {
    out.push_back(f.total[0]);
    out.push_back(f.total[2]);
    out.push_back(f.power);
  }
  return out;
}

PlateStudy PlateGridStudy(MPI_Comm comm, const PlateCase& c, const std::vector<double>& hs,
                          const Progress& progress) {
  PlateStudy st;
  for (double h : hs) {
    PlateCase k = c;
    k.h = h;
    st.h.push_back(h);
    st.runs.push_back(PlateRun(comm, k, progress));
  }
  for (size_t g = 1; g < st.runs.size(); ++g) {
    const PlateResult &a = st.runs[g - 1], &b = st.runs[g];
    st.change.push_back((b.mean_force - a.mean_force).norm() / b.mean_force.norm());
    st.cd_change.push_back(std::abs(b.cd - a.cd) / std::max(std::abs(b.cd), 1e-12));
    st.cl_change.push_back(std::abs(b.cl - a.cl) / std::max(std::abs(b.cl), 1e-12));
  }
  return st;
}

}  // namespace wingbeat::ns
