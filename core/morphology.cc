#include "core/morphology.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/conventions.h"
#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat {
namespace {

// Insect wing lengths R, mm.
constexpr double kMinWingLengthMm = 0.01, kMaxWingLengthMm = 100;
// A body point or semi-axis beyond this (mm) is another unit or a broken file.
constexpr double kMaxBodySizeMm = 1000;

double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Proper intersection of segments ab and cd (shared endpoints of neighbours excluded by caller).
bool SegmentsIntersect(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                       const Eigen::Vector2d& c, const Eigen::Vector2d& d) {
  const double d1 = Cross(b - a, c - a), d2 = Cross(b - a, d - a);
  const double d3 = Cross(d - c, a - c), d4 = Cross(d - c, b - c);
  return ((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0)) && d1 != 0 && d2 != 0 && d3 != 0 &&
         d4 != 0;
}

// Keeps the part of a polygon with ξ ≥ 0 (Sutherland–Hodgman against one half-plane).
std::vector<Eigen::Vector2d> ClipToPositiveXi(const std::vector<Eigen::Vector2d>& poly) {
  std::vector<Eigen::Vector2d> out;
  const size_t n = poly.size();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& p = poly[i];
    const Eigen::Vector2d& q = poly[(i + 1) % n];
    const bool p_in = p.x() >= 0, q_in = q.x() >= 0;
    if (p_in) out.push_back(p);
    if (p_in != q_in) {
      const double t = p.x() / (p.x() - q.x());
      out.emplace_back(0.0, p.y() + t * (q.y() - p.y()));
    }
  }
  return out;
}

}  // namespace

Planform::Planform(std::vector<Eigen::Vector2d> outline, const std::string& origin)
    : outline_(std::move(outline)) {
  if (outline_.size() > 1 && (outline_.front() - outline_.back()).norm() < 1e-12)
    outline_.pop_back();  // tolerate an explicitly closed polygon
  const size_t n = outline_.size();
  if (n < 3) throw MakeError(origin, ": a planform needs at least 3 vertices, got ", n);
  for (size_t i = 0; i < n; ++i)
    if (!outline_[i].allFinite())
      throw MakeError(origin, ": vertex ", i, " is not a finite number");
  // Insect wings, in mm: R in 0.01-100 mm. Far larger coordinates are another unit or a
  // broken file, and their squares overflow the area and moments.
  for (size_t i = 0; i < n; ++i)
    if (outline_[i].cwiseAbs().maxCoeff() > kMaxWingLengthMm)
      throw MakeError(origin, ": vertex ", i, " (", outline_[i].x(), ", ", outline_[i].y(),
                      ") mm lies beyond ", kMaxWingLengthMm,
                      " mm of the wing base; the wing length R must be within ",
                      kMinWingLengthMm, "-", kMaxWingLengthMm, " mm");

  // Shoelace area and the second moment ∫∫ ξ² dA, both exact for a polygon.
  double twice_area = 0, xi2_moment12 = 0;
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = outline_[i];
    const Eigen::Vector2d& b = outline_[(i + 1) % n];
    const double c = Cross(a, b);
    twice_area += c;
    xi2_moment12 += c * (a.x() * a.x() + a.x() * b.x() + b.x() * b.x());
  }
  if (std::abs(twice_area) < 1e-12) throw MakeError(origin, ": the planform has zero area");
  if (twice_area < 0) {
    std::reverse(outline_.begin(), outline_.end());
    twice_area = -twice_area;
    xi2_moment12 = -xi2_moment12;
  }
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 2; j < n; ++j) {
      if (i == 0 && j == n - 1) continue;  // neighbours through the closing edge
      if (SegmentsIntersect(outline_[i], outline_[i + 1], outline_[j], outline_[(j + 1) % n]))
        throw MakeError(origin, ": the outline crosses itself (edges ", i, " and ", j, ")");
    }
  area_ = 0.5 * twice_area;
  length_ = 0;
  double xi_min = 0;
  for (const auto& p : outline_) {
    length_ = std::max(length_, p.x());
    xi_min = std::min(xi_min, p.x());
  }
  if (length_ <= 0) throw MakeError(origin, ": the planform has no extent along ξ (R ≤ 0)");
  if (length_ < kMinWingLengthMm)
    throw MakeError(origin, ": the wing length R = ", length_, " mm is below ", kMinWingLengthMm,
                    " mm (coordinates are in mm)");
  if (xi_min < -1e-6 * length_)
    throw MakeError(origin, ": vertex at ξ = ", xi_min, " mm lies behind the wing base (ξ < 0)");
  r2_ = std::sqrt((xi2_moment12 / 12.0) / area_);
}

