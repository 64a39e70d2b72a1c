#pragma once
// Sharp-interface direct-forcing immersed boundary for closed bodies (Fadlun et al. 2000,
// J. Comput. Phys. 161; Balaras 2004): the no-slip condition u = u_b on the body surface
// phi(x) = 0 is imposed implicitly in the momentum solve,
//   inside points (phi < 0):            u = u_b(x)
//   forcing points (phi >= 0, a grid neighbour inside): along each grid line d that crosses
//   the surface at distance a from the point, u_b at the crossing, the point and the next
//   fluid point (spacing h_o) are collinear:  u - alpha_d u_o = (1 - alpha_d) u_b,
//   alpha_d = a / (a + h_o); the lines are averaged with weights |n_d|.
// That is second order in h, keeps the 7-point stencil and needs no Lagrangian markers. The
// surface markers of a body are used only to integrate surface stresses (forces.h).
// Zero-thickness ("sharp") plates use the same row with the crossing of a grid segment with
// the plate's mesh in place of the level set's zero (plate.h).

#include <memory>
#include <string>
#include <vector>

#include "solver_bridge/ns/grid.h"
#include "solver_bridge/ns/motion.h"

namespace wingbeat::ns {

// A closed shape in its own frame: signed distance-like function (negative inside; its zero
// set is the surface), bounding radius, and surface markers with outward normals.
class Shape {
 public:
  virtual ~Shape() = default;
  virtual double Phi(const Eigen::Vector3d& X) const = 0;
  virtual double BoundingRadius() const = 0;
  virtual double Volume() const = 0;
  // Markers (points, outward normals, areas) about `spacing` apart; velocities left empty.
  virtual SurfaceMesh Markers(double spacing) const = 0;
};

class Sphere : public Shape {
 public:
  explicit Sphere(double radius) : r_(radius) {}
  double Phi(const Eigen::Vector3d& X) const override { return X.norm() - r_; }
  double BoundingRadius() const override { return r_; }
  double Volume() const override;
  SurfaceMesh Markers(double spacing) const override;

 private:
  double r_;
};

// Ellipsoid with semi-axes a, b, c along its X, Y, Z (the insect body is a chain of these).
class Ellipsoid : public Shape {
 public:
  Ellipsoid(double a, double b, double c) : abc_(a, b, c) {}
  double Phi(const Eigen::Vector3d& X) const override;
  double BoundingRadius() const override { return abc_.maxCoeff(); }
  double Volume() const override;
  SurfaceMesh Markers(double spacing) const override;

 private:
  Eigen::Vector3d abc_;
};

// An immersed body: a closed shape moving with a prescribed rigid motion (this class), or a
// thin plate given by a per-step surface callback (PlateBody, plate.h). The solver and the
// immersed boundary use only the virtual interface.
class Body {
 public:
  Body(std::string name, std::shared_ptr<const Shape> shape, std::shared_ptr<const Motion> motion)
      : name_(std::move(name)), shape_(std::move(shape)), motion_(std::move(motion)) {}
  virtual ~Body() = default;
  const std::string& name() const { return name_; }
  virtual bool Moving() const { return motion_->Moving(); }
  virtual void SetTime(double t) { state_ = motion_->At(t); }
  // Rigid state (closed bodies; identity for plates).
  const RigidState& state() const { return state_; }
  // Level set at a lab point (negative inside) and the body velocity there.
  virtual double Phi(const Eigen::Vector3d& x) const {
    return shape_->Phi(state_.pose.rotation.conjugate() * (x - state_.pose.translation));
  }
  virtual Eigen::Vector3d Velocity(const Eigen::Vector3d& x) const {
    return state_.VelocityAt(x);
  }
  // Lab-frame markers at the current pose (body-frame markers cached per spacing).
  virtual SurfaceMesh Surface(double spacing) const;
  // Lab-frame bounding box of the solid.
  virtual void Bounds(Eigen::Vector3d* lo, Eigen::Vector3d* hi) const;
  // Momentum of the solid region, int u_b dV (rigid: volume x velocity of the centre).
  virtual Eigen::Vector3d Momentum() const { return shape_->Volume() * state_.velocity; }
  // Called before each classification with the largest cell width around the body.
  virtual void SetGridScale(double) {}
  // Thin plate (PlateBody): where it reaches into a closed body the closed body's velocity is
  // imposed (ImmersedBoundary::Classify).
  virtual bool IsPlate() const { return false; }

 protected:
  explicit Body(std::string name) : name_(std::move(name)) {}

 private:
  std::string name_;
  std::shared_ptr<const Shape> shape_;
  std::shared_ptr<const Motion> motion_;
  RigidState state_;
  mutable double cached_spacing_ = -1;
  mutable SurfaceMesh cached_;
};

// One immersed-boundary row of component c: u(i,j,k) - sum coef[m] u(nb[m]) = value.
struct IbPoint {
  PetscInt i = 0, j = 0, k = 0;
  int body = 0;
  bool inside = false;
  int n = 0;
  signed char dir[6] = {0};  // neighbour code: 2 * axis + (0 = minus, 1 = plus)
  double coef[6] = {0};
  double value = 0;  // right-hand side u_b (inside) or the interpolated boundary value
  double ub = 0;     // body velocity component c at the point (for the forcing power)
  double phi = 0;    // level set of its body at the point
  // A point shared by two bodies (inside both, e.g. two wings overlapping at the clap, or a
  // forcing point at equal distance from both): the fraction w2 of its forcing belongs to
  // body2 (velocity ub2 there), 1 - w2 to `body`; body2 = -1 when not shared.
  int body2 = -1;
  double w2 = 0;
  double ub2 = 0;
  // The shares of `body`'s and body2's parts of the forcing on their plates' second parts
  // (PlateMesh::part; sharp plates), 0 otherwise.
  double part1 = 0, part1_2 = 0;
  // A face whose two pressure nodes a zero-thickness plate separates (plate.h): its flux is
  // the plate's, so the projection leaves it alone and the Poisson operator does not couple
  // its two cells (PoissonSolver::SetCutFaces).
  bool cut = false;
};

class ImmersedBoundary {
 public:
  // Marks the owned points of every velocity component from the bodies' current poses.
  void Classify(const Grid& grid, const std::vector<std::shared_ptr<Body>>& bodies);
  const std::vector<IbPoint>& points(int c) const { return points_[c]; }
  long Count() const { return long(points_[0].size() + points_[1].size() + points_[2].size()); }

 private:
  // Forcing rows next to zero-thickness plates (PlateModel::kSharp), all such plates at once.
  void AddSharpPlateRows(const Grid& grid, const std::vector<std::shared_ptr<Body>>& bodies);

  std::vector<IbPoint> points_[3];
};

}  // namespace wingbeat::ns
