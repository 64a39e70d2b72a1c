// Momentum predictor (AB2 convection + Crank-Nicolson viscous, volume-scaled): see momentum.h.
#include "solver_bridge/ns/momentum.h"

#include <string>
#include <vector>

namespace wingbeat::ns {

namespace {
struct Strides {
  PetscInt s[3];
};
Strides GhostStrides(const Grid& g) {
  const auto gm = g.ghost_m();
  return {{1, gm[0], gm[0] * gm[1]}};
}
}  // namespace

namespace {

// Calls fn(d, side, ghost, inner) for every ghost value just outside a non-periodic domain face
// of this rank, with `inner` the adjacent interior value across that face.
template <typename Fn>
void ForEachBoundaryGhost(const Grid& g, const View& v, Fn fn) {
  const auto lo = g.lo(), m = g.m(), glo = g.ghost_lo(), gm = g.ghost_m();
  for (int d = 0; d < 3; ++d) {
    if (g.axis(d).periodic()) continue;
    const int N = g.n(d);
    const int e1 = (d + 1) % 3, e2 = (d + 2) % 3;
    for (int side = 0; side < 2; ++side) {
      if (side == 0 && lo[d] != 0) continue;
      if (side == 1 && lo[d] + m[d] != N) continue;
      for (PetscInt b = glo[e2]; b < glo[e2] + gm[e2]; ++b)
        for (PetscInt a = glo[e1]; a < glo[e1] + gm[e1]; ++a) {
          PetscInt ig[3], ii[3];
          ig[d] = side ? N : -1, ig[e1] = a, ig[e2] = b;
          ii[d] = side ? N - 1 : 0, ii[e1] = a, ii[e2] = b;
          fn(d, side, v(ig[0], ig[1], ig[2]), v(ii[0], ii[1], ii[2]));
        }
    }
  }
}

}  // namespace

void FillVelocityGhosts(const Grid& g, int c, Vec local) {
  VecArray arr(local);
  const View v = g.GhostView(arr.data());
  ForEachBoundaryGhost(g, v, [&](int d, int side, double& ghost, double inner) {
    const BoundaryCondition& bc = g.bc(d, side);
    if (d == c) {
      ghost = side == 0 ? bc.velocity[c] : inner;
    } else if (bc.type == BcType::kDirichlet) {
      ghost = 2 * bc.velocity[c] - inner;
    } else {
      ghost = inner;
    }
  });
}

void FillPressureGhosts(const Grid& g, Vec local) {
  VecArray arr(local);
  const View v = g.GhostView(arr.data());
  ForEachBoundaryGhost(g, v, [](int, int, double& ghost, double inner) { ghost = inner; });
}

namespace {

// One axis' weights for Convection over the indices -1..n (stored at i + 1): the linear
// interpolation from cell i and i + 1 to the face between them (lo_w i, hi_w i + 1), the same
// from face i and i + 1 to the centre between them (half-width over dxc), and 1 / dx, 1 / dxc.
struct AxisStencil {
  explicit AxisStencil(const Axis& a) {
    for (int i = -1; i <= a.n(); ++i) {
      const double d1 = a.dx(i), d2 = a.dx(i + 1);
      lo_w.push_back(d2 / (d1 + d2));
      hi_w.push_back(d1 / (d1 + d2));
      face_lo_w.push_back(0.5 * d2 / a.dxc(i));
      face_hi_w.push_back(0.5 * d1 / a.dxc(i));
      inv_dx.push_back(1 / d1);
      inv_dxc.push_back(1 / a.dxc(i));
    }
  }
  std::vector<double> lo_w, hi_w, face_lo_w, face_hi_w, inv_dx, inv_dxc;
};

}  // namespace

// N_c = sum_d (F_d(+) - F_d(-)) / w_d: along d = c the face values of u_c squared, across
// (d != c) the advecting u_d interpolated to the edge times u_c interpolated across d.
void Convection(const Grid& g, const Vec ul[3], int c, Vec out) {
  VecArray a0(ul[0], true), a1(ul[1], true), a2(ul[2], true), ao(out);
  const PetscScalar* U[3] = {a0.data(), a1.data(), a2.data()};
  const View gv = g.GhostView(nullptr), ov = g.OwnedView(ao.data());
  const Strides st = GhostStrides(g);
  const auto lo = g.lo(), m = g.m();
  const AxisStencil ax[3] = {AxisStencil(g.axis(0)), AxisStencil(g.axis(1)),
                             AxisStencil(g.axis(2))};
  const PetscInt sc = st.s[c];
  const PetscScalar* uc = U[c];
  for (PetscInt k = lo[2]; k < lo[2] + m[2]; ++k)
    for (PetscInt j = lo[1]; j < lo[1] + m[1]; ++j)
      for (PetscInt i = lo[0]; i < lo[0] + m[0]; ++i) {
        const PetscInt idx[3] = {i, j, k};
        if (g.IsBoundaryFace(c, int(idx[c]))) {
          ov(i, j, k) = 0;
          continue;
        }
        const PetscInt p = gv.Index(i, j, k);
        const PetscInt ic = idx[c] + 1;  // table index of this face along c
        double n = 0;
        for (int d = 0; d < 3; ++d) {
          const PetscInt sd = st.s[d], id = idx[d] + 1;
          const AxisStencil& a = ax[d];
          if (d == c) {
            const double up = 0.5 * (uc[p] + uc[p + sc]), um = 0.5 * (uc[p - sc] + uc[p]);
            n += (up * up - um * um) * a.inv_dxc[id];
            continue;
          }
          const PetscScalar* ud = U[d];
          const double w0 = ax[c].face_lo_w[ic], w1 = ax[c].face_hi_w[ic];
          const double adv_p = w0 * ud[p] + w1 * ud[p + sc];
          const double adv_m = w0 * ud[p - sd] + w1 * ud[p - sd + sc];
          const double ucp = a.lo_w[id] * uc[p] + a.hi_w[id] * uc[p + sd];
          const double ucm = a.lo_w[id - 1] * uc[p - sd] + a.hi_w[id - 1] * uc[p];
          n += (adv_p * ucp - adv_m * ucm) * a.inv_dx[id];
        }
        ov(i, j, k) = n;
      }
}

FluidRow MakeFluidRow(const Grid& g, int c, PetscInt i, PetscInt j, PetscInt k, double dt,
                      double re) {
  FluidRow r;
  const PetscInt idx[3] = {i, j, k};
  double w[3];
  r.volume = 1;
  for (int d = 0; d < 3; ++d) r.volume *= (w[d] = g.CvWidth(c, d, int(idx[d])));
  const double nu = 0.5 / re;
  r.diag = r.volume / dt;
  for (int d = 0; d < 3; ++d) {
    const Axis& ax = g.axis(d);
    const int id = int(idx[d]);
    const double dm = d == c ? ax.dx(id) : ax.dxc(id - 1);
    const double dp = d == c ? ax.dx(id + 1) : ax.dxc(id);
    r.lap[2 * d] = r.volume / (w[d] * dm);
    r.lap[2 * d + 1] = r.volume / (w[d] * dp);
    for (int s = 0; s < 2; ++s) {
      r.nb[2 * d + s] = nu * r.lap[2 * d + s];
      r.diag += r.nb[2 * d + s];
      r.in_matrix[2 * d + s] = true;
    }
    if (ax.periodic()) continue;
    const int N = ax.n();
    if (d == c) {
      if (id == 0) {  // the low boundary face is a known value
        r.lift += r.nb[2 * d] * g.bc(d, 0).velocity[c];
        r.in_matrix[2 * d] = false;
      }
    } else {
      for (int s = 0; s < 2; ++s) {
        if (id != (s ? N - 1 : 0)) continue;
        const BoundaryCondition& bc = g.bc(d, s);
        const double a = r.nb[2 * d + s];
        if (bc.type == BcType::kDirichlet) {
          r.diag += a;
          r.lift += 2 * a * bc.velocity[c];
        } else {
          r.diag -= a;
        }
        r.in_matrix[2 * d + s] = false;
      }
    }
  }
  return r;
}

MomentumSolver::MomentumSolver(const Grid& grid) : grid_(grid) {
  for (int c = 0; c < 3; ++c) {
    NS_CHECK(DMCreateMatrix(grid_.da_star(), &A_[c]));
    NS_CHECK(MatSetOption(A_[c], MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_TRUE));
  }
  NS_CHECK(KSPCreate(grid_.comm(), &ksp_));
  NS_CHECK(KSPSetOptionsPrefix(ksp_, "vel_"));
  NS_CHECK(KSPSetType(ksp_, KSPBCGS));
  PC pc;
  NS_CHECK(KSPGetPC(ksp_, &pc));
  NS_CHECK(PCSetType(pc, PCJACOBI));
  NS_CHECK(KSPSetTolerances(ksp_, 1e-8, 1e-14, PETSC_DEFAULT, 500));
  NS_CHECK(KSPSetInitialGuessNonzero(ksp_, PETSC_TRUE));
}

MomentumSolver::~MomentumSolver() {
  VecDestroy(&guess_);
  KSPDestroy(&ksp_);
  for (int c = 0; c < 3; ++c) MatDestroy(&A_[c]);
}

void MomentumSolver::Assemble(double dt, double re, const ImmersedBoundary& ib) {
  // Same dt and Re: only the rows that change (the previous and the new IB rows) are written
  // (a moving wing re-classifies every step; rebuilding the whole matrix cost O(N) per step).
  const bool incremental = assembled_ && dt == dt_ && re == re_;
  dt_ = dt, re_ = re;
  const auto lo = grid_.lo(), m = grid_.m();
  for (int c = 0; c < 3; ++c) {
    Mat A = A_[c];
    MatStencil row, col[7];
    double val[7];
    auto write_fluid_row = [&](PetscInt i, PetscInt j, PetscInt k) {
      const PetscInt idx[3] = {i, j, k};
      row.i = i, row.j = j, row.k = k, row.c = 0;
      const FluidRow r = MakeFluidRow(grid_, c, i, j, k, dt, re);
      if (grid_.IsBoundaryFace(c, idx[c])) {
        val[0] = r.volume / dt;
        NS_CHECK(MatSetValuesStencil(A, 1, &row, 1, &row, val, INSERT_VALUES));
        return;
      }
      int n = 0;
      col[n] = row, val[n++] = r.diag;
      for (int q = 0; q < 6; ++q) {
        if (!r.in_matrix[q]) continue;
        PetscInt id[3] = {i, j, k};
        id[q / 2] += (q % 2) ? 1 : -1;
        col[n].i = id[0], col[n].j = id[1], col[n].k = id[2], col[n].c = 0;
        val[n++] = -r.nb[q];
      }
      NS_CHECK(MatSetValuesStencil(A, 1, &row, n, col, val, INSERT_VALUES));
    };
    if (incremental) {
      for (const auto& p : previous_ib_[c]) write_fluid_row(p[0], p[1], p[2]);
    } else {
      NS_CHECK(MatZeroEntries(A));
      for (PetscInt k = lo[2]; k < lo[2] + m[2]; ++k)
        for (PetscInt j = lo[1]; j < lo[1] + m[1]; ++j)
          for (PetscInt i = lo[0]; i < lo[0] + m[0]; ++i) write_fluid_row(i, j, k);
    }
    // Immersed-boundary rows replace the fluid rows (scaled by the fluid diagonal).
    NS_CHECK(MatAssemblyBegin(A, MAT_FLUSH_ASSEMBLY));
    NS_CHECK(MatAssemblyEnd(A, MAT_FLUSH_ASSEMBLY));
    previous_ib_[c].clear();
    for (const IbPoint& q : ib.points(c)) {
      previous_ib_[c].push_back({q.i, q.j, q.k});
      const FluidRow r = MakeFluidRow(grid_, c, q.i, q.j, q.k, dt, re);
      row.i = q.i, row.j = q.j, row.k = q.k, row.c = 0;
      // Zero the old row first (all 7 entries), then write the IB row.
      int n = 0;
      col[n] = row, val[n++] = r.diag;
      for (int t = 0; t < 6; ++t) {
        PetscInt id[3] = {q.i, q.j, q.k};
        id[t / 2] += (t % 2) ? 1 : -1;
        if (!r.in_matrix[t]) continue;
        col[n].i = id[0], col[n].j = id[1], col[n].k = id[2], col[n].c = 0;
        val[n] = 0;
        for (int s = 0; s < q.n; ++s)
          if (q.dir[s] == t) val[n] -= r.diag * q.coef[s];
        ++n;
      }
      NS_CHECK(MatSetValuesStencil(A, 1, &row, n, col, val, INSERT_VALUES));
    }
    NS_CHECK(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY));
    NS_CHECK(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY));
  }
  if (!incremental) {
    NS_CHECK(KSPSetOperators(ksp_, A_[0], A_[0]));
    NS_CHECK(KSPSetFromOptions(ksp_));
  }
  assembled_ = true;
}