bool Planform::ChordAt(double xi, double* eta_min, double* eta_max) const {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  const size_t n = outline_.size();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = outline_[i];
    const Eigen::Vector2d& b = outline_[(i + 1) % n];
    if ((a.x() - xi) * (b.x() - xi) > 0) continue;
    if (a.x() == b.x()) {
      lo = std::min({lo, a.y(), b.y()});
      hi = std::max({hi, a.y(), b.y()});
      continue;
    }
    const double t = (xi - a.x()) / (b.x() - a.x());
    const double eta = a.y() + t * (b.y() - a.y());
    lo = std::min(lo, eta);
    hi = std::max(hi, eta);
  }
  if (!(lo <= hi)) return false;
  *eta_min = lo;
  *eta_max = hi;
  return true;
}

Planform Planform::FromCsv(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw MakeError(path.string(), ": cannot open planform CSV");
  std::vector<Eigen::Vector2d> pts;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    std::replace(line.begin(), line.end(), ';', ',');
    std::stringstream ss(line);
    std::string a, b, extra;
    if (!std::getline(ss, a, ',') || !std::getline(ss, b, ','))
      throw MakeError(path.string(), ":", line_no, ": expected two columns xi_mm,eta_mm");
    try {
      size_t pa = 0, pb = 0;
      const double xi = std::stod(a, &pa), eta = std::stod(b, &pb);
      pts.emplace_back(xi, eta);
    } catch (const std::exception&) {
      if (pts.empty() && line_no == 1) continue;  // header
      throw MakeError(path.string(), ":", line_no, ": not a number in '", line, "'");
    }
  }
  return Planform(std::move(pts), path.string());
}

void Planform::WriteCsv(const std::filesystem::path& path) const {
  std::ostringstream out;
  out.precision(9);
  out << "xi_mm,eta_mm\n";
  for (const auto& p : outline_) out << p.x() << "," << p.y() << "\n";
  WriteTextFileAtomically(path, out.str());
}

void PlanformImageOptions::Check() const {
  if (!(mm_per_pixel > 0) || !std::isfinite(mm_per_pixel))
    throw MakeError("planform image options: mm_per_pixel must be > 0");
  if ((tip_px - base_px).norm() < 1.0)
    throw MakeError("planform image options: base and tip points must differ by ≥ 1 px");
  if (trailing_side < -1 || trailing_side > 1)
    throw MakeError("planform image options: trailing_side must be -1, 0 or +1");
  if (!(hair_opening_px >= 0) || !std::isfinite(hair_opening_px))
    throw MakeError("planform image options: hair_opening_px must be ≥ 0 (0: no membrane)");
}

