// Direct-forcing immersed boundary along grid lines: u - alpha u_o = (1 - alpha) u_b.
#include "solver_bridge/ns/immersed_boundary.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "solver_bridge/ns/plate.h"

namespace wingbeat::ns {

double Sphere::Volume() const { return 4.0 / 3.0 * M_PI * r_ * r_ * r_; }

namespace {
// Fibonacci-lattice markers on the unit sphere: n nearly equal-area points.
std::vector<Eigen::Vector3d> UnitSpherePoints(int n) {
  std::vector<Eigen::Vector3d> p(n);
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / n;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    p[i] = Eigen::Vector3d(r * std::cos(golden * i), r * std::sin(golden * i), z);
  }
  return p;
}
}  // namespace

SurfaceMesh Sphere::Markers(double spacing) const {
  const int n = std::max(200, int(4 * M_PI * r_ * r_ / (spacing * spacing)));
  SurfaceMesh m;
  for (const auto& u : UnitSpherePoints(n)) {
    m.points.push_back(r_ * u);
    m.normals.push_back(u);
    m.areas.push_back(4 * M_PI * r_ * r_ / n);
  }
  return m;
}

double Ellipsoid::Phi(const Eigen::Vector3d& X) const {
  // Zero set exact; scaled so |grad phi| ~ 1 near the surface.
  const Eigen::Vector3d q = X.cwiseQuotient(abc_);
  const double qn = q.norm();
  if (qn < 1e-12) return -abc_.minCoeff();
  const double g = q.cwiseQuotient(abc_).norm() / qn;  // |grad qn|
  return (qn - 1.0) / g;
}

double Ellipsoid::Volume() const { return 4.0 / 3.0 * M_PI * abc_.prod(); }

SurfaceMesh Ellipsoid::Markers(double spacing) const {
  // Map unit-sphere markers; area element scales with |J^-T n| det J.
  const double a = abc_.maxCoeff();
  const int n = std::max(200, int(4 * M_PI * a * a / (spacing * spacing)));
  SurfaceMesh m;
  const double det = abc_.prod();
  for (const auto& u : UnitSpherePoints(n)) {
    const Eigen::Vector3d x = u.cwiseProduct(abc_);
    const Eigen::Vector3d nn = u.cwiseQuotient(abc_);
    m.points.push_back(x);
    m.normals.push_back(nn.normalized());
    m.areas.push_back(4 * M_PI / n * det * nn.norm());
  }
  return m;
}

SurfaceMesh Body::Surface(double spacing) const {
  if (spacing != cached_spacing_) {
    cached_ = shape_->Markers(spacing);
    cached_spacing_ = spacing;
  }
  SurfaceMesh m = cached_;
  m.velocities.resize(m.size());
  for (size_t i = 0; i < m.size(); ++i) {
    m.points[i] = state_.pose * cached_.points[i];
    m.normals[i] = state_.pose.rotation * cached_.normals[i];
    m.velocities[i] = state_.VelocityAt(m.points[i]);
  }
  return m;
}

void Body::Bounds(Eigen::Vector3d* lo, Eigen::Vector3d* hi) const {
  const double rad = shape_->BoundingRadius();
  *lo = state_.pose.translation - Eigen::Vector3d::Constant(rad);
  *hi = state_.pose.translation + Eigen::Vector3d::Constant(rad);
}

namespace {

// The level set φ of a body on an owned index box plus one ring, evaluated once per component
// (a plate's distance query is the cost).
class PhiBox {
 public:
  PhiBox(const std::array<PetscInt, 3>& a, const std::array<PetscInt, 3>& e)
      : a_(a), cn_{e[0] - a[0] + 2, e[1] - a[1] + 2, e[2] - a[2] + 2} {}
  void Fill(const Grid& grid, const Body& body, int c, const std::array<PetscInt, 3>& e) {
    values_.assign(size_t(cn_[0] * cn_[1] * cn_[2]), 0.0);
    for (PetscInt k = a_[2] - 1; k < e[2] + 1; ++k)
      for (PetscInt j = a_[1] - 1; j < e[1] + 1; ++j)
        for (PetscInt i = a_[0] - 1; i < e[0] + 1; ++i)
          values_[Index(i, j, k)] = body.Phi(grid.Position(c, int(i), int(j), int(k)));
  }
  double operator()(PetscInt i, PetscInt j, PetscInt k) const { return values_[Index(i, j, k)]; }