namespace {

// Component c's control volumes along axis d over the indices -1..n (stored at i + 1): the
// width w and the Laplacian's 1 / (w delta) towards the low and the high neighbour (MakeFluidRow
// per row is V times these); `edge` marks the rows next to a non-periodic domain face, whose
// boundary terms come from MakeFluidRow.
struct CvStencil {
  CvStencil(const Grid& g, int c, int d) {
    const Axis& a = g.axis(d);
    for (int i = -1; i <= a.n(); ++i) {
      const double wd = g.CvWidth(c, d, i);
      const double dm = d == c ? a.dx(i) : a.dxc(i - 1), dp = d == c ? a.dx(i + 1) : a.dxc(i);
      w.push_back(wd);
      inv_lo.push_back(1 / (wd * dm));
      inv_hi.push_back(1 / (wd * dp));
      edge.push_back(!a.periodic() && (i == 0 || (d != c && i == a.n() - 1)));
    }
  }
  std::vector<double> w, inv_lo, inv_hi;
  std::vector<char> edge;
};

}  // namespace

void MomentumSolver::BuildRhs(int c, const Vec un[3], const Convective& n, Vec pl, Vec boundary,
                              double dt, double re, Vec rhs) const {
  VecArray au(un[c], true), an(n.n_new, true), ao(n.n_old, true), ap(pl, true),
      ab(boundary, true), ar(rhs);
  const View gv = grid_.GhostView(nullptr), ov = grid_.OwnedView(nullptr);
  const Strides st = GhostStrides(grid_);
  const PetscScalar *u = au.data(), *p = ap.data(), *nn = an.data(), *no = ao.data(),
                    *bv = ab.data();
  PetscScalar* r = ar.data();
  const auto lo = grid_.lo(), m = grid_.m();
  const double nu = 0.5 / re, inv_dt = 1 / dt;
  const CvStencil cv[3] = {CvStencil(grid_, c, 0), CvStencil(grid_, c, 1), CvStencil(grid_, c, 2)};
  const AxisStencil axc(grid_.axis(c));
  // Rows next to a domain face: the general row (ghost values and the boundary lift).
  auto edge_row = [&](PetscInt i, PetscInt j, PetscInt k, PetscInt g, double rest) {
    const FluidRow fr = MakeFluidRow(grid_, c, i, j, k, dt, re);
    double lap = 0;
    for (int q = 0; q < 6; ++q) {
      const PetscInt s = st.s[q / 2] * ((q % 2) ? 1 : -1);
      lap += fr.lap[q] * (u[g + s] - u[g]);
    }
    return fr.volume * rest + nu * lap + fr.lift;
  };
  for (PetscInt k = lo[2]; k < lo[2] + m[2]; ++k)
    for (PetscInt j = lo[1]; j < lo[1] + m[1]; ++j)
      for (PetscInt i = lo[0]; i < lo[0] + m[0]; ++i) {
        const PetscInt idx[3] = {i, j, k}, t[3] = {i + 1, j + 1, k + 1};
        const PetscInt o = ov.Index(i, j, k), g = gv.Index(i, j, k);
        const double vol = cv[0].w[t[0]] * cv[1].w[t[1]] * cv[2].w[t[2]];
        if (grid_.IsBoundaryFace(c, int(idx[c]))) {
          r[o] = vol * inv_dt * bv[o];
          continue;
        }
        const double gp = (p[g + st.s[c]] - p[g]) * axc.inv_dxc[t[c]];
        const double rest = u[g] * inv_dt - (n.w_new * nn[o] + n.w_old * no[o]) - gp;
        if (cv[0].edge[t[0]] || cv[1].edge[t[1]] || cv[2].edge[t[2]]) {
          r[o] = edge_row(i, j, k, g, rest);
          continue;
        }
        double lap = 0;
        for (int d = 0; d < 3; ++d)
          lap += cv[d].inv_lo[t[d]] * (u[g - st.s[d]] - u[g]) +
                 cv[d].inv_hi[t[d]] * (u[g + st.s[d]] - u[g]);
        r[o] = vol * (rest + nu * lap);
      }
}