namespace {

// The largest external contour of a binary mask (empty when there is none).
std::vector<cv::Point> LargestContour(const cv::Mat& mask) {
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  if (contours.empty()) return {};
  return *std::max_element(contours.begin(), contours.end(), [](const auto& a, const auto& b) {
    return cv::contourArea(a) < cv::contourArea(b);
  });
}

// An image contour in wing coordinates: ξ along base→tip, η to the `right` of it (px → mm).
std::vector<Eigen::Vector2d> ContourToWing(const std::vector<cv::Point>& contour,
                                           const PlanformImageOptions& options) {
  std::vector<cv::Point> simplified;
  cv::approxPolyDP(contour, simplified, options.simplify_px, true);
  const Eigen::Vector2d u = (options.tip_px - options.base_px).normalized();
  const Eigen::Vector2d right(-u.y(), u.x());  // right of base→tip with image y pointing down
  std::vector<Eigen::Vector2d> pts;
  for (const auto& p : simplified) {
    const Eigen::Vector2d d = Eigen::Vector2d(p.x, p.y) - options.base_px;
    pts.emplace_back(d.dot(u) * options.mm_per_pixel, d.dot(right) * options.mm_per_pixel);
  }
  return pts;
}

}  // namespace

WingImageOutlines WingOutlinesFromImage(const std::filesystem::path& image_path,
                                        const PlanformImageOptions& options) {
  options.Check();
  const cv::Mat image = cv::imread(image_path.string(), cv::IMREAD_GRAYSCALE);
  if (image.empty()) throw MakeError(image_path.string(), ": cannot read image");
  cv::Mat dark;
  cv::threshold(image, dark, 0, 255,
                (options.dark_wing_on_bright ? cv::THRESH_BINARY_INV : cv::THRESH_BINARY) |
                    cv::THRESH_OTSU);
  // Close small gaps between membrane and hair fringe so the outline is one contour.
  cv::Mat mask;
  cv::morphologyEx(dark, mask, cv::MORPH_CLOSE,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
  const std::vector<cv::Point> outline = LargestContour(mask);
  if (outline.empty()) throw MakeError(image_path.string(), ": no wing found in the image");
  const double wing_px2 = cv::contourArea(outline);
  if (wing_px2 < 100)
    throw MakeError(image_path.string(), ": the largest dark region is under 100 px; no wing?");
  std::vector<Eigen::Vector2d> pts = ContourToWing(outline, options);

  double area_right = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    const auto& a = pts[i];
    const auto& b = pts[(i + 1) % pts.size()];
    // Signed area of the part with η > 0 (trapezoids against the ξ axis, clipped at η = 0).
    area_right += 0.5 * (b.x() - a.x()) * (std::max(a.y(), 0.0) + std::max(b.y(), 0.0));
  }
  double total = 0;
  for (size_t i = 0; i < pts.size(); ++i) total += Cross(pts[i], pts[(i + 1) % pts.size()]);
  total = std::abs(0.5 * total);
  int side = options.trailing_side;
  if (side == 0) side = std::abs(area_right) >= 0.5 * total ? 1 : -1;
  if (side < 0)
    for (auto& p : pts) p.y() = -p.y();
  WingImageOutlines out;
  out.planform = Planform(ClipToPositiveXi(pts), image_path.string());
  if (!(options.hair_opening_px > 0)) return out;

  // The membrane: the dark region opened by a disk wider than a hair (before the closing,
  // which bridges the hairs into a fringe).
  const int k = std::max(3, static_cast<int>(std::lround(options.hair_opening_px)) | 1);
  cv::Mat opened;
  cv::morphologyEx(dark, opened, cv::MORPH_OPEN,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
  const std::vector<cv::Point> membrane = LargestContour(opened);
  const double membrane_px2 = membrane.empty() ? 0.0 : cv::contourArea(membrane);
  if (membrane_px2 < 0.2 * wing_px2)
    throw MakeError(image_path.string(), ": an opening of ", options.hair_opening_px,
                    " px leaves ", std::lround(100 * membrane_px2 / wing_px2),
                    "% of the wing: wider than the membrane; give a width just over a hair's");
  if (membrane_px2 > 0.995 * wing_px2)
    throw MakeError(image_path.string(), ": an opening of ", options.hair_opening_px,
                    " px removes nothing: no brim of hairs that narrow (omit the membrane, or "
                    "give a width over a hair's)");
  std::vector<Eigen::Vector2d> mp = ContourToWing(membrane, options);
  if (side < 0)
    for (auto& p : mp) p.y() = -p.y();
  // The opened region lies inside the closed one, but the two contours are simplified
  // separately: each membrane vertex is held within the planform's chord at its station.
  const double r = out.planform.WingLength(), tol = 1e-6 * r;
  std::vector<Eigen::Vector2d> inside;
  for (const Eigen::Vector2d& q : ClipToPositiveXi(mp)) {
    const double xi = std::clamp(q.x(), 2 * tol, r - 2 * tol);
    double lo, hi;
    if (!out.planform.ChordAt(xi, &lo, &hi)) continue;
    inside.emplace_back(xi, std::clamp(q.y(), lo + tol, hi - tol));
  }
  out.membrane = Planform(inside, image_path.string() + " (membrane)");
  return out;
}

Planform PlanformFromImage(const std::filesystem::path& image_path,
                           const PlanformImageOptions& options) {
  PlanformImageOptions o = options;
  o.hair_opening_px = 0;
  return WingOutlinesFromImage(image_path, o).planform;
}

// ---------------------------------------------------------------------------------------------

void BodyMorphology::Check(const std::string& origin) const {
  const std::pair<const char*, Eigen::Vector3d> points[] = {
      {"head_b", head_b}, {"abdomen_tip_b", abdomen_tip_b}, {"left_hinge_b", left_hinge_b},
      {"right_hinge_b", right_hinge_b}};
  for (const auto& [name, p] : points)
    if (!p.allFinite() || p.cwiseAbs().maxCoeff() > kMaxBodySizeMm)
      throw MakeError(origin, ": body: ", name, " lies beyond ", kMaxBodySizeMm,
                      " mm of the body origin (coordinates are in mm)");
  for (const auto& e : ellipsoids)
    if (!e.center_b.allFinite() || !e.semi_axes.allFinite() ||
        e.center_b.cwiseAbs().maxCoeff() > kMaxBodySizeMm ||
        e.semi_axes.maxCoeff() > kMaxBodySizeMm)
      throw MakeError(origin, ": body ellipsoid '", e.name, "' reaches beyond ", kMaxBodySizeMm,
                      " mm of the body origin (coordinates are in mm)");
  const double scale = std::max(BodyLength(), 1e-9);
  const Eigen::Vector3d mid = 0.5 * (left_hinge_b + right_hinge_b);
  if (mid.norm() > 1e-6 * scale)
    throw MakeError(origin, ": body: the hinge midpoint must be the body-frame origin (§2)");
  const Eigen::Vector3d span = right_hinge_b - left_hinge_b;
  if (span.y() <= 0 || std::abs(span.z()) > 1e-6 * scale)
    throw MakeError(origin, ": body: right_hinge_b − left_hinge_b must point along +y_b (§2)");
  const Eigen::Vector3d axis = abdomen_tip_b - head_b;
  if (axis.x() <= 0 || axis.tail<2>().norm() > 1e-6 * scale)
    throw MakeError(origin, ": body: abdomen_tip_b − head_b must point along +x_b (§2)");
  for (const auto& e : ellipsoids)
    if (!(e.semi_axes.minCoeff() > 0))
      throw MakeError(origin, ": body ellipsoid '", e.name, "' needs positive semi-axes");
}

void HindwingBoundary::Check(const Planform& wing, const std::string& origin) const {
  const std::string field = origin + ": wing.hindwing_boundary_xi_eta_mm";
  if (!a.allFinite() || !b.allFinite())
    throw MakeError(field, ": the boundary points must be finite numbers");
  const double r = wing.WingLength(), tol = 1e-6 * r;
  for (const Eigen::Vector2d* p : {&a, &b})
    if (p->x() < -tol || p->x() > r + tol)
      throw MakeError(field, ": the point (", p->x(), ", ", p->y(),
                      ") lies outside the planform's span 0 ≤ ξ ≤ R = ", r, " mm");
  if ((b - a).norm() < tol) throw MakeError(field, ": the two points must differ");
  if (std::abs(b.x() - a.x()) < tol)
    throw MakeError(field, ": the two points lie on one chord line (same ξ); the boundary "
                    "runs along the span");
}

std::vector<Eigen::Vector2d> OutlineSplitAtHindwingBoundary(
    const std::vector<Eigen::Vector2d>& outline, const HindwingBoundary& boundary) {
  std::vector<Eigen::Vector2d> out;
  const size_t n = outline.size();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& p = outline[i];
    const Eigen::Vector2d& q = outline[(i + 1) % n];
    out.push_back(p);
    const double sp = HindwingDistance<double>(boundary.a, boundary.b, p.x(), p.y());
    const double sq = HindwingDistance<double>(boundary.a, boundary.b, q.x(), q.y());
    if ((sp > 0 && sq < 0) || (sp < 0 && sq > 0)) out.push_back(p + sp / (sp - sq) * (q - p));
  }
  return out;
}

