// Validation cases: Taylor-Green decay (order of accuracy) and sphere drag vs White (1991).
#include "solver_bridge/ns/validation.h"

#include <cmath>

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
struct SphereSetup {
  std::unique_ptr<Grid> grid;
  std::unique_ptr<Solver> solver;
};
SphereSetup MakeSphere(MPI_Comm comm, double re, double h, double far, double ratio,
                       double cfl) {
  std::array<Axis, 3> axes{Axis::Stretched(-far, 1.5 * far, -0.75, 1.75, h, ratio),
                           Axis::Stretched(-far, far, -0.75, 0.75, h, ratio),
                           Axis::Stretched(-far, far, -0.75, 0.75, h, ratio)};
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
  st.solver = std::make_unique<Solver>(*st.grid, o);
  st.solver->AddBody(std::make_shared<Body>("sphere", std::make_shared<Sphere>(0.5),
                                            std::make_shared<FixedMotion>()));
  st.solver->SetInitialVelocity([](const Eigen::Vector3d&) { return Eigen::Vector3d(1, 0, 0); });
  return st;
}
}  // namespace

SphereResult SphereDrag(MPI_Comm comm, const SphereCase& c, const Progress& progress) {
  SphereSetup st = MakeSphere(comm, c.re, c.h, c.far, c.ratio, c.cfl);
  Solver& s = *st.solver;
  const double q = 0.5 * M_PI / 4;  // 1/2 rho U^2 A
  const double t0 = MPI_Wtime();
  s.Run(c.t_end, progress);
  SphereResult r;
  r.re = c.re;
  const auto& hist = s.history();
  if (hist.empty()) throw MakeError("cfd sphere: no time steps were run");
  const BodyForce& f = hist.back().forces[0];
  r.cd = f.total[0] / q;
  r.cd_pressure = f.pressure[0] / q;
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

}  // namespace wingbeat::ns
