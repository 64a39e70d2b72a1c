#include "fitting/frame_fitter.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include <ceres/ceres.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "fitting/cost_functions/body_collision_cost.h"
#include "fitting/cost_functions/body_contour_cost.h"
#include "fitting/cost_functions/image_field.h"
#include "fitting/cost_functions/motion_prior_cost.h"
#include "fitting/cost_functions/wing_view_cost.h"
#include "fitting/solve_stage.h"

namespace wingbeat::fitting {
namespace {

constexpr int kProjectedContourPoints = 32;
// Two membranes over one: the darkness rises by 0.1–0.3;
// a step below this is noise, a vein or the other wing's hairs.
constexpr double kMinMembraneStep = 0.05;
// A membrane (D 0.3–0.7) against its own hair brim (≈ 0.1–0.25) and the background beyond.
constexpr double kMinMembraneEdge = 0.1;

// The sphere-frame axis least aligned with the direction to the camera: a stable basis for the
// contour circle (EllipsoidContourPoint).
Eigen::Vector3d HelperAxis(const ModelParameters& p, const Ellipsoid& e, const Camera& camera) {
  const Rigid3d body = p.WorldFromBody();
  const Eigen::Matrix3d axes = body.RotationMatrix() * e.body_from_ellipsoid.toRotationMatrix();
  Eigen::Vector3d o = axes.transpose() * (camera.CenterInWorld() - body * e.center_b);
  o = o.cwiseQuotient(e.semi_axes).normalized();
  int k = 0;
  o.cwiseAbs().minCoeff(&k);
  return Eigen::Vector3d::Unit(k);
}

cv::Point2f ToPoint(const Eigen::Vector2d& px) {
  return {static_cast<float>(px.x()), static_cast<float>(px.y())};
}

// Whether `p` lies outside `box` by more than `reach` px along either axis: then it is farther
// than that from whatever the box bounds, without the distance to every edge of a polygon
// (cv::pointPolygonTest, the costliest test of the fit's set-up).
bool OutsideBoxBy(const cv::Rect2f& box, const cv::Point2f& p, double reach) {
  return p.x < box.x - reach || p.y < box.y - reach || p.x > box.x + box.width + reach ||
         p.y > box.y + box.height + reach;
}

// Hidden behind another part: deeper inside its outline than `margin_px`. A point within the
// margin still lies on the union's boundary (wings pressed together at the clap, a wing edge
// along the body), so it still tells where the silhouette's edge is.
// `box` bounds the polygon: a point outside it by more than the margin reaches is not hidden.
bool Hidden(const std::vector<cv::Point2f>& polygon, const cv::Rect2f& box, const cv::Point2f& p,
            double margin_px) {
  if (polygon.size() < 3) return false;
  if (OutsideBoxBy(box, p, std::max(0.0, -margin_px) + 1)) return false;
  return cv::pointPolygonTest(polygon, p, true) > margin_px;
}

cv::Rect2f Bounds(const std::vector<cv::Point2f>& polygon) {
  if (polygon.empty()) return {};
  return cv::Rect2f(cv::boundingRect(polygon));
}

// Whether full-image pixel `px` (rounded) lies on `mask` (the silhouette's, over `roi`).
bool OnMask(const cv::Mat& mask, const cv::Rect& roi, const cv::Point2f& px) {
  const int x = static_cast<int>(std::lround(px.x)) - roi.x;
  const int y = static_cast<int>(std::lround(px.y)) - roi.y;
  return !mask.empty() && x >= 0 && y >= 0 && x < mask.cols && y < mask.rows &&
         mask.at<uint8_t>(y, x) != 0;
}

}  // namespace

void FrameFitterOptions::Check() const {
  if (outline_points < 8 || span_stations < 2 || chord_stations < 1 || body_contour_points < 8)
    throw MakeError("fit options: too few model samples");
  if (!(robust_px > 0)) throw MakeError("fit options: robust_px must be positive");
  if (max_iterations < 1 || outer_passes < 1) throw MakeError("fit options: iterations ≥ 1");
  if (!(function_tolerance > 0 && function_tolerance < 1))
    throw MakeError("fit options: function_tolerance must lie in (0, 1), got ", function_tolerance);
  if (!(prior_body_rotation_deg > 0 && prior_body_translation_mm > 0 &&
        prior_wing_rotation_deg > 0 && prior_bend_over_r > 0))
    throw MakeError("fit options: prior sigmas must be positive");
  if (!(min_overlap >= 0 && min_overlap <= 1)) throw MakeError("fit options: min_overlap in [0, 1]");
  if (!std::isfinite(hidden_margin_px) || !std::isfinite(body_hidden_margin_px) ||
      !std::isfinite(wing_hidden_margin_px))
    throw MakeError("fit options: the hidden margins must be finite");
  if (!(roll_from_wings_deg >= 0 && roll_from_wings_deg <= 90))
    throw MakeError("fit options: roll_from_wings_deg in [0, 90], got ", roll_from_wings_deg);
  if (!(outline_min_span >= 0 && outline_min_span < 0.8))
    throw MakeError("fit options: outline_min_span in [0, 0.8)");
  fold.Check();
}

cv::Rect ProjectedModel::BoundingBox() const {
  std::vector<cv::Point2f> all;
  for (const auto& part : body_parts) all.insert(all.end(), part.begin(), part.end());
  for (const auto& w : wings) all.insert(all.end(), w.begin(), w.end());
  if (all.empty()) return {};
  return cv::boundingRect(all);
}

FrameFitter::FrameFitter(const CameraRig& rig, const Morphology& morphology,
                         FrameFitterOptions options)
    : rig_(rig), morphology_(morphology), options_(options) {
  options_.Check();
  if (rig_.cameras.empty()) throw MakeError("fit: the calibration has no cameras");
  if (morphology_.body.ellipsoids.empty())
    throw MakeError("fit: the morphology has no body ellipsoids to fit");
  samples_ = SamplePlanform(morphology_.wing, options_.outline_points, options_.span_stations,
                            options_.chord_stations);
  for (const auto& s : samples_.outline) {
    double lo, hi;
    leading_.push_back(morphology_.wing.ChordAt(s.x(), &lo, &hi) && s.y() < 0.5 * (lo + hi));
  }
  if (morphology_.HasMembrane())
    membrane_points_ = MembraneEdgePoints(morphology_.membrane, samples_.outline);
}

ProjectedModel FrameFitter::Project(const ModelParameters& p, int view) const {
  const Camera& cam = rig_.cameras.at(view);
  ProjectedModel m;
  const Rigid3d body = p.WorldFromBody();
  for (const Ellipsoid& e : morphology_.body.ellipsoids) {
    const Eigen::Vector3d helper = HelperAxis(p, e, cam);
    std::vector<cv::Point2f> pts;
    for (int k = 0; k < kProjectedContourPoints; ++k) {
      const Eigen::Vector3d x = EllipsoidContourPoint(
          p.body_rotation.data(), p.body_translation.data(), e, cam.CenterInWorld(),
          2 * kPi * k / kProjectedContourPoints, helper);
      pts.push_back(ToPoint(cam.Project(x)));
    }
    std::vector<cv::Point2f> hull;
    cv::convexHull(pts, hull);
    m.body_parts.push_back(hull);
    m.body_part_boxes.push_back(cv::boundingRect(hull));
  }
  const double r = morphology_.wing.WingLength();
  for (Side side : {Side::kRight, Side::kLeft}) {
    const int w = WingIndex(side);
    const Eigen::Vector3d hinge =
        side == Side::kRight ? morphology_.body.right_hinge_b : morphology_.body.left_hinge_b;
    const Eigen::Vector3d base = body * hinge;
    const HindwingFold<double> fold = morphology_.Fold(p.wing_fold[w]);
    auto world = [&](double xi, double eta) {
      return FoldedWingPointInWorld(base, p.wing_rotation[w].data(), &p.wing_bend[w], fold,
                                    WingSign(side), xi, eta, r);
    };
    for (const auto& s : samples_.outline) {
      const cv::Point2f px = ToPoint(cam.Project(world(s.x(), s.y())));
      m.wings[w].push_back(px);
      if (leading_[&s - samples_.outline.data()]) m.leading_edges[w].push_back(px);
    }
    for (const auto& s : membrane_points_)
      m.membranes[w].push_back(ToPoint(cam.Project(world(s.x(), s.y()))));
    if (const auto& h = morphology_.hindwing_boundary)  // the fold's line, on the forewing
      m.hindwing_boundaries[w] = {ToPoint(cam.Project(world(h->a.x(), h->a.y()))),
                                  ToPoint(cam.Project(world(h->b.x(), h->b.y())))};
    m.wing_bases[w] = ToPoint(cam.Project(world(0, 0)));
    m.wing_tips[w] = ToPoint(cam.Project(world(r, 0)));
  }
  m.head = ToPoint(cam.Project(body * morphology_.body.head_b));
  m.abdomen_tip = ToPoint(cam.Project(body * morphology_.body.abdomen_tip_b));
  return m;
}

cv::Rect FrameFitter::RoiFor(const ModelParameters& p, int view) const {
  const Camera& cam = rig_.cameras.at(view);
  cv::Rect box = Project(p, view).BoundingBox();
  const int m = options_.roi_margin_px;
  box = cv::Rect(box.x - m, box.y - m, box.width + 2 * m, box.height + 2 * m);
  return box & cv::Rect(0, 0, cam.width, cam.height);
}

double FrameFitter::Overlap(const ProjectedModel& model, const Silhouette& view) const {
  if (view.wing_mask.empty()) return 0;
  cv::Mat filled = cv::Mat::zeros(view.wing_mask.size(), CV_8U);
  const cv::Point2f offset(static_cast<float>(view.roi.x), static_cast<float>(view.roi.y));
  auto fill = [&](const std::vector<cv::Point2f>& poly) {
    if (poly.size() < 3) return;
    std::vector<cv::Point> pts;
    for (const auto& q : poly) pts.emplace_back(cvRound(q.x - offset.x), cvRound(q.y - offset.y));
    cv::fillPoly(filled, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(255));
  };
  for (const auto& part : model.body_parts) fill(part);
  for (const auto& w : model.wings) fill(w);
  const double inter = cv::countNonZero(filled & view.wing_mask);
  const double uni = cv::countNonZero(filled | view.wing_mask);
  return uni > 0 ? inter / uni : 0;
}

namespace {

// A problem that owns the manifolds given to it (each pass builds its own).
ceres::Problem::Options OwningManifolds() {
  ceres::Problem::Options options;
  options.manifold_ownership = ceres::TAKE_OWNERSHIP;
  return options;
}

// The wing blocks' covariance (see FrameFitResult). EigenQuaternionManifold's tangent δ turns
// q by exp(δ) on the left, a world-frame rotation by 2|δ|: Σ_ω = 4 Σ_δ.
void WingCovariance(ceres::Problem* problem, const ceres::Solver::Summary& summary,
                    int residuals, FrameFitResult* result) {
  ModelParameters& p = result->parameters;
  if (residuals <= 8) return;
  ceres::Covariance::Options options;
  options.algorithm_type = ceres::DENSE_SVD;
  ceres::Covariance covariance(options);
  std::vector<std::pair<const double*, const double*>> blocks;
  for (int w = 0; w < 2; ++w) {
    blocks.emplace_back(p.wing_rotation[w].data(), p.wing_rotation[w].data());
    blocks.emplace_back(&p.wing_bend[w], &p.wing_bend[w]);
  }
  if (!covariance.Compute(blocks, problem)) return;
  const double s2 = 2 * summary.final_cost / (residuals - 8);
  for (int w = 0; w < 2; ++w) {
    double c[9], b = NAN;
    if (!covariance.GetCovarianceBlockInTangentSpace(p.wing_rotation[w].data(),
                                                     p.wing_rotation[w].data(), c) ||
        !covariance.GetCovarianceBlock(&p.wing_bend[w], &p.wing_bend[w], &b))
      continue;
    result->wing_rotation_covariance[w] = 4 * s2 * Eigen::Map<Eigen::Matrix3d>(c);
    result->bend_variance[w] = s2 * b;
  }
}

// What the images alone say of the body pose: Σ = s² (JᵀJ)⁻¹ over the contour residuals (the
// priors toward the prediction and, in the temporal refinement, toward the neighbours are left
// out, so a pose the outline does not pin shows as uncertain), s² = 2 cost / (N − 6). J is in
// the quaternion manifold's tangent δ (a world-frame rotation by 2δ, as in WingCovariance)
// and the translation (mm). NaN when N ≤ 6 or JᵀJ is singular.
Eigen::Matrix<double, 6, 6> BodyCovariance(ceres::Problem* problem,
                                           const std::vector<ceres::ResidualBlockId>& blocks,
                                           double* body_q, double* body_t) {
  Eigen::Matrix<double, 6, 6> nan = Eigen::Matrix<double, 6, 6>::Constant(NAN);
  if (blocks.empty()) return nan;
  ceres::Problem::EvaluateOptions eval;
  eval.residual_blocks = blocks;
  eval.parameter_blocks = {body_q, body_t};
  double cost = 0;
  ceres::CRSMatrix jac;
  if (!problem->Evaluate(eval, &cost, nullptr, nullptr, &jac)) return nan;
  const int n = jac.num_rows;
  if (n <= 6 || jac.num_cols != 6) return nan;
  Eigen::Matrix<double, 6, 6> jtj = Eigen::Matrix<double, 6, 6>::Zero();
  for (int r = 0; r < n; ++r) {
    Eigen::Matrix<double, 6, 1> row = Eigen::Matrix<double, 6, 1>::Zero();
    for (int k = jac.rows[size_t(r)]; k < jac.rows[size_t(r) + 1]; ++k)
      row[jac.cols[size_t(k)]] = jac.values[size_t(k)];
    jtj += row * row.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(jtj);
  if (eig.info() != Eigen::Success || !(eig.eigenvalues()(0) > 1e-12 * eig.eigenvalues()(5)))
    return nan;
  const double s2 = 2 * cost / (n - 6);
  Eigen::Matrix<double, 6, 6> cov = s2 * eig.eigenvectors() *
                                    eig.eigenvalues().cwiseInverse().asDiagonal() *
                                    eig.eigenvectors().transpose();
  cov.topRows<3>() *= 2;  // δ → world rotation vector ω = 2δ
  cov.leftCols<3>() *= 2;
  return cov;
}

}  // namespace

std::string FrameFitter::PrepareFields(const std::vector<Silhouette>& views,
                                       std::vector<std::unique_ptr<ImageField>>* body_fields,
                                       std::vector<std::unique_ptr<ImageField>>* wing_fields) const {
  if (views.size() != rig_.cameras.size())
    throw MakeError("fit: ", views.size(), " views for ", rig_.cameras.size(), " cameras");
  std::string blind;
  for (size_t c = 0; c < views.size(); ++c) {
    const Silhouette& s = views[c];
    if (s.frame_size != cv::Size(rig_.cameras[c].width, rig_.cameras[c].height))
      throw MakeError("fit: camera '", rig_.cameras[c].name, "' frame is ", s.frame_size.width,
                      "×", s.frame_size.height, " but calibrated for ", rig_.cameras[c].width,
                      "×", rig_.cameras[c].height);
    if (s.dark_pixels == 0) {
      blind += (blind.empty() ? "" : ",") + rig_.cameras[c].name;
      continue;
    }
    body_fields->push_back(std::make_unique<ImageField>(s.body_sdf, s.roi));
    if (wing_fields) wing_fields->push_back(std::make_unique<ImageField>(s.wing_sdf, s.roi));
  }
  return blind.empty() ? std::string() : "camera_sees_nothing:" + blind;
}

namespace {
cv::Rect2f InnerRoi(const cv::Rect& roi) {
  return cv::Rect2f(roi.x + 1.f, roi.y + 1.f, roi.width - 2.f, roi.height - 2.f);
}
}  // namespace

FrameFitResult FrameFitter::FitBody(const std::vector<Silhouette>& views,
                                    const ModelParameters& initial,
                                    const ModelParameters* prior) const {
  FrameFitResult result;
  result.parameters = initial;
  if (!initial.AllFinite() || (prior && !prior->AllFinite())) {
    result.flag = "non_finite_start";  // as in Fit
    return result;
  }
  std::vector<std::unique_ptr<ImageField>> body_fields;
  result.flag = PrepareFields(views, &body_fields, nullptr);
  if (result.flag.empty()) BodyStage(views, body_fields, prior, &result);
  return result;
}

namespace {
// The darkness at px + s·normal, averaged over three lines parallel to the normal 1 px apart
// (noise), bilinear; NaN outside the view's roi.
double DarknessAcross(const Silhouette& view, const Eigen::Vector2d& px,
                      const Eigen::Vector2d& normal, double s) {
  const cv::Mat& d = view.darkness;
  const Eigen::Vector2d tangent(-normal.y(), normal.x());
  double sum = 0;
  int n = 0;
  for (int l = -1; l <= 1; ++l) {
    const Eigen::Vector2d q = px + s * normal + double(l) * tangent;
    const double x = q.x() - view.roi.x, y = q.y() - view.roi.y;
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    if (x0 < 0 || y0 < 0 || x0 + 1 >= d.cols || y0 + 1 >= d.rows) continue;
    const double fx = x - x0, fy = y - y0;
    sum += (1 - fy) * ((1 - fx) * d.at<float>(y0, x0) + fx * d.at<float>(y0, x0 + 1)) +
           fy * ((1 - fx) * d.at<float>(y0 + 1, x0) + fx * d.at<float>(y0 + 1, x0 + 1));
    ++n;
  }
  return n ? sum / n : NAN;
}

// The sample (in the profile's 0.25 px steps) refined by a parabola through the drops around
// the steepest one.
double RefineSteepest(const std::vector<double>& v, int steepest, double steepest_drop,
                      double step) {
  if (steepest < 3 || steepest + 3 >= static_cast<int>(v.size())) return 0;
  const double before = v[steepest + 1] - v[steepest - 3], after = v[steepest + 3] - v[steepest - 1];
  const double curvature = before - 2 * steepest_drop + after;
  return curvature > 0 ? std::clamp(0.5 * (before - after) / curvature, -0.5, 0.5) * step : 0;
}
}  // namespace

MembraneStep LocateMembraneStep(const Silhouette& view, const Eigen::Vector2d& px,
                                const Eigen::Vector2d& normal, double min_step) {
  MembraneStep out;
  constexpr double kStep = 0.25, kSearch = 4, kSide = 2;
  const int n = static_cast<int>(2 * (kSearch + 0.5) / kStep) + 1;
  std::vector<double> v(n);
  for (int i = 0; i < n; ++i) {
    v[i] = DarknessAcross(view, px, normal, -(kSearch + 0.5) + i * kStep);
    if (!std::isfinite(v[i])) return out;
  }
  int steepest = -1;
  double steepest_drop = 0;  // v(s + 0.5) − v(s − 0.5), most negative
  for (int i = 2; i + 2 < n; ++i) {
    const double drop = v[i + 2] - v[i - 2];
    if (drop < steepest_drop) {
      steepest_drop = drop;
      steepest = i;
    }
  }
  if (steepest < 0) return out;
  const double s =
      -(kSearch + 0.5) + steepest * kStep + RefineSteepest(v, steepest, steepest_drop, kStep);
  out.step = DarknessAcross(view, px, normal, s - kSide) - DarknessAcross(view, px, normal, s + kSide);
  if (!(out.step >= min_step)) return out;
  out.found = true;
  out.distance_px = s;
  return out;
}

namespace {

// The least-squares fit of a membrane edge's darkness profile d(u) (LocateMembraneEdge):
//   D(u) = D_0 + D_m (1 − Φ(u − s)) + D_h (Φ(u − s) − Φ(u − s − b))
// for an edge shift s on a grid of kShift steps, the three darknesses linear.
class BrimEdgeProfile {
 public:
  static constexpr double kSample = 0.5, kSearch = 4, kShift = 0.25;

