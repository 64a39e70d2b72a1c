// Prescribed motions: x = R(t) X + c(t), u = V + Omega x (x - c).
#include "solver_bridge/ns/motion.h"

#include <cmath>

#include <Eigen/Geometry>

namespace wingbeat::ns {

double Ramp(double t, double t_ramp) {
  if (t <= 0) return t_ramp > 0 ? 0.0 : (t < 0 ? 0.0 : 1.0);
  if (t_ramp <= 0 || t >= t_ramp) return 1.0;
  const double s = t / t_ramp;
  return s * s * (3 - 2 * s);
}

double RampIntegral(double t, double t_ramp) {
  if (t <= 0) return 0;
  if (t_ramp <= 0) return t;
  if (t >= t_ramp) return t - 0.5 * t_ramp;
  const double s = t / t_ramp;
  return t_ramp * (s * s * s - 0.5 * s * s * s * s);
}

RigidState TranslationMotion::At(double t) const {
  RigidState s;
  s.pose = pose0_;
  s.pose.translation += v_ * RampIntegral(t, t_ramp_);
  s.velocity = v_ * Ramp(t, t_ramp_);
  return s;
}

RigidState RevolvingMotion::At(double t) const {
  RigidState s;
  const double angle = omega_ * RampIntegral(t, t_ramp_);
  const Eigen::Quaterniond q(Eigen::AngleAxisd(angle, axis_));
  s.pose.rotation = q * pose0_.rotation;
  s.pose.translation = centre_ + q * (pose0_.translation - centre_);
  s.omega = axis_ * omega_ * Ramp(t, t_ramp_);
  s.velocity = s.omega.cross(s.pose.translation - centre_);
  return s;
}

}  // namespace wingbeat::ns