 private:
  size_t Index(PetscInt i, PetscInt j, PetscInt k) const {
    return size_t(((k - a_[2] + 1) * cn_[1] + (j - a_[1] + 1)) * cn_[0] + (i - a_[0] + 1));
  }
  const std::array<PetscInt, 3> a_;
  const PetscInt cn_[3];
  std::vector<double> values_;
};

// The largest cell width over the body's box, from the global axes (the same on every rank).
double BodyGridScale(const Grid& grid, const Body& body) {
  Eigen::Vector3d blo, bhi;
  body.Bounds(&blo, &bhi);
  double hbox = 0;
  for (int d = 0; d < 3; ++d) {
    const Axis& ax = grid.axis(d);
    for (int i = ax.CellOf(blo[d]); i <= ax.CellOf(bhi[d]); ++i) hbox = std::max(hbox, ax.dx(i));
  }
  return hbox;
}

// The forcing row of an outside point x (φ ≥ 0) with a neighbour inside the body: along each
// axis with an inside neighbour, u at x interpolates linearly between the body's velocity at
// the crossing x_s and the outside neighbour, u = α u_out + (1 − α) u_b(x_s), weighted by
// |n_d| over the axes (a sliver thinner than two cells: no-slip at the point). False: no
// neighbour inside.
bool ForcingRow(const Grid& grid, const Body& body, const PhiBox& phi_box, int c,
                const Eigen::Vector3d& x, IbPoint* q) {
  const PetscInt i = q->i, j = q->j, k = q->k;
  const double phi = q->phi;
  double nb_phi[6];
  Eigen::Vector3d nbx[6];
  bool any_inside = false;
  for (int d = 0; d < 3; ++d)
    for (int s = 0; s < 2; ++s) {
      PetscInt id[3] = {i, j, k};
      id[d] += s ? 1 : -1;
      nbx[2 * d + s] = grid.Position(c, int(id[0]), int(id[1]), int(id[2]));
      nb_phi[2 * d + s] = phi_box(id[0], id[1], id[2]);
      any_inside |= nb_phi[2 * d + s] < 0;
    }
  if (!any_inside) return false;
  q->ub = body.Velocity(x)[c];
  Eigen::Vector3d normal;
  for (int d = 0; d < 3; ++d)
    normal[d] = (nb_phi[2 * d + 1] - nb_phi[2 * d]) / (nbx[2 * d + 1][d] - nbx[2 * d][d]);
  normal = normal.norm() > 0 ? Eigen::Vector3d(normal.normalized()) : Eigen::Vector3d(1, 0, 0);
  double wsum = 0, value = 0;
  int n = 0;
  double coef[6];
  signed char dir[6];
  for (int d = 0; d < 3; ++d) {
    const bool in0 = nb_phi[2 * d] < 0, in1 = nb_phi[2 * d + 1] < 0;
    if (!in0 && !in1) continue;
    const double w = std::max(std::abs(normal[d]), 1e-3);
    wsum += w;
    if (in0 && in1) {
      value += w * q->ub;
      continue;
    }
    const int si = in0 ? 0 : 1, so = 1 - si;  // inside / outside neighbour
    const double h_in = std::abs(nbx[2 * d + si][d] - x[d]);
    const double h_o = std::abs(nbx[2 * d + so][d] - x[d]);
    const double a_dist = h_in * phi / (phi - nb_phi[2 * d + si]);
    const Eigen::Vector3d xs = x + (nbx[2 * d + si] - x) * (a_dist / h_in);
    const double alpha = a_dist / (a_dist + h_o);
    coef[n] = w * alpha;
    dir[n] = static_cast<signed char>(2 * d + so);
    ++n;
    value += w * (1 - alpha) * body.Velocity(xs)[c];
  }
  q->n = n;
  for (int t = 0; t < n; ++t) {
    q->coef[t] = coef[t] / wsum;
    q->dir[t] = dir[t];
  }
  q->value = value / wsum;
  return true;
}

// Rows of a closed body (or a slab plate) b: points inside move with the body; outside points
// within 2.5 cells with an inside neighbour get a forcing row. Owned indices over the body's
// bounding box plus two cells.
void AddClosedBodyRows(const Grid& grid, const Body& body, int b, std::vector<IbPoint> points[3]) {
  const auto lo = grid.lo(), m = grid.m();
  Eigen::Vector3d blo, bhi;
  body.Bounds(&blo, &bhi);
  std::array<PetscInt, 3> a{}, e{};
  for (int d = 0; d < 3; ++d) {
    const Axis& ax = grid.axis(d);
    a[d] = std::max<PetscInt>(lo[d], ax.CellOf(blo[d]) - 2);
    e[d] = std::min<PetscInt>(lo[d] + m[d], ax.CellOf(bhi[d]) + 3);
  }
  if (a[0] >= e[0] || a[1] >= e[1] || a[2] >= e[2]) return;
  PhiBox phi_box(a, e);
  for (int c = 0; c < 3; ++c) {
    phi_box.Fill(grid, body, c, e);
    for (PetscInt k = a[2]; k < e[2]; ++k)
      for (PetscInt j = a[1]; j < e[1]; ++j)
        for (PetscInt i = a[0]; i < e[0]; ++i) {
          const PetscInt idx[3] = {i, j, k};
          if (grid.IsBoundaryFace(c, idx[c])) continue;
          const Eigen::Vector3d x = grid.Position(c, i, j, k);
          IbPoint q;
          q.i = i, q.j = j, q.k = k;
          q.body = b;
          q.phi = phi_box(i, j, k);
          if (q.phi < 0) {
            q.inside = true;
            q.value = q.ub = body.Velocity(x)[c];
            points[c].push_back(q);
            continue;
          }
          if (q.phi > 2.5 * std::max({grid.axis(0).dx(i), grid.axis(1).dx(j), grid.axis(2).dx(k)}))
            continue;
          if (ForcingRow(grid, body, phi_box, c, x, &q)) points[c].push_back(q);
        }
  }
}

// Two forcing rows of one point averaged, split half and half between their bodies:
// u − Σ_m c_m u_m = value.
void AverageRows(const IbPoint& r, IbPoint* q) {
  double coef[6] = {0};
  for (int t = 0; t < q->n; ++t) coef[q->dir[t]] += 0.5 * q->coef[t];
  for (int t = 0; t < r.n; ++t) coef[r.dir[t]] += 0.5 * r.coef[t];
  q->n = 0;
  for (int m = 0; m < 6; ++m)
    if (coef[m] != 0) {
      q->dir[q->n] = static_cast<signed char>(m);
      q->coef[q->n++] = coef[m];
    }
  q->value = 0.5 * (q->value + r.value);
  q->body2 = r.body, q->w2 = 0.5, q->ub2 = r.ub;
}

// Several bodies: one row per point. An inside mark wins over forcing marks, and a closed
// body's inside mark over a plate's (a wing root reaching into the thorax moves with the
// thorax: no fluid there, and the union's imposed velocity stays closer to divergence-free).
// A point inside two plates (closer than a cell, the clap) or two closed bodies is shared by
// the two deepest, with depth weights (φ_a, φ_b < 0)
//   w_a = φ_a / (φ_a + φ_b),  w_b = 1 − w_a,   u = w_a u_b,a + w_b u_b,b,
// so a point deep in one body and at the surface of the other belongs to the first, and a tie
// (a point on the midplane of mirror-symmetric wings) is split half and half: its imposed
// velocity and its forcing are mirror-symmetric. Forcing marks of two bodies: the nearer
// body's row; a tie is split half and half with the averaged row.
void MergeSharedPoints(const std::vector<std::shared_ptr<Body>>& bodies, std::vector<IbPoint>* v) {
  auto plate = [&bodies](const IbPoint& x) { return bodies[size_t(x.body)]->IsPlate(); };
  std::stable_sort(v->begin(), v->end(), [&plate](const IbPoint& x, const IbPoint& y) {
    if (x.k != y.k) return x.k < y.k;
    if (x.j != y.j) return x.j < y.j;
    if (x.i != y.i) return x.i < y.i;
    if (x.inside != y.inside) return x.inside > y.inside;
    if (x.inside && plate(x) != plate(y)) return plate(y);  // closed bodies first
    return x.phi < y.phi;
  });
  size_t out = 0;
  for (size_t s0 = 0; s0 < v->size();) {
    size_t s1 = s0 + 1;
    while (s1 < v->size() && (*v)[s1].i == (*v)[s0].i && (*v)[s1].j == (*v)[s0].j &&
           (*v)[s1].k == (*v)[s0].k)
      ++s1;
    IbPoint q = (*v)[s0];  // inside before forcing, deepest / nearest first
    if (s1 - s0 > 1 && (*v)[s0 + 1].inside == q.inside && (*v)[s0 + 1].body != q.body &&
        plate((*v)[s0 + 1]) == plate(q)) {
      const IbPoint& r = (*v)[s0 + 1];
      const double scale = std::max({std::abs(q.phi), std::abs(r.phi), 1e-300});
      if (q.inside) {
        const double wq = q.phi / (q.phi + r.phi);  // both < 0
        q.value = wq * q.value + (1 - wq) * r.value;
        q.body2 = r.body, q.w2 = 1 - wq, q.ub2 = r.ub;
      } else if (std::abs(q.phi - r.phi) <= 1e-9 * scale) {
        AverageRows(r, &q);
      }
    }
    (*v)[out++] = q;
    s0 = s1;
  }
  v->resize(out);
}

}  // namespace

