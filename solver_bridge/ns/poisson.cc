// Pressure Poisson equation and projection: see poisson.h.
#include "solver_bridge/ns/poisson.h"

#include <cstring>
#include <sstream>

namespace wingbeat::ns {

void Divergence(const Grid& g, const Vec ul[3], Vec out) {
  VecArray a0(ul[0], true), a1(ul[1], true), a2(ul[2], true), ao(out);
  const PetscScalar* U[3] = {a0.data(), a1.data(), a2.data()};
  const View gv = g.GhostView(nullptr), ov = g.OwnedView(ao.data());
  const auto gm = g.ghost_m();
  const PetscInt st[3] = {1, gm[0], gm[0] * gm[1]};
  const auto lo = g.lo(), m = g.m();
  for (PetscInt k = lo[2]; k < lo[2] + m[2]; ++k)
    for (PetscInt j = lo[1]; j < lo[1] + m[1]; ++j)
      for (PetscInt i = lo[0]; i < lo[0] + m[0]; ++i) {
        const double dx = g.axis(0).dx(i), dy = g.axis(1).dx(j), dz = g.axis(2).dx(k);
        const double A[3] = {dy * dz, dx * dz, dx * dy};
        const PetscInt p = gv.Index(i, j, k);
        double s = 0;
        for (int d = 0; d < 3; ++d) s += A[d] * (U[d][p] - U[d][p - st[d]]);
        ov(i, j, k) = s;
      }
}

void Project(const Grid& g, Vec phil, double dt, Vec u[3]) {
  VecArray ap(phil, true);
  const PetscScalar* phi = ap.data();
  const View gv = g.GhostView(nullptr);
  const auto gm = g.ghost_m();
  const PetscInt st[3] = {1, gm[0], gm[0] * gm[1]};
  const auto lo = g.lo(), m = g.m();
  for (int c = 0; c < 3; ++c) {
    VecArray au(u[c]);
    const View ov = g.OwnedView(au.data());
    const Axis& ax = g.axis(c);
    for (PetscInt k = lo[2]; k < lo[2] + m[2]; ++k)
      for (PetscInt j = lo[1]; j < lo[1] + m[1]; ++j)
        for (PetscInt i = lo[0]; i < lo[0] + m[0]; ++i) {
          const PetscInt idx[3] = {i, j, k};
          if (g.IsBoundaryFace(c, idx[c])) continue;
          const PetscInt p = gv.Index(i, j, k);
          ov(i, j, k) -= dt * (phi[p + st[c]] - phi[p]) / ax.dxc(int(idx[c]));
        }
  }
}

int DmdaMgLevels(const Grid& g) {
  int levels = 1;
  std::array<int, 3> n{g.n(0), g.n(1), g.n(2)};
  while (levels < 8) {
    bool ok = true;
    std::array<int, 3> c{};
    for (int d = 0; d < 3; ++d) {
      if (g.axis(d).periodic()) {
        ok &= n[d] % 2 == 0;
        c[d] = n[d] / 2;
      } else {
        ok &= (n[d] - 1) % 2 == 0;
        c[d] = (n[d] - 1) / 2 + 1;
      }
      ok &= c[d] >= 4;
    }
    if (!ok) break;
    n = c;
    ++levels;
  }
  return levels;
}

namespace {

// Sets a PETSc option unless the user gave it.
void DefaultOption(const char* name, const char* value) {
  PetscBool has = PETSC_FALSE;
  NS_CHECK(PetscOptionsHasName(nullptr, nullptr, name, &has));
  if (!has) NS_CHECK(PetscOptionsSetValue(nullptr, name, value));
}

}  // namespace

PoissonSolver::PoissonSolver(const Grid& g) : grid_(g) {
  AssembleLaplacian();
  SetUpKrylovSolver();
}

// −∇·∇ per cell, finite volumes: a_f = A_f / δ_f per face (A_f the face area, δ_f the distance
// of the cell centres), Neumann at non-periodic boundaries; symmetric, with the constants as
// its null space.
void PoissonSolver::AssembleLaplacian() {
  const Grid& g = grid_;
  NS_CHECK(DMCreateMatrix(g.da_star(), &P_));
  const auto lo = g.lo(), m = g.m();
  MatStencil row, col[7];
  double val[7];
  for (PetscInt k = lo[2]; k < lo[2] + m[2]; ++k)
    for (PetscInt j = lo[1]; j < lo[1] + m[1]; ++j)
      for (PetscInt i = lo[0]; i < lo[0] + m[0]; ++i) {
        const PetscInt idx[3] = {i, j, k};
        const double V = g.CellVolume(i, j, k);
        row.i = i, row.j = j, row.k = k, row.c = 0;
        int n = 1;
        double diag = 0;
        for (int d = 0; d < 3; ++d) {
          const Axis& ax = g.axis(d);
          const int id = int(idx[d]);
          const double A = V / ax.dx(id);
          for (int s = 0; s < 2; ++s) {
            if (!ax.periodic() && id == (s ? ax.n() - 1 : 0)) continue;  // Neumann
            const double a = A / (s ? ax.dxc(id) : ax.dxc(id - 1));
            PetscInt nid[3] = {i, j, k};
            nid[d] += s ? 1 : -1;
            col[n].i = nid[0], col[n].j = nid[1], col[n].k = nid[2], col[n].c = 0;
            val[n++] = -a;
            diag += a;
          }
        }
        col[0] = row, val[0] = diag;
        NS_CHECK(MatSetValuesStencil(P_, 1, &row, n, col, val, INSERT_VALUES));
      }
  NS_CHECK(MatAssemblyBegin(P_, MAT_FINAL_ASSEMBLY));
  NS_CHECK(MatAssemblyEnd(P_, MAT_FINAL_ASSEMBLY));
  NS_CHECK(MatSetOption(P_, MAT_SYMMETRIC, PETSC_TRUE));
  NS_CHECK(MatSetOption(P_, MAT_SPD, PETSC_FALSE));
  NS_CHECK(MatNullSpaceCreate(g.comm(), PETSC_TRUE, 0, nullptr, &null_));
}

// Conjugate gradients (options prefix p_). The preconditioner: -p_pc_type overrides; by
// default geometric multigrid on the DMDA when the grid coarsens to >= 3 levels, else GAMG;
// both with one Richardson/SOR sweep per level (the cheapest per step of those measured), and
// the previous φ as the initial guess.
void PoissonSolver::SetUpKrylovSolver() {
  const Grid& g = grid_;
  NS_CHECK(KSPCreate(g.comm(), &ksp_));
  NS_CHECK(KSPSetOptionsPrefix(ksp_, "p_"));
  NS_CHECK(KSPSetType(ksp_, KSPCG));
  NS_CHECK(KSPSetOperators(ksp_, P_, P_));
  NS_CHECK(KSPSetTolerances(ksp_, 1e-7, 1e-14, PETSC_DEFAULT, 1000));
  NS_CHECK(KSPSetNormType(ksp_, KSP_NORM_UNPRECONDITIONED));
  PC pc;
  NS_CHECK(KSPGetPC(ksp_, &pc));
  char type[64] = "gamg";
  if (DmdaMgLevels(g) >= 3) std::strcpy(type, "mg");
  PetscBool set = PETSC_FALSE;
  NS_CHECK(PetscOptionsGetString(nullptr, "p_", "-pc_type", type, sizeof type, &set));
  DefaultOption("-p_mg_levels_ksp_type", "richardson");
  DefaultOption("-p_mg_levels_pc_type", "sor");
  DefaultOption("-p_mg_levels_ksp_max_it", "1");
  NS_CHECK(KSPSetInitialGuessNonzero(ksp_, PETSC_TRUE));
  // The constants are always projected out of the right-hand side and the solution (Solve).
  // Geometric MG: not attached to the matrix as well, since with a null space attached
  // PETSc's Richardson + SOR smoothers leave their fused sweep for the general path (one
  // MatMult more per smoothing step); its coarse solve keeps the iterates bounded
  // (SetUpMultigrid). The algebraic preconditioners keep it attached (their coarse solves do
  // not).
  attach_null_ = std::strcmp(type, "mg") != 0;
  if (attach_null_) NS_CHECK(MatSetNullSpace(P_, null_));
  if (std::strcmp(type, "mg") == 0) {
    SetUpMultigrid(pc);
  } else {
    NS_CHECK(PCSetType(pc, type));
  }
  NS_CHECK(KSPSetFromOptions(ksp_));
  NS_CHECK(KSPSetUp(ksp_));
}

// Geometric multigrid on the DMDA's coarsenings, Galerkin coarse operators; the coarse solve's
// factorisation shifted (the operator is singular). Its last pivot is rounding noise; with a
// zero-pivot threshold relative to the row, it is shifted instead of divided by, so the
// rounding in the restricted residual's mean does not come back as a huge constant (which,
// with no null space on the matrix, stops CG as "indefinite").
void PoissonSolver::SetUpMultigrid(PC pc) {
  const Grid& g = grid_;
  const int levels = DmdaMgLevels(g);
  if (levels < 2)
    throw MakeError("cfd: -p_pc_type mg needs a grid that coarsens (", g.n(0), "x", g.n(1),
                    "x", g.n(2), " does not); use gamg or hypre");
  NS_CHECK(KSPSetDM(ksp_, g.da_star()));
  NS_CHECK(KSPSetDMActive(ksp_, PETSC_FALSE));
  NS_CHECK(PCSetType(pc, PCMG));
  NS_CHECK(PCMGSetLevels(pc, levels, nullptr));
  NS_CHECK(PCMGSetGalerkin(pc, PC_MG_GALERKIN_BOTH));
  DefaultOption("-p_mg_coarse_pc_factor_shift_type", "nonzero");
  DefaultOption("-p_mg_coarse_redundant_pc_factor_shift_type", "nonzero");
  DefaultOption("-p_mg_coarse_pc_factor_zeropivot", "1e-6");
  DefaultOption("-p_mg_coarse_redundant_pc_factor_zeropivot", "1e-6");
}

void PoissonSolver::SetCutFaces(const std::vector<std::array<PetscInt, 4>>& faces) {
  long changed_local = faces != cut_ ? 1 : 0, changed = 0;
  MPI_Allreduce(&changed_local, &changed, 1, MPI_LONG, MPI_MAX, grid_.comm());
  if (!changed) return;
  cut_ = faces;
  long n_local = long(faces.size()), n = 0;
  MPI_Allreduce(&n_local, &n, 1, MPI_LONG, MPI_SUM, grid_.comm());
  PC pc;
  NS_CHECK(KSPGetPC(ksp_, &pc));
  if (n == 0) {
    NS_CHECK(KSPSetOperators(ksp_, P_, P_));
    NS_CHECK(PCSetReusePreconditioner(pc, PETSC_TRUE));
    return;
  }
  if (!Pcut_) {
    NS_CHECK(MatDuplicate(P_, MAT_COPY_VALUES, &Pcut_));
    if (attach_null_) NS_CHECK(MatSetNullSpace(Pcut_, null_));
  } else {
    NS_CHECK(MatCopy(P_, Pcut_, SAME_NONZERO_PATTERN));
  }
  // Face c of cell L = (i, j, k) between L and R = L + e_c: remove (1 - kCutCoupling) of its
  // coefficient a = A / dxc from both rows (symmetric, row sums stay zero).
  for (const auto& f : faces) {
    const int c = int(f[0]);
    const PetscInt idx[3] = {f[1], f[2], f[3]};
    const Axis& ax = grid_.axis(c);
    const int id = int(idx[c]);
    const double V = grid_.CellVolume(f[1], f[2], f[3]);
    const double a = (1 - kCutCoupling) * V / ax.dx(id) / ax.dxc(id);
    MatStencil L, R;
    L.i = f[1], L.j = f[2], L.k = f[3], L.c = 0;
    R = L;
    (c == 0 ? R.i : c == 1 ? R.j : R.k) += 1;
    MatStencil rows[2] = {L, R};
    const double v[4] = {-a, a, a, -a};
    NS_CHECK(MatSetValuesStencil(Pcut_, 2, rows, 2, rows, v, ADD_VALUES));
  }
  NS_CHECK(MatAssemblyBegin(Pcut_, MAT_FINAL_ASSEMBLY));
  NS_CHECK(MatAssemblyEnd(Pcut_, MAT_FINAL_ASSEMBLY));
  NS_CHECK(KSPSetOperators(ksp_, Pcut_, P_));
  NS_CHECK(PCSetReusePreconditioner(pc, PETSC_TRUE));
}

PoissonSolver::~PoissonSolver() {
  KSPDestroy(&ksp_);
  MatDestroy(&Pcut_);
  MatNullSpaceDestroy(&null_);
  MatDestroy(&P_);
}

int PoissonSolver::Solve(Vec rhs, Vec phi) {
  NS_CHECK(MatNullSpaceRemove(null_, rhs));
  NS_CHECK(KSPSolve(ksp_, rhs, phi));
  KSPConvergedReason reason;
  NS_CHECK(KSPGetConvergedReason(ksp_, &reason));
  PetscInt its;
  NS_CHECK(KSPGetIterationNumber(ksp_, &its));
  if (reason == KSP_DIVERGED_NANORINF)
    throw MakeError("cfd: the solution diverged (NaN or Inf in the pressure solve); reduce dt "
                    "/ cfl or refine the grid");
  if (reason < 0)
    throw MakeError("cfd: pressure solve did not converge: ", KSPConvergedReasons[reason],
                    " after ", its, " iterations (try -p_pc_type hypre or a smaller dt)");
  NS_CHECK(MatNullSpaceRemove(null_, phi));
  return int(its);
}

std::string PoissonSolver::Describe() const {
  KSPType kt;
  PCType pt;
  PC pc;
  KSPGetType(ksp_, &kt);
  KSPGetPC(ksp_, &pc);
  PCGetType(pc, &pt);
  std::ostringstream s;
  s << (kt ? kt : "?") << "+" << (pt ? pt : "?");
  return s.str();
}

}  // namespace wingbeat::ns
