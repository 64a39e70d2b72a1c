#include "synth/insect_renderer.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat::synth {
namespace {

// Slope of the §6 bending profile, d'(ξ).
double BendingSlope(double xi, double wing_length, double d_max) {
  const double knee = 0.3 * wing_length;
  if (xi <= knee) return d_max * 2.0 / knee * (1.0 - xi / knee);
  return -d_max * 2.0 * (xi - knee) / (0.49 * wing_length * wing_length);
}

// η of the hindwing boundary (§6b) at a station, held within the station's chord.
template <typename Station>
double BoundaryEta(const HindwingFold<double>& fold, const Station& s) {
  Eigen::Vector2d l, n;
  HindwingBoundaryAxes(fold.a, fold.b, &l, &n);  // n_η > 0: the boundary is not along a chord
  const double eta = fold.a.y() - (s.xi - fold.a.x()) * n.x() / n.y();
  return std::clamp(eta, s.eta_lo, s.eta_hi);
}

double Hash01(uint64_t i) {
  return static_cast<double>(MixSeed(0x5eed, i) >> 11) / static_cast<double>(1ull << 53);
}

}  // namespace

const char* ImageFormationName(ImageFormation f) {
  return f == ImageFormation::kLayered ? "layered" : "saturating";
}

void InsectAppearance::Check() const {
  auto unit = [](double v, const char* what) {
    if (!(v > 0 && v <= 1)) throw MakeError("insect appearance: ", what, " must be in (0, 1]");
  };
  unit(body_transmittance, "body transmittance");
  unit(membrane_transmittance, "membrane transmittance");
  unit(membrane_min_transmittance, "membrane minimum transmittance");
  unit(vein_transmittance, "vein transmittance");
  unit(hair_transmittance, "hair transmittance");
  if (membrane_min_transmittance > membrane_transmittance)
    throw Error("insect appearance: membrane minimum transmittance exceeds the face-on value");
  if (!(hair_spacing_mm > 0) || !(hair_diameter_mm > 0) || hair_length_leading_mm < 0 ||
      hair_length_trailing_mm < 0 || !(vein_width_mm > 0))
    throw Error("insect appearance: hair and vein sizes must be positive");
  if (formation == ImageFormation::kSaturating) {
    if (!(membrane_max_darkening > 1 - membrane_transmittance && membrane_max_darkening < 1))
      throw Error("insect appearance: the membrane's maximum darkening must lie between its "
                  "face-on darkening and 1");
    if (!(hair_line_opacity > 0 && hair_line_opacity < 1) || !(hair_jitter_deg >= 0 && hair_jitter_deg <= 45))
      throw Error("insect appearance: hair line opacity must be in (0, 1), jitter in [0, 45] deg");
  }
  if (ellipsoid_outline_vertices < 8 || span_stations < 4)
    throw Error("insect appearance: too few outline vertices or span stations");
  for (const auto& a : appendages)
    if (a.points_b.size() < 2 || !(a.radius_mm > 0))
      throw MakeError("insect appearance: appendage '", a.name,
                      "' needs ≥ 2 points and a positive radius");
}

nlohmann::json InsectAppearance::ToJson() const {
  nlohmann::json apps = nlohmann::json::array();
  for (const auto& a : appendages) {
    nlohmann::json pts = nlohmann::json::array();
    for (const auto& p : a.points_b) pts.push_back(Vec3ToJson(p));
    apps.push_back({{"name", a.name}, {"points_b", pts}, {"radius_mm", a.radius_mm}});
  }
  return {{"formation", ImageFormationName(formation)},
          {"membrane_max_darkening", membrane_max_darkening},
          {"hair_line_opacity", hair_line_opacity},
          {"hair_jitter_deg", hair_jitter_deg},
          {"body_transmittance", body_transmittance},
          {"membrane_transmittance", membrane_transmittance},
          {"membrane_min_transmittance", membrane_min_transmittance},
          {"vein", {{"width_mm", vein_width_mm}, {"extent_R", vein_extent},
                    {"transmittance", vein_transmittance}}},
          {"marginal_hairs",
           {{"enabled", draw_hairs},
            {"length_trailing_mm", hair_length_trailing_mm},
            {"length_leading_mm", hair_length_leading_mm},
            {"spacing_mm", hair_spacing_mm},
            {"diameter_mm", hair_diameter_mm},
            {"transmittance", hair_transmittance},
            {"start_R", hair_start}}},
          {"appendages", apps}};
}