  struct Fit {
    double sse = 0;
    Eigen::Vector3d coef = Eigen::Vector3d::Zero();  // D_0, D_m, D_h
  };

  // The profile from inside the membrane to beyond the brim's tips; false where it leaves the
  // view's roi.
  bool Sample(const Silhouette& view, const Eigen::Vector2d& px, const Eigen::Vector2d& normal,
              double brim_px) {
    brim_ = brim_px >= 0.5;
    brim_px_ = brim_px;
    sigma_ = std::hypot(view.optical_blur_px, 0.3);  // the lens and the pixel
    for (double s = -kSearch - 3; s <= kSearch + std::max(brim_px, 0.0) + 3 + 1e-9; s += kSample) {
      const double v = DarknessAcross(view, px, normal, s);
      if (!std::isfinite(v)) return false;
      u_.push_back(s);
      d_.push_back(v);
    }
    Tabulate();
    return true;
  }

  // The fit at s = −kSearch + j kShift, in one pass: the normal equations, and the residual
  // from them, Σr² = dᵀd − coefᵀ Aᵀd.
  Fit At(int j) const {
    Fit f;
    // The rows are (1, a_i, b_i): the sums of their products, by hand (an Eigen rank update
    // of a 3 × 3 was a tenth of a fit's time).
    double sa = 0, sb = 0, saa = 0, sab = 0, sbb = 0, sad = 0, sbd = 0;
    const int n = static_cast<int>(u_.size());
    for (int i = 0; i < n; ++i) {
      const int q = q0_[i] - j;
      const double a = 1 - phi_edge_[q], b = brim_ ? phi_edge_[q] - phi_tips_[q] : 0.0;
      sa += a;
      sb += b;
      saa += a * a;
      sab += a * b;
      sbb += b * b;
      sad += a * d_[i];
      sbd += b * d_[i];
    }
    Eigen::Matrix3d ata;
    ata << n, sa, sb, sa, saa, sab, sb, sab, brim_ ? sbb : 1.0;
    const Eigen::Vector3d atd(sum_d_, sad, sbd);
    f.coef = ata.ldlt().solve(atd);
    f.sse = dtd_ - f.coef.dot(atd);
    return f;
  }