void ImmersedBoundary::Classify(const Grid& grid,
                                const std::vector<std::shared_ptr<Body>>& bodies) {
  for (int c = 0; c < 3; ++c) points_[c].clear();
  for (size_t b = 0; b < bodies.size(); ++b) {
    Body& body = *bodies[b];
    body.SetGridScale(BodyGridScale(grid, body));
    if (body.IsPlate() && static_cast<const PlateBody&>(body).Sharp()) continue;  // below
    AddClosedBodyRows(grid, body, int(b), points_);
  }
  AddSharpPlateRows(grid, bodies);
  if (bodies.size() > 1)
    for (int c = 0; c < 3; ++c) MergeSharedPoints(bodies, &points_[c]);
}

namespace {

// Whether the onward segment of the far neighbour of point idx (component c) along axis d,
// on side `side` (1 = +d), crosses a sharp plate other than `plate` (indices into `sharp`):
// the point then lies in a gap of under two cells between two plates.
bool OtherPlateBeyond(const Grid& grid, const std::vector<std::shared_ptr<Body>>& bodies,
                      const std::vector<int>& sharp, int c, const PetscInt idx[3], int d,
                      int side, int plate) {
  PetscInt f1[3] = {idx[0], idx[1], idx[2]}, f2[3] = {idx[0], idx[1], idx[2]};
  f1[d] += side ? 1 : -1;
  f2[d] += side ? 2 : -2;
  if (f2[d] < 0 || f2[d] >= grid.n(d)) return false;
  const Eigen::Vector3d xf = grid.Position(c, int(f1[0]), int(f1[1]), int(f1[2]));
  Eigen::Vector3d nb[6];
  for (auto& v : nb) v = xf;  // zero-length segments cross nothing
  nb[2 * d + side] = grid.Position(c, int(f2[0]), int(f2[1]), int(f2[2]));
  for (size_t r = 0; r < sharp.size(); ++r) {
    if (int(r) == plate) continue;
    PlateCrossing pc[6];
    if (static_cast<const PlateBody&>(*bodies[size_t(sharp[r])]).Crossings(xf, nb, pc) &&
        pc[2 * d + side].t < 1)
      return true;
  }
  return false;
}

}  // namespace

