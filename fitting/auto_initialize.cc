#include "fitting/auto_initialize.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <opencv2/imgproc.hpp>

#include "calib/triangulation.h"
#include "core/conventions.h"
#include "core/error.h"
#include "fitting/cost_functions/image_field.h"
#include "fitting/cost_functions/wing_view_cost.h"

namespace wingbeat::fitting {
namespace {

// Right wings must point at least this far to the body's right (y_b), left wings to its left:
// a wing is never far across the midline, even at the clap (both wings above the body).
constexpr double kMinSideward = -0.35;

// 2 × 3 Jacobian of a camera's projection at a world point (central differences, mm → px).
Eigen::Matrix<double, 2, 3> ProjectionJacobian(const Camera& cam, const Eigen::Vector3d& x) {
  constexpr double h = 1e-3;  // mm: ~0.1 px at macro scale, well inside the linear range
  Eigen::Matrix<double, 2, 3> j;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d dx = h * Eigen::Vector3d::Unit(i);
    j.col(i) = (cam.Project(x + dx) - cam.Project(x - dx)) / (2 * h);
  }
  return j;
}

double RotationAngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(0.5 * ((a.transpose() * b).trace() - 1), -1.0, 1.0);
  return RadToDeg(std::acos(c));
}

// Centroid (full-frame px) of the filled union of the body parts' projected outlines.
bool ModelBodyCentroid(const ProjectedModel& pm, Eigen::Vector2d* centroid) {
  std::vector<cv::Point2f> all;
  for (const auto& part : pm.body_parts) all.insert(all.end(), part.begin(), part.end());
  if (all.size() < 3) return false;
  const cv::Rect box = cv::boundingRect(all) + cv::Size(2, 2);
  if (box.area() <= 0 || box.area() > 4000 * 4000) return false;
  cv::Mat filled = cv::Mat::zeros(box.size(), CV_8U);
  for (const auto& part : pm.body_parts) {
    std::vector<cv::Point> pts;
    for (const auto& q : part) pts.emplace_back(cvRound(q.x - box.x), cvRound(q.y - box.y));
    if (pts.size() >= 3) cv::fillConvexPoly(filled, pts, cv::Scalar(255));
  }
  const cv::Moments m = cv::moments(filled, true);
  if (m.m00 <= 0) return false;
  *centroid = Eigen::Vector2d(m.m10 / m.m00 + box.x, m.m01 / m.m00 + box.y);
  return true;
}

bool InsideBody(const Rigid3d& world_from_body, const BodyMorphology& body,
                const Eigen::Vector3d& p_W) {
  const Eigen::Vector3d q = world_from_body.Inverse() * p_W;
  for (const Ellipsoid& e : body.ellipsoids) {
    const Eigen::Vector3d local = e.body_from_ellipsoid.conjugate() * (q - e.center_b);
    if (local.cwiseQuotient(e.semi_axes).squaredNorm() < 1) return true;
  }
  return false;
}

struct Candidate {
  double score = 0;
  Eigen::Matrix3d world_from_wing = Eigen::Matrix3d::Identity();
};
bool ByScore(const Candidate& a, const Candidate& b) { return a.score < b.score; }

void StoreRotation(const Eigen::Matrix3d& r, std::array<double, 4>* q) {
  const Eigen::Quaterniond quat(r);
  *q = {quat.x(), quat.y(), quat.z(), quat.w()};
}


// One body candidate per view, the combination whose centroids triangulate best: among those
// within 1.5× (or 2 px) of the best RMS, the one with the most pixels (the body, not a patch
// of overlapping membranes that happens to agree).
std::vector<BodyBlob> ConsistentBlobs(const CameraRig& rig,
                                      const std::vector<std::vector<BodyBlob>>& candidates) {
  const size_t n = candidates.size();
  std::vector<size_t> index(n, 0);
  struct Combination {
    std::vector<size_t> index;
    double rms = 0;
    long pixels = 0;
  };
  std::vector<Combination> all;
  for (;;) {
    std::vector<PointObservation> obs;
    long pixels = 0;
    for (size_t c = 0; c < n; ++c) {
      obs.push_back({&rig.cameras[c], candidates[c][index[c]].centroid});
      pixels += candidates[c][index[c]].pixels;
    }
    all.push_back({index, TriangulatePoint(obs).rms_px, pixels});
    size_t c = 0;
    while (c < n && ++index[c] == candidates[c].size()) index[c++] = 0;
    if (c == n) break;
  }
  double best_rms = INFINITY;
  for (const Combination& k : all) best_rms = std::min(best_rms, k.rms);
  const Combination* chosen = nullptr;
  for (const Combination& k : all)
    if (k.rms <= std::max(1.5 * best_rms, best_rms + 2) && (!chosen || k.pixels > chosen->pixels))
      chosen = &k;
  std::vector<BodyBlob> out;
  for (size_t c = 0; c < n; ++c) out.push_back(candidates[c][chosen->index[c]]);
  return out;
}

}  // namespace