  bool brim() const { return brim_; }

 private:
  // u_i − s is a whole number q of shift steps (u on a 0.5 px grid, s on a 0.25 px one): Φ(q)
  // and Φ(q − b) tabulated once per profile instead of once per sample and shift.
  void Tabulate() {
    static_assert(kSample == 2 * kShift);
    auto phi = [&](double z) { return 0.5 * std::erfc(-z / (sigma_ * std::sqrt(2.0))); };
    const int q_lo = static_cast<int>(std::lround((u_.front() - kSearch) / kShift));
    const int q_hi = static_cast<int>(std::lround((u_.back() + kSearch) / kShift));
    phi_edge_.resize(q_hi - q_lo + 1);
    phi_tips_.resize(q_hi - q_lo + 1);
    for (int q = q_lo; q <= q_hi; ++q) {
      phi_edge_[q - q_lo] = phi(q * kShift);
      phi_tips_[q - q_lo] = brim_ ? phi(q * kShift - brim_px_) : 0.0;
    }
    for (size_t i = 0; i < u_.size(); ++i) {
      q0_.push_back(static_cast<int>(std::lround((u_[i] + kSearch) / kShift)) - q_lo);
      dtd_ += d_[i] * d_[i];
      sum_d_ += d_[i];
    }
  }

