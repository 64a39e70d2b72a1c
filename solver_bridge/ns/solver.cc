// Time loop of the incompressible Navier-Stokes solver: see solver.h.
#include "solver_bridge/ns/solver.h"

#include <sys/statvfs.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/json_io.h"
#include "core/output_files.h"

namespace wingbeat::ns {

Solver::Solver(const Grid& grid, SolverOptions options)
    : grid_(grid), opt_(std::move(options)), momentum_(grid), poisson_(grid) {
  if (!(opt_.re > 0)) throw MakeError("cfd: Re must be positive, got ", opt_.re);
  if (!(opt_.dt > 0)) throw MakeError("cfd: dt must be positive, got ", opt_.dt);
  dt_ = dt_old_ = opt_.dt;
  DM da = grid_.da();
  for (int c = 0; c < 3; ++c) {
    for (Vec* v : {&u_[c], &nold_[c], &bnd_[c]}) {
      if (v == &bnd_[c] && grid_.axis(c).periodic()) continue;  // no boundary faces
      NS_CHECK(DMCreateGlobalVector(da, v));
      NS_CHECK(VecSet(*v, 0));
    }
    NS_CHECK(DMCreateLocalVector(da, &ul_[c]));
    NS_CHECK(VecSet(ul_[c], 0));
  }
  NS_CHECK(DMCreateLocalVector(da, &maskl_));
  for (Vec* v : {&p_, &phi_, &nnew_, &rhs_}) {
    NS_CHECK(DMCreateGlobalVector(da, v));
    NS_CHECK(VecSet(*v, 0));
  }
  NS_CHECK(DMCreateLocalVector(da, &pl_));
  NS_CHECK(DMCreateLocalVector(da, &phil_));
  NS_CHECK(VecSet(pl_, 0));
  NS_CHECK(VecSet(phil_, 0));
  // A domain without an outflow must have zero net Dirichlet flux.
  bool outflow = false;
  for (int d = 0; d < 3; ++d) outflow |= grid_.bc(d, 1).type == BcType::kOutflow;
  if (!outflow)
    for (int d = 0; d < 3; ++d)
      if (!grid_.axis(d).periodic() &&
          std::abs(grid_.bc(d, 0).velocity[d] - grid_.bc(d, 1).velocity[d]) > 1e-12)
        throw MakeError("cfd: boundary velocities on axis ", d,
                        " give a net inflow with no outflow boundary");
  SetInitialVelocity([](const Eigen::Vector3d&) { return Eigen::Vector3d::Zero(); });
}

Solver::~Solver() {
  for (int c = 0; c < 3; ++c)
    for (Vec* v : {&u_[c], &ul_[c], &nold_[c], &bnd_[c]}) VecDestroy(v);
  for (Vec* v : {&p_, &pl_, &phi_, &phil_, &nnew_, &rhs_, &maskl_}) VecDestroy(v);
}

void Solver::AddBody(std::shared_ptr<Body> body) {
  body->SetTime(t_);
  bodies_.push_back(std::move(body));
  ib_dirty_ = true;
}

std::shared_ptr<PlateBody> Solver::AddPlate(std::string name, PlateCallback callback) {
  auto plate = std::make_shared<PlateBody>(std::move(name), std::move(callback));
  plate->set_model(opt_.plate_model);
  AddBody(plate);
  return plate;
}

void Solver::SetInitialVelocity(
    const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& u0) {
  const auto lo = grid_.lo(), m = grid_.m();
  for (int c = 0; c < 3; ++c) {
    VecArray a(u_[c]);
    const View v = grid_.OwnedView(a.data());
    for (PetscInt k = lo[2]; k < lo[2] + m[2]; ++k)
      for (PetscInt j = lo[1]; j < lo[1] + m[1]; ++j)
        for (PetscInt i = lo[0]; i < lo[0] + m[0]; ++i) {
          const PetscInt idx[3] = {i, j, k};
          double val = u0(grid_.Position(c, i, j, k))[c];
          if (grid_.IsBoundaryFace(c, idx[c]) && grid_.bc(c, 1).type == BcType::kDirichlet)
            val = grid_.bc(c, 1).velocity[c];
          v(i, j, k) = val;
        }
  }
  started_ = false;
  have_nold_ = false;
}

void Solver::SetPressure(const std::function<double(const Eigen::Vector3d&)>& p0) {
  const auto lo = grid_.lo(), m = grid_.m();
  VecArray a(p_);
  const View v = grid_.OwnedView(a.data());
  for (PetscInt k = lo[2]; k < lo[2] + m[2]; ++k)
    for (PetscInt j = lo[1]; j < lo[1] + m[1]; ++j)
      for (PetscInt i = lo[0]; i < lo[0] + m[0]; ++i) v(i, j, k) = p0(grid_.Position(3, i, j, k));
}

void Solver::SetStartTime(double t) {
  if (step_ != 0 || started_)
    throw MakeError("cfd: the start time can only be set before the first step (step ", step_, ")");
  if (!std::isfinite(t)) throw MakeError("cfd: start time must be finite, got ", t);
  t_ = t;
  for (auto& b : bodies_) b->SetTime(t_);
  ib_dirty_ = true;
}

void Solver::UpdateGhosts(Vec u[3]) {
  for (int c = 0; c < 3; ++c) {
    NS_CHECK(DMGlobalToLocalBegin(grid_.da(), u[c], INSERT_VALUES, ul_[c]));
    NS_CHECK(DMGlobalToLocalEnd(grid_.da(), u[c], INSERT_VALUES, ul_[c]));
    FillVelocityGhosts(grid_, c, ul_[c]);
  }
}

void Solver::SetBoundaryFaces(double dt) {
  const auto lo = grid_.lo(), m = grid_.m();
  double q_local[2] = {0, 0};  // net inflow through Dirichlet faces, outflow area
  std::vector<std::pair<int, PetscInt>> outflow_faces;
  for (int d = 0; d < 3; ++d) {
    const Axis& ax = grid_.axis(d);
    if (ax.periodic()) continue;
    const int N = ax.n(), e1 = (d + 1) % 3, e2 = (d + 2) % 3;
    const Axis &a1 = grid_.axis(e1), &a2 = grid_.axis(e2);
    VecArray ab(bnd_[d]), au(ul_[d], true);
    const View bv = grid_.OwnedView(ab.data()), uv = grid_.GhostView(au.data());
    for (PetscInt b = lo[e2]; b < lo[e2] + m[e2]; ++b)
      for (PetscInt a = lo[e1]; a < lo[e1] + m[e1]; ++a) {
        const double area = a1.dx(int(a)) * a2.dx(int(b));
        if (lo[d] == 0) q_local[0] += grid_.bc(d, 0).velocity[d] * area;
        if (lo[d] + m[d] != N) continue;
        PetscInt id[3], im[3];
        id[d] = N - 1, id[e1] = a, id[e2] = b;
        im[d] = N - 2, im[e1] = a, im[e2] = b;
        const BoundaryCondition& bc = grid_.bc(d, 1);
        double& val = bv(id[0], id[1], id[2]);
        if (bc.type == BcType::kDirichlet) {
          val = bc.velocity[d];
        } else {
          const double uo = uv(id[0], id[1], id[2]), ui = uv(im[0], im[1], im[2]);
          val = uo - dt * (uo - ui) / ax.dx(N - 1);
          q_local[1] += area;
        }
        q_local[0] -= val * area;
      }
  }
  double q[2];
  MPI_Allreduce(q_local, q, 2, MPI_DOUBLE, MPI_SUM, grid_.comm());
  if (q[1] <= 0) return;
  const double corr = q[0] / q[1];
  for (int d = 0; d < 3; ++d) {
    if (grid_.axis(d).periodic() || grid_.bc(d, 1).type != BcType::kOutflow) continue;
    const int N = grid_.n(d), e1 = (d + 1) % 3, e2 = (d + 2) % 3;
    if (lo[d] + m[d] != N) continue;
    VecArray ab(bnd_[d]);
    const View bv = grid_.OwnedView(ab.data());
    for (PetscInt b = lo[e2]; b < lo[e2] + m[e2]; ++b)
      for (PetscInt a = lo[e1]; a < lo[e1] + m[e1]; ++a) {
        PetscInt id[3];
        id[d] = N - 1, id[e1] = a, id[e2] = b;
        bv(id[0], id[1], id[2]) += corr;
      }
  }
}

// Pressure in the "dead" cells of the solids: cells all six of whose faces are
// immersed-boundary rows. No fluid row and no projection uses their p, but the incremental
// update p += phi kept accumulating there (the predictor's IB rows never feed G p back, and
// a moving or deforming solid's imposed velocity is not exactly discrete-divergence-free, nor
// is the solid union's volume constant where a wing reaches into the body), so p inside
// solids drifted linearly in time (flapping plate: half-range 1.1, 1.8, 2.7, 3.7 after cycles
// 1-4). The IB rows' forcing f = -(fluid residual) contains -V G p; along a grid line through
// one body it telescopes to the fluid values, but where a line is shared by two bodies (the
// wing root inside the thorax) the split depended on the drifting interior p, so the
// per-body forces drifted (the wings' cycle-mean lift grew by ~15 % per cycle, the body's
// fell by as much; their sum was periodic). Here the dead cells get, every step, a bounded
// extension of the fluid pressure: p = 0 there, then 4 Jacobi sweeps p_i = mean of its six
// neighbours (an approximate harmonic extension from the live cells: bounded by their
// values, good in the first layers that shared lines cross, and with no memory of earlier
// steps; cells deeper than 4 layers relax toward it from 0). The flow
// changes only where a moving solid uncovers a cell: its first fluid row now sees the
// extended pressure instead of the drifted one.
void Solver::ExtendPressureIntoSolids() {
  if (bodies_.empty()) return;
  const auto lo = grid_.lo(), m = grid_.m();
  NS_CHECK(VecSet(rhs_, 0));  // scratch until the next predictor: bit c marks component c
  {
    VecArray a(rhs_);
    const View v = grid_.OwnedView(a.data());
    for (int c = 0; c < 3; ++c)
      for (const IbPoint& q : ib_.points(c)) {
        double& f = v(q.i, q.j, q.k);
        if (!(int(f) & (1 << c))) f += 1 << c;
      }
  }
  NS_CHECK(VecSet(maskl_, 0));
  NS_CHECK(DMGlobalToLocalBegin(grid_.da(), rhs_, INSERT_VALUES, maskl_));
  NS_CHECK(DMGlobalToLocalEnd(grid_.da(), rhs_, INSERT_VALUES, maskl_));
  std::vector<std::array<PetscInt, 3>> dead;
  {
    VecArray ma(maskl_, true);
    const View g = grid_.GhostView(ma.data());
    auto ib = [&](PetscInt i, PetscInt j, PetscInt k, int c) { return (int(g(i, j, k)) >> c) & 1; };
    for (PetscInt k = lo[2]; k < lo[2] + m[2]; ++k)
      for (PetscInt j = lo[1]; j < lo[1] + m[1]; ++j)
        for (PetscInt i = lo[0]; i < lo[0] + m[0]; ++i)
          if (ib(i, j, k, 0) && ib(i - 1, j, k, 0) && ib(i, j, k, 1) && ib(i, j - 1, k, 1) &&
              ib(i, j, k, 2) && ib(i, j, k - 1, 2))
            dead.push_back({i, j, k});
  }
  long n_local = long(dead.size()), n = 0;
  MPI_Allreduce(&n_local, &n, 1, MPI_LONG, MPI_SUM, grid_.comm());
  if (n == 0) return;
  {
    VecArray a(p_);
    const View v = grid_.OwnedView(a.data());
    for (const auto& d : dead) v(d[0], d[1], d[2]) = 0;
  }
  constexpr int kSweeps = 4;
  std::vector<double> next(dead.size());
  for (int sweep = 0; sweep < kSweeps; ++sweep) {
    NS_CHECK(DMGlobalToLocalBegin(grid_.da(), p_, INSERT_VALUES, pl_));
    NS_CHECK(DMGlobalToLocalEnd(grid_.da(), p_, INSERT_VALUES, pl_));
    FillPressureGhosts(grid_, pl_);
    {
      VecArray a(pl_, true);
      const View g = grid_.GhostView(a.data());
      for (size_t s = 0; s < dead.size(); ++s) {
        const PetscInt i = dead[s][0], j = dead[s][1], k = dead[s][2];
        next[s] = (g(i - 1, j, k) + g(i + 1, j, k) + g(i, j - 1, k) + g(i, j + 1, k) +
                   g(i, j, k - 1) + g(i, j, k + 1)) / 6;
      }
    }
    VecArray a(p_);
    const View v = grid_.OwnedView(a.data());
    for (size_t s = 0; s < dead.size(); ++s) v(dead[s][0], dead[s][1], dead[s][2]) = next[s];
  }
}

// A cut face (a zero-thickness plate between its two pressure nodes) carries the plate's
// flux: the operator couples its cells by only kCutCoupling, so its projection is scaled the
// same way (the projected field is then discretely divergence-free with the cut operator).
void Solver::UndoProjectionAtCutFaces(
    double dt, const std::function<void(int, const IbPoint&, double)>& on_face) {
  VecArray ap(phil_, true);
  const PetscScalar* phi = ap.data();
  const View gv = grid_.GhostView(nullptr);
  const auto gm = grid_.ghost_m();
  const PetscInt st[3] = {1, gm[0], gm[0] * gm[1]};
  for (int c = 0; c < 3; ++c) {
    VecArray au(u_[c]);
    const View ov = grid_.OwnedView(au.data());
    for (const IbPoint& q : ib_.points(c)) {
      if (!q.cut) continue;
      const PetscInt idx[3] = {q.i, q.j, q.k};
      const PetscInt p = gv.Index(q.i, q.j, q.k);
      const double grad_phi = (phi[p + st[c]] - phi[p]) / grid_.axis(c).dxc(int(idx[c]));
      ov(q.i, q.j, q.k) += (1 - PoissonSolver::kCutCoupling) * dt * grad_phi;
      on_face(c, q, grad_phi);
    }
  }
}

void Solver::Reassemble() {
  const double t0 = MPI_Wtime();
  momentum_.Assemble(dt_, opt_.re, ib_);
  assembled_dt_ = dt_;
  timings_.ib += MPI_Wtime() - t0;
}

// The immersed rows' forces on the bodies, summed on this rank: per row r of body b the force
// f_r gives F += f_r, M += (x_r − x_ref) × f_r, P −= f_r · u_b. A point shared by two bodies
// gives the fraction w2 of its forcing to body2. A plate's second part (PlateMesh::part) gets
// the row's share part1 of its body's forcing, summed apart as well.
class RowForceSum {
 public:
  static constexpr int kPer = 7;  // F(3) M(3) P
  RowForceSum(const Grid& grid, const Eigen::Vector3d& reference, int bodies)
      : grid_(grid), reference_(reference), bodies_(bodies),
        local_(size_t(2 * kPer * bodies), 0.0) {}
  void Add(int c, const IbPoint& q, double f_row) {
    const Eigen::Vector3d lever = grid_.Position(c, int(q.i), int(q.j), int(q.k)) - reference_;
    for (int share = 0; share < (q.body2 >= 0 ? 2 : 1); ++share) {
      const double fr = f_row * (share == 0 ? 1 - q.w2 : q.w2);
      const int b = share == 0 ? q.body : q.body2;
      const double ub = share == 0 ? q.ub : q.ub2;
      Accumulate(c, lever, fr, ub, &local_[size_t(kPer * b)]);
      const double part1 = share == 0 ? q.part1 : q.part1_2;
      if (part1 > 0) Accumulate(c, lever, part1 * fr, ub, &local_[size_t(kPer * (bodies_ + b))]);
    }
  }
  // The sums over all ranks: body b's entries at kPer * b, its second part's at
  // kPer * (bodies + b).
  std::vector<double> Global() const {
    std::vector<double> global(local_.size(), 0.0);
    MPI_Allreduce(local_.data(), global.data(), int(local_.size()), MPI_DOUBLE, MPI_SUM,
                  grid_.comm());
    return global;
  }

