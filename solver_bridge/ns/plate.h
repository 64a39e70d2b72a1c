#pragma once
// Thin moving surfaces (wings) for the bundled Navier-Stokes solver.
//
// API (stable; the aero bridge builds wing meshes for it):
//
//   struct PlateMesh { vertices, velocities (lab frame, one per vertex), triangles, thickness };
//   using PlateCallback = std::function<void(double t, PlateMesh&)>;
//   std::shared_ptr<PlateBody> Solver::AddPlate(std::string name, PlateCallback callback);
//
// The callback is called once per time step with the time t of the new level (and once at
// AddPlate with the current time); it fills the mesh in place (it may keep the triangles and
// only move the vertices, or change everything). Dimensionless units as the rest of the solver
// (length c̄, velocity U, time c̄/U). The step history gets one BodyForce per plate (in the order
// bodies and plates were added): total, pressure, viscous, moment about
// SolverOptions::moment_reference, power = -int (sigma.n).u dS (what the wing spends on the
// fluid). A bad mesh from the callback (sizes, indices, NaN, negative thickness) throws
// wingbeat::Error naming the plate, the time and the field.
//
// Two representations (PlateModel, SolverOptions::plate_model):
//
// kSharp (default): a zero-thickness mid-surface; no grid point is "inside" it, so its
// immersed thickness does not scale with h and the flow goes round its edges where the mesh
// ends. Crossings come from segment-triangle intersections of each velocity point's six grid
// segments to its neighbours (x_s at distance a, u_b(x_s) barycentric, n the triangle normal).
//   cut face (a crossing on its own axis c nearer than the cell centre, t < 1/2: the plate
//   separates the face's two pressure nodes):   u_c = u_b,c(x_s).
//   Its flux is a flux through the plate, so the projection leaves it alone and the Poisson
//   operator does not couple its two cells (PoissonSolver::SetCutFaces): no flow leaks
//   through the plate and the pressure may jump across it.
//   other crossed points, per crossed line d, from the point's own side (u_o the neighbour
//   away from the crossing, h_o its distance):   u - alpha u_o = (1 - alpha) u_b,
//   alpha = a / (a + h_o); crossings on both sides of a line (two plates closer than a cell
//   at the clap) give the linear interpolation of the two u_b; lines averaged with |n_d|.
// The rows of all sharp plates are built together: a row's lines can belong to two plates,
// and its forcing is split by the lines' weights. The solid momentum is that of the physical
// thickness (0 for a wing).
//
// kSlab (the older model, kept for comparison): an immersed closed body with the level set
//   phi(x) = d(x) - T_eff / 2,   d = unsigned distance to the mid-surface triangle mesh,
//   T_eff = max(thickness, 1.05 h)   (h: the largest cell width around the plate),
// so every grid line that crosses the plate has a solid point; the body velocity at x is the
// barycentric interpolation on the nearest triangle. Two plates closer than a cell overlap in
// the level-set union; a point inside both is shared with depth weights (ties half each).
// It behaves as a one-cell slab: forces converge to the thin plate's only as h -> 0 (first
// order in T_eff), and its interior rows are projected like fluid, so a pressure jump drives a
// flux through it.
//
// Both: distance and crossing queries use a uniform bin grid of width T_eff/2 + 3 h (at least
// 1/64 of the mesh extent), rebuilt whenever the mesh moves. Where a plate reaches into a
// closed body (wing root in the thorax) the closed body's velocity is imposed.
// Forces: total from the momentum balance of the direct forcing (as for closed bodies);
// moment and power from the forcing, M = sum (x - x_ref) x f_b, P = -sum f_b . u_b (f_b: the
// fluid's force on the body through each row), and of a sharp plate with two parts (PlateMesh::
// part) the second part's share of each: a row's forcing goes to the parts by the weights of
// its lines, each line to the part of the triangle it crosses; pressure from probes on both sides (markers on
// the mid-surface for a sharp plate, on the slab's faces +-T_eff/2 otherwise), viscous =
// total - pressure. The split is qualitative (probes 1.8-2.8 h out); the total, moment and
// power are the reliable numbers.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "solver_bridge/ns/immersed_boundary.h"