// ---------------------------------------------------------------------------------------------
void InsectRenderer::Projected::Add(const Eigen::Vector2d* p, int n, float w, uint8_t l) {
  begin.push_back(static_cast<int>(points.size()));
  points.insert(points.end(), p, p + n);
  weight.push_back(w);
  layer.push_back(l);
}

void InsectRenderer::Projected::AddSegment(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                           double width_px, float w, uint8_t l,
                                           double extend_px) {
  Eigen::Vector2d d = b - a;
  const double len = d.norm();
  if (!(len > 1e-9)) return;
  d /= len;
  const Eigen::Vector2d n(-d.y() * 0.5 * width_px, d.x() * 0.5 * width_px);
  const Eigen::Vector2d a2 = a - extend_px * d, b2 = b + extend_px * d;
  const Eigen::Vector2d quad[4] = {a2 + n, b2 + n, b2 - n, a2 - n};
  Add(quad, 4, w, l);
}

namespace {

// Length and direction of the marginal hair rooted where the outline's outward normal is
// `out` (long at the hind margin and tip, short along the leading edge, leaning distally).
double HairLength(const InsectAppearance& ap, const Eigen::Vector2d& out) {
  const double w = std::clamp(0.5 + 0.5 * out.y() + 0.5 * std::max(out.x(), 0.0), 0.0, 1.0);
  return ap.hair_length_leading_mm + (ap.hair_length_trailing_mm - ap.hair_length_leading_mm) * w;
}
Eigen::Vector2d HairDirection(const InsectAppearance& ap, const Eigen::Vector2d& out) {
  return (out + ap.hair_distal_lean * Eigen::Vector2d(1, 0)).normalized();
}

// The membrane inside a planform that includes the hair brim: each outline vertex moved back
// along its hair by the hair's length (ramped in over 0.1 R beyond the hairless stalk).
}  // namespace

Planform MembranePlanform(const Planform& planform, const InsectAppearance& ap) {
  const auto& o = planform.outline();
  const int n = static_cast<int>(o.size());
  const double r = planform.WingLength();
  std::vector<Eigen::Vector2d> inner(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d t0 = (o[i] - o[(i + n - 1) % n]).normalized();
    const Eigen::Vector2d t1 = (o[(i + 1) % n] - o[i]).normalized();
    const Eigen::Vector2d out = Eigen::Vector2d(t0.y() + t1.y(), -t0.x() - t1.x()).normalized();
    const double ramp = std::clamp((o[i].x() / r - ap.hair_start) / 0.1, 0.0, 1.0);
    inner[i] = o[i] - ramp * HairLength(ap, out) * HairDirection(ap, out);
  }
  return Planform(inner, "membrane inside the hair brim");
}