  bool brim_ = false;
  double brim_px_ = 0, sigma_ = 0;
  std::vector<double> u_, d_;
  std::vector<double> phi_edge_, phi_tips_;
  std::vector<int> q0_;  // u_i's index in shift steps, less q_lo
  double dtd_ = 0, sum_d_ = 0;
};

}  // namespace

MembraneStep LocateMembraneEdge(const Silhouette& view, const Eigen::Vector2d& px,
                                const Eigen::Vector2d& normal, double brim_px, double min_step) {
  using Profile = BrimEdgeProfile;
  MembraneStep out;
  Profile profile;
  if (!profile.Sample(view, px, normal, brim_px)) return out;
  // The residual is smooth in s (σ ≥ the grid): every other shift first, then the two beside
  // the least of those.
  const int m = static_cast<int>(2 * Profile::kSearch / Profile::kShift) + 1;
  std::vector<Profile::Fit> fits(m);
  std::vector<bool> done(m, false);
  auto fit = [&](int j) -> const Profile::Fit& {
    if (!done[j]) {
      fits[j] = profile.At(j);
      done[j] = true;
    }
    return fits[j];
  };
  int best = 0;
  for (int j = 0; j < m; j += 2)
    if (fit(j).sse < fit(best).sse) best = j;
  const int coarse = best;
  for (int j : {coarse - 1, coarse + 1})
    if (j >= 0 && j < m && fit(j).sse < fit(best).sse) best = j;
  if (best == 0 || best + 1 == m) return out;  // at the search's end: the edge lies farther off
  // A parabola through the three around the least.
  const double a = fit(best - 1).sse, b = fit(best).sse, c = fit(best + 1).sse;
  double shift = -Profile::kSearch + best * Profile::kShift;
  if (a + c - 2 * b > 0)
    shift += std::clamp(0.5 * (a - c) / (a + c - 2 * b), -0.5, 0.5) * Profile::kShift;
  const Eigen::Vector3d& coef = fits[best].coef;
  out.step = coef(1) - (profile.brim() ? coef(2) : 0.0);
  if (!(out.step >= min_step) || !(coef(1) >= min_step)) return out;
  out.found = true;
  out.distance_px = shift;
  return out;
}

BodyEdge LocateBodyEdge(const Silhouette& view, const ImageField& body_sdf,
                        const Eigen::Vector2d& px, const Eigen::Vector2d& normal,
                        double body_threshold) {
  BodyEdge edge;
  auto darkness_at = [&](double s) { return DarknessAcross(view, px, normal, s); };
  constexpr double kStep = 0.25;   // px between profile samples
  constexpr double kReach = 7;     // the profile spans ±kReach
  constexpr double kSearch = 4;    // the edge is looked for within ±kSearch of px
  constexpr double kSide = 2.5;    // the darkness on either side, this far from the edge
  constexpr double kMinContrast = 0.3;  // inside − outside
  constexpr double kOpaque = 0.1;       // the inside is opaque above threshold + this
  const int n = static_cast<int>(2 * kReach / kStep) + 1;
  std::vector<double> v(n);
  for (int i = 0; i < n; ++i) {
    v[i] = darkness_at(-kReach + i * kStep);
    if (!std::isfinite(v[i])) return edge;  // at the roi's border: kFar, the plain residual
  }
  bool above = false, below = false;
  int steepest = -1;
  double steepest_drop = 0;  // v(s + 0.5) − v(s − 0.5), most negative
  for (int i = 2; i + 2 < n; ++i) {
    if (std::abs(-kReach + i * kStep) > kSearch) continue;
    above |= v[i] > body_threshold;
    below |= v[i] < body_threshold;
    const double drop = v[i + 2] - v[i - 2];
    if (drop < steepest_drop) {
      steepest_drop = drop;
      steepest = i;
    }
  }
  if (!below) {
    // Dark all along: deep inside the body (the model is far off: kFar), or the edge lies
    // against something nearly as dark (the other wing doubled over a membrane, a leg, a vein),
    // where the threshold's boundary is not the body's.
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    if (*hi - *lo > 0.15) edge.kind = BodyEdge::kHidden;
    return edge;
  }
  if (!above || steepest < 0) return edge;  // no body near px: kFar
  const double s_edge = -kReach + steepest * kStep + RefineSteepest(v, steepest, steepest_drop, kStep);
  edge.darkness_inside = darkness_at(s_edge - kSide);
  edge.darkness_outside = darkness_at(s_edge + kSide);
  if (!(edge.darkness_inside > body_threshold + kOpaque)) {
    edge.kind = BodyEdge::kPale;
    return edge;
  }
  if (!(edge.darkness_inside - edge.darkness_outside > kMinContrast)) {
    edge.kind = BodyEdge::kHidden;
    return edge;
  }
  edge.kind = BodyEdge::kFound;
  edge.distance_px = s_edge;
  const Eigen::Vector2d at = px + s_edge * normal;
  edge.sdf = body_sdf.At(at.x(), at.y());
  return edge;
}

// One outer pass of stage 1: the body pose from its ellipsoids' contours in every view, with
// its priors toward the prediction.
class FrameFitter::BodyPass {
 public:
  BodyPass(const FrameFitter& fitter, int pass, const std::vector<Silhouette>& views,
           const std::vector<std::unique_ptr<ImageField>>& body_fields,
           const ModelParameters* prior, FrameFitResult* result)
      : f_(fitter), o_(fitter.options_), pass_(pass), views_(views), body_fields_(body_fields),
        prior_(prior), result_(result), p_(result->parameters),
        body_q_(p_.body_rotation.data()), body_t_(p_.body_translation.data()),
        problem_(OwningManifolds()) {}

