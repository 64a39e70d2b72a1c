#include "synth/target_renderer.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <random>

#include <nlohmann/json.hpp>

#include "core/conventions.h"
#include "core/error.h"
#include "core/image_file.h"
#include "core/json_io.h"
#include "synth/raster.h"

namespace wingbeat::synth {
namespace {

// Dark features as polygons in the target plane (x, y), finely subdivided so lens distortion
// bends their projected edges correctly.
std::vector<std::vector<Eigen::Vector2d>> DarkPolygons(const TargetSpec& s) {
  std::vector<std::vector<Eigen::Vector2d>> out;
  const double p = s.pitch_mm;
  if (s.type == TargetType::kChessboard) {
    const int sub = 4;
    for (int b = -1; b < s.rows; ++b) {
      for (int a = -1; a < s.cols; ++a) {
        if (((a + b) % 2 + 2) % 2 != 0) continue;
        const Eigen::Vector2d c[4] = {{a * p, b * p}, {(a + 1) * p, b * p},
                                      {(a + 1) * p, (b + 1) * p}, {a * p, (b + 1) * p}};
        std::vector<Eigen::Vector2d> poly;
        for (int e = 0; e < 4; ++e)
          for (int k = 0; k < sub; ++k) poly.push_back(c[e] + (c[(e + 1) % 4] - c[e]) * k / sub);
        out.push_back(poly);
      }
    }
  } else {
    const double r = 0.5 * s.circle_diameter * p;
    const int nv = 64;
    for (const Eigen::Vector3d& f : s.FeaturePoints()) {
      std::vector<Eigen::Vector2d> poly;
      for (int k = 0; k < nv; ++k) {
        const double a = 2 * kPi * k / nv;
        poly.emplace_back(f.x() + r * std::cos(a), f.y() + r * std::sin(a));
      }
      out.push_back(poly);
    }
  }
  return out;
}

Eigen::Matrix3d RotationAbout(const Eigen::Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

}  // namespace

const char* TargetTypeName(TargetType type) {
  switch (type) {
    case TargetType::kChessboard: return "chessboard";
    case TargetType::kCirclesSymmetric: return "circles_symmetric";
    case TargetType::kCirclesAsymmetric: return "circles_asymmetric";
  }
  return "chessboard";
}

TargetType TargetTypeFromName(const std::string& name) {
  if (name == "chessboard") return TargetType::kChessboard;
  if (name == "circles_symmetric" || name == "circles") return TargetType::kCirclesSymmetric;
  if (name == "circles_asymmetric") return TargetType::kCirclesAsymmetric;
  throw MakeError("unknown target type '", name,
                  "' (expected chessboard, circles_symmetric or circles_asymmetric)");
}

void TargetSpec::Check() const {
  if (rows < 2 || cols < 2 || rows > 100 || cols > 100)
    throw MakeError("target: rows and cols must be in [2, 100], got ", rows, " x ", cols);
  if (!(pitch_mm > 0)) throw Error("target: pitch must be positive");
  if (!(circle_diameter > 0 && circle_diameter < 1))
    throw Error("target: circle diameter must be a fraction of the pitch in (0, 1)");
  if (!(dark_transmittance >= 0 && dark_transmittance < 1))
    throw Error("target: dark transmittance must be in [0, 1)");
}

std::vector<Eigen::Vector3d> TargetSpec::FeaturePoints() const {
  std::vector<Eigen::Vector3d> pts;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      // OpenCV's asymmetric grid: every other row shifted by one pitch, columns 2 pitches apart.
      const double x = type == TargetType::kCirclesAsymmetric ? (2 * c + r % 2) * pitch_mm
                                                              : c * pitch_mm;
      pts.emplace_back(x, r * pitch_mm, 0.0);
    }
  return pts;
}

Eigen::Vector3d TargetSpec::Centre() const {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  const auto pts = FeaturePoints();
  for (const auto& p : pts) c += p / static_cast<double>(pts.size());
  return c;
}

std::vector<Eigen::Vector3d> TargetSpec::Outline() const {
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (const auto& p : FeaturePoints()) {
    x0 = std::min(x0, p.x());
    x1 = std::max(x1, p.x());
    y0 = std::min(y0, p.y());
    y1 = std::max(y1, p.y());
  }
  // Chessboard: the border squares; circles: one radius plus a quiet zone, one pitch in all.
  const double m = pitch_mm;
  return {{x0 - m, y0 - m, 0}, {x1 + m, y0 - m, 0}, {x1 + m, y1 + m, 0}, {x0 - m, y1 + m, 0}};
}

Rigid3d ReferenceTargetPose(const Eigen::Vector3d& normal_W, const Eigen::Vector3d& up_W) {
  const Eigen::Vector3d n = normal_W.normalized(), up = up_W.normalized();
  const Eigen::Vector3d axis = up.cross(n);
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  if (axis.norm() > 1e-12) r = RotationAbout(axis, std::acos(std::clamp(up.dot(n), -1.0, 1.0)));
  // The level target has x, y, z = W's axes only when up is W's Z; otherwise start from the
  // minimal rotation taking Z to up.
  const Eigen::Matrix3d level =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), up).toRotationMatrix();
  return Rigid3d(Eigen::Matrix3d(r * level), Eigen::Vector3d::Zero());
}

