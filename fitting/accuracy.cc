#include "fitting/accuracy.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat::fitting {
namespace {

// γ's errors: over the wing-frames where the truth folds (> 1°), and |γ| where it does not.
struct FoldScore {
  double sum2 = 0, max_elsewhere = 0;
  int n = 0;
  void Add(double truth_rad, double fit_rad) {
    if (RadToDeg(truth_rad) > 1) {
      const double e = RadToDeg(fit_rad - truth_rad);
      sum2 += e * e;
      ++n;
    } else {
      max_elsewhere = std::max(max_elsewhere, std::abs(RadToDeg(fit_rad)));
    }
  }
  void Into(FitAccuracy* a) const {
    a->fold_wing_frames = n;
    a->rms_gamma_fold_deg = n > 0 ? std::sqrt(sum2 / n) : 0;
    a->max_gamma_elsewhere_deg = max_elsewhere;
  }
};

}  // namespace

FitAccuracy CompareWithTruth(const KinematicSeries& fit, const KinematicSeries& truth) {
  std::map<int, size_t> truth_index;
  for (size_t i = 0; i < truth.frames.size(); ++i) truth_index[truth.frames[i].frame] = i;
  FitAccuracy a;
  double s_phi = 0, s_theta = 0, s_psi = 0, s_dm = 0, s_pos = 0, s_axis = 0, s_roll = 0;
  int wings = 0;
  FoldScore fold;
  for (size_t i = 0; i < fit.frames.size(); ++i) {
    const FrameKinematics& f = fit.frames[i];
    if (!f.valid) {
      ++a.frames_flagged;
      continue;
    }
    const auto it = truth_index.find(f.frame);
    if (it == truth_index.end()) continue;
    const FrameKinematics& t = truth.frames[it->second];
    ++a.frames_compared;
    FrameError fe;
    fe.frame = f.frame;
    fe.time_s = t.time_s;
    fe.position_um = 1000 * (f.world_from_body.translation - t.world_from_body.translation).norm();
    s_pos += fe.position_um * fe.position_um;
    const double axis_cos = f.world_from_body.RotationMatrix().col(0).dot(
        t.world_from_body.RotationMatrix().col(0));
    fe.axis_deg = RadToDeg(std::acos(std::min(1.0, axis_cos)));
    s_axis += fe.axis_deg * fe.axis_deg;
    // Roll: the turn about the truth's long axis from its y_b to the fit's (projected).
    const Eigen::Matrix3d rf = f.world_from_body.RotationMatrix(), rt = t.world_from_body.RotationMatrix();
    const Eigen::Vector3d y_fit = rf.col(1) - rf.col(1).dot(rt.col(0)) * rt.col(0);
    fe.roll_deg = RadToDeg(std::atan2(rt.col(1).cross(y_fit).dot(rt.col(0)), rt.col(1).dot(y_fit)));
    s_roll += fe.roll_deg * fe.roll_deg;
    // The fit's wing axes, from its own insect frame into the truth's stroke-plane angles.
    const Eigen::Matrix3d fit_world_from_insect = fit.WorldFromInsect(i);
    const Eigen::Matrix3d truth_insect_from_world = truth.WorldFromInsect(it->second).transpose();
    double worst = 0;
    for (Side side : {Side::kRight, Side::kLeft}) {
      const WingAxes<double> ax = fit.AxesInInsect(i, side);
      const WingAngles<double> got = WingAnglesFromAxesInInsect<double>(
          truth_insect_from_world * fit_world_from_insect * ax.e_r,
          truth_insect_from_world * fit_world_from_insect * ax.e_c, truth.beta_ref, side);
      const WingFrame& tw = t.Wing(side);
      const double dphi = RadToDeg(got.phi - tw.phi);
      const double dtheta = RadToDeg(got.theta - tw.theta);
      const double dpsi = RadToDeg(UnwrapNear(got.psi, tw.psi) - tw.psi);
      const double ddm = (f.Wing(side).d_max_mm - tw.d_max_mm) / truth.wing_length_mm;
      fe.wings[side == Side::kRight ? 0 : 1] = {dphi, dtheta, dpsi, ddm};
      s_phi += dphi * dphi;
      s_theta += dtheta * dtheta;
      s_psi += dpsi * dpsi;
      s_dm += ddm * ddm;
      fold.Add(tw.gamma, f.Wing(side).gamma);
      ++wings;
      worst = std::max({worst, std::abs(dphi), std::abs(dtheta), std::abs(dpsi)});
    }
    a.frames.push_back(fe);
    a.max_angle_error_deg = std::max(a.max_angle_error_deg, worst);
    if (worst > 10) ++a.frames_over_10deg;
  }
  if (wings > 0) {
    a.rms_phi_deg = std::sqrt(s_phi / wings);
    a.rms_theta_deg = std::sqrt(s_theta / wings);
    a.rms_psi_deg = std::sqrt(s_psi / wings);
    a.rms_dm_over_r = std::sqrt(s_dm / wings);
  }
  if (a.frames_compared > 0) {
    a.rms_body_position_um = std::sqrt(s_pos / a.frames_compared);
    a.rms_body_angle_deg = std::sqrt(s_axis / a.frames_compared);
    a.rms_body_roll_deg = std::sqrt(s_roll / a.frames_compared);
  }
  fold.Into(&a);
  return a;
}