  // Builds and solves the problem; false where Ceres failed.
  bool Run() {
    // The located edges from the second pass on: the first brings a rough start (the automatic
    // search's, a far-off guess) near the body on the threshold's boundary, whose basin is wide.
    locate_edges_ = o_.body_edge_from_darkness && (pass_ > 0 || o_.outer_passes == 1);
    problem_.AddParameterBlock(body_q_, 4, new ceres::EigenQuaternionManifold);
    problem_.AddParameterBlock(body_t_, 3);
    int residuals = 0;
    for (size_t c = 0; c < views_.size(); ++c) {
      const ProjectedModel pm = f_.Project(p_, static_cast<int>(c));
      for (size_t e = 0; e < f_.morphology_.body.ellipsoids.size(); ++e)
        residuals += AddContour(c, e, pm);
    }
    if (prior_) AddPriors();
    const ceres::Solver::Summary summary = SolveProblem(&problem_, o_);
    result_->iterations += static_cast<int>(summary.iterations.size());
    result_->body_cost = summary.final_cost;
    result_->residuals = residuals;
    if (summary.termination_type == ceres::FAILURE) return false;
    if (pass_ == o_.outer_passes - 1)
      result_->body_covariance = BodyCovariance(&problem_, contour_blocks_, body_q_, body_t_);
    return true;
  }

 private:
  // Ellipsoid e's exposed contour points in view c, one block (body_contour_cost.h); returns
  // the residuals added.
  int AddContour(size_t c, size_t e, const ProjectedModel& pm) {
    const Camera& cam = f_.rig_.cameras[c];
    const Ellipsoid& el = f_.morphology_.body.ellipsoids[e];
    const Eigen::Vector3d helper = HelperAxis(p_, el, cam);
    const EllipsoidContour<double> contour(body_q_, body_t_, el, cam.CenterInWorld(), helper);
    std::vector<double> angles, offsets;
    ContourPoints(c, e, pm, contour, &angles, &offsets);
    if (angles.empty()) return 0;
    auto* cost = new BodyContourCost(cam, *body_fields_[c], el, std::move(angles), helper,
                                     o_.robust_px, std::move(offsets));
    const int n = cost->NumResiduals();
    contour_blocks_.push_back(problem_.AddResidualBlock(
        new ceres::AutoDiffCostFunction<BodyContourCost, ceres::DYNAMIC, 4, 3>(cost, n), nullptr,
        body_q_, body_t_));
    return n;
  }

  // The contour points' angles not hidden by another part, each with the SDF at its located
  // edge as the offset (0: the threshold's boundary).
  void ContourPoints(size_t c, size_t e, const ProjectedModel& pm,
                     const EllipsoidContour<double>& contour, std::vector<double>* angles,
                     std::vector<double>* offsets) const {
    const Camera& cam = f_.rig_.cameras[c];
    const Silhouette& view = views_[c];
    const cv::Rect2f inner = InnerRoi(view.roi);
    const Eigen::Vector2d centre_px =
        cam.Project(p_.WorldFromBody() * f_.morphology_.body.ellipsoids[e].center_b);
    std::vector<double> plain;  // all of them, for the plain residuals
    int pale = 0;
    for (int k = 0; k < o_.body_contour_points; ++k) {
      const double angle = 2 * kPi * (k + 0.5) / o_.body_contour_points;
      const Eigen::Vector2d pxd = cam.Project(contour.Point(angle));
      const cv::Point2f px = ToPoint(pxd);
      if (!inner.contains(px)) continue;
      bool hidden = false;
      for (size_t o = 0; o < pm.body_parts.size() && !hidden; ++o)
        hidden = o != e && Hidden(pm.body_parts[o], pm.body_part_boxes[o], px, o_.hidden_margin_px);
      if (hidden) continue;
      plain.push_back(angle);
      double offset = 0;  // the plain threshold's boundary unless the edge is found
      if (locate_edges_) {
        const Eigen::Vector2d t =
            cam.Project(contour.Point(angle + 0.01)) - cam.Project(contour.Point(angle - 0.01));
        Eigen::Vector2d normal(t.y(), -t.x());
        normal.normalize();
        if (normal.dot(pxd - centre_px) < 0) normal = -normal;
        const BodyEdge edge =
            LocateBodyEdge(view, *body_fields_[c], pxd, normal, view.body_threshold);
        pale += edge.kind == BodyEdge::kPale;
        if (edge.kind == BodyEdge::kHidden || edge.kind == BodyEdge::kPale) continue;
        if (edge.kind == BodyEdge::kFound) offset = edge.sdf;
      }
      angles->push_back(angle);
      offsets->push_back(offset);
    }
    // A body paler than opaque along most of its outline in this view (its lighting, a
    // translucent abdomen): no edge to trust, the threshold's boundary as before. (Edges
    // hidden by a dark neighbour stay left out.)
    if (2 * pale > static_cast<int>(plain.size())) {
      *angles = plain;
      offsets->assign(plain.size(), 0.0);
    }
  }

  // The body's priors toward the motion prediction.
  void AddPriors() {
    problem_.AddResidualBlock(
        new ceres::AutoDiffCostFunction<QuaternionPriorCost, 3, 4>(new QuaternionPriorCost(
            prior_->body_rotation, DegToRad(o_.prior_body_rotation_deg))),
        nullptr, body_q_);
    problem_.AddResidualBlock(
        new ceres::AutoDiffCostFunction<VectorPriorCost<3>, 3, 3>(new VectorPriorCost<3>(
            prior_->body_translation.data(), o_.prior_body_translation_mm)),
        nullptr, body_t_);
  }