void AutoInitOptions::Check() const {
  if (phi_steps < 4 || psi_steps < 4)
    throw MakeError("auto-init: phi_steps and psi_steps must be ≥ 4");
  if (theta_deg.empty()) throw MakeError("auto-init: theta_deg must not be empty");
  if (candidates_per_wing < 1) throw MakeError("auto-init: candidates_per_wing must be ≥ 1");
  if (!(opening_fraction >= 0 && opening_fraction < 2))
    throw MakeError("auto-init: opening_fraction must be in [0, 2)");
  if (threads < 1) throw MakeError("auto-init: threads must be ≥ 1");
  if (refined_per_wing < candidates_per_wing)
    throw MakeError("auto-init: refined_per_wing must be ≥ candidates_per_wing");
  if (!(confident_overlap >= 0 && confident_overlap <= 1))
    throw MakeError("auto-init: confident_overlap must be in [0, 1]");
  if (frames_ahead < 0) throw MakeError("auto-init: frames_ahead must be ≥ 0");
  if (!(hidden_residual_px >= 0)) throw MakeError("auto-init: hidden_residual_px must be ≥ 0");
  if (!(roll_step_deg >= 0 && roll_search_deg >= 0 && roll_distinct_deg >= 0 &&
        roll_ambiguity_margin >= 0 && max_abs_roll_deg > 0))
    throw MakeError("auto-init: the roll hypotheses' steps, margins and max_abs_roll_deg must be ≥ 0 (max > 0)");
}

std::string AutoInitResult::Summary() const {
  const double overlap = MeanOverlap(fit);
  std::ostringstream s;
  s.precision(3);
  s << "automatic first frame";
  if (frame >= 0) s << " (" << frame << ")";
  s << ": body at (" << body_center_W.x() << ", " << body_center_W.y()
    << ", " << body_center_W.z() << ") mm (triangulated to " << body_center_rms_px << " px), "
    << body_hypotheses << " body and " << orientations_scored << " wing orientations scored, "
    << full_fits << " full fits; mean overlap " << overlap
    << (fit.flag.empty() ? "" : " [" + fit.flag + "]");
  return s.str();
}

namespace {

// Centroid, long axis and elongation of a mask's set pixels (full-frame px via `roi`).
BodyBlob BlobOf(const cv::Mat& mask, const cv::Rect& roi) {
  BodyBlob blob;
  const cv::Moments m = cv::moments(mask, true);
  blob.pixels = static_cast<int>(m.m00);
  if (m.m00 <= 0) return blob;
  blob.centroid = Eigen::Vector2d(m.m10 / m.m00 + roi.x, m.m01 / m.m00 + roi.y);
  Eigen::Matrix2d cov;
  cov << m.mu20 / m.m00, m.mu11 / m.m00, m.mu11 / m.m00, m.mu02 / m.m00;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);  // ascending eigenvalues
  blob.axis = eig.eigenvectors().col(1).normalized();
  const double l1 = eig.eigenvalues()(1), l2 = eig.eigenvalues()(0);
  blob.elongation = l1 > 0 ? std::clamp(1 - l2 / l1, 0.0, 1.0) : 0;
  return blob;
}

}  // namespace

std::vector<BodyBlob> DetectBodyBlobs(const Silhouette& view, double opening_px, int min_pixels,
                                      int count, double merge_radius_px) {
  std::vector<BodyBlob> blobs;
  if (view.body_mask.empty()) return blobs;
  // A new image: opening into a header of the view's mask would change the caller's mask.
  cv::Mat opened;
  const int k = static_cast<int>(std::lround(opening_px)) | 1;  // odd kernel
  if (k >= 3)
    cv::morphologyEx(view.body_mask, opened, cv::MORPH_OPEN,
                     cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
  else
    opened = view.body_mask.clone();
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(opened, labels, stats, centroids, 8, CV_32S);
  std::vector<int> order;
  for (int i = 1; i < n; ++i)
    if (stats.at<int>(i, cv::CC_STAT_AREA) >= min_pixels) order.push_back(i);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return stats.at<int>(a, cv::CC_STAT_AREA) > stats.at<int>(b, cv::CC_STAT_AREA);
  });
  // The opening can part the body at its waist (head, thorax, abdomen): the largest part with
  // the others near it comes first.
  if (merge_radius_px > 0 && order.size() > 1) {
    const cv::Point2d c0(centroids.at<double>(order[0], 0), centroids.at<double>(order[0], 1));
    cv::Mat merged = labels == order[0];
    int parts = 1;
    for (size_t j = 1; j < order.size(); ++j) {
      const cv::Point2d cj(centroids.at<double>(order[j], 0), centroids.at<double>(order[j], 1));
      if (cv::norm(cj - c0) <= merge_radius_px) {
        merged |= labels == order[j];
        ++parts;
      }
    }
    if (parts > 1) blobs.push_back(BlobOf(merged, view.roi));
  }
  if (static_cast<int>(order.size()) > count) order.resize(count);
  for (int label : order) blobs.push_back(BlobOf(labels == label, view.roi));
  return blobs;
}

