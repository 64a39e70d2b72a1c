// Thin plates: zero-thickness crossings (sharp) or the level set d - T_eff/2 (slab).
#include "solver_bridge/ns/plate.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "core/error.h"

namespace wingbeat::ns {

PlateModel ParsePlateModel(const std::string& name) {
  if (name == "sharp") return PlateModel::kSharp;
  if (name == "slab") return PlateModel::kSlab;
  throw MakeError("cfd: unknown plate model '", name, "' (expected sharp or slab)");
}

const char* PlateModelName(PlateModel model) {
  return model == PlateModel::kSharp ? "sharp" : "slab";
}

PlateMesh RectangularPlate(double chord, double span, int nc, int ns, double thickness) {
  if (!(chord > 0) || !(span > 0) || nc < 1 || ns < 1)
    throw MakeError("cfd plate: chord and span must be positive and nc, ns >= 1 (got chord ",
                    chord, ", span ", span, ", nc ", nc, ", ns ", ns, ")");
  PlateMesh m;
  m.thickness = thickness;
  for (int j = 0; j <= ns; ++j)
    for (int i = 0; i <= nc; ++i)
      m.vertices.emplace_back(-0.5 * chord + chord * i / nc, span * j / ns, 0.0);
  m.velocities.assign(m.vertices.size(), Eigen::Vector3d::Zero());
  for (int j = 0; j < ns; ++j)
    for (int i = 0; i < nc; ++i) {
      const int v0 = j * (nc + 1) + i, v1 = v0 + 1, v2 = v0 + nc + 1, v3 = v2 + 1;
      m.triangles.emplace_back(v0, v1, v3);
      m.triangles.emplace_back(v0, v3, v2);
    }
  return m;
}

PlateCallback RigidPlateCallback(PlateMesh body_frame, std::shared_ptr<const Motion> motion) {
  return [X = std::move(body_frame), motion](double t, PlateMesh& out) {
    const RigidState s = motion->At(t);
    out.triangles = X.triangles;
    out.thickness = X.thickness;
    out.vertices.resize(X.vertices.size());
    out.velocities.resize(X.vertices.size());
    for (size_t v = 0; v < X.vertices.size(); ++v) {
      out.vertices[v] = s.pose * X.vertices[v];
      out.velocities[v] = s.VelocityAt(out.vertices[v]);
    }
  };
}

void ValidatePlateMesh(const PlateMesh& m, const std::string& who) {
  if (m.triangles.empty()) throw MakeError(who, ": the plate mesh has no triangles");
  if (m.velocities.size() != m.vertices.size())
    throw MakeError(who, ": velocities has ", m.velocities.size(), " entries but vertices has ",
                    m.vertices.size());
  if (!(m.thickness >= 0) || !std::isfinite(m.thickness))
    throw MakeError(who, ": thickness must be finite and >= 0, got ", m.thickness);
  for (size_t v = 0; v < m.vertices.size(); ++v)
    if (!m.vertices[v].allFinite() || !m.velocities[v].allFinite())
      throw MakeError(who, ": vertex ", v, " has a non-finite position or velocity");
  const int nv = int(m.vertices.size());
  for (size_t t = 0; t < m.triangles.size(); ++t)
    for (int c = 0; c < 3; ++c)
      if (m.triangles[t][c] < 0 || m.triangles[t][c] >= nv)
        throw MakeError(who, ": triangle ", t, " refers to vertex ", m.triangles[t][c], " (",
                        nv, " vertices)");
  if (!m.part.empty() && m.part.size() != m.triangles.size())
    throw MakeError(who, ": part has ", m.part.size(), " entries but triangles has ",
                    m.triangles.size());
}

namespace {

// Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5):
// returns the barycentric weights (u, v, w) of the closest point u a + v b + w c.
Eigen::Vector3d ClosestBarycentric(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                   const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0)) return {1, 0, 0};  // degenerate triangle: its first vertex
  const double v = vb / denom, w = vc / denom;
  return {1 - v - w, v, w};
}

}  // namespace

PlateBody::PlateBody(std::string name, PlateCallback callback)
    : Body(std::move(name)), callback_(std::move(callback)) {
  if (!callback_) throw MakeError("cfd plate '", this->name(), "': no surface callback");
}