  const FrameFitter& f_;
  const FrameFitterOptions& o_;
  const int pass_;
  const std::vector<Silhouette>& views_;
  const std::vector<std::unique_ptr<ImageField>>& body_fields_;
  const ModelParameters* prior_;
  FrameFitResult* result_;
  ModelParameters& p_;       // result_'s parameters
  double* body_q_;           // the problem's blocks: p_'s body rotation and translation
  double* body_t_;
  ceres::Problem problem_;
  bool locate_edges_ = false;
  std::vector<ceres::ResidualBlockId> contour_blocks_;
};

void FrameFitter::BodyStage(const std::vector<Silhouette>& views,
                            const std::vector<std::unique_ptr<ImageField>>& body_fields,
                            const ModelParameters* prior, FrameFitResult* result) const {
  for (int pass = 0; pass < options_.outer_passes; ++pass)
    if (!BodyPass(*this, pass, views, body_fields, prior, result).Run()) break;
}

double OutlineSmearOffset(const OutlineSmear& smear, const Silhouette& view, const cv::Point2f& px,
                          const cv::Point2f& tangent, const Eigen::Vector2d& displacement) {
  const double len = std::hypot(tangent.x, tangent.y);
  if (view.edge_darkness.empty() || !(len > 1e-6)) return 0;
  // Only |displacement · n| enters, so the polygon's orientation does not matter.
  const double along_normal =
      std::abs(displacement.x() * tangent.y - displacement.y() * tangent.x) / len;
  const cv::Point2f at = px - cv::Point2f(view.roi.tl());
  const int x = std::clamp(cvRound(at.x), 0, view.edge_darkness.cols - 1);
  const int y = std::clamp(cvRound(at.y), 0, view.edge_darkness.rows - 1);
  SilhouetteOptions so = smear.silhouette;
  so.wing_threshold = view.wing_threshold;  // the view's own (EffectiveThresholds)
  const double d = EdgeCorrectionDarkness(view.edge_darkness.at<float>(y, x), so);
  const double sigma = EdgeCorrectionSigma(so);
  return SmearedCrossingOffset(so.wing_threshold, d, sigma, along_normal) -
         ThresholdCrossingOffset(so.wing_threshold, d, sigma);
}

double FrameFitter::TipDistanceOverR(const ModelParameters& p) const {
  const Rigid3d body = p.WorldFromBody();
  const double r = morphology_.wing.WingLength();
  const Eigen::Vector3d tip_right = body * morphology_.body.right_hinge_b + r * p.WorldFromWing(0).col(1),
                        tip_left = body * morphology_.body.left_hinge_b + r * p.WorldFromWing(1).col(1);
  return (tip_right - tip_left).norm() / r;
}

bool FrameFitter::RollFromWings(const ModelParameters& p) const {
  if (!(options_.roll_from_wings_deg > 0)) return false;
  // Where the wings lie against each other (the clap) their outlines merge and do not tell
  // one hinge from the other: the roll stays the body stage's there.
  return TipDistanceOverR(p) >= options_.roll_min_tip_distance_over_r;
}

bool FrameFitter::MembraneStepSample(const ProjectedModel& pm, const Silhouette& view, int w,
                                     size_t k, WingViewCost::Sample* sample) const {
  // The search spans ±4 px and the step is read 2 px either side: no body, and no edge of the
  // other wing, within that reach.
  constexpr double kClear = 6.5;
  if (pm.membranes[w].empty() || pm.membranes[1 - w].empty()) return false;
  const auto& m = pm.membranes[w];
  const size_t n = m.size();
  const cv::Point2f at = m[k];
  for (size_t e = 0; e < pm.body_parts.size(); ++e) {
    // Farther than kClear outside the part's box is farther than that from the part.
    if (e < pm.body_part_boxes.size() && OutsideBoxBy(pm.body_part_boxes[e], at, kClear))
      continue;
    if (cv::pointPolygonTest(pm.body_parts[e], at, true) > -kClear) return false;
  }
  // (The other wing's membrane lies inside its outline: outside the outline's box by more
  // than kClear, the point is clear of both.)
  const bool near_other = !OutsideBoxBy(Bounds(pm.wings[1 - w]), at, kClear + 1);
  const bool over_other =
      near_other && cv::pointPolygonTest(pm.membranes[1 - w], at, true) >= kClear;
  if (!over_other && near_other && cv::pointPolygonTest(pm.wings[1 - w], at, true) > -kClear)
    return false;
  const cv::Point2f t = m[(k + 1) % n] - m[(k + n - 1) % n];
  const double len = std::hypot(t.x, t.y);
  if (!(len > 0.5)) return false;  // edge-on here: no direction to look along
  Eigen::Vector2d normal(t.y / len, -t.x / len);
  const Eigen::Vector2d x(at.x, at.y);
  auto depth = [&](double s) {
    const Eigen::Vector2d q = x + s * normal;
    return cv::pointPolygonTest(m, cv::Point2f(float(q.x()), float(q.y())), true);
  };
  if (depth(1.5) > depth(-1.5)) normal = -normal;  // outward: out of this wing's membrane
  // A sliver (the wing nearly edge-on): its other side's edge lies within the search.
  if (depth(-3) < 1.5) return false;
  // The brim's projected width here: its tips are the outline's sample.
  const double brim_px =
      std::max(0.0, normal.dot(Eigen::Vector2d(pm.wings[w][k].x, pm.wings[w][k].y) - x));
  const MembraneStep step = over_other
                                 ? LocateMembraneStep(view, x, normal, kMinMembraneStep)
                                 : LocateMembraneEdge(view, x, normal, brim_px, kMinMembraneEdge);
  if (!step.found) return false;
  sample->xi = membrane_points_[k].x();
  sample->eta = membrane_points_[k].y();
  sample->step = true;
  sample->target = x + step.distance_px * normal;
  sample->normal = normal;
  sample->step_weight = options_.membrane_step_weight;
  return true;
}

FrameFitResult FrameFitter::Fit(const std::vector<Silhouette>& views,
                                const ModelParameters& initial, const ModelParameters* prior,
                                const OutlineSmear* smear) const {
  FrameFitResult result;
  result.parameters = initial;
  // Ceres aborts the process on a non-finite parameter block: a start or prior that is not a
  // pose (a caller's bug, a corrupt guess) is a flagged frame instead.
  if (!initial.AllFinite() || (prior && !prior->AllFinite())) {
    result.flag = "non_finite_start";
    return result;
  }
  std::vector<std::unique_ptr<ImageField>> body_fields, wing_fields;
  result.flag = PrepareFields(views, &body_fields, &wing_fields);
  if (!result.flag.empty()) return result;
  // Stage 1: the body alone, from its ellipsoids' contours.
  if (options_.fit_body) BodyStage(views, body_fields, prior, &result);
  // Stage 2: both wings, the body held but for its roll.
  WingStage(views, wing_fields, prior, smear, &result);
  // Stage 3: the hindwing fold γ where the wings are near (fold_stage.h).
  FitHindwingFold(*this, views, wing_fields, prior, &result);
  ScoreOverlap(views, &result);
  return result;
}

void FrameFitter::ScoreOverlap(const std::vector<Silhouette>& views, FrameFitResult* result) const {
  for (size_t c = 0; c < views.size(); ++c)
    result->overlap.push_back(Overlap(Project(result->parameters, static_cast<int>(c)), views[c]));
  if (MeanOverlap(*result) < options_.min_overlap) result->flag = "low_overlap";
}

// One outer pass of stage 2: both wings with the body held but for its roll δ about the long
// axis through the ellipsoids' centroid (outlines, interiors and the membranes' edges,
// collisions and priors), at the hinges and visibility of the linearisation point.
class FrameFitter::WingPass {
 public:
  WingPass(const FrameFitter& fitter, int pass, const std::vector<Silhouette>& views,
           const std::vector<std::unique_ptr<ImageField>>& wing_fields,
           const ModelParameters* prior, const OutlineSmear* smear, FrameFitResult* result)
      : f_(fitter), o_(fitter.options_), pass_(pass), views_(views), wing_fields_(wing_fields),
        prior_(prior), smear_(smear), result_(result), p_(result->parameters),
        r_(fitter.morphology_.wing.WingLength()), problem_(OwningManifolds()) {}

  // Builds and solves the problem; false where Ceres failed.
  bool Run() {
    SetUp();
    AddParameters();
    int residuals = 0;
    for (size_t c = 0; c < views_.size(); ++c) residuals += AddViewCosts(c);
    AddCollisionCosts();
    if (prior_) AddPriors();
    const ceres::Solver::Summary summary = SolveProblem(&problem_, o_);
    if (fit_roll_) TurnBody();
    result_->iterations += static_cast<int>(summary.iterations.size());
    result_->cost = summary.final_cost;
    result_->converged = summary.termination_type == ceres::CONVERGENCE;
    result_->residuals += residuals;
    if (summary.termination_type == ceres::FAILURE) return false;
    if (pass_ == o_.outer_passes - 1) {
      WingCovariance(&problem_, summary, residuals, result_);
      WingCosts();
    }
    return true;
  }

