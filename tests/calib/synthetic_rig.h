#pragma once
// A synthetic three-camera macro rig (tests and benchmarks): roughly orthogonal cameras at
// 170–200 mm, f ≈ 22 000–25 600 px, off-centre principal points, small k1; a chessboard (by
// default 8 × 6 inner corners of pitch 0.25 mm) in poses whose normals are near (1,1,1) (all
// cameras) or near the face diagonals (two cameras), in the rig's frame. World = pose 0's
// target frame (gravity −Z in it); the cameras lie on its +z side, but for a back camera.

#include <cmath>
#include <random>
#include <vector>

#include "calib/bundle_adjuster.h"
#include "calib/calibrate.h"
#include "calib/camera.h"
#include "calib/target.h"

namespace wingbeat::test {

struct SyntheticRig {
  TargetSpec target;
  std::vector<Camera> cameras;          // truth
  std::vector<Rigid3d> world_from_target;  // truth, per pose (pose 0 = identity)
  CalibrationInput input;               // noisy observations of the first `num_calib` poses
  // Every pose's noise-free and noisy observations (all poses, calibration and held out).
  std::vector<TargetObservation> clean, noisy;
};

struct SyntheticRigOptions {
  int num_poses = 12;
  double noise_px = 0.1;
  unsigned seed = 1;
  double nominal_focal_error = 0.01;
  int rows = 6, cols = 8;  // the chessboard's inner corners
  double pitch_mm = 0.25;
  // This camera (index) sees every pose from the board's back, through the glass (mirrored):
  // the rig-frame normals have its component negated. -1: every camera sees the front.
  int back_camera = -1;
  bool cameras_upside_down = false;  // every camera rolled by 180° about its optical axis
};

inline SyntheticRig MakeSyntheticRig(const SyntheticRigOptions& o) {
  SyntheticRig s;
  s.target.type = TargetType::kChessboard;
  s.target.rows = o.rows;
  s.target.cols = o.cols;
  s.target.pitch_mm = o.pitch_mm;
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> gauss(0, 1);
  std::uniform_real_distribution<double> uni(-1, 1);
  // Rig frame R: cameras along (rotated) x, y, z; world = target of pose 0, normal along (1,1,1)
  // (the back camera's component negated).
  Eigen::Vector3d flip = Eigen::Vector3d::Ones();
  if (o.back_camera >= 0) flip[o.back_camera] = -1;
  const Eigen::Quaterniond world_from_rig = Eigen::Quaterniond::FromTwoVectors(
      flip.normalized(), Eigen::Vector3d::UnitZ());
  const double f[3] = {22000, 24000, 25600}, dist[3] = {170, 190, 200};
  const double pp[3][2] = {{40, -25}, {-30, 35}, {20, 15}};
  const double k1[3] = {1.5, -1.0, 0.8};
  const int w = 1024, h = 640;
  const Eigen::Vector3d board_centre(0.5 * (o.cols - 1) * o.pitch_mm,
                                     0.5 * (o.rows - 1) * o.pitch_mm, 0);
  for (int c = 0; c < 3; ++c) {
    Eigen::Vector3d dir = Eigen::Vector3d::Unit(c) + 0.05 * Eigen::Vector3d(uni(rng), uni(rng), uni(rng));
    const Eigen::Vector3d eye = world_from_rig * (dist[c] * dir.normalized()) + board_centre;
    const Eigen::Vector3d up = (o.cameras_upside_down ? -1.0 : 1.0) *
                               (Eigen::Vector3d::UnitZ() + 0.3 * Eigen::Vector3d::Unit(c));
    Camera cam = Camera::Pinhole("cam" + std::to_string(c + 1), w, h, f[c], 0.5 * (w - 1) + pp[c][0],
                                 0.5 * (h - 1) + pp[c][1], LookAt(eye, board_centre, up));
    cam.intrinsics[kFy] = f[c] * 1.0002;
    cam.intrinsics[kK1] = k1[c];
    s.cameras.push_back(cam);
  }
  const int num_poses = o.num_poses;
  const double noise_px = o.noise_px;
  const double nominal_focal_error = o.nominal_focal_error;
  const Eigen::Vector3d normals[4] = {{1, 1, 1}, {1, 1, 0}, {1, 0, 1}, {0, 1, 1}};
  const auto model = s.target.ModelPoints();
  s.input.origin = "synthetic";
  s.input.target = s.target;
  for (const auto& cam : s.cameras)
    s.input.cameras.push_back({cam.name, cam.name, cam.width, cam.height,
                               cam.intrinsics[kFx] * (1 + nominal_focal_error)});
  for (int p = 0; p < num_poses; ++p) {
    Rigid3d wt;
    if (p > 0) {
      Eigen::Vector3d n = world_from_rig * normals[p % 4].cwiseProduct(flip).normalized();
      n = (n + 0.25 * Eigen::Vector3d(uni(rng), uni(rng), uni(rng))).normalized();
      const Eigen::Quaterniond spin(Eigen::AngleAxisd(kPi * uni(rng), n));
      const Eigen::Quaterniond r = spin * Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), n);
      const Eigen::Vector3d centre = board_centre + 0.6 * Eigen::Vector3d(uni(rng), uni(rng), uni(rng));
      wt = Rigid3d(r, centre - r * board_centre);
    }
    s.world_from_target.push_back(wt);
    s.input.poses.push_back("pose_" + std::to_string(p));
    for (int c = 0; c < 3; ++c) {
      const Camera& cam = s.cameras[c];
      const Eigen::Vector3d n = wt.rotation * Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d to_cam = (cam.CenterInWorld() - wt * board_centre).normalized();
      if (std::abs(n.dot(to_cam)) < std::cos(DegToRad(70))) continue;
      TargetObservation clean{c, p, {}, {}}, noisy{c, p, {}, {}};
      bool inside = true;
      for (const auto& m : model) {
        const Eigen::Vector2d px = cam.Project(wt * m);
        inside = inside && px.x() > 10 && px.y() > 10 && px.x() < w - 10 && px.y() < h - 10;
        clean.points.push_back(px);
        noisy.points.push_back(px + noise_px * Eigen::Vector2d(gauss(rng), gauss(rng)));
      }
      if (!inside) continue;
      s.clean.push_back(clean);
      s.noisy.push_back(noisy);
    }
  }
  return s;
}