std::string FitAccuracy::Table() const {
  char buf[768];
  std::snprintf(buf, sizeof(buf),
                "accuracy against truth (%d frames compared, %d flagged)\n"
                "  RMS error   phi %.2f deg   theta %.2f deg   psi %.2f deg   d_m/R %.4f\n"
                "              body position %.1f um   body axis %.2f deg   roll %.2f deg\n"
                "  worst angle error %.1f deg; %d frames with an error > 10 deg\n"
                "  targets     phi <= 1, theta <= 1, psi <= 2 deg, d_m/R <= 0.01, body <= 5 um, <= 1 deg\n",
                frames_compared, frames_flagged, rms_phi_deg, rms_theta_deg, rms_psi_deg,
                rms_dm_over_r, rms_body_position_um, rms_body_angle_deg, rms_body_roll_deg, max_angle_error_deg,
                frames_over_10deg);
  std::string out = buf;
  if (fold_wing_frames > 0) {
    std::snprintf(buf, sizeof(buf),
                  "  hindwing fold gamma: RMS %.2f deg over %d folded wing-frames, at most %.1f deg "
                  "where the truth is flat (target <= 3 deg, no spurious fold > 5 deg)\n",
                  rms_gamma_fold_deg, fold_wing_frames, max_gamma_elsewhere_deg);
    out += buf;
  }
  return out;
}

void FitAccuracy::WriteCsv(const std::string& path) const {
  std::ostringstream out;
  out << "frame,time_s";
  for (const char* w : {"right", "left"})
    for (const char* q : {"dphi_deg", "dtheta_deg", "dpsi_deg", "ddm_over_R"}) out << ',' << w << '_' << q;
  out << ",body_position_um,body_axis_deg,body_roll_deg\n";
  char buf[64];
  for (const FrameError& e : frames) {
    out << e.frame;
    std::snprintf(buf, sizeof(buf), ",%.7f", e.time_s);
    out << buf;
    for (const auto& w : e.wings)
      for (int k = 0; k < 4; ++k) {
        std::snprintf(buf, sizeof(buf), k == 3 ? ",%.5f" : ",%.3f", w[k]);
        out << buf;
      }
    std::snprintf(buf, sizeof(buf), ",%.3f,%.3f,%.3f\n", e.position_um, e.axis_deg, e.roll_deg);
    out << buf;
  }
  WriteTextFileAtomically(path, out.str());
}

}  // namespace wingbeat::fitting