 private:
  // The hinges and the roll's axis at the linearisation point, and what this pass fits.
  void SetUp() {
    body_ = p_.WorldFromBody();
    bases_ = {body_ * f_.morphology_.body.right_hinge_b, body_ * f_.morphology_.body.left_hinge_b};
    axis_W_ = body_.RotationMatrix().col(0);
    centroid_W_ = body_ * f_.morphology_.body.EllipsoidCentroid();
    levers_ = {axis_W_.cross(bases_[0] - centroid_W_), axis_W_.cross(bases_[1] - centroid_W_)};
    fit_roll_ = f_.RollFromWings(p_);
    // The exposed membranes' edges from the second pass on (the first brings the outline
    // near), and not at the clap.
    exposed_edges_ = o_.membrane_edges && pass_ >= 1 &&
                     f_.TipDistanceOverR(p_) >= o_.membrane_edges_min_tip_distance_over_r;
  }

  void AddParameters() {
    if (fit_roll_) {
      problem_.AddParameterBlock(&roll_, 1);
      const double zero = 0;
      roll_prior_.push_back(problem_.AddResidualBlock(
          new ceres::AutoDiffCostFunction<VectorPriorCost<1>, 1, 1>(
              new VectorPriorCost<1>(&zero, DegToRad(o_.roll_from_wings_deg))),
          nullptr, &roll_));
    }
    for (int w = 0; w < 2; ++w) {
      problem_.AddParameterBlock(p_.wing_rotation[w].data(), 4, new ceres::EigenQuaternionManifold);
      problem_.AddParameterBlock(&p_.wing_bend[w], 1);
      problem_.SetParameterLowerBound(&p_.wing_bend[w], 0, -o_.max_bend_over_r * r_);
      problem_.SetParameterUpperBound(&p_.wing_bend[w], 0, o_.max_bend_over_r * r_);
    }
  }

  // View c's outline and interior samples of both wings, one block per wing (wing_view_cost.h);
  // returns the residuals added.
  int AddViewCosts(size_t c) {
    const Camera& cam = f_.rig_.cameras[c];
    const ProjectedModel pm = f_.Project(p_, static_cast<int>(c));
    int residuals = 0;
    for (Side side : {Side::kRight, Side::kLeft}) {
      const int w = WingIndex(side);
      double* q = p_.wing_rotation[w].data();
      double* bend = &p_.wing_bend[w];
      std::vector<WingViewCost::Sample> samples = OutlineSamples(pm, c, w);
      for (const auto& s : f_.samples_.interior) samples.push_back({s.x(), s.y(), true});
      auto* cost = new WingViewCost(cam, *wing_fields_[c], bases_[w], WingSign(side), r_,
                                    std::move(samples), o_.interior_weight,
                                    o_.interior_margin_px, o_.robust_px);
      cost->fold = f_.morphology_.Fold(p_.wing_fold[w]);  // γ held here (stage 3 fits it)
      const int n = cost->NumResiduals();
      if (fit_roll_) {
        cost->lever_W = levers_[w];
        wing_blocks_[w].push_back(problem_.AddResidualBlock(
            new ceres::AutoDiffCostFunction<WingViewCost, ceres::DYNAMIC, 4, 1, 1>(cost, n),
            nullptr, q, bend, &roll_));
      } else {
        wing_blocks_[w].push_back(problem_.AddResidualBlock(
            new ceres::AutoDiffCostFunction<WingViewCost, ceres::DYNAMIC, 4, 1>(cost, n),
            nullptr, q, bend));
      }
      residuals += n;
    }
    return residuals;
  }

  // Wing w's exposed outline samples in view c: those inside the roi, beyond the stalk and not
  // hidden by the other wing or the body, each with its exposure smear's offset. Behind the
  // other wing, the membrane's edge where it shows through; exposed, the membrane's edge in
  // place of the mask's boundary inside the hair brim (exposed_edges_).
  std::vector<WingViewCost::Sample> OutlineSamples(const ProjectedModel& pm, size_t c, int w) const {
    const Silhouette& view = views_[c];
    const cv::Rect2f inner = InnerRoi(view.roi);
    const bool with_steps = o_.membrane_step_weight > 0 && !pm.membranes[w].empty();
    const auto& outline_px = pm.wings[w];
    const size_t n_outline = outline_px.size();
    const cv::Rect2f other_box = Bounds(pm.wings[1 - w]);
    const bool smeared = smear_ && c < smear_->per_view.size() &&
                         smear_->per_view[c][w].size() == n_outline && !view.edge_darkness.empty();
    std::vector<WingViewCost::Sample> samples;
    for (size_t k = 0; k < n_outline; ++k) {
      const cv::Point2f px = outline_px[k];
      if (!inner.contains(px)) continue;
      if (f_.samples_.outline[k].x() < o_.outline_min_span * r_) continue;
      const bool behind_wing = Hidden(pm.wings[1 - w], other_box, px, o_.wing_hidden_margin_px);
      bool hidden = behind_wing;
      for (size_t e = 0; e < pm.body_parts.size() && !hidden; ++e)
        hidden = Hidden(pm.body_parts[e], pm.body_part_boxes[e], px, o_.body_hidden_margin_px);
      hidden = hidden || (o_.hide_outline_on_body_mask && OnMask(view.body_mask, view.roi, px));
      if (with_steps && (behind_wing || (!hidden && exposed_edges_))) {
        WingViewCost::Sample step;
        if (f_.MembraneStepSample(pm, view, w, k, &step)) {
          samples.push_back(step);
          continue;
        }
      }
      if (hidden) continue;
      const double offset =
          smeared ? OutlineSmearOffset(*smear_, view, px,
                                       outline_px[(k + 1) % n_outline] -
                                           outline_px[(k + n_outline - 1) % n_outline],
                                       smear_->per_view[c][w][k])
                  : 0.0;
      samples.push_back({f_.samples_.outline[k].x(), f_.samples_.outline[k].y(), false, offset});
    }
    return samples;
  }

  // Wings cannot pass through the body: interior samples inside an ellipsoid cost.
  void AddCollisionCosts() {
    for (Side side : {Side::kRight, Side::kLeft}) {
      const int w = WingIndex(side);
      for (const auto& s : f_.samples_.interior) {
        if (s.x() < o_.collision_min_span * r_) continue;  // the stalk starts on the body
        for (const Ellipsoid& el : f_.morphology_.body.ellipsoids)
          wing_blocks_[w].push_back(problem_.AddResidualBlock(
              new ceres::AutoDiffCostFunction<BodyCollisionCost, 1, 4, 1>(new BodyCollisionCost(
                  body_, el, bases_[w], WingSign(side), s.x(), s.y(), r_, o_.collision_weight)),
              nullptr, p_.wing_rotation[w].data(), &p_.wing_bend[w]));
      }
    }
  }