InsectRenderer::InsectRenderer(Morphology morphology, InsectAppearance appearance,
                               ImagingOptions imaging)
    : morphology_(std::move(morphology)),
      appearance_(std::move(appearance)),
      imaging_(imaging) {
  appearance_.Check();
  imaging_.Check();
  const double r = morphology_.wing.WingLength();
  if (!(r > 0)) throw Error("insect renderer: the morphology has no wing planform");
  // The morphology's planform is the membrane plus the brim of marginal hairs, as the seed's
  // model wing (§2.2: "the hairs that line the wing are modeled as an extension of the
  // membranous wing"). With hairs drawn, the membrane is that planform inset along each
  // hair's direction by the hair's length, so the hair tips reach the planform's outline.
  const Planform membrane = appearance_.draw_hairs ? MembranePlanform(morphology_.wing, appearance_)
                                                   : morphology_.wing;
  const Planform& wing = membrane;
  // Span stations: every outline vertex ξ plus a uniform grid. Because bending depends on ξ
  // only, the surface is straight along η at each station, so strips between stations are
  // exact for planforms whose every station cuts one chord interval.
  std::vector<double> xs;
  // With a hindwing boundary (§6b), also where it crosses the outline: between stations the
  // boundary then cuts every chord or none, so the strips split exactly into fore- and hindwing.
  const auto& h = morphology_.hindwing_boundary;
  for (const auto& p : h ? OutlineSplitAtHindwingBoundary(wing.outline(), *h) : wing.outline())
    xs.push_back(p.x());
  for (int i = 0; i <= appearance_.span_stations; ++i)
    xs.push_back(r * i / appearance_.span_stations);
  const double eps = 1e-6 * r;
  for (double& x : xs) x = std::clamp(x, eps, r - eps);
  std::sort(xs.begin(), xs.end());
  xs.erase(std::unique(xs.begin(), xs.end(), [&](double a, double b) { return b - a < eps; }),
           xs.end());
  for (double x : xs) {
    double lo, hi;
    if (wing.ChordAt(x, &lo, &hi)) stations_.push_back({x, lo, hi});
  }
  if (stations_.size() < 2) throw Error("insect renderer: the planform has no span extent");

  // Marginal hairs at even spacing along the outline beyond the stalk, pointing outward (the
  // outline is counter-clockwise, so outward is to the right of each edge) and leaning distally.
  const auto& o = wing.outline();
  const int n = static_cast<int>(o.size());
  double carry = 0;
  uint64_t index = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d a = o[i], b = o[(i + 1) % n];
    const double len = (b - a).norm();
    if (len <= 0) continue;
    const Eigen::Vector2d t = (b - a) / len;
    const Eigen::Vector2d out(t.y(), -t.x());
    for (double s = carry; s < len; s += appearance_.hair_spacing_mm) {
      const Eigen::Vector2d root = a + s * t;
      ++index;
      if (root.x() < appearance_.hair_start * r) continue;
      Eigen::Vector2d dir = HairDirection(appearance_, out);
      if (appearance_.formation == ImageFormation::kSaturating) {
        const double a = DegToRad(appearance_.hair_jitter_deg) * (2 * Hash01(index ^ 0xa11e) - 1);
        dir = Eigen::Rotation2Dd(a) * dir;
      }
      const double ramp = std::clamp((root.x() / r - appearance_.hair_start) / 0.1, 0.0, 1.0);
      // Natural variation (deterministic) around the length that reaches the planform's edge.
      const double length = ramp * HairLength(appearance_, out) * (0.85 + 0.3 * Hash01(index));
      hairs_.push_back({root, root + length * dir});
    }
    carry = appearance_.hair_spacing_mm - std::fmod(len - carry, appearance_.hair_spacing_mm);
    if (carry >= appearance_.hair_spacing_mm) carry = 0;
  }
}

void InsectRenderer::SetDefocus(const Eigen::Vector3d& focus_point_W, double px_per_mm) {
  if (!(px_per_mm >= 0 && px_per_mm < 100) || !focus_point_W.allFinite())
    throw Error("insect renderer: defocus must be in [0, 100) px per mm at a finite focus point");
  focus_point_W_ = focus_point_W;
  defocus_px_per_mm_ = px_per_mm;
}

double InsectRenderer::BlurSigmaPx(const Camera& camera,
                                   const std::vector<InsectState>& instants) const {
  const double optical = imaging_.blur_sigma_px;
  if (defocus_px_per_mm_ <= 0 || instants.empty()) return optical;
  const double dz = camera.Depth(instants[0].world_from_body.translation) - camera.Depth(focus_point_W_);
  return std::hypot(optical, defocus_px_per_mm_ * dz);
}

std::vector<InsectState> InsectRenderer::ExposureInstants(const KinematicsModel& model,
                                                          double time_s) const {
  std::vector<InsectState> out;
  const int k = imaging_.shutter_s > 0 ? imaging_.motion_blur_samples : 1;
  for (int i = 0; i < k; ++i) {
    const double t = time_s + imaging_.shutter_s * ((i + 0.5) / k - 0.5);
    out.push_back(model.Evaluate(t, morphology_));
  }
  return out;
}

