#pragma once
// Randomized recording conditions for the fitting benchmark: every condition of a synthetic
// recording (imaging, image formation, morphology, rig, heading, kinematics) drawn from one seed,
// and the benchmark's two disjoint seed sets.
//
// Tune on the dev set only. The test set is scored, never tuned on: a fitting tuned on the
// renderer it is measured on measures the renderer, not the fitting.

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "synth/synth_recording.h"

namespace wingbeat::synth {

struct ValueRange {
  double lo = 0, hi = 0;
  bool Contains(double v) const { return v >= lo && v <= hi; }
};

// The ranges the draw covers (uniform within each unless stated).
struct ScenarioRanges {
  // Imaging (8-bit DN; a 12-bit draw scales them by 16).
  ValueRange led_dn{120, 250};              // background at the image centre
  ValueRange vignetting{0, 0.4};            // relative darkening at the corners
  ValueRange flicker{0, 0.015};             // relative std of the light frame to frame
  ValueRange noise_dn{0.3, 6};              // noise std on the background
  ValueRange blur_px{0.6, 2.5};             // optical blur sigma
  ValueRange defocus_px_per_mm{0, 1.5};     // depth defocus (plus a focus error ≤ 0.3 mm)
  ValueRange dust_spots{0, 8};
  ValueRange pixel_gain_std{0, 0.015};      // fixed-pattern noise
  ValueRange column_offset_dn{0, 2};
  // Appearance.
  ValueRange membrane_contrast{0.15, 0.5};  // face-on darkening of a membrane
  ValueRange body_transmittance{0.02, 0.45};  // opaque to grey
  ValueRange hair_brim_r{0, 0.2};           // longest marginal hair / R (0: none)
  ValueRange hair_spacing_mm{0.005, 0.025};
  // Morphology.
  ValueRange wing_length_mm{0.3, 1.2};
  ValueRange body_length_factor{0.8, 1.25};  // body length and width relative to E. formosa's
  ValueRange body_width_factor{0.8, 1.25};   // ... once scaled to the wing length
  ValueRange hinge_distance_factor{0.8, 1.2};
  ValueRange aspect_ratio{2.4, 4.0};        // R² / S
  // Rig.
  ValueRange camera_off_axis_deg{0, 15};
  ValueRange camera_roll_deg{-30, 30};
  ValueRange camera_aim_offset_mm{0, 0.3};
  // Heading and motion.
  ValueRange yaw_deg{0, 360};
  ValueRange body_angle_deg{25, 60};
  ValueRange roll_deg{-15, 15};
  ValueRange yaw_rate_deg_s{-300, 300};     // a slow turn
  ValueRange advance_ratio{0, 0.06};        // slow ascent (J)
  ValueRange left_phi_offset_deg{-4, 4};    // left/right asymmetry
  ValueRange left_amplitude_ratio{0.95, 1.05};
  ValueRange left_theta_offset_deg{-3, 3};
  ValueRange left_psi_offset_deg{-4, 4};
};
const ScenarioRanges& DefaultScenarioRanges();

struct ScenarioDrawOptions {
  int width = 896;   // a smaller image sees the same field of view at a coarser pixel
  int height = 488;
  double wingbeats = 6;  // complete wingbeats the recording holds (from a start before the first)
  int target_poses = 15;
  void Check() const;
};

// The values drawn, as they went into the recording.
struct ScenarioValues {
  std::string kinematics;  // "rowing" (rowing, clap and fling) or "hovering"
  std::string planform;    // "paddle" (a blade on a stalk) or "elliptic"
  ImageFormation formation = ImageFormation::kLayered;
  int bit_depth = 8;
  double led_dn = 0, vignetting = 0, flicker = 0, noise_dn = 0, blur_px = 0, defocus_px_per_mm = 0;
  int dust_spots = 0;
  double pixel_gain_std = 0, column_offset_dn = 0;
  double membrane_contrast = 0, body_transmittance = 0, hair_brim_r = 0, hair_spacing_mm = 0;
  double wing_length_mm = 0, body_length_factor = 0, body_width_factor = 0;
  double hinge_distance_factor = 0, aspect_ratio = 0, pixel_size_mm = 0;
  double camera_off_axis_deg[3] = {0, 0, 0}, camera_roll_deg[3] = {0, 0, 0};
  double camera_aim_offset_mm[3] = {0, 0, 0};
  double yaw_deg = 0, body_angle_deg = 0, roll_deg = 0, yaw_rate_deg_s = 0, advance_ratio = 0;
  double frequency_hz = 0, stroke_plane_deg = 0, start_phase = 0;
  double left_phi_offset_deg = 0, left_amplitude_ratio = 1, left_theta_offset_deg = 0;
  double left_psi_offset_deg = 0;
  nlohmann::json ToJson() const;
  std::string Summary() const;  // one line: the conditions that matter most
};

struct RandomScenario {
  uint64_t seed = 0;
  ScenarioValues values;
  SynthRecordingOptions recording;  // ready for WriteSynthRecording
};

// Deterministic per seed (and options). The rig is redrawn (from the same seed) until every
// camera sees the calibration target's reference pose.
RandomScenario DrawScenario(uint64_t seed, const ScenarioDrawOptions& options = {});

enum class BenchmarkSet { kDev, kTest };
BenchmarkSet BenchmarkSetFromName(const std::string& name);  // "dev" or "test"; else Error
// dev: seeds 1000–1099 (tune on these only); test: seeds 2000–2015 (scored, never tuned on).
std::vector<uint64_t> BenchmarkSeeds(BenchmarkSet set);
// The CI subset (benchmark --quick): two dev seeds of moderate conditions, one hovering with the
// layered image formation and one rowing with the saturating one, so that CI checks the whole
// pipeline rather than the fitting's hardest cases.
std::vector<uint64_t> QuickSeeds();

}  // namespace wingbeat::synth
