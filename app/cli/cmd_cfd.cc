// wingbeat cfd: the bundled Navier-Stokes solver's validation cases and benchmarks.
//   wingbeat cfd validate [--quick]        sphere drag table vs White (1991), Taylor-Green and
//                                          flat-plate grid convergence
//   wingbeat cfd sphere --re R --grid N    one sphere-drag run (N cells per diameter)
//   wingbeat cfd taylor-green --n N        Taylor-Green convergence from N cells per 2 pi
//   wingbeat cfd bench --n N --steps S     ns per cell per step on an N^3 periodic box
//   wingbeat cfd plate --alpha A [--revolving] --grid N    one flat-plate run (N cells/chord)
//   wingbeat cfd plate-study --alpha A [--revolving]       three grids: change in mean forces
//   wingbeat cfd qs-coefficients --re R --aspect A -o F    revolving plates at 0..90 deg → the
//                                          quasi-steady C_L(α), C_D(α) fit (aero --coefficients F)
// PETSc options (-p_pc_type hypre, -vel_ksp_type gmres, -log_view, ...) pass through; run
// under mpirun for several ranks.

#include <sys/resource.h>

#include <time.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <petscsys.h>

#include "app/cli/commands.h"
#include "app/cli/progress_bar.h"
#include "app/cli/validators.h"
#include "core/analysis.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/output_files.h"
#include "core/geometry.h"
#include "solver_bridge/aero.h"
#include "solver_bridge/ns/solver.h"
#include "solver_bridge/qs_coefficients.h"
#include "solver_bridge/ns/validation.h"

