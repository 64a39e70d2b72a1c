#include "fitting/silhouette.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace wingbeat::fitting {

void SilhouetteOptions::Check() const {
  if (!(body_threshold > wing_threshold && wing_threshold > 0 && body_threshold < 1))
    throw MakeError("silhouette options: need 0 < wing_threshold < body_threshold < 1");
  if (background_frames < 3) throw MakeError("silhouette options: background_frames must be ≥ 3");
  if (!(background_percentile >= 0.5 && background_percentile <= 1))
    throw MakeError("silhouette options: background_percentile must lie in [0.5, 1]");
  if (!(optical_blur_px >= 0 && optical_blur_px < 20 && edge_darkness_smoothing_px >= 0 &&
        edge_darkness_cap > wing_threshold && edge_darkness_cap <= 1))
    throw MakeError("silhouette options: need optical_blur_px in [0, 20), "
                    "edge_darkness_smoothing_px ≥ 0 and wing_threshold < edge_darkness_cap ≤ 1");
  if (!(body_fraction > 0 && body_fraction <= 1 && wing_fraction > 0 && wing_fraction <= 1 &&
        noise_sigmas >= 0 && smoothed_noise > 0 && insect_sigmas >= 0 && min_insect_darkness >= 0))
    throw MakeError("silhouette options: need body_fraction and wing_fraction in (0, 1], "
                    "smoothed_noise > 0 and noise_sigmas, insect_sigmas, min_insect_darkness ≥ 0");
}

namespace {

constexpr double kDarknessSmoothingPx = 0.7;
constexpr double kMaxSmoothingPx = 2.0;
constexpr double kMinWingThreshold = 0.03;
constexpr double kMinBodyAboveWing = 0.1;  // τ_body − τ_wing at least
// D_b: the darkness of a frame's 200th darkest pixel, inside the body's core in every view at
// macro scale (the thorax alone is some 25 px across), and past the few pixels where both
// wings lie over the body (darker than a grey body alone).
constexpr int kBodyCorePixels = 200;

// White noise of σ after a 2-D Gaussian of σ_s px: σ / (2√π σ_s).
double SmoothedNoise(double sigma, double smoothing_px) {
  return sigma / (2 * std::sqrt(M_PI) * smoothing_px);
}

}  // namespace

DarknessThresholds EffectiveThresholds(const SilhouetteOptions& o, const DarknessLevels& l) {
  DarknessThresholds t;
  t.body = o.body_threshold;
  t.wing = o.wing_threshold;
  t.smoothed_noise = SmoothedNoise(l.noise, t.smoothing_px);
  if (!o.adaptive_thresholds) return t;
  t.smoothing_px = std::clamp(l.noise / (2 * std::sqrt(M_PI) * o.smoothed_noise), kDarknessSmoothingPx,
                              kMaxSmoothingPx);
  t.smoothed_noise = SmoothedNoise(l.noise, t.smoothing_px);
  // Frames that show no insect (or backgrounds estimated from insect-free frames) measure no
  // insect to scale by: the fixed thresholds then.
  if (std::isfinite(l.body))
    t.insect_visible = l.body >= std::max(o.min_insect_darkness, o.insect_sigmas * t.smoothed_noise);
  if (!std::isfinite(l.body) || !t.insect_visible) return t;
  const double floor = std::max(o.noise_sigmas * t.smoothed_noise, kMinWingThreshold);
  if (std::isfinite(l.membrane))
    t.wing = std::min(o.wing_threshold, std::max(o.wing_fraction * l.membrane, floor));
  t.body = std::min(o.body_threshold, o.body_fraction * l.body);
  t.body = std::max(t.body, std::min(t.wing + kMinBodyAboveWing, o.body_threshold));
  return t;
}

