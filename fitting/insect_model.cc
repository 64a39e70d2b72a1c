#include "fitting/insect_model.h"

#include <algorithm>
#include <cmath>

namespace wingbeat::fitting {
namespace {

void StoreQuaternion(const Eigen::Quaterniond& q, std::array<double, 4>* out) {
  const Eigen::Quaterniond n = q.normalized();
  *out = {n.x(), n.y(), n.z(), n.w()};
}

}  // namespace

bool ModelParameters::AllFinite() const {
  auto finite = [](const auto& values) {
    for (double v : values)
      if (!std::isfinite(v)) return false;
    return true;
  };
  auto rotation = [&](const std::array<double, 4>& q) {
    return finite(q) && q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] > 1e-12;
  };
  return rotation(body_rotation) && finite(body_translation) && rotation(wing_rotation[0]) &&
         rotation(wing_rotation[1]) && finite(wing_bend);
}

Rigid3d ModelParameters::WorldFromBody() const {
  const auto& q = body_rotation;
  return Rigid3d(Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized(),
                 Eigen::Vector3d(body_translation[0], body_translation[1], body_translation[2]));
}

Eigen::Matrix3d ModelParameters::WorldFromWing(int w) const {
  return QuaternionToMatrix(wing_rotation[w].data());
}

ModelParameters ModelParameters::FromFrame(const FrameKinematics& frame, double beta,
                                           const Eigen::Vector3d& up) {
  ModelParameters p;
  StoreQuaternion(frame.world_from_body.rotation, &p.body_rotation);
  for (int k = 0; k < 3; ++k) p.body_translation[k] = frame.world_from_body.translation(k);
  const Eigen::Matrix3d world_from_insect =
      WorldFromInsectRotation<double>(frame.world_from_body.RotationMatrix().col(0), up);
  for (Side side : {Side::kRight, Side::kLeft}) {
    const WingFrame& wf = frame.Wing(side);
    const WingAxes<double> a = WingAxesInInsect(wf.phi, wf.theta, wf.psi, beta, side);
    Eigen::Matrix3d r;
    r.col(0) = world_from_insect * a.e_c;
    r.col(1) = world_from_insect * a.e_r;
    r.col(2) = r.col(0).cross(r.col(1));
    StoreQuaternion(Eigen::Quaterniond(r), &p.wing_rotation[WingIndex(side)]);
    p.wing_bend[WingIndex(side)] = std::isfinite(wf.d_max_mm) ? wf.d_max_mm : 0.0;
    p.wing_fold[WingIndex(side)] = std::isfinite(wf.gamma) ? wf.gamma : 0.0;
  }
  return p;
}

void ModelParameters::ToFrame(double beta, const Eigen::Vector3d& up, FrameKinematics* frame,
                              const double* psi_reference) const {
  frame->world_from_body = WorldFromBody();
  const Eigen::Matrix3d insect_from_world =
      WorldFromInsectRotation<double>(frame->world_from_body.RotationMatrix().col(0), up)
          .transpose();
  for (Side side : {Side::kRight, Side::kLeft}) {
    const int w = WingIndex(side);
    const Eigen::Matrix3d r = WorldFromWing(w);
    const WingAngles<double> a = WingAnglesFromAxesInInsect<double>(
        insect_from_world * r.col(1), insect_from_world * r.col(0), beta, side);
    WingFrame& wf = frame->Wing(side);
    wf.phi = a.phi;
    wf.theta = a.theta;
    wf.psi = psi_reference ? UnwrapNear(a.psi, psi_reference[w]) : a.psi;
    wf.d_max_mm = wing_bend[w];
    wf.gamma = wing_fold[w];
  }
}

PlanformSamples SamplePlanform(const Planform& planform, int outline_points, int span_stations,
                               int chord_stations) {
  PlanformSamples s;
  const auto& poly = planform.outline();
  double perimeter = 0;
  for (size_t i = 0; i < poly.size(); ++i) perimeter += (poly[(i + 1) % poly.size()] - poly[i]).norm();
  const double step = perimeter / outline_points;
  double carry = 0;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d a = poly[i], b = poly[(i + 1) % poly.size()];
    const double len = (b - a).norm();
    double pos = carry;
    while (pos < len) {
      s.outline.push_back(a + (b - a) * (pos / len));
      pos += step;
    }
    carry = pos - len;
  }
  const double r = planform.WingLength();
  for (int i = 0; i < span_stations; ++i) {
    const double xi = r * (i + 0.5) / span_stations;
    double lo, hi;
    if (!planform.ChordAt(xi, &lo, &hi)) continue;
    for (int j = 0; j < chord_stations; ++j)
      s.interior.emplace_back(xi, lo + (hi - lo) * (j + 0.5) / chord_stations);
  }
  return s;
}

std::vector<Eigen::Vector2d> MembraneEdgePoints(const Planform& membrane,
                                                const std::vector<Eigen::Vector2d>& outline) {
  const auto& poly = membrane.outline();
  std::vector<Eigen::Vector2d> out;
  out.reserve(outline.size());
  for (const Eigen::Vector2d& x : outline) {
    Eigen::Vector2d best = x;
    double best_d2 = INFINITY;
    for (size_t i = 0; i < poly.size(); ++i) {
      const Eigen::Vector2d a = poly[i], d = poly[(i + 1) % poly.size()] - a;
      const double t = std::clamp((x - a).dot(d) / std::max(d.squaredNorm(), 1e-18), 0.0, 1.0);
      const Eigen::Vector2d q = a + t * d;
      if ((q - x).squaredNorm() < best_d2) {
        best_d2 = (q - x).squaredNorm();
        best = q;
      }
    }
    out.push_back(best);
  }
  return out;
}

}  // namespace wingbeat::fitting
