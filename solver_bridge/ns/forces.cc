// Surface stresses from normal probes: sigma.n = -p n + (1/Re) du_rel/dn.
#include "solver_bridge/ns/forces.h"

#include <algorithm>

namespace wingbeat::ns {

namespace {
// Base index b and weight t on axis d for field c: position(b) <= x < position(b+1).
void Bracket(const Grid& g, int c, int d, double x, PetscInt* b, double* t) {
  const Axis& ax = g.axis(d);
  int cell = ax.CellOf(x);
  double x0, x1;
  if (c == d) {  // faces: component index i sits at xf(i+1)
    int i = cell - 1;
    x0 = ax.xf(i + 1), x1 = ax.xf(i + 2);
    *b = i;
  } else {
    int i = x < ax.xc(cell) ? cell - 1 : cell;
    x0 = ax.xc(i), x1 = ax.xc(i + 1);
    *b = i;
  }
  *t = std::clamp((x - x0) / (x1 - x0), 0.0, 1.0);
}
}  // namespace

bool Interpolate(const Grid& g, int c, const PetscScalar* a, const Eigen::Vector3d& x,
                 double* value) {
  PetscInt b[3];
  double t[3];
  for (int d = 0; d < 3; ++d) Bracket(g, c, d, x[d], &b[d], &t[d]);
  const auto lo = g.lo(), m = g.m();
  for (int d = 0; d < 3; ++d)
    if (b[d] < lo[d] || b[d] >= lo[d] + m[d]) return false;
  const View v = g.GhostView(const_cast<PetscScalar*>(a));
  double s = 0;
  for (int q = 0; q < 8; ++q) {
    const int o0 = q & 1, o1 = (q >> 1) & 1, o2 = (q >> 2) & 1;
    const double w = (o0 ? t[0] : 1 - t[0]) * (o1 ? t[1] : 1 - t[1]) * (o2 ? t[2] : 1 - t[2]);
    s += w * v(b[0] + o0, b[1] + o1, b[2] + o2);
  }
  *value = s;
  return true;
}

void SurfaceStress(const Grid& g, const Vec ul[3], Vec pl, const SurfaceMesh& surf, double re,
                   const Eigen::Vector3d& x_ref, BodyForce* out) {
  VecArray a0(ul[0], true), a1(ul[1], true), a2(ul[2], true), ap(pl, true);
  const PetscScalar* F[4] = {a0.data(), a1.data(), a2.data(), ap.data()};
  // Accumulate linear contributions of each probe owned by this rank.
  double acc[10] = {0};  // Fp(3) Fv(3) M(3) power
  for (size_t s = 0; s < surf.size(); ++s) {
    const Eigen::Vector3d& xs = surf.points[s];
    const Eigen::Vector3d& n = surf.normals[s];
    const Eigen::Vector3d ub = surf.velocities.empty() ? Eigen::Vector3d::Zero()
                                                       : surf.velocities[s];
    const double A = surf.areas[s];
    double h = 0;
    for (int d = 0; d < 3; ++d) h = std::max(h, g.axis(d).dx(g.axis(d).CellOf(xs[d])));
    const double d1 = 1.8 * h, d2 = 2.8 * h;
    // p_wall = c1 p1 + c2 p2 ; du/dn = e1 u1 + e2 u2 (u relative to ub)
    const double c1 = 1 + d1 / (d2 - d1), c2 = -d1 / (d2 - d1);
    const double e1 = d2 * d2 / (d1 * d2 * (d2 - d1)), e2 = -d1 * d1 / (d1 * d2 * (d2 - d1));
    for (int probe = 0; probe < 2; ++probe) {
      const Eigen::Vector3d xp = xs + n * (probe ? d2 : d1);
      double p;
      if (!Interpolate(g, 3, F[3], xp, &p)) continue;  // owned by another rank
      Eigen::Vector3d u;
      for (int c = 0; c < 3; ++c) {
        double v = 0;
        // Same base cell ownership assumed for all components (neighbouring indices are ghosts).
        if (!Interpolate(g, c, F[c], xp, &v)) {
          // Face bracket may sit one below the owned range: read through the ghost view.
          PetscInt b[3];
          double t[3];
          for (int d = 0; d < 3; ++d) Bracket(g, c, d, xp[d], &b[d], &t[d]);
          const View vw = g.GhostView(const_cast<PetscScalar*>(F[c]));
          v = 0;
          for (int q = 0; q < 8; ++q) {
            const int o0 = q & 1, o1 = (q >> 1) & 1, o2 = (q >> 2) & 1;
            const double w =
                (o0 ? t[0] : 1 - t[0]) * (o1 ? t[1] : 1 - t[1]) * (o2 ? t[2] : 1 - t[2]);
            v += w * vw(b[0] + o0, b[1] + o1, b[2] + o2);
          }
        }
        u[c] = v;
      }
      const Eigen::Vector3d urel = u - ub;
      const double cp = probe ? c2 : c1, ce = probe ? e2 : e1;
      const Eigen::Vector3d fp = -cp * p * n * A;
      Eigen::Vector3d dudn = ce * urel;
      dudn -= n * n.dot(dudn);  // tangential only (rigid no-slip wall)
      const Eigen::Vector3d fv = dudn * (A / re);
      const Eigen::Vector3d f = fp + fv;
      const Eigen::Vector3d mom = (xs - x_ref).cross(f);
      for (int d = 0; d < 3; ++d) {
        acc[d] += fp[d];
        acc[3 + d] += fv[d];
        acc[6 + d] += mom[d];
      }
      acc[9] -= f.dot(ub);
    }
  }
  double sum[10];
  MPI_Allreduce(acc, sum, 10, MPI_DOUBLE, MPI_SUM, g.comm());
  out->pressure = Eigen::Vector3d(sum[0], sum[1], sum[2]);
  out->viscous = Eigen::Vector3d(sum[3], sum[4], sum[5]);
  out->moment_surface = Eigen::Vector3d(sum[6], sum[7], sum[8]);
  out->power_surface = sum[9];
}

Eigen::Vector3d PressureJumpForce(const Grid& g, Vec pl, const Body& body) {
  Eigen::Vector3d blo, bhi;
  body.Bounds(&blo, &bhi);
  const auto lo = g.lo(), m = g.m();
  std::array<PetscInt, 3> a{}, e{};
  for (int d = 0; d < 3; ++d) {
    a[d] = std::max<PetscInt>(lo[d], g.axis(d).CellOf(blo[d]) - 1);
    e[d] = std::min<PetscInt>(lo[d] + m[d], g.axis(d).CellOf(bhi[d]) + 2);
  }
  Eigen::Vector3d F = Eigen::Vector3d::Zero();
  if (a[0] >= e[0] || a[1] >= e[1] || a[2] >= e[2]) return F;
  // phi at the cell centres of the box plus one ring above (the +c neighbour of a face).
  const PetscInt cn[3] = {e[0] - a[0] + 1, e[1] - a[1] + 1, e[2] - a[2] + 1};
  auto cix = [&](PetscInt i, PetscInt j, PetscInt k) {
    return size_t(((k - a[2]) * cn[1] + (j - a[1])) * cn[0] + (i - a[0]));
  };
  std::vector<double> pc(size_t(cn[0] * cn[1] * cn[2]));
  for (PetscInt k = a[2]; k < e[2] + 1; ++k)
    for (PetscInt j = a[1]; j < e[1] + 1; ++j)
      for (PetscInt i = a[0]; i < e[0] + 1; ++i)
        pc[cix(i, j, k)] = body.Phi(g.Position(3, int(i), int(j), int(k)));
  VecArray ap(pl, true);
  const View gv = g.GhostView(ap.data());
  for (int c = 0; c < 3; ++c)
    for (PetscInt k = a[2]; k < e[2]; ++k)
      for (PetscInt j = a[1]; j < e[1]; ++j)
        for (PetscInt i = a[0]; i < e[0]; ++i) {
          const PetscInt idx[3] = {i, j, k};
          if (g.IsBoundaryFace(c, idx[c])) continue;
          PetscInt r[3] = {i, j, k};
          r[c] += 1;
          const double phl = pc[cix(i, j, k)], phr = pc[cix(r[0], r[1], r[2])];
          if (phl >= 0 && phr >= 0 && body.Phi(g.Position(c, int(i), int(j), int(k))) >= 0)
            continue;
          double A = 1;
          for (int d = 0; d < 3; ++d)
            if (d != c) A *= g.axis(d).dx(int(idx[d]));
          F[c] -= A * (gv(r[0], r[1], r[2]) - gv(i, j, k));
        }
  return F;
}

}  // namespace wingbeat::ns