 private:
  static void Accumulate(int c, const Eigen::Vector3d& lever, double fr, double ub, double* acc) {
    acc[c] += fr;
    Eigen::Vector3d fv = Eigen::Vector3d::Zero();
    fv[c] = fr;
    const Eigen::Vector3d mr = lever.cross(fv);
    for (int d = 0; d < 3; ++d) acc[3 + d] += mr[d];
    acc[6] -= fr * ub;
  }
  const Grid& grid_;
  const Eigen::Vector3d reference_;
  const int bodies_;
  std::vector<double> local_;
};

// One step: move the bodies, predict the velocity (momentum with the immersed rows), project
// it, then the forces and the checks, and the next step's dt.
const StepRecord& Solver::Step() {
  const double t_start = MPI_Wtime();
  if (!started_) ProjectInitialField();
  const double dt = dt_, t_new = t_ + dt;
  const std::vector<Eigen::Vector3d> mom_old = MoveBodies(t_new, dt);
  StepRecord rec;
  RowForceSum row_forces(grid_, opt_.moment_reference, int(bodies_.size()));
  PredictVelocity(dt, &rec, row_forces);
  ProjectVelocity(dt, &rec, row_forces);
  const std::vector<double> fg = row_forces.Global();
  t_ = t_new;
  dt_old_ = dt;
  ++step_;
  rec.step = step_;
  rec.time = t_;
  rec.dt = dt;
  ComputeForces(dt, mom_old, fg, &rec);
  CheckAndAdaptTimeStep(dt, &rec);
  history_.push_back(rec);
  if (!opt_.checkpoint_path.empty() && opt_.checkpoint_every > 0 &&
      step_ % opt_.checkpoint_every == 0)
    SaveCheckpoint(opt_.checkpoint_path);
  timings_.total += MPI_Wtime() - t_start;
  ++timings_.steps;
  return history_.back();
}

void Solver::ProjectInitialField() {
  UpdateGhosts(u_);
  Divergence(grid_, ul_, rhs_);
  NS_CHECK(VecScale(rhs_, -1.0));
  poisson_.Solve(rhs_, phi_);
  NS_CHECK(DMGlobalToLocalBegin(grid_.da(), phi_, INSERT_VALUES, phil_));
  NS_CHECK(DMGlobalToLocalEnd(grid_.da(), phi_, INSERT_VALUES, phil_));
  FillPressureGhosts(grid_, phil_);
  Project(grid_, phil_, 1.0, u_);
  started_ = true;
}

// The bodies to t_new, classified again where they moved; the momentum matrices and the
// Poisson solver's cut faces follow. Returns the solid momentum ∫ u_b dV at t^n: a plate's
// effective thickness is set by its first classification, so it is classified once at t^n
// after bodies were added or a restart.
std::vector<Eigen::Vector3d> Solver::MoveBodies(double t_new, double dt) {
  const int nb = int(bodies_.size());
  if (ib_dirty_ && nb > 0) ib_.Classify(grid_, bodies_);
  std::vector<Eigen::Vector3d> mom_old(nb);
  bool moved = ib_dirty_;
  for (int b = 0; b < nb; ++b) {
    mom_old[b] = bodies_[b]->Momentum();
    bodies_[b]->SetTime(t_new);
    moved |= bodies_[b]->Moving();
  }
  if (moved) {
    const double t0 = MPI_Wtime();
    ib_.Classify(grid_, bodies_);
    timings_.ib += MPI_Wtime() - t0;
    ib_dirty_ = true;
  }
  if (ib_dirty_ || dt != assembled_dt_) Reassemble();
  if (ib_dirty_) {
    std::vector<std::array<PetscInt, 4>> cut;
    for (int c = 0; c < 3; ++c)
      for (const IbPoint& q : ib_.points(c))
        if (q.cut) cut.push_back({c, q.i, q.j, q.k});
    poisson_.SetCutFaces(cut);
  }
  ib_dirty_ = false;
  return mom_old;
}

// The momentum equation, Adams–Bashforth convection (variable step) and implicit diffusion,
// with the immersed rows forced to the bodies' velocity; then the rows' forces (the residual of
// each row's equation without its forcing).
void Solver::PredictVelocity(double dt, StepRecord* rec, RowForceSum& row_forces) {
  double t0 = MPI_Wtime();
  UpdateGhosts(u_);
  NS_CHECK(DMGlobalToLocalBegin(grid_.da(), p_, INSERT_VALUES, pl_));
  NS_CHECK(DMGlobalToLocalEnd(grid_.da(), p_, INSERT_VALUES, pl_));
  FillPressureGhosts(grid_, pl_);
  SetBoundaryFaces(dt);
  // One component at a time (the solves write u_, the right-hand sides read only ul_): N^n
  // into nnew_, extrapolated with N^{n-1} (Adams–Bashforth, variable step; N^n alone at the
  // first step), then nnew_ and nold_[c] swap, so that nold_[c] holds N^n for the next step.
  const double r = dt / dt_old_;
  const double w_new = have_nold_ ? 1 + 0.5 * r : 1, w_old = have_nold_ ? -0.5 * r : 0;
  std::vector<std::vector<double>> rhs_ib(3);
  for (int c = 0; c < 3; ++c) {
    Convection(grid_, ul_, c, nnew_);
    momentum_.BuildRhs(c, ul_, {nnew_, nold_[c], w_new, w_old}, pl_, bnd_[c], dt, opt_.re,
                       rhs_);
    std::swap(nnew_, nold_[c]);
    {
      VecArray ar(rhs_, true);
      const View ov = grid_.OwnedView(ar.data());
      for (const IbPoint& q : ib_.points(c)) rhs_ib[c].push_back(ov(q.i, q.j, q.k));
    }
    momentum_.SetIbRhs(c, ib_, rhs_);
    rec->vel_iterations += momentum_.Solve(c, rhs_, u_[c]);
  }
  have_nold_ = true;
  UpdateGhosts(u_);
  timings_.momentum += MPI_Wtime() - t0;
  t0 = MPI_Wtime();
  AddImmersedRowForces(dt, rhs_ib, row_forces);
  timings_.ib += MPI_Wtime() - t0;
}

// Momentum balance of the direct forcing: the force on the body at row r is −(A u − b)_r of the
// row's fluid equation, which the forcing replaced.
void Solver::AddImmersedRowForces(double dt, const std::vector<std::vector<double>>& rhs_ib,
                                  RowForceSum& row_forces) {
  for (int c = 0; c < 3; ++c) {
    VecArray au(ul_[c], true);
    const View gv = grid_.GhostView(au.data());
    const auto gm = grid_.ghost_m();
    const PetscInt st[3] = {1, gm[0], gm[0] * gm[1]};
    const auto& pts = ib_.points(c);
    for (size_t s = 0; s < pts.size(); ++s) {
      const IbPoint& q = pts[s];
      const FluidRow r = MakeFluidRow(grid_, c, q.i, q.j, q.k, dt, opt_.re);
      const PetscInt g = gv.Index(q.i, q.j, q.k);
      double res = r.diag * au.data()[g];
      for (int t = 0; t < 6; ++t)
        if (r.in_matrix[t]) res -= r.nb[t] * au.data()[g + st[t / 2] * ((t % 2) ? 1 : -1)];
      row_forces.Add(c, q, -(res - rhs_ib[c][s]));
    }
  }
}

// Projection: ∇²φ = ∇·u*/dt, u = u* − dt ∇φ, p += φ. Every face but a cut one receives the
// impulse −V G φ dt, and those impulses sum to zero over a closed domain; a cut face keeps the
// plate's velocity, so the projection gives the fluid the net momentum
// (1 − kCutCoupling) Σ_cut V G φ dt: a force of the plate on the fluid (the pressure
// increment's jump across it), here added to the rows'. The body force is then the residual of
// the whole step's momentum equation at the immersed rows. Without this term the revolving
// plate's C_D depends on the time step (tests/solver_bridge/ns/plate_test.cc).
void Solver::ProjectVelocity(double dt, StepRecord* rec, RowForceSum& row_forces) {
  const double t0 = MPI_Wtime();
  Divergence(grid_, ul_, rhs_);
  NS_CHECK(VecScale(rhs_, -1.0 / dt));
  rec->p_iterations = poisson_.Solve(rhs_, phi_);
  NS_CHECK(DMGlobalToLocalBegin(grid_.da(), phi_, INSERT_VALUES, phil_));
  NS_CHECK(DMGlobalToLocalEnd(grid_.da(), phi_, INSERT_VALUES, phil_));
  FillPressureGhosts(grid_, phil_);
  Project(grid_, phil_, dt, u_);
  UndoProjectionAtCutFaces(dt, [&](int c, const IbPoint& q, double grad_phi) {
    const PetscInt idx[3] = {q.i, q.j, q.k};
    double V = 1;
    for (int d = 0; d < 3; ++d) V *= grid_.CvWidth(c, d, int(idx[d]));
    row_forces.Add(c, q, -(1 - PoissonSolver::kCutCoupling) * V * grad_phi);
  });
  NS_CHECK(VecAXPY(p_, 1.0, phi_));
  ExtendPressureIntoSolids();
  timings_.poisson += MPI_Wtime() - t0;
}

// Each body's force: the rows' momentum balance plus the change of its own momentum; the
// pressure part from surface probes, the viscous part the rest. The pressure force from the
// jump between the fluid cell centres bracketing the solid (forces.h) is a diagnostic only:
// next to a direct-forcing boundary the discrete pressure is polluted, so the reported
// pressure part is the probe integral for plates too (probes on both faces).
void Solver::ComputeForces(double dt, const std::vector<Eigen::Vector3d>& mom_old,
                           const std::vector<double>& fg, StepRecord* rec) {
  const double t0 = MPI_Wtime();
  const int nb = int(bodies_.size());
  if (nb > 0) {
    UpdateGhosts(u_);
    NS_CHECK(DMGlobalToLocalBegin(grid_.da(), p_, INSERT_VALUES, pl_));
    NS_CHECK(DMGlobalToLocalEnd(grid_.da(), p_, INSERT_VALUES, pl_));
    FillPressureGhosts(grid_, pl_);
  }
  const double hmin = MinCellWidth();
  std::vector<double> pj_l(3 * nb, 0.0), pj(3 * nb, 0.0);
  for (int b = 0; b < nb; ++b) {
    const Eigen::Vector3d F = PressureJumpForce(grid_, pl_, *bodies_[size_t(b)]);
    for (int d = 0; d < 3; ++d) pj_l[size_t(3 * b + d)] = F[d];
  }
  if (nb > 0) MPI_Allreduce(pj_l.data(), pj.data(), 3 * nb, MPI_DOUBLE, MPI_SUM, grid_.comm());
  for (int b = 0; b < nb; ++b) {
    BodyForce f;
    const Body& body = *bodies_[b];
    const double* g = &fg[size_t(RowForceSum::kPer * b)];
    f.total = Eigen::Vector3d(g[0], g[1], g[2]) + (body.Momentum() - mom_old[b]) / dt;
    f.moment = Eigen::Vector3d(g[3], g[4], g[5]);
    f.power = g[6];
    const double* g1 = &fg[size_t(RowForceSum::kPer * (nb + b))];
    f.part1_total = Eigen::Vector3d(g1[0], g1[1], g1[2]);
    f.part1_moment = Eigen::Vector3d(g1[3], g1[4], g1[5]);
    f.part1_power = g1[6];
    const double spacing = opt_.probe_spacing > 0 ? opt_.probe_spacing : hmin;
    SurfaceStress(grid_, ul_, pl_, body.Surface(spacing), opt_.re, opt_.moment_reference, &f);
    // The probe-based wall shear is too far from the wall on coarse grids; the viscous part
    // is the momentum-balance total minus the (smoother, better resolved) pressure integral.
    f.pressure_surface = f.pressure;
    f.pressure_jump = Eigen::Vector3d(pj[size_t(3 * b)], pj[size_t(3 * b + 1)], pj[size_t(3 * b + 2)]);
    f.viscous_surface = f.viscous;
    f.viscous = f.total - f.pressure;
    rec->forces.push_back(f);
  }
  timings_.forces += MPI_Wtime() - t0;
}

double Solver::MinCellWidth() const {
  double hmin = 1e300;
  for (int d = 0; d < 3; ++d) hmin = std::min(hmin, grid_.axis(d).MinWidth());
  return hmin;
}

// Divergence of the solution, the CFL held (adaptive) or checked (fixed dt), and every tenth
// step the largest divergence.
void Solver::CheckAndAdaptTimeStep(double dt, StepRecord* rec) {
  rec->cfl = Cfl();
  const double umax = MaxVelocity();
  if (!std::isfinite(umax) || umax > opt_.divergence_limit)
    throw MakeError("cfd: the solution diverged at step ", step_, " (t = ", t_,
                    "): max |u| = ", umax, ", CFL = ", rec->cfl,
                    "; reduce dt / cfl or refine the grid");
  if (opt_.adaptive_dt) {
    if (rec->cfl > 1.15 * opt_.cfl_target || rec->cfl < 0.7 * opt_.cfl_target) {
      const double f = std::clamp(opt_.cfl_target / std::max(rec->cfl, 1e-12), 0.5, 1.2);
      dt_ = dt * f;
    }
  } else if (rec->cfl > opt_.cfl_max) {
    throw MakeError("cfd: CFL = ", rec->cfl, " exceeds cfl_max = ", opt_.cfl_max, " at step ",
                    step_, " (t = ", t_, "); reduce dt or enable the adaptive time step");
  }
  if (step_ % 10 == 0) {
    UpdateGhosts(u_);
    Divergence(grid_, ul_, rhs_);
    double dmax;
    NS_CHECK(VecNorm(rhs_, NORM_INFINITY, &dmax));
    const double hmin = MinCellWidth();
    rec->max_div = dmax / (hmin * hmin * hmin);
  }
}

void Solver::Run(double t_end, const Progress& progress) {
  const long total = std::max(1L, long(std::ceil((t_end - t_) / dt_ - 1e-9)));
  long done = 0;
  while (t_ + 0.5 * dt_ < t_end) {
    if (progress.StopRequested()) break;
    Step();
    ++done;  // not inside the call: the order its arguments are evaluated in is unspecified
    progress.Report(done, std::max(total, done), "cfd");
  }
}

double Solver::MaxVelocity() const {
  double m = 0;
  for (int c = 0; c < 3; ++c) {
    double v;
    NS_CHECK(VecNorm(u_[c], NORM_INFINITY, &v));
    if (!std::isfinite(v)) return v;
    m = std::max(m, v);
  }
  return m;
}

double Solver::KineticEnergy() const {
  const auto lo = grid_.lo(), m = grid_.m();
  double e = 0;
  for (int c = 0; c < 3; ++c) {
    VecArray a(u_[c], true);
    const View v = grid_.OwnedView(a.data());
    for (PetscInt k = lo[2]; k < lo[2] + m[2]; ++k)
      for (PetscInt j = lo[1]; j < lo[1] + m[1]; ++j)
        for (PetscInt i = lo[0]; i < lo[0] + m[0]; ++i) {
          const PetscInt idx[3] = {i, j, k};
          if (grid_.IsBoundaryFace(c, idx[c])) continue;
          double V = 1;
          for (int d = 0; d < 3; ++d) V *= grid_.CvWidth(c, d, int(idx[d]));
          e += 0.5 * v(i, j, k) * v(i, j, k) * V;
        }
  }
  double g;
  MPI_Allreduce(&e, &g, 1, MPI_DOUBLE, MPI_SUM, grid_.comm());
  return g;
}

double Solver::PressureSpread() const {
  PetscReal pmax, pmin;
  NS_CHECK(VecMax(p_, nullptr, &pmax));
  NS_CHECK(VecMin(p_, nullptr, &pmin));
  return 0.5 * (pmax - pmin);
}

double Solver::Cfl() const {
  const auto lo = grid_.lo(), m = grid_.m();
  double cfl = 0;
  VecArray a0(u_[0], true), a1(u_[1], true), a2(u_[2], true);
  const View v0 = grid_.OwnedView(a0.data()), v1 = grid_.OwnedView(a1.data()),
             v2 = grid_.OwnedView(a2.data());
  for (PetscInt k = lo[2]; k < lo[2] + m[2]; ++k)
    for (PetscInt j = lo[1]; j < lo[1] + m[1]; ++j)
      for (PetscInt i = lo[0]; i < lo[0] + m[0]; ++i) {
        const double c = std::abs(v0(i, j, k)) / grid_.axis(0).dx(i) +
                         std::abs(v1(i, j, k)) / grid_.axis(1).dx(j) +
                         std::abs(v2(i, j, k)) / grid_.axis(2).dx(k);
        cfl = std::max(cfl, c);
      }
  cfl *= dt_old_;
  double g;
  MPI_Allreduce(&cfl, &g, 1, MPI_DOUBLE, MPI_MAX, grid_.comm());
  return g;
}

std::pair<double, double> Solver::VelocityError(
    const std::function<Eigen::Vector3d(const Eigen::Vector3d&, double)>& exact) const {
  const auto lo = grid_.lo(), m = grid_.m();
  double loc[3] = {0, 0, 0};  // sum e^2 V, sum V, max
  for (int c = 0; c < 3; ++c) {
    VecArray a(u_[c], true);
    const View v = grid_.OwnedView(a.data());
    for (PetscInt k = lo[2]; k < lo[2] + m[2]; ++k)
      for (PetscInt j = lo[1]; j < lo[1] + m[1]; ++j)
        for (PetscInt i = lo[0]; i < lo[0] + m[0]; ++i) {
          const PetscInt idx[3] = {i, j, k};
          if (grid_.IsBoundaryFace(c, idx[c])) continue;
          const double e = v(i, j, k) - exact(grid_.Position(c, i, j, k), t_)[c];
          double V = 1;
          for (int d = 0; d < 3; ++d) V *= grid_.CvWidth(c, d, int(idx[d]));
          loc[0] += e * e * V;
          loc[1] += V;
          loc[2] = std::max(loc[2], std::abs(e));
        }
  }
  double g[2], gm;
  MPI_Allreduce(loc, g, 2, MPI_DOUBLE, MPI_SUM, grid_.comm());
  MPI_Allreduce(&loc[2], &gm, 1, MPI_DOUBLE, MPI_MAX, grid_.comm());
  return {std::sqrt(3 * g[0] / g[1]), gm};
}

namespace {
int Rank(MPI_Comm comm) {
  int r;
  MPI_Comm_rank(comm, &r);
  return r;
}
}  // namespace

void Solver::WriteHistoryCsv(const std::string& path) const {
  if (Rank(grid_.comm()) != 0) return;
  std::ostringstream out;
  out << "step,time,dt,cfl,body,Fx,Fy,Fz,Fpx,Fpy,Fpz,Fvx,Fvy,Fvz,Mx,My,Mz,power,vel_its,p_its\n";
  out.precision(10);
  for (const StepRecord& r : history_)
    for (size_t b = 0; b < r.forces.size(); ++b) {
      const BodyForce& f = r.forces[b];
      out << r.step << ',' << r.time << ',' << r.dt << ',' << r.cfl << ','
          << bodies_[b]->name();
      for (const Eigen::Vector3d* v : {&f.total, &f.pressure, &f.viscous, &f.moment})
        for (int d = 0; d < 3; ++d) out << ',' << (*v)[d];
      out << ',' << f.power << ',' << r.vel_iterations << ',' << r.p_iterations << '\n';
    }
  WriteTextFileAtomically(path, out.str());
}

void Solver::WriteHistoryJson(const std::string& path) const {
  if (Rank(grid_.comm()) != 0) return;
  nlohmann::json j;
  j["re"] = opt_.re;
  j["grid"] = grid_.Describe();
  nlohmann::json steps = nlohmann::json::array();
  auto vec = [](const Eigen::Vector3d& v) { return nlohmann::json::array({v[0], v[1], v[2]}); };
  for (const StepRecord& r : history_) {
    nlohmann::json s{{"step", r.step}, {"time", r.time}, {"dt", r.dt}, {"cfl", r.cfl}};
    nlohmann::json bs = nlohmann::json::array();
    for (size_t b = 0; b < r.forces.size(); ++b) {
      const BodyForce& f = r.forces[b];
      bs.push_back({{"body", bodies_[b]->name()}, {"force", vec(f.total)},
                    {"pressure", vec(f.pressure)}, {"viscous", vec(f.viscous)},
                    {"moment", vec(f.moment)}, {"power", f.power}});
    }
    s["bodies"] = bs;
    steps.push_back(s);
  }
  j["history"] = steps;
  WriteTextFileAtomically(path, j.dump(1) + "\n");
}

void Solver::SaveCheckpoint(const std::string& path) const {
  // The fields go to a temporary beside, renamed once the header is written: a full disk or a
  // killed run leaves the last checkpoint whole (no PETSc .info file beside it either).
  const std::string tmp = TemporaryBeside(path).string();
  PetscViewer v = nullptr;
  try {
    NS_CHECK(PetscViewerCreate(grid_.comm(), &v));
    NS_CHECK(PetscViewerSetType(v, PETSCVIEWERBINARY));
    NS_CHECK(PetscViewerFileSetMode(v, FILE_MODE_WRITE));
    NS_CHECK(PetscViewerBinarySetSkipInfo(v, PETSC_TRUE));
    NS_CHECK(PetscViewerFileSetName(v, tmp.c_str()));
    for (int c = 0; c < 3; ++c) NS_CHECK(VecView(u_[c], v));
    NS_CHECK(VecView(p_, v));
    for (int c = 0; c < 3; ++c) NS_CHECK(VecView(nold_[c], v));
    NS_CHECK(PetscViewerDestroy(&v));
  } catch (const Error& e) {
    if (v) PetscViewerDestroy(&v);
    // PETSc reports a failed write without the system's reason; a full disk is the usual one.
    const std::filesystem::path folder = std::filesystem::absolute(tmp).parent_path();
    struct statvfs fs_stat;
    const bool full = statvfs(folder.c_str(), &fs_stat) == 0 && fs_stat.f_bavail == 0;
    std::error_code ignored;
    if (Rank(grid_.comm()) == 0) std::filesystem::remove(tmp, ignored);
    throw MakeError(path, ": cannot write the checkpoint (", e.what(),
                    full ? "; No space left on device" : "", ")");
  }
  if (Rank(grid_.comm()) == 0) {
    nlohmann::json j{{"time", t_}, {"step", step_}, {"dt", dt_}, {"dt_old", dt_old_},
                     {"have_nold", have_nold_}, {"started", started_},
                     {"cells", {grid_.n(0), grid_.n(1), grid_.n(2)}}, {"re", opt_.re}};
    try {
      WriteTextFileAtomically(path + ".json", j.dump(1) + "\n");
    } catch (...) {
      std::error_code ignored;
      std::filesystem::remove(tmp, ignored);
      throw;
    }
    ReplaceWithTemporary(tmp, path);
  }
}

void Solver::LoadCheckpoint(const std::string& path) {
  std::ifstream in(path + ".json");
  if (!in) throw MakeError(path, ".json: checkpoint header not found");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    throw MakeError(path, ".json: not a checkpoint header: ", e.what());
  }
  const auto cells = j.at("cells");
  for (int d = 0; d < 3; ++d)
    if (cells.at(d).get<int>() != grid_.n(d))
      throw MakeError(path, ": checkpoint grid ", cells.dump(), " does not match ",
                      grid_.Describe());
  PetscViewer v;
  NS_CHECK(PetscViewerBinaryOpen(grid_.comm(), path.c_str(), FILE_MODE_READ, &v));
  for (int c = 0; c < 3; ++c) NS_CHECK(VecLoad(u_[c], v));
  NS_CHECK(VecLoad(p_, v));
  for (int c = 0; c < 3; ++c) NS_CHECK(VecLoad(nold_[c], v));
  NS_CHECK(PetscViewerDestroy(&v));
  t_ = j.at("time");
  step_ = j.at("step");
  dt_ = j.at("dt");
  dt_old_ = j.at("dt_old");
  have_nold_ = j.at("have_nold");
  started_ = j.at("started");
  for (auto& b : bodies_) b->SetTime(t_);
  ib_dirty_ = true;
}

