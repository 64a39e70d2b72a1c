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
// Method: the plate is an immersed closed body whose level set is
//   phi(x) = d(x) - T_eff / 2,   d = unsigned distance to the mid-surface triangle mesh,
//   T_eff = max(thickness, 1.05 h)   (h: the largest cell width around the plate),
// so a plate thinner than a cell still has a solid point on every grid line that crosses it
// (the forcing of immersed_boundary.h then blocks the flow; slivers are no-slip). The body
// velocity at x is the barycentric interpolation of the vertex velocities on the triangle
// nearest to x. Distance queries use a uniform bin grid of width r_c = T_eff/2 + 3 h (at least
// 1/64 of the mesh extent) over the
// mesh, so a query costs O(triangles near x). Two plates closer than a cell (clap) overlap
// in the level-set union: a point inside either is solid and is shared by the two plates with
// depth weights (a tie, on the midplane of mirror-symmetric wings, half each: the per-plate
// forces of mirror-image plates mirror each other); the solver does not fail. Where a plate
// reaches into a closed body (wing root in the thorax) the closed body's velocity is imposed. The bins are rebuilt whenever the mesh moves.
// Forces: total from the momentum balance of the direct forcing (as for closed bodies);
// pressure from probes on both sides of the mid-surface (markers on the two faces at
// +-T_eff/2, normals +-n), i.e. the pressure jump integrated over the plate; viscous = total -
// pressure; moment and power from the forcing, M = sum (x - x_ref) x f_b, P = -sum f_b . u_b
// (f_b: the force the fluid exerts on the body through each immersed-boundary row).
// Accuracy (benchmarks/RESULTS.md): total, moment and power converge under refinement (Re 20,
// alpha 45: < 1 % change of C_D on the last of three grids at 12-21 cells per chord); the
// pressure/viscous split is qualitative on such grids (the probes sit 2.3-3.3 h off the
// mid-surface; the normal plate shows only 55-70 % pressure drag where ~100 % is expected).
// T_eff makes a plate thinner than a cell behave as a ~1-cell slab: forces converge to the
// thin-plate values only as h -> 0 (first order in T_eff).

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
};
using PlateCallback = std::function<void(double t, PlateMesh&)>;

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

  const PlateMesh& mesh() const { return mesh_; }
  double EffectiveThickness() const { return t_eff_; }
  double Area() const;
  // Unsigned distance to the mesh, capped at the query cutoff; sets the nearest triangle and
  // barycentric weights (tri = -1 when nothing lies within the cutoff).
  double Distance(const Eigen::Vector3d& x, int* tri, Eigen::Vector3d* bary) const;

 private:
  void BuildBins();

  PlateCallback callback_;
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