// Membrane strips between the span stations; optical density grows with the obliquity of the
// local surface.
void InsectRenderer::ProjectMembrane(const Camera& camera, const WingState& wing,
                                     const std::vector<Eigen::Vector3d>& le3,
                                     const std::vector<Eigen::Vector3d>& te3,
                                     const std::vector<Eigen::Vector2d>& le,
                                     const std::vector<Eigen::Vector2d>& te,
                                     Projected* out) const {
  const InsectAppearance& ap = appearance_;
  const double r = morphology_.wing.WingLength();
  const Eigen::Vector3d eye = camera.CenterInWorld();
  const int ns = static_cast<int>(stations_.size());
  const double d_face = -std::log(ap.membrane_transmittance);
  const double cos_min = std::log(ap.membrane_transmittance) / std::log(ap.membrane_min_transmittance);
  auto density_of = [&](const Eigen::Vector3d& normal, const Eigen::Vector3d& mid) {
    const double c = std::abs(normal.dot((mid - eye).normalized()));
    float density = static_cast<float>(d_face / std::max(c, cos_min));
    if (ap.formation == ImageFormation::kSaturating) {
      const double d_max = ap.membrane_max_darkening;
      const double k = -std::log(1.0 - (1.0 - ap.membrane_transmittance) / d_max);
      const double dark = d_max * (1.0 - std::exp(-k / std::max(c, 1e-3)));
      density = static_cast<float>(-std::log(1.0 - dark));
    }
    return density;
  };
  // A folded wing (§6b): each strip splits at the boundary into a forewing quad (le → b) and a
  // hindwing quad (b → te) turned by γ, whose normal is the quad's own.
  const bool folded = wing.fold.has_boundary && wing.gamma != 0;
  std::vector<Eigen::Vector3d> crease3(folded ? ns : 0);
  std::vector<Eigen::Vector2d> crease(folded ? ns : 0);
  for (int i = 0; folded && i < ns; ++i) {
    crease3[i] = wing.SurfacePoint(stations_[i].xi, BoundaryEta(wing.fold, stations_[i]), r);
    crease[i] = camera.Project(crease3[i]);
  }
  for (int i = 0; i + 1 < ns; ++i) {
    const double xm = 0.5 * (stations_[i].xi + stations_[i + 1].xi);
    const Eigen::Vector3d normal =
        (wing.axes_W.e_w - BendingSlope(xm, r, wing.d_max_mm) * wing.axes_W.e_r).normalized();
    if (!folded) {
      const Eigen::Vector3d mid = 0.25 * (le3[i] + le3[i + 1] + te3[i] + te3[i + 1]);
      const Eigen::Vector2d quad[4] = {le[i], le[i + 1], te[i + 1], te[i]};
      out->Add(quad, 4, density_of(normal, mid), 1);
      continue;
    }
    const Eigen::Vector3d fore_mid = 0.25 * (le3[i] + le3[i + 1] + crease3[i] + crease3[i + 1]);
    const Eigen::Vector2d fore[4] = {le[i], le[i + 1], crease[i + 1], crease[i]};
    out->Add(fore, 4, density_of(normal, fore_mid), 1);
    const Eigen::Vector3d hind_normal = (te3[i + 1] - crease3[i]).cross(te3[i] - crease3[i + 1]);
    if (!(hind_normal.norm() > 0)) continue;  // no hindwing at these stations
    const Eigen::Vector3d hind_mid = 0.25 * (crease3[i] + crease3[i + 1] + te3[i] + te3[i + 1]);
    const Eigen::Vector2d hind[4] = {crease[i], crease[i + 1], te[i + 1], te[i]};
    out->Add(hind, 4, density_of(hind_normal.normalized(), hind_mid), 1);
  }
}