namespace wingbeat::ns {

struct PlateMesh {
  std::vector<Eigen::Vector3d> vertices, velocities;  // lab frame, per vertex
  std::vector<Eigen::Vector3i> triangles;             // vertex indices of the mid-surface
  double thickness = 0;                               // physical thickness (0: zero-thickness)
  // Per triangle: 1 where it belongs to the plate's second part (a wing's hindwing, behind
  // the fore/hindwing boundary), else 0; empty: one part. The sharp model reports that part's
  // share of the forcing (BodyForce::part1_*).
  std::vector<unsigned char> part;
};
using PlateCallback = std::function<void(double t, PlateMesh&)>;

enum class PlateModel { kSharp, kSlab };
// "sharp" / "slab"; throws wingbeat::Error naming the bad value.
PlateModel ParsePlateModel(const std::string& name);
const char* PlateModelName(PlateModel model);

// The nearest crossing of a grid segment x0 -> x1 with a plate: x_s = x0 + t (x1 - x0).
struct PlateCrossing {
  double t = 2;  // in [0, 1) when found
  int tri = -1;
  Eigen::Vector3d bary = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit normal of the crossed triangle
};

// Flat rectangular plate in its own frame: chord along X in [-chord/2, chord/2], span along Y
// in [0, span] (root at the origin), normal Z; nc x ns quads split into two triangles each.
PlateMesh RectangularPlate(double chord, double span, int nc, int ns, double thickness = 0);

// A callback moving a body-frame mesh rigidly: x = R(t) X + c(t), u = V + Omega x (x - c).
PlateCallback RigidPlateCallback(PlateMesh body_frame, std::shared_ptr<const Motion> motion);

// Throws wingbeat::Error if the mesh is malformed (`who` names the plate and time).
void ValidatePlateMesh(const PlateMesh& mesh, const std::string& who);

class PlateBody : public Body {
 public:
  PlateBody(std::string name, PlateCallback callback);
  bool Moving() const override { return true; }
  void SetTime(double t) override;
  double Phi(const Eigen::Vector3d& x) const override;
  Eigen::Vector3d Velocity(const Eigen::Vector3d& x) const override;
  SurfaceMesh Surface(double spacing) const override;
  void Bounds(Eigen::Vector3d* lo, Eigen::Vector3d* hi) const override;
  Eigen::Vector3d Momentum() const override;
  void SetGridScale(double h) override;
  bool IsPlate() const override { return true; }
  PlateModel model() const { return model_; }
  void set_model(PlateModel model) { model_ = model; }
  bool Sharp() const { return model_ == PlateModel::kSharp; }

  // For each of the six segments x -> nb[s] the nearest crossing with t in [0, 1) (t = 2 when
  // none); returns whether any segment crosses. Triangles come from the bins around x.
  bool Crossings(const Eigen::Vector3d& x, const Eigen::Vector3d nb[6],
                 PlateCrossing out[6]) const;
  // Vertex velocities interpolated at barycentric weights on a triangle.
  Eigen::Vector3d VelocityOn(int tri, const Eigen::Vector3d& bary) const;
  // Whether a triangle belongs to the second part (PlateMesh::part).
  bool InPart1(int tri) const { return !mesh_.part.empty() && mesh_.part[size_t(tri)] != 0; }

  const PlateMesh& mesh() const { return mesh_; }
  double EffectiveThickness() const { return t_eff_; }
  double Area() const;
  // Unsigned distance to the mesh, capped at the query cutoff; sets the nearest triangle and
  // barycentric weights (tri = -1 when nothing lies within the cutoff).
  double Distance(const Eigen::Vector3d& x, int* tri, Eigen::Vector3d* bary) const;

 private:
  void BuildBins();
  // Calls f(t, A, B, C) for the triangles binned within `reach` of x (a triangle spanning
  // several bins more than once); false when x is farther than that from every bin.
  template <class F>
  bool ForEachTriangleNear(const Eigen::Vector3d& x, double reach, F&& f) const;

  PlateCallback callback_;
  PlateModel model_ = PlateModel::kSharp;
  PlateMesh mesh_;
  double time_ = 0, h_ = 0, t_eff_ = 0, cutoff_ = 0;
  Eigen::Vector3d lo_ = Eigen::Vector3d::Zero(), hi_ = Eigen::Vector3d::Zero();
  // Bin grid over [bin_lo_, bin_lo_ + bin_n_ * bin_w_); triangles per bin (CSR).
  Eigen::Vector3d bin_lo_ = Eigen::Vector3d::Zero();
  double bin_w_ = 1;
  Eigen::Vector3i bin_n_ = Eigen::Vector3i::Zero();
  std::vector<int> bin_start_, bin_tris_;
  bool bins_dirty_ = true;
};

}  // namespace wingbeat::ns
