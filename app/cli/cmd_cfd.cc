// wingbeat cfd: the bundled Navier-Stokes solver's validation cases and benchmarks.
//   wingbeat cfd validate [--quick]        sphere drag table vs White (1991) + convergence
//   wingbeat cfd sphere --re R --grid N    one sphere-drag run (N cells per diameter)
//   wingbeat cfd taylor-green --n N        Taylor-Green convergence from N cells per 2 pi
//   wingbeat cfd bench --n N --steps S     ns per cell per step on an N^3 periodic box
// PETSc options (-p_pc_type hypre, -vel_ksp_type gmres, -log_view, ...) pass through; run
// under mpirun for several ranks.

#include <sys/resource.h>

#include <time.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <petscsys.h>

#include "app/cli/commands.h"
#include "app/cli/progress_bar.h"
#include "core/error.h"
#include "solver_bridge/ns/solver.h"
#include "solver_bridge/ns/validation.h"

namespace wingbeat::cli {
namespace {

// Initialises PETSc with the subcommand's unparsed arguments; finalises on scope exit.
class PetscSession {
 public:
  explicit PetscSession(const std::vector<std::string>& extras) {
    args_.push_back("wingbeat");
    for (const auto& e : extras) args_.push_back(e);
    for (auto& a : args_) argv_.push_back(a.data());
    argv_.push_back(nullptr);
    int argc = int(args_.size());
    char** argv = argv_.data();
    if (PetscInitialize(&argc, &argv, nullptr, nullptr) != 0)
      throw Error("cfd: PETSc failed to initialise");
  }
  ~PetscSession() { PetscFinalize(); }
  PetscSession(const PetscSession&) = delete;
  PetscSession& operator=(const PetscSession&) = delete;