void Solver::WriteVtk(const std::string& path) const {
  // Cell-centred fields gathered to rank 0 in natural order.
  const auto lo = grid_.lo(), m = grid_.m();
  Vec cc[4];
  for (int f = 0; f < 4; ++f) NS_CHECK(DMCreateGlobalVector(grid_.da(), &cc[f]));
  Vec ul[3];
  for (int c = 0; c < 3; ++c) {
    NS_CHECK(DMCreateLocalVector(grid_.da(), &ul[c]));
    NS_CHECK(DMGlobalToLocalBegin(grid_.da(), u_[c], INSERT_VALUES, ul[c]));
    NS_CHECK(DMGlobalToLocalEnd(grid_.da(), u_[c], INSERT_VALUES, ul[c]));
    FillVelocityGhosts(grid_, c, ul[c]);
    VecArray a(ul[c], true), o(cc[c]);
    const View gv = grid_.GhostView(a.data()), ov = grid_.OwnedView(o.data());
    for (PetscInt k = lo[2]; k < lo[2] + m[2]; ++k)
      for (PetscInt j = lo[1]; j < lo[1] + m[1]; ++j)
        for (PetscInt i = lo[0]; i < lo[0] + m[0]; ++i) {
          PetscInt id[3] = {i, j, k};
          id[c] -= 1;
          ov(i, j, k) = 0.5 * (gv(i, j, k) + gv(id[0], id[1], id[2]));
        }
  }
  NS_CHECK(VecCopy(p_, cc[3]));
  std::vector<std::vector<double>> data(4);
  for (int f = 0; f < 4; ++f) {
    Vec nat, seq;
    VecScatter sc;
    NS_CHECK(DMDACreateNaturalVector(grid_.da(), &nat));
    NS_CHECK(DMDAGlobalToNaturalBegin(grid_.da(), cc[f], INSERT_VALUES, nat));
    NS_CHECK(DMDAGlobalToNaturalEnd(grid_.da(), cc[f], INSERT_VALUES, nat));
    NS_CHECK(VecScatterCreateToZero(nat, &sc, &seq));
    NS_CHECK(VecScatterBegin(sc, nat, seq, INSERT_VALUES, SCATTER_FORWARD));
    NS_CHECK(VecScatterEnd(sc, nat, seq, INSERT_VALUES, SCATTER_FORWARD));
    if (Rank(grid_.comm()) == 0) {
      PetscInt n;
      NS_CHECK(VecGetLocalSize(seq, &n));
      VecArray a(seq, true);
      data[f].assign(a.data(), a.data() + n);
    }
    VecScatterDestroy(&sc);
    VecDestroy(&seq);
    VecDestroy(&nat);
  }
  for (int c = 0; c < 3; ++c) VecDestroy(&ul[c]);
  for (int f = 0; f < 4; ++f) VecDestroy(&cc[f]);
  if (Rank(grid_.comm()) != 0) return;
  // Written beside, then renamed: a full disk leaves the old file (or none), not half of one.
  const std::filesystem::path tmp = TemporaryBeside(path);
  CheckOutputFile(path, /*force=*/true);
  std::FILE* out = std::fopen(tmp.c_str(), "w");
  if (!out) throw MakeError(path, ": cannot write the VTK file (", std::strerror(errno), ")");
  std::fprintf(out, "# vtk DataFile Version 3.0\nwingbeat cfd t=%g\nASCII\nDATASET RECTILINEAR_GRID\n",
               t_);
  std::fprintf(out, "DIMENSIONS %d %d %d\n", grid_.n(0) + 1, grid_.n(1) + 1, grid_.n(2) + 1);
  const char* names[3] = {"X_COORDINATES", "Y_COORDINATES", "Z_COORDINATES"};
  for (int d = 0; d < 3; ++d) {
    std::fprintf(out, "%s %d double\n", names[d], grid_.n(d) + 1);
    for (double x : grid_.axis(d).faces()) std::fprintf(out, "%.9g\n", x);
  }
  const long n = grid_.CellCount();
  std::fprintf(out, "CELL_DATA %ld\nVECTORS velocity double\n", n);
  for (long i = 0; i < n; ++i)
    std::fprintf(out, "%.7g %.7g %.7g\n", data[0][i], data[1][i], data[2][i]);
  std::fprintf(out, "SCALARS pressure double 1\nLOOKUP_TABLE default\n");
  for (long i = 0; i < n; ++i) std::fprintf(out, "%.7g\n", data[3][i]);
  const bool failed = std::ferror(out) != 0;
  const int e = errno;
  if (std::fclose(out) != 0 || failed) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw MakeError(path, ": write failed (", std::strerror(failed ? e : errno), ")");
  }
  ReplaceWithTemporary(tmp, path);
}

}  // namespace wingbeat::ns