namespace {

constexpr double kHalfStep = 0.5 + 1e-9;
constexpr double kContactGap = 0.25;  // two plates nearer than this × h: in contact

struct Hit {
  PlateCrossing x;
  int plate = -1;  // index into SharpPlates::sharp
};

// The zero-thickness plates among the bodies and the owned index box of each (its bounds plus
// two cells).
struct SharpPlates {
  SharpPlates(const Grid& g, const std::vector<std::shared_ptr<Body>>& b) : grid(g), bodies(b) {
    for (size_t i = 0; i < bodies.size(); ++i)
      if (bodies[i]->IsPlate() && static_cast<const PlateBody&>(*bodies[i]).Sharp())
        sharp.push_back(int(i));
    const auto lo = grid.lo(), m = grid.m();
    box.resize(sharp.size());
    for (size_t p = 0; p < sharp.size(); ++p) {
      Eigen::Vector3d blo, bhi;
      bodies[size_t(sharp[p])]->Bounds(&blo, &bhi);
      for (int d = 0; d < 3; ++d) {
        const Axis& ax = grid.axis(d);
        box[p][d] = std::max<PetscInt>(lo[d], ax.CellOf(blo[d]) - 2);
        box[p][3 + d] = std::min<PetscInt>(lo[d] + m[d], ax.CellOf(bhi[d]) + 3);
      }
    }
  }
  bool InBox(size_t p, PetscInt i, PetscInt j, PetscInt k) const {
    const auto& B = box[p];
    return i >= B[0] && i < B[3] && j >= B[1] && j < B[4] && k >= B[2] && k < B[5];
  }
  const PlateBody& Plate(int p) const {
    return static_cast<const PlateBody&>(*bodies[size_t(sharp[size_t(p)])]);
  }

