#pragma once
// Ready-made synthetic insects and a camera rig.
//
// "encarsia": the tiny wasp Encarsia formosa after Cheng & Sun (Table 1, EF1-like): R = 0.61 mm,
//   S = 0.14 mm², r₂ ≈ 0.64 R, l_r = 0.21 mm, n = 361 Hz, Φ = 144°, paddle wing on a stalk;
//   rowing back sweep with the wing surface nearly horizontal, a dorsal clap at the end of the
//   back sweep and a fling, a hover-like forth sweep that swings up at its end; slow ascent,
//   J ≈ 0.055.
// "hover": the same wasp with the kinematics of larger insects (the paper's Fig. 17 case):
//   horizontal stroke plane (β = 0), Φ = 130°, mid-stroke angle of attack 45°, wing rotation
//   at the reversals, small deviation, no clap, J = 0.

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calib/camera.h"
#include "core/morphology.h"
#include "synth/insect_renderer.h"
#include "synth/kinematics_model.h"

namespace wingbeat::synth {

struct Preset {
  std::string name;
  std::string description;
  Morphology morphology;
  InsectAppearance appearance;
  // The body position is centred on the world origin at t = 0; CentreTrajectory moves it.
  KinematicsModel kinematics;
};

std::vector<std::string> PresetNames();
Preset MakePreset(const std::string& name);  // throws Error for an unknown name

Morphology EncarsiaMorphology();
InsectAppearance EncarsiaAppearance();  // legs, antennae, marginal hairs
KinematicsModel EncarsiaKinematics();
KinematicsModel HoverKinematics();

// Shifts the body trajectory so that the hinge midpoint passes through `centre_W` at the middle
// of [t0, t1] (keeps the insect in view during a slow ascent).
void CentreTrajectory(KinematicsModel* model, const Eigen::Vector3d& centre_W, double t0,
                      double t1);

// One camera moved off its nominal placement: its direction from the view centre turned by a
// rotation vector (rad), the camera rolled about its optical axis, and aimed at a point off the
// view centre.
struct CameraOffset {
  Eigen::Vector3d axis_turn_rad = Eigen::Vector3d::Zero();
  double roll_deg = 0;
  Eigen::Vector3d aim_offset_mm = Eigen::Vector3d::Zero();
};

struct RigOptions {
  int width = 896;   // the Photron FASTCAM Mini UX100 frame of the paper
  int height = 488;
  Eigen::Vector3d look_at_W = Eigen::Vector3d::Zero();  // the common view centre
  // The whole rig turned about the vertical through the view centre, then tilted about the
  // world X axis: other camera angles for the same insect (fitting robustness tests).
  double turn_deg = 0;
  double tilt_deg = 0;
  double pixel_size_mm = 0.008;  // at the view centre (sets the focal lengths)
  std::array<CameraOffset, 3> offsets{};  // cam1..cam3
  void Check() const;
};

// Three roughly orthogonal macro cameras (looking along −X, −Y and down −Z, each tilted a few
// degrees), working distances 190–210 mm, about 8 µm per pixel (f ≈ 24 000–26 000 px), small
// radial distortion (≤ 0.5 px at the corners of a full frame), off-centre principal points.
CameraRig PresetRig(const RigOptions& options);

}  // namespace wingbeat::synth