void PlateBody::SetTime(double t) {
  time_ = t;
  callback_(t, mesh_);
  ValidatePlateMesh(mesh_, "cfd plate '" + name() + "' at t = " + std::to_string(t));
  lo_ = hi_ = mesh_.vertices[size_t(mesh_.triangles[0][0])];
  for (const auto& tri : mesh_.triangles)
    for (int c = 0; c < 3; ++c) {
      lo_ = lo_.cwiseMin(mesh_.vertices[size_t(tri[c])]);
      hi_ = hi_.cwiseMax(mesh_.vertices[size_t(tri[c])]);
    }
  t_eff_ = std::max(mesh_.thickness, 1.05 * h_);
  bins_dirty_ = true;
}

void PlateBody::SetGridScale(double h) {
  if (h != h_) bins_dirty_ = true;
  h_ = h;
  t_eff_ = std::max(mesh_.thickness, 1.05 * h_);
}

void PlateBody::Bounds(Eigen::Vector3d* lo, Eigen::Vector3d* hi) const {
  *lo = lo_ - Eigen::Vector3d::Constant(0.5 * t_eff_);
  *hi = hi_ + Eigen::Vector3d::Constant(0.5 * t_eff_);
}

void PlateBody::BuildBins() {
  // Queries farther than the cutoff than any triangle return the cutoff: the immersed boundary
  // ignores points with phi > 2.5 h, and cutoff - T_eff/2 = 3 h.
  cutoff_ = 0.5 * t_eff_ + 3.0 * std::max(h_, 1e-12);
  bin_lo_ = lo_ - Eigen::Vector3d::Constant(cutoff_);
  const Eigen::Vector3d ext = hi_ - lo_ + Eigen::Vector3d::Constant(2 * cutoff_);
  bin_w_ = std::max(cutoff_, ext.maxCoeff() / 64);  // at most ~64 bins per axis
  for (int d = 0; d < 3; ++d)
    bin_n_[d] = std::clamp(int(std::ceil(ext[d] / bin_w_)), 1, 1 << 10);
  const size_t nbins = size_t(bin_n_[0]) * bin_n_[1] * bin_n_[2];
  std::vector<int> count(nbins + 1, 0);
  auto range = [&](int t, Eigen::Vector3i* a, Eigen::Vector3i* b) {
    Eigen::Vector3d tl = mesh_.vertices[size_t(mesh_.triangles[t][0])], th = tl;
    for (int c = 1; c < 3; ++c) {
      tl = tl.cwiseMin(mesh_.vertices[size_t(mesh_.triangles[t][c])]);
      th = th.cwiseMax(mesh_.vertices[size_t(mesh_.triangles[t][c])]);
    }
    for (int d = 0; d < 3; ++d) {
      (*a)[d] = std::clamp(int(std::floor((tl[d] - bin_lo_[d]) / bin_w_)), 0, bin_n_[d] - 1);
      (*b)[d] = std::clamp(int(std::floor((th[d] - bin_lo_[d]) / bin_w_)), 0, bin_n_[d] - 1);
    }
  };
  auto bin_index = [&](int i, int j, int k) {
    return (size_t(k) * bin_n_[1] + size_t(j)) * bin_n_[0] + size_t(i);
  };
  const int nt = int(mesh_.triangles.size());
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {
      bin_start_.assign(nbins + 1, 0);
      for (size_t q = 0; q < nbins; ++q) bin_start_[q + 1] = bin_start_[q] + count[q];
      bin_tris_.assign(size_t(bin_start_[nbins]), 0);
      std::fill(count.begin(), count.end(), 0);
    }
    for (int t = 0; t < nt; ++t) {
      Eigen::Vector3i a, b;
      range(t, &a, &b);
      for (int k = a[2]; k <= b[2]; ++k)
        for (int j = a[1]; j <= b[1]; ++j)
          for (int i = a[0]; i <= b[0]; ++i) {
            const size_t q = bin_index(i, j, k);
            if (pass == 1) bin_tris_[size_t(bin_start_[q] + count[q])] = t;
            ++count[q];
          }
    }
  }
  bins_dirty_ = false;
}