namespace {

// Least-squares 2-D polynomial (degree 4 in normalised coordinates) through the pixels of
// `image` where `use` is set, evaluated over the whole image: the smooth part of the backlight.
// The basis x^i y^j is separable, so powers are tabulated per column and row once (a pow per
// term and pixel was ~5 % of a whole `wingbeat fit` at 896 × 488).
cv::Mat SmoothSurface(const cv::Mat& image, const cv::Mat& use) {
  constexpr int kDegree = 4, kStep = 4;
  const int w = image.cols, h = image.rows;
  // xp(u, i) = x_u^i, yp(v, j) = y_v^j with x, y ∈ [−1, 1].
  Eigen::MatrixXd xp(w, kDegree + 1), yp(h, kDegree + 1);
  for (int u = 0; u < w; ++u) {
    const double x = w > 1 ? 2.0 * u / (w - 1) - 1 : 0;
    xp(u, 0) = 1;
    for (int i = 1; i <= kDegree; ++i) xp(u, i) = xp(u, i - 1) * x;
  }
  for (int v = 0; v < h; ++v) {
    const double y = h > 1 ? 2.0 * v / (h - 1) - 1 : 0;
    yp(v, 0) = 1;
    for (int j = 1; j <= kDegree; ++j) yp(v, j) = yp(v, j - 1) * y;
  }
  std::vector<std::pair<int, int>> powers;
  for (int i = 0; i <= kDegree; ++i)
    for (int j = 0; i + j <= kDegree; ++j) powers.emplace_back(i, j);
  const int m = static_cast<int>(powers.size());
  Eigen::MatrixXd ata = Eigen::MatrixXd::Zero(m, m);
  Eigen::VectorXd atb = Eigen::VectorXd::Zero(m);
  Eigen::VectorXd row(m);
  for (int v = 0; v < h; v += kStep)
    for (int u = 0; u < w; u += kStep) {
      if (!use.at<uint8_t>(v, u)) continue;
      for (int k = 0; k < m; ++k) row(k) = xp(u, powers[k].first) * yp(v, powers[k].second);
      ata.selfadjointView<Eigen::Lower>().rankUpdate(row);
      atb += row * image.at<float>(v, u);
    }
  const Eigen::VectorXd c = ata.selfadjointView<Eigen::Lower>().ldlt().solve(atb);
  // Per row, the polynomial in x: a_i(v) = Σ_j c_ij y_v^j.
  cv::Mat out(h, w, CV_32F);
  Eigen::VectorXd a(kDegree + 1);
  for (int v = 0; v < h; ++v) {
    a.setZero();
    for (int k = 0; k < m; ++k) a(powers[k].first) += c(k) * yp(v, powers[k].second);
    float* o = out.ptr<float>(v);
    for (int u = 0; u < w; ++u) o[u] = static_cast<float>(xp.row(u).dot(a));
  }
  return out;
}

// Frame / background over the roi, normalised by the frame's light level (median ratio of the
// clearly bright pixels of the whole frame: robust to the insect, follows LED flicker).
double LightGain(const cv::Mat& frame, const cv::Mat& background) {
  std::vector<float> bright;
  bright.reserve(frame.total() / 16);
  for (int v = 0; v < frame.rows; v += 4) {
    const float* f = frame.ptr<float>(v);
    const float* b = background.ptr<float>(v);
    for (int u = 0; u < frame.cols; u += 4) {
      const float r = f[u] / std::max(b[u], 1e-3f);
      if (r > 0.85f) bright.push_back(r);
    }
  }
  if (bright.empty()) return 1.0;
  std::nth_element(bright.begin(), bright.begin() + bright.size() / 2, bright.end());
  return bright[bright.size() / 2];
}

cv::Mat Darkness(const cv::Mat& frame, const cv::Mat& background, double gain) {
  cv::Mat ratio;
  cv::divide(frame, cv::max(background, 1e-3) * gain, ratio);
  cv::Mat d = 1.0 - ratio;
  cv::max(d, 0.0, d);
  cv::min(d, 1.0, d);
  return d;
}


// 1.4826 · MAD of the signed darkness 1 − I/(g·B) over every other pixel of a frame (the
// insect covers a few per cent of them at most, so the median and MAD are the background's).
double FrameNoise(const cv::Mat& frame, const cv::Mat& background, double gain) {
  std::vector<float> r;
  r.reserve(frame.total() / 4);
  for (int v = 0; v < frame.rows; v += 2) {
    const float* f = frame.ptr<float>(v);
    const float* b = background.ptr<float>(v);
    for (int u = 0; u < frame.cols; u += 2)
      if (b[u] > 0.02f) r.push_back(1 - f[u] / (static_cast<float>(gain) * b[u]));
  }
  if (r.size() < 16) return 0;
  auto mid = r.begin() + r.size() / 2;
  std::nth_element(r.begin(), mid, r.end());
  const float median = *mid;
  for (float& x : r) x = std::abs(x - median);
  std::nth_element(r.begin(), mid, r.end());
  return 1.4826 * *mid;
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// DarknessLevels of a camera from its background frames: the noise first (it sets the
// smoothing), then per frame the core's darkness (the 200th darkest smoothed pixel) and the
// pixels between the noise floor and the body threshold, whose median is the membranes'.
DarknessLevels MeasureLevels(const std::vector<cv::Mat>& frames, const cv::Mat& background,
                             const SilhouetteOptions& options) {
  DarknessLevels levels;
  std::vector<double> gains, noise, body;
  for (const cv::Mat& f : frames) {
    gains.push_back(LightGain(f, background));
    noise.push_back(FrameNoise(f, background, gains.back()));
  }
  levels.noise = Median(noise);
  const DarknessThresholds t0 = EffectiveThresholds(options, levels);
  std::vector<cv::Mat> smoothed;
  for (size_t i = 0; i < frames.size(); ++i) {
    cv::Mat d = Darkness(frames[i], background, gains[i]);
    cv::GaussianBlur(d, d, cv::Size(0, 0), t0.smoothing_px);
    std::vector<float> values(d.begin<float>(), d.end<float>());
    const int k = std::min<int>(kBodyCorePixels, static_cast<int>(values.size()) - 1);
    std::nth_element(values.begin(), values.begin() + k, values.end(), std::greater<float>());
    body.push_back(values[k]);
    smoothed.push_back(d);
  }
  levels.body = Median(body);
  const DarknessThresholds t1 = EffectiveThresholds(options, levels);
  const float lo = static_cast<float>(std::max(options.noise_sigmas * t1.smoothed_noise, kMinWingThreshold));
  const float hi = static_cast<float>(t1.body);
  std::vector<double> membrane;
  for (const cv::Mat& d : smoothed)
    for (auto it = d.begin<float>(); it != d.end<float>(); ++it)
      if (*it > lo && *it < hi) membrane.push_back(*it);
  if (membrane.size() >= 50) levels.membrane = Median(membrane);
  return levels;
}

}  // namespace

BackgroundModel BackgroundModel::Estimate(const std::vector<cv::Mat>& frames,
                                          const SilhouetteOptions& options) {
  options.Check();
  if (frames.size() < 3) throw MakeError("background: needs at least 3 frames, got ", frames.size());
  const cv::Size size = frames.front().size();
  for (const auto& f : frames)
    if (f.size() != size || f.type() != CV_32F)
      throw MakeError("background: frames must share one size and be CV_32F");
  const int n = static_cast<int>(frames.size());
  const int k = std::clamp(static_cast<int>(std::lround(options.background_percentile * (n - 1))),
                           0, n - 1);
  cv::Mat percentile(size, CV_32F);
  std::vector<float> values(n);
  for (int v = 0; v < size.height; ++v)
    for (int u = 0; u < size.width; ++u) {
      for (int i = 0; i < n; ++i) values[i] = frames[i].at<float>(v, u);
      std::nth_element(values.begin(), values.begin() + k, values.end());
      percentile.at<float>(v, u) = values[k];
    }
  // Pixels the insect never left stay dark in the percentile image: fit the smooth backlight to
  // the bright pixels (two robust passes) and use it wherever the percentile falls well below.
  cv::Mat use = percentile > 0.05f;
  cv::Mat smooth = SmoothSurface(percentile, use);
  for (int pass = 0; pass < 2; ++pass) {
    use = percentile > 0.93 * smooth;
    smooth = SmoothSurface(percentile, use);
  }
  BackgroundModel model;
  model.background_ = percentile.clone();
  for (int v = 0; v < size.height; ++v)
    for (int u = 0; u < size.width; ++u) {
      float& b = model.background_.at<float>(v, u);
      const float s = smooth.at<float>(v, u);
      if (b < 0.95f * s) b = s;
    }
  model.levels_ = MeasureLevels(frames, model.background_, options);
  return model;
}

cv::Mat SignedDistance(const cv::Mat& mask, double clamp_px) {
  cv::Mat inside, outside, not_mask;
  cv::bitwise_not(mask, not_mask);
  cv::distanceTransform(not_mask, outside, cv::DIST_L2, cv::DIST_MASK_PRECISE);  // outside > 0
  cv::distanceTransform(mask, inside, cv::DIST_L2, cv::DIST_MASK_PRECISE);       // inside > 0
  // The boundary lies half a pixel between a set pixel and an unset one.
  cv::Mat out = outside - inside;  // CV_32F: ≥ 1 outside, ≤ −1 inside
  const float c = static_cast<float>(clamp_px);
  out.forEach<float>([c](float& d, const int*) {
    d = std::clamp(d > 0 ? d - 0.5f : d + 0.5f, -c, c);
  });
  return out;
}

double ThresholdCrossingOffset(double threshold, double darkness, double sigma_px) {
  // Φ⁻¹ by bisection on Φ(z) = erfc(−z/√2)/2 (monotone; 60 halvings of [−8, 8]).
  const double p = threshold / darkness;
  double lo = -8, hi = 8;
  for (int k = 0; k < 60; ++k) {
    const double m = 0.5 * (lo + hi);
    (0.5 * std::erfc(-m / std::sqrt(2.0)) < p ? lo : hi) = m;
  }
  return -sigma_px * 0.5 * (lo + hi);
}

double SmearedCrossingOffset(double threshold, double darkness, double sigma_px, double smear_px) {
  const double l = std::abs(smear_px);
  if (l < 1e-3 * sigma_px) return ThresholdCrossingOffset(threshold, darkness, sigma_px);
  auto psi = [](double z) {
    return z * 0.5 * std::erfc(-z / std::sqrt(2.0)) + std::exp(-0.5 * z * z) / std::sqrt(2 * M_PI);
  };
  auto coverage = [&](double u) {  // G(u): falls from 1 inside to 0 outside
    return sigma_px / l * (psi((0.5 * l - u) / sigma_px) - psi((-0.5 * l - u) / sigma_px));
  };
  const double p = threshold / darkness;
  double lo = -0.5 * l - 8 * sigma_px, hi = 0.5 * l + 8 * sigma_px;  // G(lo) ≈ 1, G(hi) ≈ 0
  for (int k = 0; k < 60; ++k) {
    const double m = 0.5 * (lo + hi);
    (coverage(m) > p ? lo : hi) = m;
  }
  return 0.5 * (lo + hi);
}

namespace {

// SDF += x_T(D_local) near the boundary (SilhouetteOptions::edge_correction). D_local: the
// smoothed darkness' maximum nearby, so a pixel just outside an edge sees the darkness behind
// it; x_T tabulated over D.
void CorrectEdgeOffsets(const cv::Mat& darkness, const SilhouetteOptions& o, cv::Mat* sdf,
                        cv::Mat* edge_darkness) {
  const double sigma = EdgeCorrectionSigma(o);
  cv::Mat local;  // its own buffer: it is kept as the silhouette's edge_darkness
  if (o.edge_darkness_smoothing_px > 0)
    cv::GaussianBlur(darkness, local, cv::Size(0, 0), o.edge_darkness_smoothing_px);
  else
    local = darkness.clone();
  // 2σ: a pixel just outside the edge reaches most of the plateau. (Reaching all of it, past
  // the estimate's own smoothing, corrects a pale disk exactly but reaches across a wing into
  // the other lying over it: sample 3 frames > 10° instead of 0; as it is, D = 0.3 is over-
  // corrected by 0.2 px where it was 0.45 px short.)
  const int r = std::max(1, static_cast<int>(std::ceil(2 * sigma)));
  cv::dilate(local, local, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
  *edge_darkness = local;
  std::array<float, 256> table;
  for (int k = 0; k < 256; ++k)
    table[k] = static_cast<float>(
        ThresholdCrossingOffset(o.wing_threshold, EdgeCorrectionDarkness(k / 255.0, o), sigma));
  // Far from the boundary the SDF only steers a start toward it: left as it is.
  const float near = static_cast<float>(4 * sigma + 2);
  for (int y = 0; y < sdf->rows; ++y) {
    float* out = sdf->ptr<float>(y);
    const float* d = local.ptr<float>(y);
    for (int x = 0; x < sdf->cols; ++x)
      if (std::abs(out[x]) <= near) out[x] += table[std::clamp(static_cast<int>(d[x] * 255 + 0.5f), 0, 255)];
  }
}

}  // namespace

double EdgeCorrectionSigma(const SilhouetteOptions& options) {
  return std::hypot(options.optical_blur_px, kDarknessSmoothingPx);
}

double EdgeCorrectionDarkness(double darkness, const SilhouetteOptions& options) {
  const double lo = options.wing_threshold + 0.02;
  return std::clamp(darkness, lo, std::max(lo, options.edge_darkness_cap));
}

namespace {

void CheckFrame(const cv::Mat& frame, const BackgroundModel& background) {
  if (background.empty()) throw MakeError("silhouette: no background model");
  if (frame.size() != background.image().size() || frame.type() != CV_32F)
    throw MakeError("silhouette: frame of ", frame.cols, "×", frame.rows,
                    " does not match the background of ", background.image().cols, "×",
                    background.image().rows);
}

}  // namespace

Silhouette MakeSilhouette(const cv::Mat& frame, const BackgroundModel& background,
                          const SilhouetteOptions& options, cv::Rect roi) {
  CheckFrame(frame, background);
  const cv::Rect full(0, 0, frame.cols, frame.rows);
  if (roi.empty()) roi = full;
  roi &= full;
  Silhouette s;
  s.roi = roi;
  s.frame_size = frame.size();
  if (roi.empty()) return s;
  s.light_gain = LightGain(frame, background.image());
  s.darkness = Darkness(frame(roi), background.image()(roi), s.light_gain);
  // Smooth first (by the noise: EffectiveThresholds) so single noisy pixels don't make mask
  // speckle.
  const DarknessThresholds t = EffectiveThresholds(options, background.levels());
  cv::Mat smoothed;
  cv::GaussianBlur(s.darkness, smoothed, cv::Size(0, 0), t.smoothing_px);
  s.body_threshold = t.body;
  s.wing_threshold = t.wing;
  s.noise = t.smoothed_noise;
  s.insect_visible = t.insect_visible;
  s.optical_blur_px = options.optical_blur_px;
  s.body_mask = smoothed > t.body;
  s.wing_mask = smoothed > t.wing;
  s.dark_pixels = cv::countNonZero(s.wing_mask);
  s.body_sdf = SignedDistance(s.body_mask, options.sdf_clamp_px);
  s.wing_sdf = SignedDistance(s.wing_mask, options.sdf_clamp_px);
  if (options.edge_correction) {
    SilhouetteOptions at = options;
    at.wing_threshold = t.wing;
    CorrectEdgeOffsets(smoothed, at, &s.wing_sdf, &s.edge_darkness);
  }
  if (options.sdf_smoothing_px > 0) {
    cv::GaussianBlur(s.body_sdf, s.body_sdf, cv::Size(0, 0), options.sdf_smoothing_px);
    cv::GaussianBlur(s.wing_sdf, s.wing_sdf, cv::Size(0, 0), options.sdf_smoothing_px);
  }
  return s;
}

namespace {

// The smoothed darkness of the per-pixel median of `nearby` over `roi`.
cv::Mat StillDarkness(const std::vector<cv::Mat>& nearby, const BackgroundModel& background,
                      const SilhouetteOptions& options, const cv::Rect& roi) {
  for (const cv::Mat& f : nearby) CheckFrame(f, background);
  const int n = static_cast<int>(nearby.size());
  cv::Mat median(roi.size(), CV_32F);
  std::vector<float> values(n);
  for (int v = 0; v < roi.height; ++v)
    for (int u = 0; u < roi.width; ++u) {
      for (int i = 0; i < n; ++i) values[i] = nearby[i].at<float>(roi.y + v, roi.x + u);
      std::nth_element(values.begin(), values.begin() + n / 2, values.end());
      median.at<float>(v, u) = values[n / 2];
    }
  double gain = 0;
  for (const cv::Mat& f : nearby) gain += LightGain(f, background.image()) / n;
  cv::Mat d = Darkness(median, background.image()(roi), gain);
  cv::GaussianBlur(d, d, cv::Size(0, 0), EffectiveThresholds(options, background.levels()).smoothing_px);
  return d;
}

// The body's typical darkness in a still image: the median of the pixels darker than half its
// core (the 200th darkest, as MeasureLevels): a grey body's parts that a wing's root stays over
// are darker than the rest of it. NaN when the image is too small.
double StillBodyLevel(const cv::Mat& smoothed) {
  std::vector<float> values(smoothed.begin<float>(), smoothed.end<float>());
  if (values.size() <= kBodyCorePixels) return NAN;
  std::nth_element(values.begin(), values.begin() + kBodyCorePixels, values.end(), std::greater<float>());
  const float floor = 0.5f * values[kBodyCorePixels];
  std::vector<double> body;
  for (float v : values)
    if (v > floor) body.push_back(v);
  return Median(body);
}

}  // namespace

double StillBodyDarkness(const std::vector<cv::Mat>& nearby, const BackgroundModel& background,
                         const SilhouetteOptions& options) {
  if (nearby.size() < 3) return NAN;
  return StillBodyLevel(StillDarkness(nearby, background, options,
                                      cv::Rect(0, 0, background.image().cols, background.image().rows)));
}

Silhouette WithStillBody(const Silhouette& view, const std::vector<cv::Mat>& nearby,
                         const BackgroundModel& background, const SilhouetteOptions& options) {
  if (nearby.size() < 3 || view.roi.empty()) return view;
  const cv::Mat d = StillDarkness(nearby, background, options, view.roi);
  const double level = StillBodyLevel(d);
  if (!std::isfinite(level)) return view;
  Silhouette out = view;
  out.body_threshold = std::min(options.body_threshold,
                                std::max(0.5 * level, view.wing_threshold + kMinBodyAboveWing));
  out.body_mask = d > out.body_threshold;
  out.body_sdf = SignedDistance(out.body_mask, options.sdf_clamp_px);
  if (options.sdf_smoothing_px > 0)
    cv::GaussianBlur(out.body_sdf, out.body_sdf, cv::Size(0, 0), options.sdf_smoothing_px);
  return out;
}

cv::Rect DarkRegion(const cv::Mat& frame, const BackgroundModel& background,
                    const SilhouetteOptions& options, int padding_px) {
  CheckFrame(frame, background);
  cv::Mat d = Darkness(frame, background.image(), LightGain(frame, background.image()));
  const DarknessThresholds t = EffectiveThresholds(options, background.levels());
  cv::GaussianBlur(d, d, cv::Size(0, 0), std::max(1.0, t.smoothing_px));
  cv::Mat mask = d > t.wing;
  if (cv::countNonZero(mask) < 20) return {};
  cv::Rect box = cv::boundingRect(mask);
  box.x -= padding_px;
  box.y -= padding_px;
  box.width += 2 * padding_px;
  box.height += 2 * padding_px;
  return box & cv::Rect(0, 0, frame.cols, frame.rows);
}

}  // namespace wingbeat::fitting
