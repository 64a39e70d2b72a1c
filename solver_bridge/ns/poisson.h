#pragma once
// Pressure projection on the MAC grid:
//   D G phi = D u* / dt,   u^{n+1} = u* - dt G phi,   p^{n+1/2} = p^{n-1/2} + phi,
// volume-scaled so the matrix P = -V D G (sum over faces of A/delta) is symmetric positive
// semi-definite; every non-periodic boundary is a zero-gradient (Neumann) boundary for phi
// (normal velocities there are prescribed), so the constant is a null space, projected out of
// the right-hand side and the solution (and attached to the matrix, except for geometric MG).
// Solved with PETSc KSP (CG) and a multigrid preconditioner: geometric on the DMDA hierarchy
// (the default when the sizes coarsen to >= 3 levels: N = k 2^L periodic, k 2^L + 1
// otherwise), algebraic (GAMG, the default otherwise) or hypre (-p_pc_type hypre); one
// Richardson/SOR sweep per level; the previous phi is the initial guess. All options take the
// prefix "p_".

#include <array>
#include <vector>

#include "solver_bridge/ns/grid.h"

namespace wingbeat::ns {

// V div(u) per cell (owned), u ghosted.
void Divergence(const Grid& grid, const Vec ul[3], Vec out);
// u_c -= dt G_c phi at interior faces; phi ghosted; u global.
void Project(const Grid& grid, Vec phil, double dt, Vec u[3]);

class PoissonSolver {
 public:
  explicit PoissonSolver(const Grid& grid);
  ~PoissonSolver();
  PoissonSolver(const PoissonSolver&) = delete;
  PoissonSolver& operator=(const PoissonSolver&) = delete;
  // Solves P phi = rhs (rhs made compatible first). Returns iterations.
  int Solve(Vec rhs, Vec phi);
  // Faces (component c, owned index) across which the operator does not couple its two cells
  // (zero-thickness plates, ImmersedBoundary): their coefficient is scaled by kCutCoupling.
  // The multigrid preconditioner stays that of the uncut operator. An empty list restores P.
  void SetCutFaces(const std::vector<std::array<PetscInt, 4>>& faces);
  // The remaining coupling of a cut face: not zero, so that a cell every face of which is cut
  // (two plates enclosing it at the clap) leaves the operator with only the constant null space.
  static constexpr double kCutCoupling = 1e-6;
  KSP ksp() const { return ksp_; }
  std::string Describe() const;

 private:
  void AssembleLaplacian();
  void SetUpKrylovSolver();
  void SetUpMultigrid(PC pc);

  const Grid& grid_;
  Mat P_ = nullptr, Pcut_ = nullptr;
  std::vector<std::array<PetscInt, 4>> cut_;
  MatNullSpace null_ = nullptr;
  bool attach_null_ = true;  // null_ attached to the matrices (SetUpKrylovSolver)
  KSP ksp_ = nullptr;
};

// Number of multigrid levels the DMDA of `grid` coarsens to (>= 1).
int DmdaMgLevels(const Grid& grid);

}  // namespace wingbeat::ns