BodyBlob DetectBodyBlob(const Silhouette& view, double opening_px, int min_pixels) {
  const std::vector<BodyBlob> blobs = DetectBodyBlobs(view, opening_px, 1, 1);
  if (blobs.empty()) return {};
  BodyBlob blob = blobs.front();
  if (blob.pixels < min_pixels) {  // too small to trust: only its size is reported
    const int pixels = blob.pixels;
    blob = BodyBlob();
    blob.pixels = pixels;
  }
  return blob;
}

namespace {

// The wing search's score S (auto_initialize.h) of one wing's orientations with the body held.
class WingScorer {
 public:
  WingScorer(const FrameFitter& fitter, const std::vector<Silhouette>& views,
             const ModelParameters& pb, const AutoInitOptions& options)
      : fitter_(fitter), views_(views), body_(pb.WorldFromBody()), body_r_(body_.RotationMatrix()) {
    const FrameFitterOptions& fo = fitter.options();
    for (const Silhouette& s : views) fields_.push_back(std::make_unique<ImageField>(s.wing_sdf, s.roi));
    for (size_t c = 0; c < views.size(); ++c) projected_.push_back(fitter.Project(pb, static_cast<int>(c)));
    // A hidden outline point costs as much as a visible one `hidden_residual_px` off: less, and
    // the coarse grid (whose points are all somewhat off) prefers wings tucked behind the body.
    const double hidden_h = HuberResidual(options.hidden_residual_px, fo.robust_px);
    hidden_cost_ = 0.5 * hidden_h * hidden_h;
    through_body_cost_ = 2 * fo.robust_px * fo.robust_px * views.size();
  }
  void SetSide(Side side) {
    const BodyMorphology& b = fitter_.morphology().body;
    side_ = side;
    base_ = body_ * (side == Side::kRight ? b.right_hinge_b : b.left_hinge_b);
  }
  // Right wings point to the body's right (y_b), left wings to its left, within kMinSideward.
  bool Allowed(const Eigen::Matrix3d& rw) const {
    return WingSign(side_) * rw.col(1).dot(body_r_.col(1)) >= kMinSideward;
  }
  // S for one orientation of this side's wing, unbent.
  double Score(const Eigen::Matrix3d& rw) const {
    double s = 0;
    for (size_t c = 0; c < views_.size(); ++c) {
      AddOutlineCost(c, rw, &s);
      AddInteriorCost(c, rw, &s);
    }
    return s;
  }

 private:
  void AddOutlineCost(size_t c, const Eigen::Matrix3d& rw, double* sum) const {
    const FrameFitterOptions& fo = fitter_.options();
    const Camera& cam = fitter_.rig().cameras[c];
    double& s = *sum;
    for (const auto& q : fitter_.samples().outline) {
      const Eigen::Vector2d px = cam.Project(base_ + q.x() * rw.col(1) + q.y() * rw.col(0));
      const cv::Point2f pt(static_cast<float>(px.x()), static_cast<float>(px.y()));
      bool hidden = false;
      for (const auto& part : projected_[c].body_parts)
        hidden = hidden || (part.size() >= 3 &&
                            cv::pointPolygonTest(part, pt, true) > fo.body_hidden_margin_px);
      if (hidden) {
        s += hidden_cost_;
        continue;
      }
      const double h = HuberResidual(fields_[c]->At(px.x(), px.y()), fo.robust_px);
      s += 0.5 * h * h;
    }
  }
  void AddInteriorCost(size_t c, const Eigen::Matrix3d& rw, double* sum) const {
    const FrameFitterOptions& fo = fitter_.options();
    const Camera& cam = fitter_.rig().cameras[c];
    const double r_wing = fitter_.morphology().wing.WingLength();
    double& s = *sum;
    for (const auto& q : fitter_.samples().interior) {
      const Eigen::Vector3d p = base_ + q.x() * rw.col(1) + q.y() * rw.col(0);
      if (c == 0 && q.x() > fo.collision_min_span * r_wing && InsideBody(body_, fitter_.morphology().body, p))
        s += through_body_cost_;  // through the body: never a real pose
      const Eigen::Vector2d px = cam.Project(p);
      const double e = std::max(0.0, fields_[c]->At(px.x(), px.y()) + fo.interior_margin_px);
      const double h = HuberResidual(fo.interior_weight * e, fo.robust_px);
      s += 0.5 * h * h;
    }
  }