 private:
  std::vector<std::string> args_;
  std::vector<char*> argv_;
};

bool Root() {
  int r = 0;
  MPI_Comm_rank(PETSC_COMM_WORLD, &r);
  return r == 0;
}

template <typename... A>
void Out(const char* fmt, A... a) {
  if (Root()) {
    std::printf(fmt, a...);
    std::fflush(stdout);
  }
}

void PrintSphereHeader() {
  Out("%6s %8s %9s %9s %8s %8s %9s %9s %9s %6s\n", "Re", "h(D)", "C_D", "White", "error",
      "drift", "C_D,p", "C_D,v", "cells", "s");
}
void PrintSphere(const ns::SphereResult& r, double h) {
  Out("%6.2f %8.4f %9.4f %9.4f %+7.2f%% %7.2f%% %9.4f %9.4f %9ld %6.0f\n", r.re, h, r.cd,
      r.cd_white, 100 * r.rel_error, 100 * r.cd_drift, r.cd_pressure, r.cd_viscous, r.cells,
      r.seconds);
}

void PrintConvergence(const char* name, const ns::ConvergenceResult& c) {
  Out("Taylor-Green (%s): t = 1, Re = 10, dt ~ h\n", name);
  Out("%6s %9s %11s %11s %7s %7s\n", "n", "dt", "L2 error", "Linf error", "L2 ord", "Linf ord");
  for (size_t g = 0; g < c.runs.size(); ++g) {
    const auto& r = c.runs[g];
    if (g == 0) Out("%6d %9.5f %11.3e %11.3e\n", r.n, r.dt, r.l2, r.linf);
    else
      Out("%6d %9.5f %11.3e %11.3e %7.2f %7.2f\n", r.n, r.dt, r.l2, r.linf, c.l2_order[g - 1],
          c.linf_order[g - 1]);
  }
}

double CpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

double MaxRssMiB() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

}  // namespace

void AddCfdCommand(CLI::App& app) {
  auto* cfd = app.add_subcommand(
      "cfd",
      "Bundled incompressible Navier-Stokes solver (MAC grid, PETSc, immersed boundary):\n"
      "validation cases and benchmarks. PETSc options (e.g. -p_pc_type hypre) pass through.");
  cfd->require_subcommand(1);

  auto* validate = cfd->add_subcommand(
      "validate", "Sphere drag at Re = 0.5..20 vs White (1991) and Taylor-Green convergence");
  validate->allow_extras();
  auto quick = std::make_shared<bool>(false);
  auto vh = std::make_shared<double>(0);
  validate->add_flag("--quick", *quick, "coarse grids, short runs (about a minute)");
  validate->add_option("--h", *vh, "near-field cell width in diameters (default 1/16, quick 1/8)");
  validate->callback([validate, quick, vh] {
    PetscSession petsc(validate->remaining());
    PrintConvergence("uniform", ns::TaylorGreenConvergence(PETSC_COMM_WORLD, *quick ? 16 : 32, 10,
                                                           1.0, 0.4, false));
    PrintConvergence("stretched", ns::TaylorGreenConvergence(PETSC_COMM_WORLD,
                                                             *quick ? 16 : 32, 10, 1.0, 0.4, true));
    const std::vector<double> res = *quick ? std::vector<double>{1, 10}
                                           : std::vector<double>{0.5, 1, 2, 5, 10, 20};
    ns::SphereCase c;
    c.h = *vh > 0 ? *vh : (*quick ? 1.0 / 8 : 1.0 / 16);
    c.far = *quick ? 8 : 20;
    c.ratio = *quick ? 1.2 : 1.12;
    Out("Sphere drag (D = 1, U = 1), far field %.0f D, stretching <= %.2f\n", c.far, c.ratio);
    PrintSphereHeader();
    for (double re : res) {
      c.re = re;
      c.t_end = *quick ? 8 : std::max(15.0, 30.0 / std::sqrt(re));
      const ns::SphereResult r = ns::SphereDrag(PETSC_COMM_WORLD, c);
      PrintSphere(r, c.h);
      if (re == res.front()) Out("  (blockage %.4f%%; %s)\n", 100 * r.blockage, r.grid.c_str());
    }
  });

  auto* sphere = cfd->add_subcommand("sphere", "Drag of a fixed sphere in a uniform stream");
  sphere->allow_extras();
  struct SphereOpts {
    double re = 10, grid = 16, far = 20, ratio = 1.12, t_end = 0, cfl = 0.5;
    std::string csv, json, vtk;
  };
  auto so = std::make_shared<SphereOpts>();
  sphere->add_option("--re", so->re, "Reynolds number U D / nu")->required();
  sphere->add_option("--grid", so->grid, "cells per diameter in the near field");
  sphere->add_option("--far", so->far, "far-field distance in diameters");
  sphere->add_option("--ratio", so->ratio, "maximum cell stretching ratio");
  sphere->add_option("--t-end", so->t_end, "dimensionless end time (default by Re)");
  sphere->add_option("--cfl", so->cfl, "time step as a CFL number in the near field");
  sphere->callback([sphere, so] {
    PetscSession petsc(sphere->remaining());
    if (so->grid < 2) throw Error("cfd sphere: --grid must be at least 2");
    ns::SphereCase c;
    c.re = so->re;
    c.h = 1.0 / so->grid;
    c.far = so->far;
    c.ratio = so->ratio;
    c.cfl = so->cfl;
    c.t_end = so->t_end > 0 ? so->t_end : std::max(15.0, 30.0 / std::sqrt(so->re));
    ProgressBar bar(Root());
    const ns::SphereResult r = ns::SphereDrag(PETSC_COMM_WORLD, c, bar.MakeProgress());
    bar.Finish();
    PrintSphereHeader();
    PrintSphere(r, c.h);
    Out("blockage %.4f%%; %s; %d steps\n", 100 * r.blockage, r.grid.c_str(), r.steps);
  });

  auto* tg = cfd->add_subcommand("taylor-green", "Taylor-Green vortex convergence study");
  tg->allow_extras();
  auto tn = std::make_shared<int>(32);
  auto tst = std::make_shared<bool>(false);
  tg->add_option("--n", *tn, "cells per 2 pi on the coarsest of three grids");
  tg->add_flag("--stretched", *tst, "smoothly non-uniform periodic grid");
  tg->callback([tg, tn, tst] {
    PetscSession petsc(tg->remaining());
    PrintConvergence(*tst ? "stretched" : "uniform",
                     ns::TaylorGreenConvergence(PETSC_COMM_WORLD, *tn, 10, 1.0, 0.4, *tst));
  });

  auto* bench = cfd->add_subcommand("bench", "Time steps on an N^3 periodic Taylor-Green box");
  bench->allow_extras();
  auto bn = std::make_shared<int>(100);
  auto bs = std::make_shared<int>(10);
  bench->add_option("--n", *bn, "cells per axis");
  bench->add_option("--steps", *bs, "timed steps (after 2 warm-up steps)");
  bench->callback([bench, bn, bs] {
    PetscSession petsc(bench->remaining());
    const int n = *bn;
    const double L = 2 * M_PI;
    std::array<ns::Axis, 3> axes{ns::Axis::Uniform(0, L, n, true), ns::Axis::Uniform(0, L, n, true),
                                 ns::Axis::Uniform(0, L, n, true)};
    std::array<std::array<ns::BoundaryCondition, 2>, 3> bc;
    for (auto& a : bc)
      for (auto& s : a) s.type = ns::BcType::kPeriodic;
    const double rss0 = MaxRssMiB();
    ns::Grid grid(PETSC_COMM_WORLD, axes, bc);
    ns::SolverOptions o;
    o.re = 100;
    o.dt = 0.5 * L / n;
    o.cfl_max = 3;
    ns::Solver s(grid, o);
    s.SetInitialVelocity([](const Eigen::Vector3d& x) {
      return Eigen::Vector3d(std::sin(x[0]) * std::cos(x[1]) * std::cos(x[2]),
                             -std::cos(x[0]) * std::sin(x[1]) * std::cos(x[2]), 0);
    });
    s.Step();
    s.Step();
    const ns::Timings t0 = s.timings();
    const double cpu0 = CpuSeconds();
    long pits = 0, vits = 0;
    for (int k = 0; k < *bs; ++k) {
      const auto& r = s.Step();
      pits += r.p_iterations;
      vits += r.vel_iterations;
    }
    const ns::Timings& t1 = s.timings();
    double cpu = CpuSeconds() - cpu0, cpu_max = 0;
    MPI_Allreduce(&cpu, &cpu_max, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
    const double cells = double(grid.CellCount()), steps = *bs;
    const double total = t1.total - t0.total, pois = t1.poisson - t0.poisson,
                 mom = t1.momentum - t0.momentum;
    int size = 1;
    MPI_Comm_size(PETSC_COMM_WORLD, &size);
    double rss = MaxRssMiB() - rss0, rss_sum = 0;
    MPI_Allreduce(&rss, &rss_sum, 1, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
    Out("bench: %d^3 = %.0f cells, %d rank(s), Poisson %s, %d steps\n", n, cells, size,
        s.PoissonDescription().c_str(), *bs);
    Out("  %.1f ns/cell/step total (momentum %.1f, Poisson %.1f = %.0f%%), Poisson its/step "
        "%.1f, velocity its/step %.1f (3 components)\n",
        1e9 * total / (cells * steps), 1e9 * mom / (cells * steps), 1e9 * pois / (cells * steps),
        100 * pois / total, pits / steps, vits / steps);
    Out("  %.1f ns/cell/step CPU time of the busiest rank (wall clock above; the machine may be "
        "shared)\n", 1e9 * cpu_max / (cells * steps));
    Out("  memory ~%.0f bytes/cell (max RSS growth, all ranks)\n", rss_sum * 1048576.0 / cells);
  });
}

}  // namespace wingbeat::cli