  // The wings' priors toward the motion prediction.
  void AddPriors() {
    for (int w = 0; w < 2; ++w) {
      wing_blocks_[w].push_back(problem_.AddResidualBlock(
          new ceres::AutoDiffCostFunction<QuaternionPriorCost, 3, 4>(new QuaternionPriorCost(
              prior_->wing_rotation[w], DegToRad(o_.prior_wing_rotation_deg))),
          nullptr, p_.wing_rotation[w].data()));
      wing_blocks_[w].push_back(problem_.AddResidualBlock(
          new ceres::AutoDiffCostFunction<VectorPriorCost<1>, 1, 1>(
              new VectorPriorCost<1>(&prior_->wing_bend[w], o_.prior_bend_over_r * r_)),
          nullptr, &p_.wing_bend[w]));
    }
  }

  // The body turned by δ exactly, about the axis through the centroid (the outline stays).
  void TurnBody() {
    if (!std::isfinite(roll_) || roll_ == 0) return;
    const Eigen::Matrix3d turn = Eigen::AngleAxisd(roll_, axis_W_).toRotationMatrix();
    const Eigen::Quaterniond q(turn * body_.RotationMatrix());
    const Eigen::Vector3d t = centroid_W_ + turn * (body_.translation - centroid_W_);
    p_.body_rotation = {q.x(), q.y(), q.z(), q.w()};
    p_.body_translation = {t.x(), t.y(), t.z()};
  }

  // Each wing's share of the cost; the roll's prior belongs to both wings (they set the roll
  // together): half to each.
  void WingCosts() {
    double roll_cost = 0;
    if (!roll_prior_.empty()) {
      ceres::Problem::EvaluateOptions eval;
      eval.residual_blocks = roll_prior_;
      if (!problem_.Evaluate(eval, &roll_cost, nullptr, nullptr, nullptr)) roll_cost = NAN;
    }
    for (int w = 0; w < 2; ++w) {
      ceres::Problem::EvaluateOptions eval;
      eval.residual_blocks = wing_blocks_[w];
      eval.apply_loss_function = true;
      double cost = 0;
      if (problem_.Evaluate(eval, &cost, nullptr, nullptr, nullptr))
        result_->wing_cost[w] = cost + 0.5 * roll_cost;
    }
  }

  const FrameFitter& f_;
  const FrameFitterOptions& o_;
  const int pass_;
  const std::vector<Silhouette>& views_;
  const std::vector<std::unique_ptr<ImageField>>& wing_fields_;
  const ModelParameters* prior_;
  const OutlineSmear* smear_;
  FrameFitResult* result_;
  ModelParameters& p_;  // result_'s parameters, the problem's blocks
  const double r_;      // the wing length
  ceres::Problem problem_;
  double roll_ = 0;     // δ
  std::vector<ceres::ResidualBlockId> roll_prior_;
  std::array<std::vector<ceres::ResidualBlockId>, 2> wing_blocks_;  // per-wing cost
  Rigid3d body_;
  std::array<Eigen::Vector3d, 2> bases_, levers_;  // the hinges, and ∂hinge / ∂δ
  Eigen::Vector3d axis_W_, centroid_W_;
  bool fit_roll_ = false, exposed_edges_ = false;
};

void FrameFitter::WingStage(const std::vector<Silhouette>& views,
                            const std::vector<std::unique_ptr<ImageField>>& wing_fields,
                            const ModelParameters* prior, const OutlineSmear* smear,
                            FrameFitResult* result) const {
  for (int pass = 0; pass < options_.outer_passes; ++pass)
    if (!WingPass(*this, pass, views, wing_fields, prior, smear, result).Run()) break;
}

double MeanOverlap(const FrameFitResult& r) {
  double m = 0;
  for (double o : r.overlap) m += o;
  return r.overlap.empty() ? 0 : m / r.overlap.size();
}

void SetStandardDeviations(const FrameFitResult& fit, double beta, const Eigen::Vector3d& up,
                           FrameKinematics* frame) {
  const double h = 1e-6;  // rad
  FrameKinematics base;
  fit.parameters.ToFrame(beta, up, &base);
  if (fit.body_covariance.allFinite()) {
    BodyUncertainty& sd = frame->body_sd;
    for (int d = 0; d < 3; ++d)
      sd.translation_mm[d] = std::sqrt(std::max(fit.body_covariance(3 + d, 3 + d), 0.0));
    const Eigen::Matrix3d world_from_body = fit.parameters.WorldFromBody().RotationMatrix();
    const BodyAngles<double> a0 = BodyAnglesFromPose<double>(world_from_body, up);
    Eigen::Matrix3d jac;  // ∂(yaw, body angle, roll) / ∂ω
    for (int i = 0; i < 3; ++i) {
      const Eigen::Matrix3d turned =
          Eigen::AngleAxisd(h, Eigen::Vector3d::Unit(i)).toRotationMatrix() * world_from_body;
      const BodyAngles<double> a = BodyAnglesFromPose<double>(turned, up);
      jac(0, i) = std::remainder(a.yaw - a0.yaw, 2 * kPi) / h;
      jac(1, i) = (a.body_angle - a0.body_angle) / h;
      jac(2, i) = std::remainder(a.roll - a0.roll, 2 * kPi) / h;
    }
    const Eigen::Matrix3d angles = jac * fit.body_covariance.topLeftCorner<3, 3>() * jac.transpose();
    sd.yaw = std::sqrt(std::max(angles(0, 0), 0.0));
    sd.body_angle = std::sqrt(std::max(angles(1, 1), 0.0));
    sd.roll = std::sqrt(std::max(angles(2, 2), 0.0));
  }
  for (int w = 0; w < 2; ++w) {
    WingFrame& out = frame->wings[w];
    const double var_d = fit.bend_variance[w];
    out.sd_d_max_mm = std::isfinite(var_d) && var_d >= 0 ? std::sqrt(var_d) : NAN;
    const double var_g = fit.fold_variance[w];
    out.sd_gamma = std::isfinite(var_g) && var_g >= 0 ? std::sqrt(var_g) : NAN;
    const Eigen::Matrix3d& cov = fit.wing_rotation_covariance[w];
    if (!cov.allFinite()) continue;
    Eigen::Matrix3d jac;  // ∂(φ, θ, ψ) / ∂ω
    for (int i = 0; i < 3; ++i) {
      ModelParameters q = fit.parameters;
      const Eigen::Quaterniond turned =
          Eigen::AngleAxisd(h, Eigen::Vector3d::Unit(i)) * Eigen::Quaterniond(q.WorldFromWing(w));
      q.wing_rotation[w] = {turned.x(), turned.y(), turned.z(), turned.w()};
      FrameKinematics f;
      q.ToFrame(beta, up, &f);
      jac(0, i) = (f.wings[w].phi - base.wings[w].phi) / h;
      jac(1, i) = (f.wings[w].theta - base.wings[w].theta) / h;
      jac(2, i) = (UnwrapNear(f.wings[w].psi, base.wings[w].psi) - base.wings[w].psi) / h;
    }
    const Eigen::Matrix3d angles = jac * cov * jac.transpose();
    out.sd_phi = std::sqrt(std::max(angles(0, 0), 0.0));
    out.sd_theta = std::sqrt(std::max(angles(1, 1), 0.0));
    out.sd_psi = std::sqrt(std::max(angles(2, 2), 0.0));
  }
}

}  // namespace wingbeat::fitting