  const Grid& grid;
  const std::vector<std::shared_ptr<Body>>& bodies;
  std::vector<int> sharp;
  std::vector<std::array<PetscInt, 6>> box;
};

// The nearest crossing of each of the six segments to the neighbours over all sharp plates
// near the point, if it is nearer this point than the neighbour (t ≤ 1/2). A point is forced
// only by a plate within half a grid step: forcing every point whose segment crosses (t < 1)
// would close in the cells next to the plate with forced and cut faces on all six sides, whose
// interpolated values no divergence-free field matches: each projection would move them off,
// the next step's forcing put them back, and that exchange (one per step) make forces and
// power drift like 1/dt. With t ≤ 1/2 the face of such a cell that looks away from the plate
// is free. A plate exactly midway (e.g. edge-on in a grid plane) forces both points.
bool NearestCrossings(const SharpPlates& sp, PetscInt i, PetscInt j, PetscInt k,
                      const Eigen::Vector3d& x, const Eigen::Vector3d nbx[6], Hit hit[6]) {
  bool any = false;
  for (size_t r = 0; r < sp.sharp.size(); ++r) {
    if (!sp.InBox(r, i, j, k)) continue;
    PlateCrossing pc[6];
    if (!sp.Plate(int(r)).Crossings(x, nbx, pc)) continue;
    for (int g = 0; g < 6; ++g)
      if (pc[g].t <= kHalfStep && pc[g].t < hit[g].x.t) hit[g] = Hit{pc[g], int(r)};
    any = true;
  }
  return any;
}

// A sharp-plate forcing row being built line by line: u − Σ_m c_m u_m = value, with each
// line's weight |n_d| going to the plate(s) it crosses (for the per-plate split of the forcing).
class SharpRow {
 public:
  SharpRow(const SharpPlates& sp, int c, PetscInt i, PetscInt j, PetscInt k) : sp_(sp), c_(c) {
    q_.i = i, q_.j = j, q_.k = k;
  }
  double Ub(const Hit& h) const { return sp_.Plate(h.plate).VelocityOn(h.x.tri, h.x.bary)[c_]; }
  // A line whose crossing is taken as is: the cut face's plate velocity.
  void AddCrossing(double w, const Hit& h, double a) {
    const double ub = Ub(h);
    wsum_ += w;
    value_ += w * ub;
    AddShare(h, w, ub);
    nearest_ = std::min(nearest_, a);
  }
  // Crossings on both sides: the linear interpolation between them.
  void AddBetween(double w, const Hit& h0, double a0, const Hit& h1, double a1) {
    const double f0 = a0 + a1 > 0 ? a1 / (a0 + a1) : 0.5;  // weight of crossing 0
    const double u0 = Ub(h0), u1 = Ub(h1);
    wsum_ += w;
    value_ += w * (f0 * u0 + (1 - f0) * u1);
    AddShare(h0, w * f0, u0);
    AddShare(h1, w * (1 - f0), u1);
    nearest_ = std::min({nearest_, a0, a1});
  }
  // One crossing at distance a: interpolate from the far neighbour (direction `far`, h_o away).
  void AddInterpolated(double w, const Hit& h, double a, double h_o, int far) {
    const double alpha = a / (a + h_o);
    const double ub = Ub(h);
    wsum_ += w;
    q_.coef[n_] = w * alpha;
    q_.dir[n_] = static_cast<signed char>(far);
    ++n_;
    value_ += w * (1 - alpha) * ub;
    AddShare(h, w, ub);
    nearest_ = std::min(nearest_, a);
  }
  bool Empty() const { return wsum_ == 0; }  // only free gap lines