HindwingFold<double> Morphology::Fold(double gamma) const {
  if (!hindwing_boundary) return HindwingFold<double>::None();
  return {true, hindwing_boundary->a, hindwing_boundary->b, gamma};
}

namespace {

std::optional<HindwingBoundary> ReadHindwingBoundary(const nlohmann::json& wing,
                                                     const Planform& planform,
                                                     const std::string& origin) {
  if (!wing.contains("hindwing_boundary_xi_eta_mm")) return std::nullopt;
  const auto& j = wing.at("hindwing_boundary_xi_eta_mm");
  auto number_pair = [](const nlohmann::json& p) {
    return p.is_array() && p.size() == 2 && p[0].is_number() && p[1].is_number();
  };
  if (!j.is_array() || j.size() != 2 || !number_pair(j[0]) || !number_pair(j[1]))
    throw MakeError(origin, ": wing.hindwing_boundary_xi_eta_mm must be two [ξ, η] pairs (mm)");
  HindwingBoundary h;
  h.a = {j[0][0].get<double>(), j[0][1].get<double>()};
  h.b = {j[1][0].get<double>(), j[1][1].get<double>()};
  h.Check(planform, origin);
  return h;
}

}  // namespace

Morphology Morphology::FromJson(const nlohmann::json& j, const std::string& origin) {
  Morphology m;
  m.name = j.value("name", std::string());
  const auto& wing = RequireField(j, "wing", origin);
  auto read_outline = [&](const nlohmann::json& outline, const std::string& field) {
    if (!outline.is_array())
      throw MakeError(origin, ": wing.", field, " must be an array of [ξ, η] pairs");
    std::vector<Eigen::Vector2d> pts;
    for (size_t i = 0; i < outline.size(); ++i) {
      const auto& p = outline[i];
      if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number())
        throw MakeError(origin, ": wing.", field, "[", i, "] must be [ξ, η] numbers");
      pts.emplace_back(p[0].get<double>(), p[1].get<double>());
    }
    return Planform(std::move(pts), origin + ": wing." + field);
  };
  m.wing = read_outline(RequireField(wing, "planform_xi_eta_mm", origin + ": wing"),
                        "planform_xi_eta_mm");
  if (wing.contains("membrane_xi_eta_mm")) {
    m.membrane = read_outline(wing.at("membrane_xi_eta_mm"), "membrane_xi_eta_mm");
    // The membrane lies within the planform (the brim of hairs surrounds it).
    const double r = m.wing.WingLength();
    for (size_t i = 0; i < m.membrane.outline().size(); ++i) {
      const Eigen::Vector2d& q = m.membrane.outline()[i];
      double lo, hi;
      const double tol = 1e-6 * r;
      if (!m.wing.ChordAt(std::clamp(q.x(), tol, r - tol), &lo, &hi) || q.y() < lo - tol ||
          q.y() > hi + tol)
        throw MakeError(origin, ": wing.membrane_xi_eta_mm[", i, "] = (", q.x(), ", ", q.y(),
                        ") lies outside the planform");
    }
  }

  m.hindwing_boundary = ReadHindwingBoundary(wing, m.wing, origin);

  const auto& body = RequireField(j, "body", origin);
  const std::string bo = origin + ": body";
  m.body.head_b = RequireVector3(body, "head_b", bo);
  m.body.abdomen_tip_b = RequireVector3(body, "abdomen_tip_b", bo);
  m.body.left_hinge_b = RequireVector3(body, "left_hinge_b", bo);
  m.body.right_hinge_b = RequireVector3(body, "right_hinge_b", bo);
  if (body.contains("ellipsoids")) {
    for (const auto& e : body.at("ellipsoids")) {
      Ellipsoid el;
      el.name = e.value("name", std::string("ellipsoid"));
      const std::string eo = bo + ".ellipsoids['" + el.name + "']";
      el.center_b = RequireVector3(e, "center_b", eo);
      el.semi_axes = RequireVector3(e, "semi_axes_mm", eo);
      if (e.contains("body_from_ellipsoid_wxyz"))
        el.body_from_ellipsoid = RequireQuaternion(e, "body_from_ellipsoid_wxyz", eo);
      m.body.ellipsoids.push_back(el);
    }
  }
  m.body.Check(origin);
  return m;
}