template <class F>
bool PlateBody::ForEachTriangleNear(const Eigen::Vector3d& x, double reach, F&& f) const {
  if (bins_dirty_) const_cast<PlateBody*>(this)->BuildBins();
  int a[3], b[3];
  for (int d = 0; d < 3; ++d) {
    a[d] = int(std::floor((x[d] - reach - bin_lo_[d]) / bin_w_));
    b[d] = int(std::floor((x[d] + reach - bin_lo_[d]) / bin_w_));
    if (b[d] < 0 || a[d] >= bin_n_[d]) return false;
    a[d] = std::max(a[d], 0);
    b[d] = std::min(b[d], bin_n_[d] - 1);
  }
  for (int k = a[2]; k <= b[2]; ++k)
    for (int j = a[1]; j <= b[1]; ++j)
      for (int i = a[0]; i <= b[0]; ++i) {
        const size_t q = (size_t(k) * bin_n_[1] + size_t(j)) * bin_n_[0] + size_t(i);
        for (int s = bin_start_[q]; s < bin_start_[q + 1]; ++s) {
          const int t = bin_tris_[size_t(s)];
          const auto& T = mesh_.triangles[size_t(t)];
          f(t, mesh_.vertices[size_t(T[0])], mesh_.vertices[size_t(T[1])],
            mesh_.vertices[size_t(T[2])]);
        }
      }
  return true;
}

double PlateBody::Distance(const Eigen::Vector3d& x, int* tri, Eigen::Vector3d* bary) const {
  if (bins_dirty_) const_cast<PlateBody*>(this)->BuildBins();  // sets cutoff_
  *tri = -1;
  double best2 = cutoff_ * cutoff_;
  ForEachTriangleNear(x, cutoff_, [&](int t, const Eigen::Vector3d& A, const Eigen::Vector3d& B,
                                      const Eigen::Vector3d& C) {
    const Eigen::Vector3d w = ClosestBarycentric(x, A, B, C);
    const double d2 = (w[0] * A + w[1] * B + w[2] * C - x).squaredNorm();
    if (d2 < best2) {
      best2 = d2;
      *tri = t;
      *bary = w;
    }
  });
  return *tri < 0 ? cutoff_ : std::sqrt(best2);
}

double PlateBody::Phi(const Eigen::Vector3d& x) const {
  int tri;
  Eigen::Vector3d w;
  return Distance(x, &tri, &w) - 0.5 * t_eff_;
}

bool PlateBody::Crossings(const Eigen::Vector3d& x, const Eigen::Vector3d nb[6],
                          PlateCrossing out[6]) const {
  double reach = 0;
  for (int s = 0; s < 6; ++s) {
    out[s] = PlateCrossing();
    reach = std::max(reach, (nb[s] - x).cwiseAbs().maxCoeff());
  }
  bool any = false;
  ForEachTriangleNear(x, reach, [&](int t, const Eigen::Vector3d& A, const Eigen::Vector3d& B,
                                    const Eigen::Vector3d& C) {
    const Eigen::Vector3d e1 = B - A, e2 = C - A, cr = e1.cross(e2);
    const double cn = cr.norm();
    if (!(cn > 0)) return;
    const Eigen::Vector3d n = cr / cn;
    // No segment reaches a triangle whose plane is farther than the longest segment.
    if (std::abs(n.dot(x - A)) > reach) return;
    for (int g = 0; g < 6; ++g) {
      // Moller-Trumbore: x + t (nb - x) = A + u e1 + v e2.
      const Eigen::Vector3d dir = nb[g] - x;
      const Eigen::Vector3d pv = dir.cross(e2);
      const double det = e1.dot(pv);
      if (std::abs(det) <= 1e-12 * cn * dir.norm()) continue;  // segment in the plane
      const double inv = 1.0 / det;
      const Eigen::Vector3d sv = x - A;
      const double u = sv.dot(pv) * inv;
      constexpr double kEps = 1e-9;  // a segment through a shared edge hits one side
      if (u < -kEps || u > 1 + kEps) continue;
      const Eigen::Vector3d qv = sv.cross(e1);
      const double v = dir.dot(qv) * inv;
      if (v < -kEps || u + v > 1 + kEps) continue;
      double tt = e2.dot(qv) * inv;
      if (tt < -1e-12 || tt >= 1) continue;
      tt = std::max(tt, 0.0);
      if (tt < out[g].t) {
        const double uc = std::clamp(u, 0.0, 1.0), vc = std::clamp(v, 0.0, 1.0 - uc);
        out[g].t = tt;
        out[g].tri = t;
        out[g].bary = Eigen::Vector3d(1 - uc - vc, uc, vc);
        out[g].normal = n;
        any = true;
      }
    }
  });
  return any;
}

