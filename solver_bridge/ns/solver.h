#pragma once
// Incompressible Navier-Stokes, dimensionless (reference c̄, U, time c̄/U):
//   div u = 0,   du/dt + div(u u) = -grad p + (1/Re) lap u
// Fractional step per time step (second order in time for the velocity):
//   1. outflow faces: du/dt + U_c du/dn = 0, rescaled so the net boundary flux is zero;
//   2. predictor (momentum.h): AB2 convection + Crank-Nicolson viscous, IB rows implicit;
//   3. projection (poisson.h): P phi = -V div u*/dt, u = u* - dt G phi, p += phi; in solid
//      cells no fluid row uses, p is re-extended from the fluid each step (else it drifts and
//      biases the per-body force split where two bodies share a grid line; solver.cc);
//   4. forces: on each body the residual of the whole step's momentum equation at its IB rows
//      (the predictor's forcing plus the projection's impulse at cut faces; surface pressure
//      from probes, forces.h), step checks: CFL (adaptive dt or stop), NaN / divergence (stop with
//      a message), progress and stop flag, periodic checkpoints.
// Bodies: closed rigid shapes (AddBody, immersed_boundary.h) and thin moving plates given by a
// per-step mesh callback (AddPlate, plate.h), in any combination; one BodyForce per body.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/progress.h"
#include "solver_bridge/ns/forces.h"
#include "solver_bridge/ns/grid.h"
#include "solver_bridge/ns/immersed_boundary.h"
#include "solver_bridge/ns/momentum.h"
#include "solver_bridge/ns/plate.h"
#include "solver_bridge/ns/poisson.h"

namespace wingbeat::ns {

struct SolverOptions {
  double re = 10;
  double dt = 0.01;            // initial (and, without adaptive_dt, fixed) time step
  double cfl_max = 0.8;        // stop (fixed dt) or shrink dt (adaptive) above this
  bool adaptive_dt = false;    // keep CFL near cfl_target
  double cfl_target = 0.5;
  double divergence_limit = 1e3;  // max |u| / U above which the run stops as diverged
  double probe_spacing = 0;    // surface marker spacing; 0 = the finest cell width
  Eigen::Vector3d moment_reference = Eigen::Vector3d::Zero();
  PlateModel plate_model = PlateModel::kSharp;  // how AddPlate immerses a plate (plate.h)
  std::string checkpoint_path;  // write every checkpoint_every steps when non-empty
  int checkpoint_every = 0;
};

struct StepRecord {
  int step = 0;
  double time = 0, dt = 0, cfl = 0, max_div = 0;
  int vel_iterations = 0, p_iterations = 0;
  std::vector<BodyForce> forces;  // one per body
};

struct Timings {
  double momentum = 0, poisson = 0, ib = 0, forces = 0, total = 0;
  long steps = 0;
};

// The immersed rows' forces summed over a step (solver.cc).
class RowForceSum;

class Solver {
 public:
  Solver(const Grid& grid, SolverOptions options);
  ~Solver();
  Solver(const Solver&) = delete;
  Solver& operator=(const Solver&) = delete;

  void AddBody(std::shared_ptr<Body> body);
  // A thin moving surface (wing) given by a per-step mesh callback: see plate.h.
  std::shared_ptr<PlateBody> AddPlate(std::string name, PlateCallback callback);
  // Initial velocity u(x); the first projection makes it divergence-free.
  void SetInitialVelocity(const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& u0);
  // Pressure (for exact-solution tests, and a start from another grid's flow).
  void SetPressure(const std::function<double(const Eigen::Vector3d&)>& p0);
  // Starts the clock at t instead of 0 (before the first step): a run continued on another
  // grid (field_sampler.h) keeps the bodies' motion in phase.
  void SetStartTime(double t);

  const StepRecord& Step();
  // Runs to t_end (or until the stop flag); reports progress.
  void Run(double t_end, const Progress& progress = Progress());