  // Owner: the plate with the largest share; a second plate gets its share as w2 (a third,
  // three plates within a cell, is folded into the owner's).
  IbPoint Finish(bool cut) {
    q_.n = n_;
    for (int t = 0; t < n_; ++t) q_.coef[t] /= wsum_;
    q_.value = value_ / wsum_;
    q_.phi = nearest_;
    q_.cut = cut;
    int first = 0, second = -1;
    double total = 0;
    for (int t = 0; t < n_share_; ++t) {
      total += share_[t].w;
      if (share_[t].w > share_[first].w) second = first, first = t;
      else if (t != first && (second < 0 || share_[t].w > share_[second].w)) second = t;
    }
    q_.body = sp_.sharp[size_t(share_[first].plate)];
    q_.ub = share_[first].wu / share_[first].w;
    q_.part1 = share_[first].w1 / share_[first].w;
    if (second >= 0 && share_[second].w > 0) {
      q_.body2 = sp_.sharp[size_t(share_[second].plate)];
      q_.w2 = share_[second].w / total;
      q_.ub2 = share_[second].wu / share_[second].w;
      q_.part1_2 = share_[second].w1 / share_[second].w;
    }
    return q_;
  }

 private:
  struct Share {
    int plate = -1;
    double w = 0, wu = 0;  // sum of line weights, and of weight × u_b
    double w1 = 0;         // sum of the weights of lines crossing the plate's second part
  };
  void AddShare(const Hit& h, double w, double u) {
    int s = 0;
    while (s < n_share_ && share_[s].plate != h.plate) ++s;
    if (s == n_share_) share_[n_share_++].plate = h.plate;
    share_[s].w += w;
    share_[s].wu += w * u;
    if (sp_.Plate(h.plate).InPart1(h.x.tri)) share_[s].w1 += w;
  }
  const SharpPlates& sp_;
  const int c_;
  IbPoint q_;
  Share share_[6];
  int n_share_ = 0, n_ = 0;
  double wsum_ = 0, value_ = 0, nearest_ = 1e300;
};

// Whether line d (a tangential component, d ≠ c) is left free: in a gap of under two cells
// between two different plates (the wings near the clap). Interpolated towards the other plate
// it would hold the gap's fluid at the plates' tangential velocity, so the fluid squeezed out
// as the gap closes could not leave; the pocket's continuity and the forcing then disagree
// every step, and the squeeze force between two approaching plates grows with each halving of
// dt. But two plates nearer each other than a quarter cell are in contact (the wings pressed
// together at the clap, held 0.01 c̄ apart): little is squeezed out, and the point between
// them is the only one within half a step of either, so left free it would leave the pair
// without any tangential forcing. It takes the plates' velocity, interpolated between them. A
// quarter rather than a half cell keeps the approach's squeeze free.
bool LineInFreeGap(const SharpPlates& sp, int c, const PetscInt idx[3], int d, const Hit& h0,
                   double a0, const Hit& h1, double a1, double len0, double len1) {
  const bool c0 = h0.plate >= 0, c1 = h1.plate >= 0;
  const bool contact =
      c0 && c1 && h0.plate != h1.plate && a0 + a1 < kContactGap * 0.5 * (len0 + len1);
  if (d == c || contact) return false;
  return c0 && c1 ? h0.plate != h1.plate
                  : OtherPlateBeyond(sp.grid, sp.bodies, sp.sharp, c, idx, d, c0 ? 1 : 0,
                                     c0 ? h0.plate : h1.plate);
}

// The forcing row of point (i, j, k) of component c from its crossings. A cut face: the plate
// passes between the point and one of the two pressure nodes it separates (t < 1/2 along its
// own axis c; the cell centre is the midpoint of the face-to-face segment). Its flux is a flux
// through the plate, so u = u_b there (an interpolation from one side would pass the fluid's
// relative velocity α (u_o − u_b) through the plate), and the Poisson operator does not couple
// its two cells (poisson.h), so the projection leaves it alone. Per line d otherwise: one
// crossing → interpolate from the far neighbour; crossings on both sides → the linear
// interpolation between them. False: only free gap lines.
bool SharpPlateRow(const SharpPlates& sp, int c, const PetscInt idx[3], const Eigen::Vector3d& x,
                   const Eigen::Vector3d nbx[6], const Hit hit[6], IbPoint* q) {
  SharpRow row(sp, c, idx[0], idx[1], idx[2]);
  const bool cut0 = hit[2 * c].plate >= 0 && hit[2 * c].x.t < 0.5;
  const bool cut1 = hit[2 * c + 1].plate >= 0 && hit[2 * c + 1].x.t < 0.5;
  for (int d = 0; d < 3; ++d) {
    if ((cut0 || cut1) && d != c) continue;
    const Hit &h0 = hit[2 * d], &h1 = hit[2 * d + 1];
    const bool c0 = h0.plate >= 0, c1 = h1.plate >= 0;
    if (!c0 && !c1) continue;
    // Distances to the neighbours along line d, and to the crossings (if any).
    const double len0 = (nbx[2 * d] - x).norm(), len1 = (nbx[2 * d + 1] - x).norm();
    const double a0 = h0.x.t * len0, a1 = h1.x.t * len1;
    if (LineInFreeGap(sp, c, idx, d, h0, a0, h1, a1, len0, len1)) continue;
    const Hit& hn = (c0 && (!c1 || a0 <= a1)) ? h0 : h1;
    const double w = std::max(std::abs(hn.x.normal[d]), 1e-3);
    if (c0 && c1)
      row.AddBetween(w, h0, a0, h1, a1);
    else if (d == c && (cut0 || cut1))
      row.AddCrossing(w, c0 ? h0 : h1, c0 ? a0 : a1);
    else
      row.AddInterpolated(w, c0 ? h0 : h1, c0 ? a0 : a1, c0 ? len1 : len0, 2 * d + (c0 ? 1 : 0));
  }
  if (row.Empty()) return false;
  *q = row.Finish(cut0 || cut1);
  return true;
}

}  // namespace