Eigen::Vector3d PlateBody::VelocityOn(int tri, const Eigen::Vector3d& w) const {
  const auto& T = mesh_.triangles[size_t(tri)];
  return w[0] * mesh_.velocities[size_t(T[0])] + w[1] * mesh_.velocities[size_t(T[1])] +
         w[2] * mesh_.velocities[size_t(T[2])];
}

Eigen::Vector3d PlateBody::Velocity(const Eigen::Vector3d& x) const {
  int tri;
  Eigen::Vector3d w;
  Distance(x, &tri, &w);
  if (tri < 0) {  // beyond the cutoff (not used by the solver): the nearest vertex
    size_t best = 0;
    for (size_t v = 1; v < mesh_.vertices.size(); ++v)
      if ((mesh_.vertices[v] - x).squaredNorm() < (mesh_.vertices[best] - x).squaredNorm())
        best = v;
    return mesh_.velocities[best];
  }
  const auto& T = mesh_.triangles[size_t(tri)];
  return w[0] * mesh_.velocities[size_t(T[0])] + w[1] * mesh_.velocities[size_t(T[1])] +
         w[2] * mesh_.velocities[size_t(T[2])];
}

double PlateBody::Area() const {
  double a = 0;
  for (const auto& T : mesh_.triangles)
    a += 0.5 * (mesh_.vertices[size_t(T[1])] - mesh_.vertices[size_t(T[0])])
                   .cross(mesh_.vertices[size_t(T[2])] - mesh_.vertices[size_t(T[0])])
                   .norm();
  return a;
}

Eigen::Vector3d PlateBody::Momentum() const {
  // int u_b dV over the solid: area x thickness x mean vertex velocity per triangle (the
  // slab's thickness is T_eff; a sharp plate has only its physical thickness).
  const double thickness = Sharp() ? mesh_.thickness : t_eff_;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (const auto& T : mesh_.triangles) {
    const Eigen::Vector3d &A = mesh_.vertices[size_t(T[0])], &B = mesh_.vertices[size_t(T[1])],
                          &C = mesh_.vertices[size_t(T[2])];
    const double area = 0.5 * (B - A).cross(C - A).norm();
    p += area * thickness / 3.0 *
         (mesh_.velocities[size_t(T[0])] + mesh_.velocities[size_t(T[1])] +
          mesh_.velocities[size_t(T[2])]);
  }
  return p;
}

SurfaceMesh PlateBody::Surface(double spacing) const {
  // Both faces: each triangle split into k^2 congruent sub-triangles (k from the marker
  // spacing); a marker at each sub-triangle centroid, offset along +-n to the slab's faces
  // (+-T_eff/2) or, for a sharp plate, on the mid-surface itself (its two faces).
  const double offset = Sharp() ? 0.0 : 0.5 * t_eff_;
  SurfaceMesh s;
  for (const auto& T : mesh_.triangles) {
    const Eigen::Vector3d &A = mesh_.vertices[size_t(T[0])], &B = mesh_.vertices[size_t(T[1])],
                          &C = mesh_.vertices[size_t(T[2])];
    const Eigen::Vector3d cr = (B - A).cross(C - A);
    const double area = 0.5 * cr.norm();
    if (!(area > 0)) continue;
    const Eigen::Vector3d n = cr.normalized();
    const double edge = std::max({(B - A).norm(), (C - B).norm(), (A - C).norm()});
    const int k = std::clamp(int(std::ceil(edge / std::max(spacing, 1e-12))), 1, 64);
    const double sub = area / (k * k);
    auto add = [&](double u, double v) {  // barycentric (1-u-v, u, v)
      const Eigen::Vector3d x = (1 - u - v) * A + u * B + v * C;
      const Eigen::Vector3d vel = (1 - u - v) * mesh_.velocities[size_t(T[0])] +
                                  u * mesh_.velocities[size_t(T[1])] +
                                  v * mesh_.velocities[size_t(T[2])];
      for (int side = 0; side < 2; ++side) {
        const Eigen::Vector3d ns = side ? Eigen::Vector3d(-n) : n;
        s.points.push_back(x + offset * ns);
        s.normals.push_back(ns);
        s.areas.push_back(sub);
        s.velocities.push_back(vel);
      }
    };
    for (int i = 0; i < k; ++i)
      for (int j = 0; i + j < k; ++j) {
        add((i + 1.0 / 3) / k, (j + 1.0 / 3) / k);
        if (i + j < k - 1) add((i + 2.0 / 3) / k, (j + 2.0 / 3) / k);
      }
  }
  return s;
}

}  // namespace wingbeat::ns