inline SyntheticRig MakeSyntheticRig(int num_poses, double noise_px, unsigned seed = 1,
                                     double nominal_focal_error = 0.01) {
  SyntheticRigOptions o;
  o.num_poses = num_poses;
  o.noise_px = noise_px;
  o.seed = seed;
  o.nominal_focal_error = nominal_focal_error;
  return MakeSyntheticRig(o);
}

// Keeps the observations of poses [0, num_calib) in s.input.
inline void UsePosesForCalibration(SyntheticRig& s, int num_calib) {
  s.input.observations.clear();
  s.input.status.clear();
  for (const auto& o : s.noisy)
    if (o.pose < num_calib) s.input.observations.push_back(o);
  s.input.poses.resize(num_calib);
}

// The orientation of a camera's image frame: the rays through the image centre and a pixel
// 200 px to its right. At macro fields this is what the images determine (a principal-point
// shift and a camera rotation look alike), so rotation accuracy is checked on it.
inline Eigen::Quaterniond ImageFrameRotation(const Camera& c) {
  Eigen::Vector3d o, z, xr;
  const Eigen::Vector2d centre(0.5 * (c.width - 1), 0.5 * (c.height - 1));
  c.PixelRay(centre, &o, &z);
  c.PixelRay(centre + Eigen::Vector2d(200, 0), &o, &xr);
  const Eigen::Vector3d x = (xr - xr.dot(z) * z).normalized();
  Eigen::Matrix3d r;
  r.row(0) = x;
  r.row(1) = z.cross(x);
  r.row(2) = z;
  return Eigen::Quaterniond(r);
}

}  // namespace wingbeat::test