void MomentumSolver::SetIbRhs(int c, const ImmersedBoundary& ib, Vec rhs) const {
  VecArray ar(rhs);
  const View ov = grid_.OwnedView(ar.data());
  for (const IbPoint& q : ib.points(c)) {
    const FluidRow r = MakeFluidRow(grid_, c, q.i, q.j, q.k, dt_, re_);
    ov(q.i, q.j, q.k) = r.diag * q.value;
  }
}

int MomentumSolver::Solve(int c, Vec rhs, Vec x) {
  if (!guess_) NS_CHECK(VecDuplicate(x, &guess_));
  NS_CHECK(VecCopy(x, guess_));
  NS_CHECK(KSPSetOperators(ksp_, A_[c], A_[c]));
  NS_CHECK(KSPSolve(ksp_, rhs, x));
  KSPConvergedReason reason;
  NS_CHECK(KSPGetConvergedReason(ksp_, &reason));
  KSPType type;
  NS_CHECK(KSPGetType(ksp_, &type));
  if (reason == KSP_DIVERGED_BREAKDOWN && std::string(type) == KSPBCGS) {
    // BiCGStab can break down on a rare exact cancellation (seen with two mirror-image plates
    // in a symmetric grid); the same system is solved again with GMRES from the same guess.
    NS_CHECK(KSPSetType(ksp_, KSPGMRES));
    NS_CHECK(VecCopy(guess_, x));
    NS_CHECK(KSPSolve(ksp_, rhs, x));
    NS_CHECK(KSPGetConvergedReason(ksp_, &reason));
    NS_CHECK(KSPSetType(ksp_, KSPBCGS));
  }
  PetscInt its;
  NS_CHECK(KSPGetIterationNumber(ksp_, &its));
  if (reason == KSP_DIVERGED_NANORINF)
    throw MakeError("cfd: the solution diverged (NaN or Inf in the velocity solve, component ",
                    c, "); reduce dt / cfl or refine the grid");
  if (reason < 0)
    throw MakeError("cfd: velocity solve (component ", c, ") did not converge: ",
                    KSPConvergedReasons[reason], " after ", its, " iterations");
  return int(its);
}

}  // namespace wingbeat::ns