void ImmersedBoundary::AddSharpPlateRows(const Grid& grid,
                                         const std::vector<std::shared_ptr<Body>>& bodies) {
  const SharpPlates sp(grid, bodies);
  for (int c = 0; c < 3; ++c)
    for (size_t p = 0; p < sp.sharp.size(); ++p) {
      const auto& B = sp.box[p];
      for (PetscInt k = B[2]; k < B[5]; ++k)
        for (PetscInt j = B[1]; j < B[4]; ++j)
          for (PetscInt i = B[0]; i < B[3]; ++i) {
            const PetscInt idx[3] = {i, j, k};
            if (grid.IsBoundaryFace(c, idx[c])) continue;
            bool seen = false;  // a point in several plates' boxes is built once, by the first
            for (size_t r = 0; r < p && !seen; ++r) seen = sp.InBox(r, i, j, k);
            if (seen) continue;
            const Eigen::Vector3d x = grid.Position(c, i, j, k);
            Eigen::Vector3d nbx[6];
            for (int d = 0; d < 3; ++d)
              for (int s = 0; s < 2; ++s) {
                PetscInt id[3] = {i, j, k};
                id[d] += s ? 1 : -1;
                nbx[2 * d + s] = grid.Position(c, int(id[0]), int(id[1]), int(id[2]));
              }
            Hit hit[6];
            IbPoint q;
            if (NearestCrossings(sp, i, j, k, x, nbx, hit) && SharpPlateRow(sp, c, idx, x, nbx, hit, &q))
              points_[c].push_back(q);
          }
    }
}

}  // namespace wingbeat::ns