  double time() const { return t_; }
  int step() const { return step_; }
  double dt() const { return dt_; }
  const Grid& grid() const { return grid_; }
  const SolverOptions& options() const { return opt_; }
  const std::vector<StepRecord>& history() const { return history_; }
  const Timings& timings() const { return timings_; }
  Vec velocity(int c) const { return u_[c]; }
  Vec pressure() const { return p_; }
  const std::vector<std::shared_ptr<Body>>& bodies() const { return bodies_; }
  std::string PoissonDescription() const { return poisson_.Describe(); }

  // Discrete L2 (volume-weighted RMS) and max errors of the velocity against u_exact(x, t).
  std::pair<double, double> VelocityError(
      const std::function<Eigen::Vector3d(const Eigen::Vector3d&, double)>& exact) const;
  double MaxVelocity() const;
  // Kinetic energy of the whole domain, sum 1/2 u_c^2 V_c over the MAC control volumes
  // (immersed solids included; a diagnostic of periodicity).
  double KineticEnergy() const;
  // max |p - mean p| over the domain (p is defined up to a constant).
  double PressureSpread() const;
  double Cfl() const;

  // Force history: CSV (one row per step and body) and JSON.
  void WriteHistoryCsv(const std::string& path) const;
  void WriteHistoryJson(const std::string& path) const;
  // Cell-centred velocity and pressure as a legacy VTK rectilinear grid (rank 0 writes).
  void WriteVtk(const std::string& path) const;
  // PETSc binary fields + a text header; restart reads them back (any rank count).
  void SaveCheckpoint(const std::string& path) const;
  void LoadCheckpoint(const std::string& path);

 private:
  // The steps of Step(), in order.
  void ProjectInitialField();
  std::vector<Eigen::Vector3d> MoveBodies(double t_new, double dt);
  void PredictVelocity(double dt, StepRecord* rec, RowForceSum& row_forces);
  void AddImmersedRowForces(double dt, const std::vector<std::vector<double>>& rhs_ib,
                            RowForceSum& row_forces);
  void ProjectVelocity(double dt, StepRecord* rec, RowForceSum& row_forces);
  void ComputeForces(double dt, const std::vector<Eigen::Vector3d>& mom_old,
                     const std::vector<double>& fg, StepRecord* rec);
  void CheckAndAdaptTimeStep(double dt, StepRecord* rec);
  double MinCellWidth() const;
  void UpdateGhosts(Vec u[3]);
  void SetBoundaryFaces(double dt);
  void Reassemble();
  void ExtendPressureIntoSolids();
  // Restores the cut faces' velocity after the projection; on_face(c, point, G phi) per face.
  void UndoProjectionAtCutFaces(double dt,
                                const std::function<void(int, const IbPoint&, double)>& on_face);

  const Grid& grid_;
  SolverOptions opt_;
  MomentumSolver momentum_;
  PoissonSolver poisson_;
  ImmersedBoundary ib_;
  std::vector<std::shared_ptr<Body>> bodies_;

  Vec u_[3] = {}, ul_[3] = {}, nold_[3] = {};
  Vec bnd_[3] = {};  // boundary-face values of u_c; null on a periodic axis c
  Vec nnew_ = nullptr;  // N^n of the component being predicted; swapped into nold_ after use
  Vec rhs_ = nullptr;   // scratch: a predictor right-hand side, the divergence, the IB mask
  Vec p_ = nullptr, pl_ = nullptr, phi_ = nullptr, phil_ = nullptr;
  Vec maskl_ = nullptr;  // ghosted immersed-boundary mask, bit c for component c
  double t_ = 0, dt_ = 0, dt_old_ = 0, assembled_dt_ = -1;
  int step_ = 0;
  bool have_nold_ = false, started_ = false, ib_dirty_ = true;
  std::vector<StepRecord> history_;
  Timings timings_;
};

}  // namespace wingbeat::ns