nlohmann::json Morphology::ToJson() const {
  nlohmann::json outline = nlohmann::json::array();
  for (const auto& p : wing.outline()) outline.push_back(nlohmann::json::array({p.x(), p.y()}));
  nlohmann::json wing_json = {{"planform_xi_eta_mm", outline},
                               {"derived",
                                {{"R_mm", wing.WingLength()},
                                 {"S_mm2", wing.Area()},
                                 {"mean_chord_mm", wing.MeanChord()},
                                 {"r2_mm", wing.RadiusOfGyration()},
                                 {"r2_over_R", wing.RadiusOfGyration() / wing.WingLength()}}}};
  if (HasMembrane()) {
    nlohmann::json membrane_outline = nlohmann::json::array();
    for (const auto& p : membrane.outline())
      membrane_outline.push_back(nlohmann::json::array({p.x(), p.y()}));
    wing_json["membrane_xi_eta_mm"] = membrane_outline;
  }
  if (hindwing_boundary) {
    const HindwingBoundary& h = *hindwing_boundary;
    wing_json["hindwing_boundary_xi_eta_mm"] = {{h.a.x(), h.a.y()}, {h.b.x(), h.b.y()}};
  }
  nlohmann::json ellipsoids = nlohmann::json::array();
  for (const auto& e : body.ellipsoids)
    ellipsoids.push_back({{"name", e.name},
                          {"center_b", Vec3ToJson(e.center_b)},
                          {"semi_axes_mm", Vec3ToJson(e.semi_axes)},
                          {"body_from_ellipsoid_wxyz", ToJsonWxyz(e.body_from_ellipsoid)}});
  return {{"format", "wingbeat-morphology"},
          {"conventions", kConventionsVersion},
          {"units", "mm"},
          {"name", name},
          {"wing", wing_json},
          {"body",
           {{"head_b", Vec3ToJson(body.head_b)},
            {"abdomen_tip_b", Vec3ToJson(body.abdomen_tip_b)},
            {"left_hinge_b", Vec3ToJson(body.left_hinge_b)},
            {"right_hinge_b", Vec3ToJson(body.right_hinge_b)},
            {"hinge_distance_mm", body.HingeDistance()},
            {"ellipsoids", ellipsoids}}}};
}

Morphology Morphology::Load(const std::filesystem::path& path) {
  return FromJson(ReadJsonFile(path), path.string());
}

void Morphology::Save(const std::filesystem::path& path) const { WriteJsonFile(path, ToJson()); }

}  // namespace wingbeat