std::optional<Rigid3d> ColourFrameFromTarget(const TargetSpec& spec) {
  if (spec.type != TargetType::kChessboard || spec.cols % 2 == spec.rows % 2) return std::nullopt;
  // Square (0, 0) is dark (DarkPolygons); the other dark corner square ends the x side when cols
  // is even, the y side when rows is even. Turning by 180° about the other in-plane axis moves
  // the origin there and reverses the axis along that side and z.
  const double p = spec.pitch_mm;
  if (spec.cols % 2 == 0)
    return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitY())),
                   Eigen::Vector3d((spec.cols - 1) * p, 0, 0));
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX())),
                 Eigen::Vector3d(0, (spec.rows - 1) * p, 0));
}

void TargetPoseOptions::Check() const {
  if (num_poses < 1 || num_poses > 100) throw Error("target poses: count must be in [1, 100]");
  if (!(max_view_angle_deg > 0 && max_view_angle_deg < 90))
    throw Error("target poses: maximum view angle must be in (0, 90)°");
}

bool CameraSeesTarget(const Camera& camera, const TargetSpec& spec,
                      const Rigid3d& world_from_target, const TargetPoseOptions& options) {
  // The front side faces the camera with the target's z pointing away from it (OpenCV's
  // convention), so detected corner orders are proper, unmirrored correspondences.
  const Eigen::Vector3d front = -world_from_target.RotationMatrix().col(2);
  const Eigen::Vector3d c = world_from_target * spec.Centre();
  const Eigen::Vector3d to_cam = (camera.CenterInWorld() - c).normalized();
  if (front.dot(to_cam) < std::cos(DegToRad(options.max_view_angle_deg))) return false;
  // Squares squeezed too thin (strong foreshortening along one direction) defeat corner
  // detectors: require a minimum image spacing of neighbouring features.
  const auto f = spec.FeaturePoints();
  const Eigen::Vector2d p00 = camera.Project(world_from_target * f[0]);
  const double dx = (camera.Project(world_from_target * f[1]) - p00).norm();
  const double dy = (camera.Project(world_from_target * f[spec.cols]) - p00).norm();
  if (std::min(dx, dy) < options.min_feature_spacing_px) return false;
  for (const auto& p : spec.Outline()) {
    const Eigen::Vector3d pw = world_from_target * p;
    if (camera.Depth(pw) <= 0) return false;
    const Eigen::Vector2d px = camera.Project(pw);
    if (px.x() < options.margin_px || px.y() < options.margin_px ||
        px.x() > camera.width - 1 - options.margin_px ||
        px.y() > camera.height - 1 - options.margin_px)
      return false;
  }
  return true;
}

