#pragma once
// Momentum predictor, second order in space and time on the MAC grid:
//   (u* - u^n)/dt + [ (1 + r/2) N(u^n) - (r/2) N(u^{n-1}) ] = -G p^{n-1/2}
//                                                   + (1 / 2Re) L (u* + u^n)        (+ IB rows)
// N(u) = div(u u) in finite-volume (divergence) form with linear interpolation on the stretched
// grid (Adams-Bashforth 2, r = dt/dt_old for a variable step), L the 7-point Laplacian
// (Crank-Nicolson, implicit: no viscous step limit). Every row is multiplied by its control
// volume, so the fluid part of the matrix is symmetric. Boundary ghosts: Dirichlet tangential
// u_g = 2 u_b - u_0, outflow zero gradient; the normal component's boundary face is a row
// u = value (Dirichlet value or the convective outflow value).

#include <array>
#include <vector>

#include "solver_bridge/ns/grid.h"
#include "solver_bridge/ns/immersed_boundary.h"

namespace wingbeat::ns {

// Fills the domain-boundary ghost layers of a local (ghosted) vector of velocity component c.
void FillVelocityGhosts(const Grid& grid, int c, Vec local);
// Pressure ghosts: zero normal gradient.
void FillPressureGhosts(const Grid& grid, Vec local);

// N_c = div(u u_c) at the owned points of component c (0 on boundary faces). `ul` are ghosted.
void Convection(const Grid& grid, const Vec ul[3], int c, Vec out);

// One fluid row, volume-scaled: diag u_p - sum nb[m] u_m = rhs + lift, nb[m] for neighbour
// code m = 2 axis + side; in_matrix[m] false where the neighbour is a ghost folded into diag/lift.
struct FluidRow {
  double volume = 0, diag = 0, lift = 0;
  double nb[6] = {0};
  double lap[6] = {0};  // V / (w delta) per neighbour (the Laplacian weights, before 1/2Re)
  bool in_matrix[6] = {false};
};
FluidRow MakeFluidRow(const Grid& grid, int c, PetscInt i, PetscInt j, PetscInt k, double dt,
                      double re);

class MomentumSolver {
 public:
  explicit MomentumSolver(const Grid& grid);
  ~MomentumSolver();
  MomentumSolver(const MomentumSolver&) = delete;
  MomentumSolver& operator=(const MomentumSolver&) = delete;

  // (Re)assembles the three matrices for this dt and these IB rows (with dt and Re unchanged
  // only the previous and the new IB rows are rewritten).
  void Assemble(double dt, double re, const ImmersedBoundary& ib);
  // Volume-scaled right-hand side of component c (fluid rows; boundary rows = value * scale).
  // `un` ghosted u^n; the convection term is extrapolated, N* = w_new N^n + w_old N^{n-1}, from
  // the global `n_new`, `n_old`; `pl` ghosted p^{n-1/2}; `boundary` a global vector holding the
  // new boundary-face values of component c (may be null where axis c is periodic).
  struct Convective {
    Vec n_new, n_old;
    double w_new, w_old;
  };
  void BuildRhs(int c, const Vec un[3], const Convective& n, Vec pl, Vec boundary, double dt,
                double re, Vec rhs) const;
  // Overwrites the IB rows of rhs with their values (scaled like the assembled rows).
  void SetIbRhs(int c, const ImmersedBoundary& ib, Vec rhs) const;
  // Solves A_c x = rhs (x holds the initial guess). Returns the iteration count.
  int Solve(int c, Vec rhs, Vec x);

 private:
  const Grid& grid_;
  Mat A_[3] = {nullptr, nullptr, nullptr};
  KSP ksp_ = nullptr;  // one solver for the three components: one set of work vectors
  double dt_ = 0, re_ = 1;
  bool assembled_ = false;
  std::vector<std::array<PetscInt, 3>> previous_ib_[3];  // rows of the last IB (per component)
  Vec guess_ = nullptr;  // the initial guess, kept for a second solve after a breakdown
};

}  // namespace wingbeat::ns
