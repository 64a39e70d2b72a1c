#include "fitting/batch_common.h"

#include <algorithm>
#include <cmath>

#include "core/conventions.h"

namespace wingbeat::fitting {

Eigen::Quaterniond Quat(const std::array<double, 4>& q) {
  return Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized();
}

double RotationAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return std::acos(std::clamp(0.5 * ((a.transpose() * b).trace() - 1), -1.0, 1.0));
}

bool WingsApart(const ModelParameters& a, const ModelParameters& b, double deg) {
  for (int w = 0; w < 2; ++w)
    if (RotationAngle(a.WorldFromWing(w), b.WorldFromWing(w)) > DegToRad(deg)) return true;
  return false;
}

void StoreFit(const FrameFitResult& r, double beta, const Eigen::Vector3d& up,
              const double* psi_ref, FrameKinematics* f) {
  r.parameters.ToFrame(beta, up, f, psi_ref);
  SetStandardDeviations(r, beta, up, f);
  f->flag = r.flag;
  f->valid = r.flag.empty();
  for (auto& w : f->wings) w.valid = f->valid;
  f->cost = r.cost;
  f->overlap_per_view = r.overlap;
}

void RightWingPhi(const std::vector<FrameKinematics>& frames, std::vector<double>* t,
                  std::vector<double>* phi) {
  for (const auto& f : frames) {
    t->push_back(f.time_s);
    phi->push_back(f.valid ? f.wings[0].phi : NAN);
  }
}

double MeanFrameOverlap(const FrameKinematics& f) {
  double m = 0;
  for (double o : f.overlap_per_view) m += o / f.overlap_per_view.size();
  return m;
}

}  // namespace wingbeat::fitting