std::vector<Rigid3d> MakeTargetPoses(const CameraRig& rig, const TargetSpec& spec,
                                     const Rigid3d& reference, const TargetPoseOptions& options) {
  spec.Check();
  options.Check();
  for (const Camera& cam : rig.cameras)
    if (!CameraSeesTarget(cam, spec, reference, options))
      throw MakeError("calibration target: the reference pose is not fully seen by ", cam.name,
                      " (image ", cam.width, "x", cam.height,
                      "); use a larger image or a smaller target");
  std::vector<Rigid3d> poses = {reference};
  const Eigen::Vector3d centre = reference * spec.Centre();
  const int nc = static_cast<int>(rig.cameras.size());
  // Groups of cameras to aim at: all, then each pair.
  std::vector<std::vector<int>> groups = {{}};
  for (int i = 0; i < nc; ++i) groups[0].push_back(i);
  for (int i = 0; i < nc; ++i)
    for (int j = i + 1; j < nc; ++j) groups.push_back({i, j});
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  const Eigen::Vector3d ref_x = reference.RotationMatrix().col(0);
  for (int i = 1; i < options.num_poses; ++i) {
    const auto& group = groups[i % groups.size()];
    Eigen::Vector3d aim = Eigen::Vector3d::Zero();
    for (int g : group) aim += (rig.cameras[g].CenterInWorld() - centre).normalized();
    aim.normalize();
    bool found = false;
    for (int attempt = 0; attempt < 500 && !found; ++attempt) {
      const double scale = attempt < 250 ? 1.0 : 0.5;  // shrink the jitter if it keeps failing
      Eigen::Vector3d tilt_axis = aim.cross(Eigen::Vector3d(uni(rng), uni(rng), uni(rng)));
      Eigen::Vector3d n = aim;
      if (tilt_axis.norm() > 1e-9)
        n = RotationAbout(tilt_axis, scale * DegToRad(options.tilt_jitter_deg) * std::abs(uni(rng))) * aim;
      n = -n;  // z points away from the cameras it faces
      Eigen::Vector3d x = ref_x - n * n.dot(ref_x);
      if (x.norm() < 1e-6) x = n.unitOrthogonal();
      x = RotationAbout(n, scale * DegToRad(options.spin_jitter_deg) * uni(rng)) * x.normalized();
      Eigen::Matrix3d r;
      r.col(0) = x;
      r.col(1) = n.cross(x);
      r.col(2) = n;
      const Eigen::Vector3d c =
          centre + scale * options.position_jitter_mm * Eigen::Vector3d(uni(rng), uni(rng), uni(rng));
      const Rigid3d pose(r, c - r * spec.Centre());
      int seen = 0;
      for (const Camera& cam : rig.cameras) seen += CameraSeesTarget(cam, spec, pose, options);
      if (seen >= 2) {
        poses.push_back(pose);
        found = true;
      }
    }
    if (!found)
      throw MakeError("calibration target: could not place pose ", i,
                      " so that two cameras see it; use a larger image or a smaller target");
  }
  return poses;
}

cv::Mat RenderTarget(const Camera& camera, const TargetSpec& spec,
                     const Rigid3d& world_from_target, const ImagingOptions& imaging,
                     uint64_t seed, cv::Mat* signal) {
  std::vector<std::vector<Eigen::Vector2d>> polys;
  double u0 = 1e300, v0 = 1e300, u1 = -1e300, v1 = -1e300;
  for (const auto& poly : DarkPolygons(spec)) {
    std::vector<Eigen::Vector2d> px;
    for (const auto& p : poly) {
      const Eigen::Vector3d pw = world_from_target * Eigen::Vector3d(p.x(), p.y(), 0);
      if (camera.Depth(pw) <= 0) break;
      px.push_back(camera.Project(pw));
      u0 = std::min(u0, px.back().x());
      u1 = std::max(u1, px.back().x());
      v0 = std::min(v0, px.back().y());
      v1 = std::max(v1, px.back().y());
    }
    if (px.size() == poly.size()) polys.push_back(std::move(px));
  }
  cv::Mat t;
  cv::Rect roi;
  if (!polys.empty() && u1 > -1e6 && v1 > -1e6 && u0 < 1e6 && v0 < 1e6) {
    const int m = static_cast<int>(std::ceil(3.5 * imaging.blur_sigma_px)) + 3;
    roi = cv::Rect(cv::Point(static_cast<int>(std::floor(u0)) - m, static_cast<int>(std::floor(v0)) - m),
                   cv::Point(static_cast<int>(std::ceil(u1)) + m, static_cast<int>(std::ceil(v1)) + m)) &
          cv::Rect(0, 0, camera.width, camera.height);
  }
  if (!roi.empty()) {
    CoverageRaster raster;
    raster.Reset(roi);
    for (const auto& p : polys) raster.AddPolygon(p, 1.0f);
    raster.Resolve(&t);
    const float k = static_cast<float>(1.0 - spec.dark_transmittance);
    for (int y = 0; y < t.rows; ++y) {
      float* row = t.ptr<float>(y);
      for (int x = 0; x < t.cols; ++x) row[x] = 1.0f - std::clamp(row[x], 0.0f, 1.0f) * k;
    }
    BlurTransmittance(&t, imaging.blur_sigma_px);
  }
  const Backlight light = MakeBacklight(camera.width, camera.height, camera.intrinsics[kCx],
                                        camera.intrinsics[kCy], imaging, MixSeed(seed, 1));
  return ComposeFrame(camera.width, camera.height, light, t, roi, imaging, MixSeed(seed, 2),
                      signal, SensorSeed(camera.name));
}