void InsectRenderer::ProjectWing(const Camera& camera, const WingState& wing,
                                 Projected* out) const {
  const InsectAppearance& ap = appearance_;
  const double r = morphology_.wing.WingLength();
  const int ns = static_cast<int>(stations_.size());
  std::vector<Eigen::Vector3d> le3(ns), te3(ns);
  std::vector<Eigen::Vector2d> le(ns), te(ns);
  for (int i = 0; i < ns; ++i) {
    le3[i] = wing.SurfacePoint(stations_[i].xi, stations_[i].eta_lo, r);
    te3[i] = wing.SurfacePoint(stations_[i].xi, stations_[i].eta_hi, r);
    le[i] = camera.Project(le3[i]);
    te[i] = camera.Project(te3[i]);
  }
  ProjectMembrane(camera, wing, le3, te3, le, te, out);
  if (ap.draw_vein) {
    const float density = static_cast<float>(-std::log(ap.vein_transmittance));
    for (int i = 0; i + 1 < ns && stations_[i].xi < ap.vein_extent * r; ++i) {
      const double w = ap.vein_width_mm * camera.PixelsPerMmAt(le3[i]);
      out->AddSegment(le[i], le[i + 1], w, density, 1, 0.0);
    }
  }
  if (ap.draw_hairs) {
    const bool lines = ap.formation == ImageFormation::kSaturating;
    const float density = static_cast<float>(
        lines ? -std::log(1.0 - ap.hair_line_opacity) : -std::log(ap.hair_transmittance));
    for (const Hair& h : hairs_) {
      const Eigen::Vector3d a = wing.SurfacePoint(h.root.x(), h.root.y(), r);
      const Eigen::Vector3d b = wing.SurfacePoint(h.tip.x(), h.tip.y(), r);
      const double w = lines ? 1.0 : ap.hair_diameter_mm * camera.PixelsPerMmAt(a);
      out->AddSegment(camera.Project(a), camera.Project(b), w, density, 1, 0.0);
    }
  }
}

void InsectRenderer::Project(const Camera& camera, const InsectState& state,
                             Projected* out) const {
  const InsectAppearance& ap = appearance_;
  const Eigen::Vector3d eye = camera.CenterInWorld();
  const Eigen::Matrix3d r_wb = state.world_from_body.RotationMatrix();
  if (ap.draw_body) {
    // Exact silhouette of each ellipsoid: in its unit-sphere coordinates the rim seen from the
    // eye is a circle; map its points back and project (distortion included).
    const int nv = ap.ellipsoid_outline_vertices;
    std::vector<Eigen::Vector2d> poly(nv);
    for (const Ellipsoid& e : morphology_.body.ellipsoids) {
      const Eigen::Vector3d c = state.world_from_body * e.center_b;
      const Eigen::Matrix3d a =
          r_wb * e.body_from_ellipsoid.toRotationMatrix() * e.semi_axes.asDiagonal();
      const Eigen::Vector3d o = a.inverse() * (eye - c);
      const double o2 = o.squaredNorm();
      if (o2 <= 1.0) continue;  // eye inside the ellipsoid
      const Eigen::Vector3d q = o / o2;
      const double rad = std::sqrt(1.0 - 1.0 / o2);
      const Eigen::Vector3d axis = o.normalized();
      Eigen::Vector3d e1 = axis.unitOrthogonal();
      Eigen::Vector3d e2 = axis.cross(e1);
      for (int k = 0; k < nv; ++k) {
        const double ang = 2.0 * kPi * k / nv;
        const Eigen::Vector3d p = q + rad * (std::cos(ang) * e1 + std::sin(ang) * e2);
        poly[k] = camera.Project(c + a * p);
      }
      out->Add(poly.data(), nv, 1.0f, 0);
    }
  }
  if (ap.draw_appendages) {
    for (const Appendage& app : ap.appendages) {
      Eigen::Vector3d prev = state.world_from_body * app.points_b[0];
      Eigen::Vector2d prev_px = camera.Project(prev);
      for (size_t i = 1; i < app.points_b.size(); ++i) {
        const Eigen::Vector3d cur = state.world_from_body * app.points_b[i];
        const Eigen::Vector2d cur_px = camera.Project(cur);
        const double w = 2.0 * app.radius_mm * camera.PixelsPerMmAt(0.5 * (prev + cur));
        out->AddSegment(prev_px, cur_px, w, 1.0f, 0, 0.5 * w);
        prev = cur;
        prev_px = cur_px;
      }
    }
  }
  if (ap.draw_wings)
    for (const WingState& w : state.wings) ProjectWing(camera, w, out);
  out->begin.push_back(static_cast<int>(out->points.size()));
}