  const FrameFitter& fitter_;
  const std::vector<Silhouette>& views_;
  const Rigid3d body_;
  const Eigen::Matrix3d body_r_;
  std::vector<std::unique_ptr<ImageField>> fields_;
  std::vector<ProjectedModel> projected_;
  double hidden_cost_ = 0, through_body_cost_ = 0;
  Side side_ = Side::kRight;
  Eigen::Vector3d base_ = Eigen::Vector3d::Zero();
};

// (φ, θ, ψ) in rad: the span azimuth, its elevation and the pitch all the way round.
std::vector<Eigen::Vector3d> OrientationGrid(const AutoInitOptions& options) {
  std::vector<Eigen::Vector3d> grid;
  for (int i = 0; i < options.phi_steps; ++i)
    for (double theta : options.theta_deg)
      for (int j = 0; j < options.psi_steps; ++j)
        grid.emplace_back(-kPi + 2 * kPi * i / options.phi_steps, DegToRad(theta),
                          2 * kPi * j / options.psi_steps);
  return grid;
}

// Every grid orientation of one wing scored (not allowed: infinite), best first.
std::vector<Candidate> ScoreGrid(const WingScorer& scorer, const std::vector<Eigen::Vector3d>& grid,
                                 const Eigen::Matrix3d& world_from_insect, Side side, int threads) {
  std::vector<Candidate> scored(grid.size());
#pragma omp parallel for num_threads(threads) schedule(static)
  for (size_t g = 0; g < grid.size(); ++g) {
    const WingAxes<double> a = WingAxesInInsect(grid[g](0), grid[g](1), grid[g](2), 0.0, side);
    Eigen::Matrix3d rw;
    rw.col(0) = world_from_insect * a.e_c;
    rw.col(1) = world_from_insect * a.e_r;
    rw.col(2) = rw.col(0).cross(rw.col(1));
    scored[g] = {scorer.Allowed(rw) ? scorer.Score(rw) : INFINITY, rw};
  }
  std::sort(scored.begin(), scored.end(), ByScore);
  return scored;
}

// The first `n` finite candidates of `from` (sorted) at least `separation_deg` from each other.
std::vector<Candidate> PickDistinct(const std::vector<Candidate>& from, size_t n, double separation_deg) {
  std::vector<Candidate> out;
  for (const Candidate& cand : from) {
    if (!std::isfinite(cand.score) || out.size() >= n) break;
    bool distinct = true;
    for (const Candidate& k : out)
      distinct = distinct && RotationAngleDeg(k.world_from_wing, cand.world_from_wing) >= separation_deg;
    if (distinct) out.push_back(cand);
  }
  return out;
}

// The grid is coarse next to the cost's basin (15° turns the tip by tens of pixels): a pattern
// search over small turns about the world axes (10°, 5°, 2.5°) refines each seed in place;
// returns the number of orientations scored.
long RefineByTurns(const WingScorer& scorer, std::vector<Candidate>* seeds, int threads) {
  long refined = 0;
#pragma omp parallel for num_threads(threads) schedule(dynamic) reduction(+ : refined)
  for (size_t i = 0; i < seeds->size(); ++i) {
    Candidate& cand = (*seeds)[i];
    for (double step : {10.0, 5.0, 2.5})
      for (int iter = 0; iter < 4; ++iter) {
        bool improved = false;
        for (int axis = 0; axis < 3; ++axis)
          for (double sgn : {-1.0, 1.0}) {
            const Eigen::Matrix3d rw =
                Eigen::AngleAxisd(sgn * DegToRad(step), Eigen::Vector3d::Unit(axis)).toRotationMatrix() *
                cand.world_from_wing;
            if (!scorer.Allowed(rw)) continue;
            const double sc = scorer.Score(rw);
            ++refined;
            if (sc < cand.score) {
              cand = {sc, rw};
              improved = true;
            }
          }
        if (!improved) break;
      }
  }
  return refined;
}

}  // namespace

std::array<std::vector<Eigen::Matrix3d>, 2> SearchWingOrientations(
    const FrameFitter& fitter, const std::vector<Silhouette>& views, const ModelParameters& pb,
    const Eigen::Vector3d& up, const AutoInitOptions& options, long* evaluations) {
  const std::vector<Eigen::Vector3d> grid = OrientationGrid(options);
  const Eigen::Matrix3d world_from_insect =
      WorldFromInsectRotation<double>(pb.WorldFromBody().RotationMatrix().col(0), up);
  WingScorer scorer(fitter, views, pb, options);
  std::array<std::vector<Eigen::Matrix3d>, 2> kept;
  long count = 0;
  for (Side side : {Side::kRight, Side::kLeft}) {
    scorer.SetSide(side);
    const std::vector<Candidate> scored = ScoreGrid(scorer, grid, world_from_insect, side, options.threads);
    count += static_cast<long>(grid.size());
    std::vector<Candidate> seeds = PickDistinct(scored, options.refined_per_wing, 10);
    count += RefineByTurns(scorer, &seeds, options.threads);
    std::sort(seeds.begin(), seeds.end(), ByScore);
    for (const Candidate& c : PickDistinct(seeds, options.candidates_per_wing, options.min_separation_deg))
      kept[WingIndex(side)].push_back(c.world_from_wing);
  }
  if (evaluations) *evaluations += count;
  return kept;
}