int WriteCalibrationImages(const std::filesystem::path& dir, const CameraRig& rig,
                           const TargetSpec& spec, const std::vector<Rigid3d>& poses,
                           const TargetPoseOptions& pose_options, const ImagingOptions& imaging,
                           const Eigen::Vector3d& gravity_W, uint64_t seed,
                           const Progress& progress) {
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  nlohmann::json cams = nlohmann::json::array();
  for (const Camera& c : rig.cameras) {
    fs::create_directories(dir / c.name);
    cams.push_back({{"name", c.name},
                    {"folder", c.name},
                    {"nominal_focal_px", std::round(0.5 * (c.intrinsics[kFx] + c.intrinsics[kFy]))}});
  }
  std::vector<std::string> names;
  for (size_t i = 0; i < poses.size(); ++i) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "pose_%02zu.png", i);
    names.push_back(buf);
  }
  const int nc = static_cast<int>(rig.cameras.size());
  const int jobs = static_cast<int>(poses.size()) * nc;
  std::atomic<int> written{0}, done{0};
  bool failed = false;
  std::string failure;
#pragma omp parallel for schedule(dynamic)
  for (int job = 0; job < jobs; ++job) {
    const size_t pi = job / nc;
    const Camera& cam = rig.cameras[job % nc];
    if (CameraSeesTarget(cam, spec, poses[pi], pose_options)) {
      const cv::Mat img = RenderTarget(cam, spec, poses[pi], imaging,
                                       MixSeed(seed, 0x7a26e7, pi, job % nc));
      try {
        WriteImageFile(dir / cam.name / names[pi], img);
      } catch (const Error& e) {
#pragma omp critical(wingbeat_synth_target_fail)
        {
          failed = true;
          failure = e.what();
        }
      }
      ++written;
    }
    const int d = ++done;
#pragma omp critical(wingbeat_synth_target_progress)
    progress.Report(d, jobs, "calibration images");
  }
  if (failed) throw Error(failure);
  // Gravity in the first camera's frame: unambiguous, unlike the reference board's own frame,
  // whose labelling a symmetric board fixes only up to a 180° turn (calib/target.h).
  const Eigen::Vector3d g_cam = rig.cameras.front().cam_from_world.rotation * gravity_W.normalized();
  nlohmann::json j = {
      {"format", "wingbeat-calibration-images"},
      {"version", 1},
      {"conventions", kConventionsVersion},
      {"target",
       {{"type", TargetTypeName(spec.type)},
        {"rows", spec.rows},
        {"cols", spec.cols},
        {"pitch_mm", spec.pitch_mm}}},
      {"cameras", cams},
      {"poses", names},
      {"gravity", {{"frame", rig.cameras.front().name}, {"direction", Vec3ToJson(g_cam)}}},
      {"note", "synthetic: rendered by wingbeat synth; a missing image = the camera did not "
               "see that pose"}};
  if (spec.type != TargetType::kChessboard)
    j["target"]["circle_diameter_mm"] = spec.circle_diameter * spec.pitch_mm;
  WriteJsonFile(dir / "calibration_images.json", j);
  return written;
}

}  // namespace wingbeat::synth