cv::Rect InsectRenderer::RenderTransmittance(const Camera& camera,
                                             const std::vector<InsectState>& instants,
                                             cv::Mat* transmittance) const {
  std::vector<Projected> proj(instants.size());
  double u0 = 1e300, v0 = 1e300, u1 = -1e300, v1 = -1e300;
  for (size_t i = 0; i < instants.size(); ++i) {
    Project(camera, instants[i], &proj[i]);
    for (const auto& p : proj[i].points) {
      if (!std::isfinite(p.x()) || !std::isfinite(p.y())) continue;
      u0 = std::min(u0, p.x());
      u1 = std::max(u1, p.x());
      v0 = std::min(v0, p.y());
      v1 = std::max(v1, p.y());
    }
  }
  transmittance->release();
  if (u0 > u1) return {};
  const double sigma = BlurSigmaPx(camera, instants);
  const int margin = static_cast<int>(std::ceil(3.5 * sigma)) + 3;
  const cv::Rect image(0, 0, camera.width, camera.height);
  const double big = 1e7;  // far outside: clamp before converting to int
  const int x0 = static_cast<int>(std::floor(std::clamp(u0, -big, big))) - margin;
  const int y0 = static_cast<int>(std::floor(std::clamp(v0, -big, big))) - margin;
  const int x1 = static_cast<int>(std::ceil(std::clamp(u1, -big, big))) + margin;
  const int y1 = static_cast<int>(std::ceil(std::clamp(v1, -big, big))) + margin;
  if (x1 < 0 || y1 < 0 || x0 >= camera.width || y0 >= camera.height) return {};
  const cv::Rect roi = cv::Rect(cv::Point(x0, y0), cv::Point(x1, y1)) & image;
  if (roi.empty()) return {};

  cv::Mat sum(roi.size(), CV_32F, cv::Scalar(0));
  CoverageRaster body, density;
  cv::Mat cb, dn;
  const float tb = static_cast<float>(appearance_.body_transmittance);
  const float inv_k = 1.0f / static_cast<float>(instants.size());
  for (const Projected& p : proj) {
    body.Reset(roi);
    density.Reset(roi);
    bool any_body = false, any_density = false;
    for (size_t i = 0; i + 1 < p.begin.size(); ++i) {
      const int b = p.begin[i], n = p.begin[i + 1] - b;
      (p.layer[i] == 0 ? body : density).AddPolygon(p.points.data() + b, n, p.weight[i]);
      (p.layer[i] == 0 ? any_body : any_density) = true;
    }
    if (any_body) body.Resolve(&cb);
    if (any_density) density.Resolve(&dn);
    for (int y = 0; y < roi.height; ++y) {
      float* s = sum.ptr<float>(y);
      const float* c = any_body ? cb.ptr<float>(y) : nullptr;
      const float* d = any_density ? dn.ptr<float>(y) : nullptr;
      for (int x = 0; x < roi.width; ++x) {
        float t = 1.0f;
        if (c) t = 1.0f - std::clamp(c[x], 0.0f, 1.0f) * (1.0f - tb);
        if (d && d[x] > 1e-6f) t *= std::exp(-d[x]);
        s[x] += t * inv_k;
      }
    }
  }
  BlurTransmittance(&sum, sigma);
  *transmittance = sum;
  return roi;
}

cv::Mat InsectRenderer::RenderFrame(const Camera& camera, const std::vector<InsectState>& instants,
                                    uint64_t frame_seed, cv::Mat* signal) const {
  cv::Mat t;
  const cv::Rect roi = RenderTransmittance(camera, instants, &t);
  const Backlight light =
      MakeBacklight(camera.width, camera.height, camera.intrinsics[kCx], camera.intrinsics[kCy],
                    imaging_, MixSeed(frame_seed, 1));
  return ComposeFrame(camera.width, camera.height, light, t, roi, imaging_,
                      MixSeed(frame_seed, 2), signal, SensorSeed(camera.name));
}

}  // namespace wingbeat::synth