namespace {

// The search's fitter: the tracker's options with the simpler body terms for its rough starts
// (roll 0, the axis from the blobs): the body on its threshold's boundary, contour points up to
// 3 px inside another ellipsoid kept. The tracker's exact visibility and located edges
// (FrameFitterOptions) are for the last fraction of a pixel and the roll; from the search's
// starts the 0 px margin lost the sample's frame 50 (mean overlap 0.59 instead of 0.75) and
// frame 45 dropped from 0.72 to 0.69. The batch fits the frame again from the result.
FrameFitter SearchFitter(const FrameFitter& tracking_fitter) {
  FrameFitterOptions search_options = tracking_fitter.options();
  search_options.body_edge_from_darkness = false;
  search_options.hidden_margin_px = 3;
  return FrameFitter(tracking_fitter.rig(), tracking_fitter.morphology(), search_options);
}

// Every view shows an insect and a body core; returns the cores' raw centroids triangulated.
Eigen::Vector3d CheckViewsShowABody(const CameraRig& rig, const std::vector<Silhouette>& views,
                                    const AutoInitOptions& options) {
  if (views.size() != rig.cameras.size())
    throw MakeError("auto-init: ", views.size(), " views for ", rig.cameras.size(), " cameras");
  std::vector<PointObservation> raw;
  for (size_t c = 0; c < views.size(); ++c) {
    const Silhouette& s = views[c];
    const std::string& name = rig.cameras[c].name;
    if (!s.insect_visible)
      throw MakeError("auto-init: camera '", name, "' shows no insect: nothing in its frames is "
                      "darker than its background by more than its noise allows (smoothed noise σ ",
                      s.noise, " of the darkness 1 − I/B)");
    if (s.dark_pixels == 0 || s.body_mask.empty())
      throw MakeError("auto-init: camera '", name, "' sees nothing dark in this frame");
    const cv::Moments m = cv::moments(s.body_mask, true);
    if (m.m00 < options.min_body_pixels)
      throw MakeError("auto-init: camera '", name, "' shows no body in this frame (", m.m00,
                      " pixels darker than its body threshold, darkness ", s.body_threshold, ")");
    raw.push_back({&rig.cameras[c], Eigen::Vector2d(m.m10 / m.m00 + s.roi.x, m.m01 / m.m00 + s.roi.y)});
  }
  return TriangulatePoint(raw).point_W;
}

// The body's volume centroid (body frame) and the thickness of its thickest (largest) part.
struct BodyShape {
  Eigen::Vector3d centroid_b = Eigen::Vector3d::Zero();
  double thickest_mm = 0;
};
BodyShape ShapeOf(const BodyMorphology& body) {
  BodyShape shape;
  double best_volume = 0, volume_sum = 0;
  for (const Ellipsoid& e : body.ellipsoids) {
    const double v = e.semi_axes.prod();
    shape.centroid_b += v * e.center_b;
    volume_sum += v;
    if (v > best_volume) {
      best_volume = v;
      shape.thickest_mm = 2 * e.semi_axes.minCoeff();
    }
  }
  if (volume_sum > 0) shape.centroid_b /= volume_sum;
  return shape;
}

// Per view the body core candidates (DetectBodyBlobs), opened by a fraction of the thickest
// part's projected width to remove thinner appendages. A grey, blurred body's core is thinner
// than the body (its mask holds only the darkest middle): where the opening leaves nothing, it
// is halved until a core remains.
std::vector<std::vector<BodyBlob>> BodyCandidates(const CameraRig& rig, const BodyMorphology& body,
                                                  const std::vector<Silhouette>& views,
                                                  const Eigen::Vector3d& x_raw,
                                                  const AutoInitOptions& options) {
  const double thickest_mm = ShapeOf(body).thickest_mm;
  std::vector<std::vector<BodyBlob>> candidates;
  for (size_t c = 0; c < views.size(); ++c) {
    const double ppm = rig.cameras[c].PixelsPerMmAt(x_raw);
    const double opening_px = options.opening_fraction * thickest_mm * ppm;
    for (double px = opening_px; candidates.size() <= c; px *= 0.5) {
      std::vector<BodyBlob> found =
          DetectBodyBlobs(views[c], px < 3 ? 0 : px, options.min_body_pixels, options.body_candidates,
                          0.6 * body.BodyLength() * ppm);
      if (!found.empty() || px < 3) candidates.push_back(std::move(found));
    }
    if (candidates.back().empty())
      throw MakeError("auto-init: camera '", rig.cameras[c].name,
                      "': no body core of at least ", options.min_body_pixels,
                      " pixels darker than its body threshold ", views[c].body_threshold);
  }
  return candidates;
}

// The chosen cores triangulated into X₀ (result's body centre and residual); throws where the
// cameras disagree by more than half a body length.
TriangulatedPoint LocateBody(const CameraRig& rig, const BodyMorphology& body, AutoInitResult* result) {
  std::vector<PointObservation> cores;
  for (size_t c = 0; c < rig.cameras.size(); ++c) cores.push_back({&rig.cameras[c], result->blobs[c].centroid});
  const TriangulatedPoint x0 = TriangulatePoint(cores);
  result->body_center_W = x0.point_W;
  result->body_center_rms_px = x0.rms_px;
  const double body_px = body.BodyLength() * rig.cameras[0].PixelsPerMmAt(x0.point_W);
  if (x0.rms_px > 0.5 * body_px)
    throw MakeError("auto-init: the cameras disagree on where the body is (its centroids "
                    "triangulate to ", x0.rms_px, " px RMS): check the calibration");
  return x0;
}

// The 3-D long axis from the views' image axes (auto_initialize.h), with each view's
// projection Jacobian at X₀.
Eigen::Vector3d BodyAxis(const CameraRig& rig, const std::vector<BodyBlob>& blobs,
                         const Eigen::Vector3d& x0, std::vector<Eigen::Matrix<double, 2, 3>>* jacobians) {
  Eigen::MatrixXd normals(blobs.size(), 3);
  for (size_t c = 0; c < blobs.size(); ++c) {
    jacobians->push_back(ProjectionJacobian(rig.cameras[c], x0));
    const BodyBlob& b = blobs[c];
    Eigen::Vector3d n = jacobians->back().transpose() * Eigen::Vector2d(-b.axis.y(), b.axis.x());
    normals.row(c) = b.elongation * n.normalized().transpose();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(normals, Eigen::ComputeFullV);
  return svd.matrixV().col(2).normalized();
}

// The body along x_b, roll zero, translated so its projected centroid lies on the views' cores
// (two Gauss–Newton steps on the centroids' offsets).
ModelParameters UprightBodyOnCores(const FrameFitter& fitter, const Eigen::Vector3d& x_b,
                                   const Eigen::Vector3d& up, const Eigen::Vector3d& x0,
                                   const BodyShape& shape, const std::vector<BodyBlob>& blobs,
                                   const std::vector<Eigen::Matrix<double, 2, 3>>& jacobians) {
  Eigen::Vector3d y_b = up.cross(x_b);
  if (y_b.norm() < 1e-6) y_b = x_b.unitOrthogonal();  // body vertical: roll is arbitrary
  y_b.normalize();
  Eigen::Matrix3d r;
  r << x_b, y_b, x_b.cross(y_b);
  ModelParameters p;
  StoreRotation(r, &p.body_rotation);
  Eigen::Vector3d t = x0 - r * shape.centroid_b;
  for (int iter = 0; iter < 2; ++iter) {
    for (int k = 0; k < 3; ++k) p.body_translation[k] = t(k);
    Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    for (size_t c = 0; c < blobs.size(); ++c) {
      Eigen::Vector2d m;
      if (!ModelBodyCentroid(fitter.Project(p, static_cast<int>(c)), &m)) continue;
      a += jacobians[c].transpose() * jacobians[c];
      rhs += jacobians[c].transpose() * (blobs[c].centroid - m);
    }
    if (a.determinant() != 0) t += a.ldlt().solve(rhs);
  }
  for (int k = 0; k < 3; ++k) p.body_translation[k] = t(k);
  return p;
}

// Head-first and abdomen-first bodies fitted; the head/abdomen choice is usually plain from the
// body alone (the ellipsoids differ): a hypothesis goes on only if its body cost is within
// `body_cost_ratio` of the best.
std::vector<FrameFitResult> BodyHypotheses(const FrameFitter& fitter, const std::vector<Silhouette>& views,
                                           const Eigen::Vector3d& up, const AutoInitOptions& options,
                                           AutoInitResult* result) {
  const CameraRig& rig = fitter.rig();
  const BodyMorphology& body = fitter.morphology().body;
  result->blobs = ConsistentBlobs(rig, BodyCandidates(rig, body, views, CheckViewsShowABody(rig, views, options), options));
  const TriangulatedPoint x0 = LocateBody(rig, body, result);
  std::vector<Eigen::Matrix<double, 2, 3>> jacobians;
  const Eigen::Vector3d axis = BodyAxis(rig, result->blobs, x0.point_W, &jacobians);
  const BodyShape shape = ShapeOf(body);
  std::vector<FrameFitResult> bodies;
  for (double sign : {1.0, -1.0})
    bodies.push_back(fitter.FitBody(
        views, UprightBodyOnCores(fitter, sign * axis, up, x0.point_W, shape, result->blobs, jacobians),
        nullptr));
  const double best_body = std::min(bodies[0].body_cost, bodies[1].body_cost);
  std::erase_if(bodies, [&](const FrameFitResult& b) {
    return !(b.body_cost <= options.body_cost_ratio * best_body) || !b.flag.empty();
  });
  if (bodies.empty()) throw MakeError("auto-init: the body fit failed from both directions");
  result->body_hypotheses = static_cast<int>(bodies.size());
  return bodies;
}

// Every pairing of each body's right and left wing candidates, unbent.
std::vector<ModelParameters> WingStarts(const FrameFitter& fitter, const std::vector<Silhouette>& views,
                                        const std::vector<FrameFitResult>& bodies,
                                        const Eigen::Vector3d& up, const AutoInitOptions& options,
                                        long* orientations_scored) {
  std::vector<ModelParameters> starts;
  for (const FrameFitResult& body_fit : bodies) {
    const auto kept = SearchWingOrientations(fitter, views, body_fit.parameters, up, options,
                                             orientations_scored);
    for (const Eigen::Matrix3d& right : kept[0])
      for (const Eigen::Matrix3d& left : kept[1]) {
        ModelParameters p = body_fit.parameters;
        StoreRotation(right, &p.wing_rotation[0]);
        StoreRotation(left, &p.wing_rotation[1]);
        p.wing_bend = {0, 0};
        starts.push_back(p);
      }
  }
  if (starts.empty())
    throw MakeError("auto-init: no wing orientation could be scored (the planform has no samples?)");
  return starts;
}

// The lowest cost among the fits that explain nearly as much of the silhouettes as the best
// one: the cost alone prefers a wing tucked behind the body or the other wing (its hidden
// outline points leave the cost), the overlap does not.
size_t ChooseFit(const std::vector<FrameFitResult>& fits, const AutoInitOptions& options) {
  double best_overlap = 0;
  for (const FrameFitResult& f : fits) best_overlap = std::max(best_overlap, MeanOverlap(f));
  size_t best = fits.size();
  for (size_t i = 0; i < fits.size(); ++i)
    if (MeanOverlap(fits[i]) >= best_overlap - options.overlap_tolerance &&
        (best == fits.size() ||
         fits[i].cost + fits[i].body_cost < fits[best].cost + fits[best].body_cost))
      best = i;
  return best;
}

double RollDeg(const ModelParameters& p, const Eigen::Vector3d& up) {
  return RadToDeg(BodyAnglesFromPose<double>(p.WorldFromBody().RotationMatrix(), up).roll);
}

}  // namespace

AutoInitResult AutoInitialize(const FrameFitter& tracking_fitter,
                              const std::vector<Silhouette>& views, const Eigen::Vector3d& up,
                              const AutoInitOptions& options) {
  options.Check();
  const FrameFitter fitter = SearchFitter(tracking_fitter);
  AutoInitResult result;
  const std::vector<FrameFitResult> bodies = BodyHypotheses(fitter, views, up, options, &result);
  const std::vector<ModelParameters> starts =
      WingStarts(fitter, views, bodies, up, options, &result.orientations_scored);
  std::vector<FrameFitResult> fits(starts.size());
#pragma omp parallel for num_threads(options.threads) schedule(dynamic)
  for (size_t i = 0; i < starts.size(); ++i) fits[i] = fitter.Fit(views, starts[i], nullptr);
  result.full_fits = static_cast<int>(fits.size());
  const FrameFitResult& chosen = fits[ChooseFit(fits, options)];
  // The roll hypotheses for a fit that rolled well away from the upright start: on frames
  // whose fit stays near it, the cost's differences between rolls are the model's bias, not the
  // roll (the renderer's frames: 14° off where the fit alone was within 4°).
  const bool rolled = std::abs(RollDeg(chosen.parameters, up)) > 0.5 * options.roll_search_deg;
  result.fit = options.roll_hypotheses && rolled
                   ? ResolveRoll(fitter, views, chosen, up, options, &result.roll_hypotheses)
                   : chosen;
  return result;
}

size_t ChooseRoll(const std::vector<RollCandidate>& candidates, const AutoInitOptions& options,
                  bool* ambiguous) {
  *ambiguous = false;
  double best_overlap = -1;
  for (const RollCandidate& c : candidates)
    if (c.ok && std::abs(c.roll_deg) <= options.max_abs_roll_deg)
      best_overlap = std::max(best_overlap, c.overlap);
  auto eligible = [&](const RollCandidate& c) {
    return c.ok && std::abs(c.roll_deg) <= options.max_abs_roll_deg &&
           c.overlap >= best_overlap - options.overlap_tolerance;
  };
  size_t best = candidates.size();
  for (size_t i = 0; i < candidates.size(); ++i)
    if (eligible(candidates[i]) && (best == candidates.size() || candidates[i].cost < candidates[best].cost))
      best = i;
  if (best == candidates.size()) return best;
  for (const RollCandidate& c : candidates) {
    const double apart = std::abs(std::remainder(c.roll_deg - candidates[best].roll_deg, 360.0));
    if (eligible(c) && apart > options.roll_distinct_deg &&
        c.cost <= (1 + options.roll_ambiguity_margin) * candidates[best].cost)
      *ambiguous = true;
  }
  return best;
}

namespace {


// `p` with the body turned about its long axis to `roll_deg` (yaw and body angle kept) about
// the ellipsoids' volume centroid, so the outline stays and the hinges move; the wings keep
// their orientations in the world.
ModelParameters WithBodyRoll(const ModelParameters& p, const Eigen::Vector3d& centroid_b,
                             double roll_deg, const Eigen::Vector3d& up) {
  ModelParameters out = p;
  const Rigid3d pose = p.WorldFromBody();
  BodyAngles<double> a = BodyAnglesFromPose<double>(pose.RotationMatrix(), up);
  a.roll = DegToRad(roll_deg);
  const Eigen::Quaterniond q(WorldFromBodyRotation<double>(a, up));
  const Eigen::Vector3d t = pose * centroid_b - q * centroid_b;
  out.body_rotation = {q.x(), q.y(), q.z(), q.w()};
  out.body_translation = {t.x(), t.y(), t.z()};
  return out;
}

RollCandidate Describe(const FrameFitResult& f, const Eigen::Vector3d& up) {
  return {RollDeg(f.parameters, up), f.cost + f.body_cost, MeanOverlap(f), f.flag.empty()};
}

}  // namespace

FrameFitResult ResolveRoll(const FrameFitter& fitter, const std::vector<Silhouette>& views,
                           const FrameFitResult& fit, const Eigen::Vector3d& up,
                           const AutoInitOptions& options, std::vector<RollCandidate>* hypotheses) {
  const Eigen::Vector3d centroid_b = ShapeOf(fitter.morphology().body).centroid_b;
  const double roll = RollDeg(fit.parameters, up);
  // Mirrored about the upright, then the rolls around the upright (a flier's roll stays
  // within some ±15°); those near the fit's own roll or one already listed add nothing.
  std::vector<double> rolls = {-roll};
  if (options.roll_step_deg > 0)
    for (double r = 0; r <= options.roll_search_deg + 1e-9; r += options.roll_step_deg)
      for (double sign : {1.0, -1.0})
        if (r > 0 || sign > 0) rolls.push_back(sign * r);
  const double apart = 0.4 * std::max(options.roll_step_deg, 1.0);
  std::vector<double> tries;
  for (double t : rolls) {
    t = std::remainder(t, 360.0);
    bool near = std::abs(std::remainder(t - roll, 360.0)) <= apart || std::abs(t) > options.max_abs_roll_deg;
    for (double d : tries) near = near || std::abs(t - d) <= apart;
    if (!near) tries.push_back(t);
  }
  std::vector<FrameFitResult> fits(tries.size() + 1);
  fits[0] = fit;
#pragma omp parallel for num_threads(options.threads) schedule(dynamic)
  for (size_t i = 0; i < tries.size(); ++i)
    fits[i + 1] = fitter.Fit(views, WithBodyRoll(fit.parameters, centroid_b, tries[i], up), nullptr);
  std::vector<RollCandidate> candidates;
  for (const FrameFitResult& f : fits) candidates.push_back(Describe(f, up));
  bool ambiguous = false;
  size_t best = ChooseRoll(candidates, options, &ambiguous);
  if (best == candidates.size()) best = 0;  // nothing fitted: the given fit and its flag
  // The given fit stays unless another roll is clearly cheaper: fits from different rolls end
  // a few per cent apart in cost by where each stopped, not by which roll is right.
  if (best != 0 && candidates[0].ok && std::abs(candidates[0].roll_deg) <= options.max_abs_roll_deg &&
      candidates[0].overlap >= candidates[best].overlap - options.overlap_tolerance &&
      candidates[best].cost > (1 - options.roll_ambiguity_margin) * candidates[0].cost)
    best = 0;
  FrameFitResult out = fits[best];
  if (ambiguous && out.flag.empty()) out.flag = "ambiguous_roll";
  if (hypotheses) *hypotheses = candidates;
  return out;
}

}  // namespace wingbeat::fitting
