#include "synth/random_scenario.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/error.h"

namespace wingbeat::synth {
namespace {

// Uniform draws from a seed and a stream index: each condition has its own stream, so adding a
// condition later does not change the others.
class Draws {
 public:
  explicit Draws(uint64_t seed) : seed_(seed) {}
  double Uniform01(uint64_t stream) const {
    return static_cast<double>(MixSeed(seed_, 0x5ce7a, stream) >> 11) /
           static_cast<double>(1ull << 53);
  }
  double In(const ValueRange& r, uint64_t stream) const {
    return r.lo + (r.hi - r.lo) * Uniform01(stream);
  }
  bool Chance(double p, uint64_t stream) const { return Uniform01(stream) < p; }
  Eigen::Vector3d UnitVector(uint64_t stream) const {
    const double z = 2 * Uniform01(stream) - 1, a = 2 * kPi * Uniform01(stream + 1);
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    return {r * std::cos(a), r * std::sin(a), z};
  }

 private:
  uint64_t seed_;
};

// Streams (never reorder: each number is one condition's draw).
enum Stream : uint64_t {
  kKinematics = 1, kPlanform, kFormation, kBits, kLed, kVignetting, kFlicker, kNoise, kBlur,
  kDefocus, kFocus, kDust, kDustDepth, kDustRadius, kGain, kColumn, kContrast, kBody, kBrim,
  kHairSpacing, kHairDiameter, kHairOpacity, kHairLead, kMinTransmittance, kMaxDarkening,
  kVein, kAppendages, kWingLength, kBodyLength, kBodyWidth, kHinge, kAspect, kPixel, kYaw,
  kBodyAngle, kRoll, kYawRate, kAdvance, kClimb, kFrequency, kAmplitude, kStrokePlane,
  kStartPhase, kLeftPhi, kLeftAmplitude, kLeftTheta, kLeftPsi, kShutter, kTargetSeed,
  kRig = 1000  // + 100 × attempt + 10 × camera + k
};

// A planform without a stalk: chord c(s) ∝ 0.15 (1 − s) + 2 √(s (1 − s)), s = ξ / R, the pitch
// axis at a quarter chord, scaled to `area`.
Planform EllipticPlanform(double r, double area) {
  auto outline = [&](double scale) {
    const int n = 64;
    std::vector<Eigen::Vector2d> le, te;
    for (int i = 0; i <= n; ++i) {
      const double s = 0.5 * (1.0 - std::cos(kPi * i / n));
      const double c = scale * (0.15 * (1 - s) + 2 * std::sqrt(std::max(0.0, s * (1 - s))));
      le.emplace_back(s * r, -0.25 * c);
      te.emplace_back(s * r, 0.75 * c);
    }
    std::vector<Eigen::Vector2d> o = le;
    for (int i = n - 1; i >= 0; --i) o.push_back(te[i]);
    return o;
  };
  const Planform unit(outline(r), "elliptic planform");
  return Planform(outline(r * area / unit.Area()), "elliptic planform");
}

// E. formosa's paddle scaled to wing length r, its chords stretched to `area`.
Planform PaddlePlanform(double r, double area) {
  const Planform e = EncarsiaMorphology().wing;
  const double s = r / e.WingLength(), k = area / (s * s * e.Area());
  std::vector<Eigen::Vector2d> o;
  for (const auto& p : e.outline()) o.emplace_back(s * p.x(), s * k * p.y());
  return Planform(o, "paddle planform");
}

double MaxChord(const Planform& p) {
  double best = 0;
  for (int i = 1; i < 100; ++i) {
    double lo, hi;
    if (p.ChordAt(p.WingLength() * i / 100.0, &lo, &hi)) best = std::max(best, hi - lo);
  }
  return best;
}

// E. formosa's body and appendages scaled to wing length r: lengths along x_b by `length`,
// widths (y_b, z_b) by `width`, the hinges' distance by width × hinge.
void ScaleBody(double s, double length, double width, double hinge, Morphology* m,
               InsectAppearance* a) {
  const Eigen::Vector3d k(s * length, s * width, s * width);
  BodyMorphology& b = m->body;
  b.head_b = k.cwiseProduct(b.head_b);
  b.abdomen_tip_b = k.cwiseProduct(b.abdomen_tip_b);
  b.left_hinge_b = k.cwiseProduct(b.left_hinge_b);
  b.right_hinge_b = k.cwiseProduct(b.right_hinge_b);
  b.left_hinge_b.y() *= hinge;
  b.right_hinge_b.y() *= hinge;
  for (Ellipsoid& e : b.ellipsoids) {
    e.center_b = k.cwiseProduct(e.center_b);
    e.semi_axes = k.cwiseProduct(e.semi_axes);
  }
  for (Appendage& app : a->appendages) {
    for (auto& p : app.points_b) p = k.cwiseProduct(p);
    app.radius_mm *= s;
  }
}

void ScaleAbout(PeriodicCurve* c, double centre, double k) {
  c->mean = centre + (c->mean - centre) * k;
  for (double& v : c->cos_terms) v *= k;
  for (double& v : c->sin_terms) v *= k;
}

void DrawKinematics(const Draws& d, const ScenarioRanges& rg, double r, ScenarioValues* v,
                    KinematicsModel* k) {
  const bool rowing = d.Chance(0.6, kKinematics);
  v->kinematics = rowing ? "rowing" : "hovering";
  *k = rowing ? EncarsiaKinematics() : HoverKinematics();
  PeriodicCurve& phi = k->right.phi_deg;
  if (rowing) {  // Φ about φ's minimum, which sets the clap
    ScaleAbout(&phi, phi(PhaseOfMinPhi(*k, Side::kRight)), 0.9 + 0.15 * d.Uniform01(kAmplitude));
    k->stroke_plane_deg += -8 + 16 * d.Uniform01(kStrokePlane);
  } else {
    ScaleAbout(&phi, phi.mean, 0.85 + 0.3 * d.Uniform01(kAmplitude));
    k->stroke_plane_deg = -5 + 15 * d.Uniform01(kStrokePlane);
  }
  k->frequency_hz = std::clamp(361 * std::sqrt(0.61 / r) * (0.9 + 0.2 * d.Uniform01(kFrequency)),
                               200.0, 600.0);
  k->left = k->right;
  v->left_phi_offset_deg = d.In(rg.left_phi_offset_deg, kLeftPhi);
  v->left_amplitude_ratio = d.In(rg.left_amplitude_ratio, kLeftAmplitude);
  v->left_theta_offset_deg = d.In(rg.left_theta_offset_deg, kLeftTheta);
  v->left_psi_offset_deg = d.In(rg.left_psi_offset_deg, kLeftPsi);
  ScaleAbout(&k->left.phi_deg, k->left.phi_deg.mean, v->left_amplitude_ratio);
  k->left.phi_deg.mean += v->left_phi_offset_deg;
  k->left.theta_deg.mean += v->left_theta_offset_deg;
  k->left.psi_deg.mean += v->left_psi_offset_deg;

  BodyMotion& b = k->body;
  v->yaw_deg = b.yaw_deg = d.In(rg.yaw_deg, kYaw);
  v->body_angle_deg = b.body_angle_deg = d.In(rg.body_angle_deg, kBodyAngle);
  v->roll_deg = b.roll_deg = d.In(rg.roll_deg, kRoll);
  v->yaw_rate_deg_s = b.yaw_rate_deg_s = d.In(rg.yaw_rate_deg_s, kYawRate);
  v->advance_ratio = d.In(rg.advance_ratio, kAdvance);
  const double speed = v->advance_ratio * 2 * DegToRad(StrokeAmplitudeDeg(*k, Side::kRight)) *
                       k->frequency_hz * r;
  const double yaw = DegToRad(b.yaw_deg);
  const Eigen::Vector3d heading(std::cos(yaw), std::sin(yaw), 0);
  b.velocity_mm_s =
      speed * (0.5 * d.Uniform01(kClimb) * heading + Eigen::Vector3d::UnitZ()).normalized();
  b.oscillation_mm *= r / 0.61;
  v->frequency_hz = k->frequency_hz;
  v->stroke_plane_deg = k->stroke_plane_deg;
  v->start_phase = k->start_phase = -0.3 + 0.25 * d.Uniform01(kStartPhase);
  k->name = v->kinematics;
  k->Check();
}

void DrawAppearance(const Draws& d, const ScenarioRanges& rg, const Planform& wing,
                    ScenarioValues* v, InsectAppearance* a) {
  v->formation = d.Chance(0.5, kFormation) ? ImageFormation::kSaturating : ImageFormation::kLayered;
  a->formation = v->formation;
  v->membrane_contrast = d.In(rg.membrane_contrast, kContrast);
  a->membrane_transmittance = 1 - v->membrane_contrast;
  a->membrane_min_transmittance = a->membrane_transmittance * (0.25 + 0.35 * d.Uniform01(kMinTransmittance));
  a->membrane_max_darkening =
      std::min(0.95, v->membrane_contrast + 0.1 + 0.4 * d.Uniform01(kMaxDarkening));
  v->body_transmittance = a->body_transmittance = d.In(rg.body_transmittance, kBody);
  // Marginal hairs: at most 60 % of the widest chord together, so a membrane remains inside.
  const double r = wing.WingLength();
  const double lead = 0.2 + 0.3 * d.Uniform01(kHairLead);
  const double brim = std::min(d.In(rg.hair_brim_r, kBrim), 0.6 * MaxChord(wing) / (r * (1 + lead)));
  // Shortened where the membrane inside the brim would cross itself.
  for (v->hair_brim_r = brim;; v->hair_brim_r *= 0.8) {
    if (v->hair_brim_r < 0.01) v->hair_brim_r = 0;
    a->draw_hairs = v->hair_brim_r > 0;
    a->hair_length_trailing_mm = v->hair_brim_r * r;
    a->hair_length_leading_mm = lead * v->hair_brim_r * r;
    if (!a->draw_hairs) break;
    try {
      MembranePlanform(wing, *a);
      break;
    } catch (const Error&) {
    }
  }
  v->hair_spacing_mm = a->hair_spacing_mm = d.In(rg.hair_spacing_mm, kHairSpacing);
  a->hair_diameter_mm = 0.001 + 0.002 * d.Uniform01(kHairDiameter);
  a->hair_transmittance = 0.1 + 0.5 * d.Uniform01(kHairOpacity);
  a->hair_line_opacity = 0.1 + 0.4 * d.Uniform01(kHairOpacity);
  a->draw_vein = d.Chance(0.7, kVein);
  a->vein_width_mm *= r / 0.61;
  a->draw_appendages = d.Chance(0.85, kAppendages);
}

void DrawImaging(const Draws& d, const ScenarioRanges& rg, ScenarioValues* v, ImagingOptions* im) {
  v->bit_depth = im->bit_depth = d.Chance(0.2, kBits) ? 12 : 8;
  const double scale = im->FullScale() / 255.0;
  v->led_dn = d.In(rg.led_dn, kLed);
  im->background_level = v->led_dn / 255.0;
  v->vignetting = im->vignetting = d.In(rg.vignetting, kVignetting);
  v->flicker = im->flicker = d.In(rg.flicker, kFlicker);
  v->blur_px = im->blur_sigma_px = d.In(rg.blur_px, kBlur);
  im->shutter_s = (10 + 20 * d.Uniform01(kShutter)) * 1e-6;
  v->noise_dn = d.In(rg.noise_dn, kNoise);
  im->noise_scale = 1;
  im->noise_scale = v->noise_dn * scale / im->NoiseStdDn(v->led_dn * scale);
  v->dust_spots = im->dust_spots =
      static_cast<int>(std::floor(d.In({rg.dust_spots.lo, rg.dust_spots.hi + 0.999}, kDust)));
  im->dust_max_darkening = 0.03 + 0.22 * d.Uniform01(kDustDepth);
  im->dust_max_radius_px = 3 + 12 * d.Uniform01(kDustRadius);
  v->pixel_gain_std = im->pixel_gain_std = d.In(rg.pixel_gain_std, kGain);
  v->column_offset_dn = d.In(rg.column_offset_dn, kColumn);
  im->column_offset_std = v->column_offset_dn / 255.0;
}

// Each camera turned off its nominal axis (about an axis across it), rolled, and aimed off the
// view centre; `attempt` redraws.
void DrawRig(const Draws& d, const ScenarioRanges& rg, int attempt, ScenarioValues* v,
             SynthRecordingOptions* o) {
  RigOptions nominal{o->width, o->height, Eigen::Vector3d::Zero()};
  const CameraRig rig = PresetRig(nominal);
  for (int c = 0; c < 3; ++c) {
    const uint64_t s = kRig + 100 * attempt + 10 * c;
    const Eigen::Vector3d dir = rig.cameras[c].CenterInWorld().normalized();
    Eigen::Vector3d axis = d.UnitVector(s);
    axis = (axis - axis.dot(dir) * dir).normalized();
    v->camera_off_axis_deg[c] = d.In(rg.camera_off_axis_deg, s + 2);
    v->camera_roll_deg[c] = d.In(rg.camera_roll_deg, s + 3);
    v->camera_aim_offset_mm[c] = d.In(rg.camera_aim_offset_mm, s + 4);
    CameraOffset& off = o->camera_offsets[c];
    off.axis_turn_rad = DegToRad(v->camera_off_axis_deg[c]) * axis;
    off.roll_deg = v->camera_roll_deg[c];
    off.aim_offset_mm = v->camera_aim_offset_mm[c] * d.UnitVector(s + 5);
  }
}

bool RigSeesTarget(const SynthRecordingOptions& o) {
  try {
    const SynthScene scene = MakeSynthScene(o);
    MakeTargetPoses(scene.rig, o.target, scene.reference_target_pose, o.target_poses);
    return true;
  } catch (const Error&) {
    return false;
  }
}

}  // namespace

const ScenarioRanges& DefaultScenarioRanges() {
  static const ScenarioRanges ranges;
  return ranges;
}

void ScenarioDrawOptions::Check() const {
  if (width < 160 || height < 96 || width > 4096 || height > 4096)
    throw MakeError("scenario: image size ", width, "x", height, " out of range");
  if (!(wingbeats >= 1 && wingbeats <= 100)) throw Error("scenario: wingbeats must be in [1, 100]");
  if (target_poses < 4 || target_poses > 100) throw Error("scenario: target poses must be in [4, 100]");
}

RandomScenario DrawScenario(uint64_t seed, const ScenarioDrawOptions& options) {
  options.Check();
  const ScenarioRanges& rg = DefaultScenarioRanges();
  const Draws d(seed);
  RandomScenario sc;
  sc.seed = seed;
  ScenarioValues& v = sc.values;
  SynthRecordingOptions& o = sc.recording;
  o.seed = MixSeed(seed, 0x5eed);
  o.width = options.width;
  o.height = options.height;
  o.name = "scenario " + std::to_string(seed);

  Preset p;
  p.name = o.name;
  p.morphology = EncarsiaMorphology();
  p.appearance = EncarsiaAppearance();
  v.wing_length_mm = d.In(rg.wing_length_mm, kWingLength);
  v.aspect_ratio = d.In(rg.aspect_ratio, kAspect);
  const double r = v.wing_length_mm, s = r / p.morphology.wing.WingLength();
  v.planform = d.Chance(0.5, kPlanform) ? "elliptic" : "paddle";
  const double area = r * r / v.aspect_ratio;
  p.morphology.wing = v.planform == "paddle" ? PaddlePlanform(r, area) : EllipticPlanform(r, area);
  v.body_length_factor = d.In(rg.body_length_factor, kBodyLength);
  v.body_width_factor = d.In(rg.body_width_factor, kBodyWidth);
  v.hinge_distance_factor = d.In(rg.hinge_distance_factor, kHinge);
  ScaleBody(s, v.body_length_factor, v.body_width_factor, v.hinge_distance_factor, &p.morphology,
            &p.appearance);
  p.morphology.name = o.name;
  p.morphology.body.Check(o.name + " morphology");
  DrawAppearance(d, rg, p.morphology.wing, &v, &p.appearance);
  if (v.planform == "elliptic") p.appearance.hair_start = 0.15;
  DrawKinematics(d, rg, r, &v, &p.kinematics);
  DrawImaging(d, rg, &v, &o.imaging);
  v.defocus_px_per_mm = o.defocus_px_per_mm = d.In(rg.defocus_px_per_mm, kDefocus);
  o.focus_offset_mm = 0.3 * d.Uniform01(kFocus) * d.UnitVector(kFocus + 1);
  o.custom_preset = p;
  // The start phase lies in [−0.3, −0.05]: the first wingbeat is complete, and the record
  // ends 0.5–0.75 wingbeats after the last.
  o.wingbeats = options.wingbeats + 0.8;

  // The field of view grows with the insect (a lab picks the magnification), and with a smaller
  // image the same field is seen at a coarser pixel; the target scales with the field, its
  // pattern in pixels with the image.
  v.pixel_size_mm = 0.008 * std::sqrt(s) * (0.9 + 0.2 * d.Uniform01(kPixel)) * (896.0 / options.width);
  o.pixel_size_mm = v.pixel_size_mm;
  const double image_scale = options.width / 896.0;
  const double target_scale = v.pixel_size_mm / 0.008 * image_scale;
  o.target.pitch_mm *= target_scale;
  o.target_poses.position_jitter_mm *= target_scale;
  o.target_poses.margin_px *= image_scale;
  o.target_poses.min_feature_spacing_px *= image_scale;
  o.target_poses.num_poses = options.target_poses;
  o.target_poses.seed = MixSeed(seed, kTargetSeed);
  for (int attempt = 0;; ++attempt) {
    DrawRig(d, rg, attempt, &v, &o);
    if (RigSeesTarget(o)) break;
    if (attempt == 49)
      throw MakeError("scenario ", seed, ": no rig draw lets every camera see the target");
  }
  o.custom_preset->description = v.Summary();
  o.Check();
  return sc;
}

nlohmann::json ScenarioValues::ToJson() const {
  auto three = [](const double* a) { return nlohmann::json::array({a[0], a[1], a[2]}); };
  return {{"kinematics", kinematics},
          {"planform", planform},
          {"image_formation", ImageFormationName(formation)},
          {"bit_depth", bit_depth},
          {"led_dn", led_dn},
          {"vignetting", vignetting},
          {"flicker", flicker},
          {"noise_dn", noise_dn},
          {"blur_px", blur_px},
          {"defocus_px_per_mm", defocus_px_per_mm},
          {"dust_spots", dust_spots},
          {"pixel_gain_std", pixel_gain_std},
          {"column_offset_dn", column_offset_dn},
          {"membrane_contrast", membrane_contrast},
          {"body_transmittance", body_transmittance},
          {"hair_brim_R", hair_brim_r},
          {"hair_spacing_mm", hair_spacing_mm},
          {"wing_length_mm", wing_length_mm},
          {"body_length_factor", body_length_factor},
          {"body_width_factor", body_width_factor},
          {"hinge_distance_factor", hinge_distance_factor},
          {"aspect_ratio", aspect_ratio},
          {"pixel_size_mm", pixel_size_mm},
          {"camera_off_axis_deg", three(camera_off_axis_deg)},
          {"camera_roll_deg", three(camera_roll_deg)},
          {"camera_aim_offset_mm", three(camera_aim_offset_mm)},
          {"yaw_deg", yaw_deg},
          {"body_angle_deg", body_angle_deg},
          {"roll_deg", roll_deg},
          {"yaw_rate_deg_s", yaw_rate_deg_s},
          {"advance_ratio", advance_ratio},
          {"frequency_hz", frequency_hz},
          {"stroke_plane_deg", stroke_plane_deg},
          {"start_phase", start_phase},
          {"left_phi_offset_deg", left_phi_offset_deg},
          {"left_amplitude_ratio", left_amplitude_ratio},
          {"left_theta_offset_deg", left_theta_offset_deg},
          {"left_psi_offset_deg", left_psi_offset_deg}};
}

std::string ScenarioValues::Summary() const {
  const double off = std::max({camera_off_axis_deg[0], camera_off_axis_deg[1], camera_off_axis_deg[2]});
  double roll = 0;
  for (double x : camera_roll_deg) roll = std::max(roll, std::abs(x));
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "%s, %s R %.2f mm, %s, %d-bit, LED %.0f DN, noise %.1f DN, blur %.1f px, "
                "body T %.2f, membrane %.0f %%, brim %.2f R, cameras <= %.0f deg off, <= %.0f deg roll",
                kinematics.c_str(), planform.c_str(), wing_length_mm, ImageFormationName(formation),
                bit_depth, led_dn, noise_dn, blur_px, body_transmittance, 100 * membrane_contrast,
                hair_brim_r, off, roll);
  return buf;
}

BenchmarkSet BenchmarkSetFromName(const std::string& name) {
  if (name == "dev") return BenchmarkSet::kDev;
  if (name == "test") return BenchmarkSet::kTest;
  throw MakeError("benchmark: unknown set '", name, "' (expected dev or test)");
}

std::vector<uint64_t> BenchmarkSeeds(BenchmarkSet set) {
  std::vector<uint64_t> seeds;
  const uint64_t first = set == BenchmarkSet::kDev ? 1000 : 2000;
  const int count = set == BenchmarkSet::kDev ? 100 : 16;
  for (int i = 0; i < count; ++i) seeds.push_back(first + i);
  return seeds;
}

std::vector<uint64_t> QuickSeeds() { return {1095, 1021}; }

}  // namespace wingbeat::synth