namespace wingbeat::cli {
namespace {

// Initialises PETSc with the subcommand's unparsed arguments; finalises on scope exit.
class PetscSession {
 public:
  explicit PetscSession(const CLI::App* command) {
    // The subcommands pass their unparsed arguments to PETSc, whose options take one dash; a
    // mistyped "--option" would otherwise vanish into PETSc's database unused. The message
    // lists the options the subcommand has.
    const std::vector<std::string> extras = command->remaining();
    for (const auto& e : extras)
      if (e.rfind("--", 0) == 0) {
        std::string known;
        for (const CLI::Option* opt : command->get_options())
          for (const std::string& name : opt->get_lnames())
            if (name != "help") known += (known.empty() ? "--" : ", --") + name;
        throw MakeError("cfd ", command->get_name(), ": unknown option '", e, "' (its options: ",
                        known, "; see --help)");
      }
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

// --vtk, --checkpoint, --checkpoint-every, --restart and --force for the single-run
// subcommands.
void AddRunFileOptions(CLI::App* c, ns::RunFiles* files, bool* force) {
  c->add_flag("--force", *force, "overwrite existing --vtk, --checkpoint and --csv files");
  c->add_option("--vtk", files->vtk_path, "write the final flow field (legacy VTK, ParaView)");
  c->add_option("--checkpoint", files->checkpoint_path, "checkpoint file (with --checkpoint-every)");
  c->add_option("--checkpoint-every", files->checkpoint_every, "write the checkpoint every N steps")
      ->check(CLI::PositiveNumber);
  c->add_option("--restart", files->restart_path, "continue from this checkpoint to --t-end");
}

// Before the run: the options go together, and every file it writes (`csv` too, where given)
// is new or --force replaces it; their folders are made where missing.
void CheckRunFiles(const ns::RunFiles& files, const std::string& csv, bool force) {
  if (files.checkpoint_path.empty() != (files.checkpoint_every == 0))
    throw Error("cfd: --checkpoint and --checkpoint-every go together");
  if (!files.restart_path.empty() && !std::filesystem::exists(files.restart_path))
    throw MakeError(files.restart_path, ": no such checkpoint");
  std::vector<std::filesystem::path> outputs;
  if (!files.vtk_path.empty()) outputs.push_back(files.vtk_path);
  if (!files.checkpoint_path.empty()) {
    outputs.push_back(files.checkpoint_path);
    outputs.push_back(files.checkpoint_path + ".json");
  }
  if (!csv.empty()) outputs.push_back(csv);
  CheckOutputFiles(outputs, force);
  for (const std::filesystem::path& p : outputs)
    if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path());
}

// The immersed plates are validated at CFL 0.125-0.5 (tests/solver_bridge/ns); at CFL 5 a plate at Re 10,
// alpha 45 gives C_D 1.30 instead of 2.36: the time step outruns the forcing.
constexpr double kPlateCflMax = 1.0, kPlateCflValidated = 0.5;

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

// A number the command reports: finite, and a drag positive; else nothing is reported as a
// result (a diverged or unresolved run is an error, not a coefficient).
void CheckResult(const std::string& what, const char* name, double v, bool positive = false) {
  if (!std::isfinite(v) || (positive && !(v > 0)))
    throw MakeError(what, ": ", name, " = ", v, " is not a finite", positive ? " positive" : "",
                    " number; the run did not resolve the flow (refine --grid, lower --cfl)");
}
void CheckSphere(const ns::SphereResult& r) {
  CheckResult("cfd sphere", "C_D", r.cd, true);
  CheckResult("cfd sphere", "C_D,p", r.cd_pressure);
  CheckResult("cfd sphere", "C_D,v", r.cd_viscous);
}
void CheckPlate(const ns::PlateResult& r) {
  CheckResult("cfd plate", "C_D,mov", r.cd_moving, true);
  for (const auto& [name, v] : {std::pair<const char*, double>{"C_D", r.cd}, {"C_L", r.cl},
                                {"C_D,p", r.cd_pressure}, {"C_L,p", r.cl_pressure},
                                {"power", r.mean_power}})
    CheckResult("cfd plate", name, v);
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

// cfd validate's sphere table: drag at Re 0.5–20 (quick: 1, 10) against White (1991), each
// optionally extrapolated from h and h / 1.5 (Richardson, formal order 2).
void ValidateSpheres(bool quick, double h, bool richardson) {
  const std::vector<double> res = quick ? std::vector<double>{1, 10}
                                        : std::vector<double>{0.5, 1, 2, 5, 10, 20};
  ns::SphereCase c;
  // 20 cells per diameter: the error is first order in h plus ~1.4 %, so 16 cells per
  // diameter do not hold 3 % at Re 10.
  c.h = h > 0 ? h : (quick ? 1.0 / 8 : 1.0 / 20);
  c.far = quick ? 8 : 20;
  c.ratio = quick ? 1.2 : 1.12;
  // The steady drag does not depend on dt at CFL 0.5–1 (at CFL 4, Re 0.5 drifts: the pressure
  // part lags), so the full table runs at 1.
  c.cfl = quick ? 0.5 : 1.0;
  const double far0 = c.far;
  Out("Sphere drag (D = 1, U = 1), far field >= %.0f D (and >= 20 / Re D: 10 Oseen lengths), "
      "stretching <= %.2f; pass: |error| < 3%%\n", far0, c.ratio);
  PrintSphereHeader();
  int pass = 0;
  for (double re : res) {
    c.re = re;
    c.far = std::max(far0, quick ? far0 : 20.0 / re);
    // Steady by t = 15 D/U at Re ≥ 1; Re 0.5 is still high at t = 15, hence 15 / Re there.
    c.t_end = quick ? 8 : std::max(15.0, 15.0 / re);
    const ns::SphereResult r = ns::SphereDrag(PETSC_COMM_WORLD, c);
    CheckSphere(r);
    PrintSphere(r, c.h);
    double err = r.rel_error;
    if (richardson) {
      // Richardson: C_inf = C_f + (C_f - C_c) / (q^2 - 1), q = h_c / h_f = 1.5.
      ns::SphereCase f = c;
      f.h = c.h / 1.5;
      const ns::SphereResult rf = ns::SphereDrag(PETSC_COMM_WORLD, f);
      CheckSphere(rf);
      PrintSphere(rf, f.h);
      const double cinf = rf.cd + (rf.cd - r.cd) / (1.5 * 1.5 - 1);
      err = (cinf - r.cd_white) / r.cd_white;
      Out("  Richardson (order 2): C_D %.4f, error %+.2f%%\n", cinf, 100 * err);
    }
    pass += std::abs(err) < 0.03;
    Out("  (far %.0f D, blockage %.4f%%; %s)\n", c.far, 100 * r.blockage, r.grid.c_str());
  }
  Out("sphere: %d of %zu within 3%% of White (1991)\n", pass, res.size());
}

// cfd validate's flat plates: a three-grid study (dt ~ h) of the mean forces, translating and
// revolving.
void ValidatePlates(bool quick) {
  for (int rev = 0; rev < 2; ++rev) {
    ns::PlateCase p;
    p.re = 20;
    p.alpha_deg = 45;
    p.revolving = rev == 1;
    p.span = rev ? 1 : 2;
    p.far = 2;
    p.ratio = 1.3;
    p.t_end = rev ? 1.2 : 1.5;
    p.t_mean = rev ? 0.6 : 0.75;
    const double h0 = quick ? 1.0 / 6 : 1.0 / 12, r = 4.0 / 3;
    const ns::PlateStudy st = ns::PlateGridStudy(PETSC_COMM_WORLD, p, {h0, h0 / r, h0 / (r * r)});
    Out("Flat plate, %s, Re 20, alpha 45, span %.0f c, dt = 0.5 h, means over [%.2f, %.2f]\n",
        rev ? "revolving" : "translating", p.span, p.t_mean, p.t_end);
    Out("%8s %8s %8s %8s %9s %9s %6s\n", "h(c)", "C_D", "C_L", "C_L,p", "power", "cells", "s");
    for (size_t g = 0; g < st.runs.size(); ++g)
      Out("%8.4f %8.4f %8.4f %8.4f %9.4f %9ld %6.0f\n", st.h[g], st.runs[g].cd, st.runs[g].cl,
          st.runs[g].cl_pressure, st.runs[g].mean_power, st.runs[g].cells, st.runs[g].seconds);
    const double worst = std::max(st.cd_change.back(), st.cl_change.back());
    Out("  change on the last refinement: C_D %.2f%%, C_L %.2f%% (force vector |dF|/|F| "
        "%.2f%%): %s\n", 100 * st.cd_change.back(), 100 * st.cl_change.back(),
        100 * st.change.back(), worst < 0.03 ? "C_D, C_L converged (< 3%)" : "not converged");
  }
}

void AddValidateCommand(CLI::App* cfd) {
  auto* validate = cfd->add_subcommand(
      "validate", "Sphere drag at Re = 0.5..20 vs White (1991) and Taylor-Green convergence");
  validate->allow_extras();
  auto quick = std::make_shared<bool>(false);
  auto vh = std::make_shared<double>(0);
  validate->add_flag("--quick", *quick, "coarse grids, short runs (a few minutes)");
  validate->add_option("--h", *vh, "near-field cell width in diameters (default 1/20, quick 1/8)")
      ->check(FiniteIn(0.005, 0.5, "the cell width"));
  auto rich = std::make_shared<bool>(false);
  validate->add_flag("--richardson", *rich,
                     "also run each sphere at h / 1.5 and extrapolate C_D (formal order 2)");
  validate->callback([validate, quick, vh, rich] {
    PetscSession petsc(validate);
    PrintConvergence("uniform", ns::TaylorGreenConvergence(PETSC_COMM_WORLD, *quick ? 16 : 32, 10,
                                                           1.0, 0.4, false));
    PrintConvergence("stretched", ns::TaylorGreenConvergence(PETSC_COMM_WORLD,
                                                             *quick ? 16 : 32, 10, 1.0, 0.4, true));
    ValidateSpheres(*quick, *vh, *rich);
    ValidatePlates(*quick);
  });
}

void AddSphereCommand(CLI::App* cfd) {
  auto* sphere = cfd->add_subcommand("sphere", "Drag of a fixed sphere in a uniform stream");
  sphere->allow_extras();
  struct SphereOpts {
    double re = 10, grid = 20, far = 20, ratio = 1.12, t_end = 0, cfl = 1.0;  // as validate
  };
  auto so = std::make_shared<SphereOpts>();
  auto sphere_files = std::make_shared<ns::RunFiles>();
  auto sphere_force = std::make_shared<bool>(false);
  AddRunFileOptions(sphere, sphere_files.get(), sphere_force.get());
  sphere->add_option("--re", so->re, "Reynolds number U D / nu")
      ->required()
      ->check(FiniteIn(1e-3, 1e4, "the Reynolds number"));
  sphere->add_option("--grid", so->grid, "cells per diameter in the near field (2-200)");
  sphere->add_option("--far", so->far, "far-field distance in diameters (1.2-1000)")
      ->check(FiniteIn(1.2, 1000, "the far-field distance"));
  sphere->add_option("--ratio", so->ratio, "maximum cell stretching ratio")
      ->check(FiniteIn(1.0, 2.0, "the stretching ratio"));
  sphere->add_option("--t-end", so->t_end, "dimensionless end time (default max(15, 15 / Re))")
      ->check(FinitePositive("the end time"));
  sphere->add_option("--cfl", so->cfl, "time step as a CFL number in the near field (0.01-2)")
      ->check(FiniteIn(0.01, 2.0, "the CFL number"));
  sphere->callback([sphere, so, sphere_files, sphere_force] {
    PetscSession petsc(sphere);
    if (!(so->grid >= 2 && so->grid <= 200))
      throw Error("cfd sphere: --grid must be at least 2 and at most 200 cells per diameter");
    CheckRunFiles(*sphere_files, "", *sphere_force);
    ns::SphereCase c;
    c.re = so->re;
    c.h = 1.0 / so->grid;
    c.far = so->far;
    c.ratio = so->ratio;
    c.cfl = so->cfl;
    c.t_end = so->t_end > 0 ? so->t_end : std::max(15.0, 15.0 / so->re);  // see validate
    c.files = *sphere_files;
    ProgressBar bar(Root());
    const ns::SphereResult r = ns::SphereDrag(PETSC_COMM_WORLD, c, bar.MakeProgress());
    bar.Finish();
    CheckSphere(r);
    PrintSphereHeader();
    PrintSphere(r, c.h);
    Out("blockage %.4f%%; %s; %d steps; C_D,p from the pressure jump %.4f\n", 100 * r.blockage,
        r.grid.c_str(), r.steps, r.cd_pressure_jump);
  });
}

// Flat plates (plate.h): a single run and the three-grid / time-step study share these options.
struct PlateOpts {
  double re = 20, alpha = 90, span = 2, grid = 8, far = 4, ratio = 1.2, t_end = 2, t_mean = 1,
         cfl = 0.5, thickness = 0, refine = 1.5;
  bool revolving = false, force = false;
  std::string csv, plate_model = "sharp";
};

void AddPlateOptions(CLI::App* c, PlateOpts* po, bool study) {
  c->allow_extras();
  c->add_option("--re", po->re, "Reynolds number U c / nu")
      ->check(FiniteIn(1e-3, 1e4, "the Reynolds number"));
  c->add_option("--alpha", po->alpha, "angle of attack in degrees")
      ->check(FiniteIn(-180, 180, "the angle of attack"));
  c->add_option("--span", po->span, "span in chords (aspect ratio)")
      ->check(FiniteIn(0.01, 100, "the span"));
  c->add_option("--grid", po->grid, study ? "cells per chord on the coarsest grid (2-200)"
                                          : "cells per chord in the near field (2-200)");
  c->add_option("--far", po->far, "far-field margin in chords (0.5-1000)")
      ->check(FiniteIn(0.5, 1000, "the far-field margin"));
  c->add_option("--ratio", po->ratio, "maximum cell stretching ratio")
      ->check(FiniteIn(1.0, 2.0, "the stretching ratio"));
  c->add_option("--t-end", po->t_end, "dimensionless end time")
      ->check(FinitePositive("the end time"));
  c->add_option("--t-mean", po->t_mean, "mean forces from this time to t-end")
      ->check(FiniteNonNegative("the averaging start"));
  c->add_option("--cfl", po->cfl, "CFL the adaptive time step keeps (dt ~ h; 0.01-1, validated "
                                  "0.125-0.5)")
      ->check(FiniteIn(0.01, kPlateCflMax, "the CFL number (the plates are validated at "
                                           "0.125-0.5 and go wrong at larger ones)"));
  c->add_option("--thickness", po->thickness, "plate thickness in chords")
      ->check(FiniteIn(0, 1, "the thickness"));
  c->add_flag("--revolving", po->revolving, "revolve about z (root 0.25 c from the axis)");
  c->add_option("--plate", po->plate_model,
                "plate model: sharp (zero thickness) or slab (1.05 h thick)")
      ->capture_default_str();
  if (study) c->add_option("--refine", po->refine, "grid refinement ratio between runs");
  else c->add_option("--csv", po->csv, "write the force history (CSV)");
}

ns::PlateCase PlateCaseFrom(const PlateOpts& po) {
  ns::PlateCase c;
  c.re = po.re;
  c.alpha_deg = po.alpha;
  c.span = po.span;
  c.far = po.far;
  c.ratio = po.ratio;
  c.t_end = po.t_end;
  c.t_mean = po.t_mean;
  c.cfl = po.cfl;
  c.thickness = po.thickness;
  c.revolving = po.revolving;
  c.plate_model = ns::ParsePlateModel(po.plate_model);
  if (!(po.grid >= 2 && po.grid <= 200))
    throw Error("cfd plate: --grid must be at least 2 and at most 200 cells per chord");
  if (!(po.t_mean < po.t_end))
    throw MakeError("cfd plate: --t-mean ", po.t_mean, " must be below --t-end ", po.t_end);
  if (po.cfl > kPlateCflValidated)
    std::fprintf(stderr, "wingbeat: warning: --cfl %g is above the plates' validated range "
                         "0.125-0.5; the forces may be off\n", po.cfl);
  c.h = 1.0 / po.grid;
  return c;
}

void PrintPlateHeader() {
  Out("%8s %8s %8s %8s %8s %8s %8s %9s %9s %9s %7s %6s\n", "h(c)", "C_D", "C_L", "C_D,mov",
      "C_D,p", "C_L,p", "T_eff", "power", "P_probe", "cells", "steps", "s");
}

// C_D,mov: the drag in the frame moving with the plate (for a revolving plate C_D is the lab x
// component, which turns with it).
void PrintPlate(const ns::PlateResult& r, double h) {
  Out("%8.4f %8.4f %8.4f %8.4f %8.4f %8.4f %8.4f %9.4f %9.4f %9ld %7d %6.0f\n", h, r.cd, r.cl,
      r.cd_moving, r.cd_pressure, r.cl_pressure, r.t_eff, r.mean_power, r.mean_power_surface,
      r.cells, r.steps, r.seconds);
}

// The plate's force history, one row per step (rank 0 writes).
void WritePlateCsv(const ns::PlateResult& r, const std::string& csv) {
  if (csv.empty() || !Root()) return;
  std::string text = "time,Fx,Fy,Fz,Fpx,Fpy,Fpz,Mx,My,Mz,power,power_probe\n";
  char row[512];
  for (size_t k = 0; k < r.time.size(); ++k) {
    const ns::BodyForce& b = r.forces[k];
    std::snprintf(row, sizeof row, "%.6f,%.8g,%.8g,%.8g,%.8g,%.8g,%.8g,%.8g,%.8g,%.8g,%.8g,%.8g\n",
                  r.time[k], b.total[0], b.total[1], b.total[2], b.pressure[0], b.pressure[1],
                  b.pressure[2], b.moment[0], b.moment[1], b.moment[2], b.power, b.power_surface);
    text += row;
  }
  WriteTextFileAtomically(csv, text);
}

void AddPlateCommand(CLI::App* cfd, const std::shared_ptr<PlateOpts>& po) {
  auto* plate = cfd->add_subcommand("plate", "Impulsively started flat plate (translating or "
                                             "revolving): mean force coefficients");
  AddPlateOptions(plate, po.get(), false);
  auto files = std::make_shared<ns::RunFiles>();
  AddRunFileOptions(plate, files.get(), &po->force);
  plate->callback([plate, po, files] {
    PetscSession petsc(plate);
    CheckRunFiles(*files, po->csv, po->force);
    ns::PlateCase c = PlateCaseFrom(*po);
    c.files = *files;
    ProgressBar bar(Root());
    const ns::PlateResult r = ns::PlateRun(PETSC_COMM_WORLD, c, bar.MakeProgress());
    bar.Finish();
    CheckPlate(r);
    Out("plate: %s, Re %.1f, alpha %.1f deg, span %.2f c; means over t in [%.2f, %.2f]\n",
        c.revolving ? "revolving" : "translating", c.re, c.alpha_deg, c.span, c.t_mean, c.t_end);
    PrintPlateHeader();
    PrintPlate(r, c.h);
    Out("%s\ntime (wall s): momentum %.2f, Poisson %.2f, IB classify + assembly %.2f, forces "
        "%.2f\n", r.grid.c_str(), r.s_momentum, r.s_poisson, r.s_ib, r.s_forces);
    WritePlateCsv(r, po->csv);
  });
}

void AddPlateStudyCommand(CLI::App* cfd, const std::shared_ptr<PlateOpts>& po) {
  auto* pstudy = cfd->add_subcommand(
      "plate-study", "Grid / time-step study of a flat plate on three grids (dt ~ h): change "
                     "of the mean forces between grids");
  AddPlateOptions(pstudy, po.get(), true);
  pstudy->callback([pstudy, po] {
    PetscSession petsc(pstudy);
    const ns::PlateCase c = PlateCaseFrom(*po);
    if (!(po->refine > 1 && po->refine <= 4))
      throw Error("cfd plate-study: --refine must be > 1 and at most 4");
    const std::vector<double> hs{c.h, c.h / po->refine, c.h / (po->refine * po->refine)};
    Out("plate study: %s, Re %.1f, alpha %.1f deg, span %.2f c, dt = %.2f h; means over t in "
        "[%.2f, %.2f]\n", c.revolving ? "revolving" : "translating", c.re, c.alpha_deg, c.span,
        c.cfl, c.t_mean, c.t_end);
    ProgressBar bar(Root());
    const ns::PlateStudy st = ns::PlateGridStudy(PETSC_COMM_WORLD, c, hs, bar.MakeProgress());
    bar.Finish();
    for (const ns::PlateResult& run : st.runs) CheckPlate(run);
    PrintPlateHeader();
    for (size_t g = 0; g < st.runs.size(); ++g) PrintPlate(st.runs[g], st.h[g]);
    for (size_t g = 0; g < st.change.size(); ++g)
      Out("change grid %zu -> %zu: |dF|/|F| %.2f%%, C_D %.2f%%, C_L %.2f%%\n", g, g + 1,
          100 * st.change[g], 100 * st.cd_change[g], 100 * st.cl_change[g]);
    Out("C_D and C_L converged (< 3%% change on the last refinement): %s\n",
        std::max(st.cd_change.back(), st.cl_change.back()) < 0.03 ? "yes" : "no");
  });
}

// Quasi-steady coefficients from revolving plates (solver_bridge/qs_coefficients.h).
struct QsOpts {
  aero::RevolvingPlateOptions plate;
  std::string kinematics, output;
  bool force = false;
};

void AddQsOptions(CLI::App* qs, QsOpts* qo) {
  qs->allow_extras();
  qs->add_option("--kinematics", qo->kinematics,
                 "kinematics.json from 'analyse': Re and aspect ratio R/c from the recording")
      ->check(CLI::ExistingFile);
  auto number = [qs](const char* name, double* field, const char* help, double lo, double hi,
                     const char* what) {
    qs->add_option(name, *field, help)->check(FiniteIn(lo, hi, what));
  };
  aero::RevolvingPlateOptions& p = qo->plate;
  number("--re", &p.reynolds, "Reynolds number U c / nu (U at 0.75 span)", 1e-3, 1e4,
         "the Reynolds number");
  number("--aspect", &p.aspect, "span / chord of the plate", 0.1, 100, "the aspect ratio");
  number("--root", &p.root, "axis to plate root, chords", 0, 100, "the root offset");
  number("--grid", &p.cells_per_chord, "cells per chord in the near field (2-200)", 2, 200,
         "the cells per chord");
  number("--far", &p.far, "far-field margin in chords", 0.5, 1000, "the far-field margin");
  number("--ratio", &p.ratio, "maximum cell stretching ratio", 1.0, 2.0, "the stretching ratio");
  number("--travel", &p.travel, "chords travelled at 0.75 span (run length)", 0.01, 1000,
         "the travel");
  qs->add_option("--mean-from", p.mean_from, "average the forces from this travel on")
      ->check(FiniteNonNegative("the averaging start"));
  qs->add_option("--alphas", qo->plate.alphas_deg, "angles of attack, deg (comma-separated)")
      ->delimiter(',')
      ->check(FiniteIn(0, 90, "each angle of attack"));
  qs->add_option("-o,--output", qo->output, "coefficients JSON to write")->required();
  qs->add_flag("--force", qo->force, "overwrite the output");
}

// The samples against the fit, the fit's formula, and the coefficients file (rank 0).
void ReportQsFit(const aero::RevolvingPlateOptions& o,
                 const std::vector<aero::RevolvingPlateSample>& samples,
                 const aero::CoefficientFit& fit, const std::string& output) {
  const aero::ForceCoefficients& k = fit.coefficients;
  Out("%8s %8s %8s %8s %8s %9s %6s\n", "alpha", "C_L", "fit", "C_D", "fit", "cells", "s");
  for (const auto& x : samples) {
    const double a = DegToRad(x.alpha_deg);
    Out("%8.1f %8.4f %8.4f %8.4f %8.4f %9ld %6.0f\n", x.alpha_deg, x.cl, k.CL(a), x.cd, k.CD(a),
        x.cells, x.seconds);
  }
  Out("C_L = %.4f + %.4f sin(%.4f a %+.2f deg), C_D = %.4f - %.4f cos(%.4f a %+.2f deg); rms "
      "%.4f / %.4f\n", k.l0, k.l1, k.l2, RadToDeg(k.l3), k.d0, k.d1, k.d2, RadToDeg(k.d3),
      fit.rms_cl, fit.rms_cd);
  if (!Root()) return;
  nlohmann::json j = aero::CoefficientsJson(k);
  j["case"] = {{"reynolds", o.reynolds}, {"aspect", o.aspect}, {"root", o.root},
               {"cells_per_chord", o.cells_per_chord}, {"far", o.far}, {"ratio", o.ratio},
               {"travel", o.travel}, {"mean_from", o.mean_from},
               {"normalisation", "F = 1/2 rho Omega^2 c C I2, I2 = int r^2 dr"}};
  j["rms"] = {{"CL", fit.rms_cl}, {"CD", fit.rms_cd}};
  for (const auto& x : samples)
    j["samples"].push_back({{"alpha_deg", x.alpha_deg}, {"CL", x.cl}, {"CD", x.cd}});
  WriteJsonFile(output, j);
  Out("wrote %s\n", output.c_str());
}

void AddQsCoefficientsCommand(CLI::App* cfd) {
  auto qo = std::make_shared<QsOpts>();
  auto* qs = cfd->add_subcommand(
      "qs-coefficients", "Revolving flat plates at a range of angles of attack: the quasi-steady "
                         "C_L(alpha), C_D(alpha) fit that 'aero --coefficients FILE' reads");
  AddQsOptions(qs, qo.get());
  qs->callback([qs, qo] {
    aero::RevolvingPlateOptions o = qo->plate;
    if (!qo->kinematics.empty()) {
      const aero::AeroCase c = aero::CaseFromAnalysis(AnalysisResult::Load(qo->kinematics));
      if (qs->count("--re") == 0) o.reynolds = c.reynolds;
      if (qs->count("--aspect") == 0) o.aspect = c.wing_length_mm / c.mean_chord_mm;
    }
    o.Check();
    CheckOutputFile(qo->output, qo->force);
    const std::filesystem::path out(qo->output);
    if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
    PetscSession petsc(qs);
    Out("qs-coefficients: revolving plate, Re %.2f, aspect ratio %.2f, root %.2f c, %g cells/c, "
        "travel %.1f c (mean from %.1f)\n", o.reynolds, o.aspect, o.root, o.cells_per_chord,
        o.travel, o.mean_from);
    ProgressBar bar(Root());
    const auto samples = aero::RevolvingPlateSamples(PETSC_COMM_WORLD, o, bar.MakeProgress());
    bar.Finish();
    char name[64];
    std::snprintf(name, sizeof name, "cfd-revolving-re%.3g-ar%.3g", o.reynolds, o.aspect);
    ReportQsFit(o, samples, aero::FitForceCoefficients(samples, name), qo->output);
  });
}

void AddTaylorGreenCommand(CLI::App* cfd) {
  auto* tg = cfd->add_subcommand("taylor-green", "Taylor-Green vortex convergence study");
  tg->allow_extras();
  auto tn = std::make_shared<int>(32);
  auto tst = std::make_shared<bool>(false);
  tg->add_option("--n", *tn, "cells per 2 pi on the coarsest of three grids (4-256)")
      ->check(IntIn(4, 256, "the cells per 2 pi"));
  tg->add_flag("--stretched", *tst, "smoothly non-uniform periodic grid");
  tg->callback([tg, tn, tst] {
    PetscSession petsc(tg);
    PrintConvergence(*tst ? "stretched" : "uniform",
                     ns::TaylorGreenConvergence(PETSC_COMM_WORLD, *tn, 10, 1.0, 0.4, *tst));
  });
}

// ns per cell per step, its stages and the memory per cell on an n³ periodic Taylor–Green box,
// after two warm-up steps.
void RunBench(int n_cells, int steps_n) {
  const int n = n_cells;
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
  for (int k = 0; k < steps_n; ++k) {
    const auto& r = s.Step();
    pits += r.p_iterations;
    vits += r.vel_iterations;
  }
  const ns::Timings& t1 = s.timings();
  double cpu = CpuSeconds() - cpu0, cpu_max = 0;
  MPI_Allreduce(&cpu, &cpu_max, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
  const double cells = double(grid.CellCount()), steps = steps_n;
  const double total = t1.total - t0.total, pois = t1.poisson - t0.poisson,
               mom = t1.momentum - t0.momentum;
  int size = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  double rss = MaxRssMiB() - rss0, rss_sum = 0;
  MPI_Allreduce(&rss, &rss_sum, 1, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
  Out("bench: %d^3 = %.0f cells, %d rank(s), Poisson %s, %d steps\n", n, cells, size,
      s.PoissonDescription().c_str(), steps_n);
  Out("  %.1f ns/cell/step total (momentum %.1f, Poisson %.1f = %.0f%%), Poisson its/step "
      "%.1f, velocity its/step %.1f (3 components)\n",
      1e9 * total / (cells * steps), 1e9 * mom / (cells * steps), 1e9 * pois / (cells * steps),
      100 * pois / total, pits / steps, vits / steps);
  Out("  %.1f ns/cell/step CPU time of the busiest rank (wall clock above; the machine may be "
      "shared)\n", 1e9 * cpu_max / (cells * steps));
  Out("  memory ~%.0f bytes/cell (max RSS growth, all ranks)\n", rss_sum * 1048576.0 / cells);
}

void AddBenchCommand(CLI::App* cfd) {
  auto* bench = cfd->add_subcommand("bench", "Time steps on an N^3 periodic Taylor-Green box");
  bench->allow_extras();
  auto bn = std::make_shared<int>(100);
  auto bs = std::make_shared<int>(10);
  bench->add_option("--n", *bn, "cells per axis (4-1000)")
      ->check(IntIn(4, 1000, "the cells per axis"));
  bench->add_option("--steps", *bs, "timed steps (after 2 warm-up steps)")
      ->check(IntIn(1, 100000, "the number of steps"));
  bench->callback([bench, bn, bs] {
    PetscSession petsc(bench);
    RunBench(*bn, *bs);
  });
}

}  // namespace

void AddCfdCommand(CLI::App& app) {
  auto* cfd = app.add_subcommand(
      "cfd",
      "Bundled incompressible Navier-Stokes solver (MAC grid, PETSc, immersed boundary):\n"
      "validation cases and benchmarks. PETSc options (e.g. -p_pc_type hypre) pass through.");
  cfd->require_subcommand(1);
  AddValidateCommand(cfd);
  AddSphereCommand(cfd);
  const auto plate_options = std::make_shared<PlateOpts>();
  AddPlateCommand(cfd, plate_options);
  AddPlateStudyCommand(cfd, plate_options);
  AddQsCoefficientsCommand(cfd);
  AddTaylorGreenCommand(cfd);
  AddBenchCommand(cfd);
}

}  // namespace wingbeat::cli
