#pragma once
// Prescribed body motions. A rigid motion gives the pose x = R(t) X + c(t) of body-frame points
// X and the velocity field u(x) = V(t) + Omega(t) x (x - c(t)) of the body. A surface callback
// replaces the whole surface (points and velocities) every step (deforming wings; the bridge).

#include <functional>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "core/geometry.h"

namespace wingbeat::ns {

struct RigidState {
  Rigid3d pose;                                         // lab_from_body
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();   // of the body-frame origin c(t)
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();      // angular velocity (lab frame)
  Eigen::Vector3d VelocityAt(const Eigen::Vector3d& x) const {
    return velocity + omega.cross(x - pose.translation);
  }
};

class Motion {
 public:
  virtual ~Motion() = default;
  virtual RigidState At(double t) const = 0;
  virtual bool Moving() const { return true; }
};

// Fixed pose, zero velocity.
class FixedMotion : public Motion {
 public:
  explicit FixedMotion(Rigid3d pose = Rigid3d()) { s_.pose = pose; }
  RigidState At(double) const override { return s_; }
  bool Moving() const override { return false; }

 private:
  RigidState s_;
};

// Smooth start: 0 at t <= 0, 1 at t >= t_ramp (t_ramp = 0: impulsive), C1 in between.
double Ramp(double t, double t_ramp);
// Integral of Ramp from 0 to t.
double RampIntegral(double t, double t_ramp);

// Translation at velocity V * Ramp(t) from pose0 (impulsively started when t_ramp = 0).
class TranslationMotion : public Motion {
 public:
  TranslationMotion(Rigid3d pose0, Eigen::Vector3d velocity, double t_ramp = 0)
      : pose0_(pose0), v_(velocity), t_ramp_(t_ramp) {}
  RigidState At(double t) const override;

 private:
  Rigid3d pose0_;
  Eigen::Vector3d v_;
  double t_ramp_;
};

// Rotation about a fixed lab axis through `centre` at angular speed omega * Ramp(t): a
// revolving wing (pose0 places the wing at its angle of attack, span along the radius).
class RevolvingMotion : public Motion {
 public:
  RevolvingMotion(Rigid3d pose0, Eigen::Vector3d centre, Eigen::Vector3d axis, double omega,
                  double t_ramp = 0)
      : pose0_(pose0), centre_(centre), axis_(axis.normalized()), omega_(omega),
        t_ramp_(t_ramp) {}
  RigidState At(double t) const override;

 private:
  Rigid3d pose0_;
  Eigen::Vector3d centre_, axis_;
  double omega_, t_ramp_;
};

// Arbitrary rigid motion from a user function (e.g. interpolated measured kinematics).
class FunctionMotion : public Motion {
 public:
  explicit FunctionMotion(std::function<RigidState(double)> f) : f_(std::move(f)) {}
  RigidState At(double t) const override { return f_(t); }

 private:
  std::function<RigidState(double)> f_;
};

// A surface given directly in the lab frame: marker points, unit normals (pointing into the
// fluid, either side for a zero-thickness plate), areas and velocities.
struct SurfaceMesh {
  std::vector<Eigen::Vector3d> points, normals, velocities;
  std::vector<double> areas;
  size_t size() const { return points.size(); }
};
// Per-step surface callback: fills the surface at time t (the bridge supplies wing meshes).
using SurfaceCallback = std::function<void(double t, SurfaceMesh& surface)>;

}  // namespace wingbeat::ns
