#pragma once
// From backlit frames to what the cost functions sample: a background model per camera, a
// per-pixel darkness image, and signed distance fields of the dark regions.
//
//   background  B(x): per-pixel median over frames spread through the recording (the
//               insect moves, the light does not), repaired by a smooth polynomial where the
//               insect never left a pixel (slow bodies), since vignetting is smooth.
//   darkness    D(x) = clamp(1 − I(x) / (g · B(x)), 0, 1), g the frame's light level relative
//               to B (LED flicker), estimated from the bright pixels of the frame.
//   levels      measured per camera from the background frames: the darkness' noise σ_D
//               (1.4826 · MAD of 1 − I/(g·B) over the frames, where the insect covers a few
//               per cent of the pixels at most), the insect's core darkness D_b (the body; its
//               darkest pixels) and its membranes' D_m (the median of the darkened pixels
//               paler than the body): no level depends on the bit depth or the LED's DN.
//   masks       body: D > τ_body (opaque body, legs); wing: D > τ_wing (membrane; hairs and
//               noise stay below it). With adaptive thresholds (the default) τ_body and
//               τ_wing follow the measured levels: τ_body = min(body_threshold,
//               body_fraction · D_b) (a grey body's core is its own reference), τ_wing =
//               min(wing_threshold, max(wing_fraction · D_m, noise_sigmas · σ_D,s)), σ_D,s
//               the noise left after the smoothing, which grows with σ_D so that σ_D,s stays
//               near `smoothed_noise`. On clean video with an opaque body the caps hold and
//               the masks are the fixed thresholds'. Semi-transparent membranes never need
//               a perfect binary mask: the costs use smooth signed distances and darkness
//               values.
//   SDF         signed distance (px) to the mask boundary, negative inside, Gaussian-smoothed so
//               a bicubic interpolant has continuous derivatives.

#include <vector>

#include <opencv2/core.hpp>

namespace wingbeat::fitting {

struct SilhouetteOptions {
  double body_threshold = 0.7;   // opaque body ≈ 0.9–0.95; two membranes over each other
                                 // mostly < 0.7, but 0.8–0.9 seen obliquely
  double wing_threshold = 0.2;   // membranes (transmit 50–70 %) ≈ 0.3–0.5; the hair brim, part
                                 // of the model planform (seed §2.2), ≈ 0.2–0.3 face-on
  // Where a blurred edge crosses the threshold depends on the darkness D behind it: for a
  // Gaussian blur σ the crossing of T lies x_T = −σ Φ⁻¹(T / D) outside the true edge (inside
  // for D < 2T: a pale membrane or the hair brim looks smaller, a doubled membrane larger).
  // The wing SDF is shifted by x_T, D taken locally (the darkness smoothed by
  // `edge_darkness_smoothing_px`, its maximum nearby, at most `edge_darkness_cap`).
  // σ = √(optical_blur_px² + 0.7²): the optics' blur and the darkness' own smoothing below.
  // Off here by default; the batch's temporal refinement turns it on for its own silhouettes
  // (FitBatchOptions::refinement.edge_correction; `wingbeat fit --edge-correction
  // off|refinement|all`). In the passes it biased the left wing's ψ at the rear reversal
  // (t/T 0.41–0.49) by +6°…12° in every wingbeat of the sample, and with the heavy sequence's
  // true blur it turned wings over. 0.8 px suits the project's
  // renderer; set it for the lens (`--optical-blur`).
  bool edge_correction = false;
  double optical_blur_px = 0.8;
  double edge_darkness_smoothing_px = 1.0;
  // Above this D is two membranes over each other or the opaque body: capped, because the
  // larger outward shift there moved a wing lying over the other (sample, rear reversal:
  // left ψ +7°…10° at a cap of 0.6, 0 frames > 10° at 0.5).
  double edge_darkness_cap = 0.5;
  double sdf_smoothing_px = 0.8;
  double sdf_clamp_px = 40;      // distances saturate beyond this (keeps far pixels from pulling)
  int background_frames = 25;
  double background_percentile = 0.5;  // the median: unbiased by noise; insect-free repair below
  // The thresholds from the measured levels (see the top of this file); false: the fixed
  // body_threshold and wing_threshold above.
  bool adaptive_thresholds = true;
  double body_fraction = 0.8;     // τ_body / D_b: 0.7 at D_b = 0.875, the fixed cap's
  double wing_fraction = 0.7;     // τ_wing / D_m: the fixed 0.2 down to D_m ≈ 0.29
  double noise_sigmas = 5;        // τ_wing ≥ this many σ of the smoothed darkness
  double smoothed_noise = 0.012;  // the smoothing's σ grows (0.7 … 2 px) to keep σ_D,s near this
  // An insect is seen where its core is this many smoothed-noise σ darker than the background
  // (and at least `min_insect_darkness`): below it the camera shows only background.
  double insect_sigmas = 8;
  double min_insect_darkness = 0.08;
  void Check() const;
};

// What a camera's background frames show (BackgroundModel::Estimate): all relative darkness.
struct DarknessLevels {
  double noise = 0;          // σ of a pixel's darkness 1 − I/(g·B) (unsmoothed)
  double body = NAN;         // the insect's core darkness D_b (NaN: not measured)
  double membrane = NAN;     // the membranes' typical darkness D_m (NaN: none seen)
};

// The thresholds and smoothing a silhouette uses (SilhouetteOptions, DarknessLevels).
struct DarknessThresholds {
  double body = 0.7, wing = 0.2;
  double smoothing_px = 0.7;   // Gaussian σ of the darkness before thresholding
  double smoothed_noise = 0;   // σ of the darkness after that smoothing
  bool insect_visible = true;  // the core stands out of the noise (SilhouetteOptions)
};
DarknessThresholds EffectiveThresholds(const SilhouetteOptions& options, const DarknessLevels& levels);

// x_T = −σ Φ⁻¹(T / D) for D in (T, 1): the offset (px, positive outward) of the threshold
// crossing of a Gaussian-blurred straight edge from the true edge (SilhouetteOptions).
double ThresholdCrossingOffset(double threshold, double darkness, double sigma_px);

// The same for an edge that also moved by `smear_px` along its normal during the exposure,
// measured from its position at mid-exposure (the frame's time stamp). The recorded coverage is
// the exposure's mean of the blurred edge,
//   G(u) = (1/L) ∫_{−L/2}^{L/2} Φ((s − u)/σ) ds = (σ/L) [Ψ((L/2 − u)/σ) − Ψ((−L/2 − u)/σ)],
//   Ψ(z) = z Φ(z) + φ(z),
// and x_T solves D G(x_T) = T. L = 0 gives ThresholdCrossingOffset. A membrane darker than 2T
// looks wider along its motion, a paler one (D < 2T: the hair brim) narrower.
double SmearedCrossingOffset(double threshold, double darkness, double sigma_px, double smear_px);

// The edge correction's σ: √(optical_blur_px² + σ_d²), σ_d the darkness' own smoothing.
double EdgeCorrectionSigma(const SilhouetteOptions& options);

// The darkness D behind an edge as the correction uses it: at least T + 0.02 (x_T is finite)
// and at most edge_darkness_cap.
double EdgeCorrectionDarkness(double darkness, const SilhouetteOptions& options);

class BackgroundModel {
 public:
  BackgroundModel() = default;
  // `frames` single-channel images of one camera spread through the recording, values already
  // scaled to [0, 1] (CV_32F).
  static BackgroundModel Estimate(const std::vector<cv::Mat>& frames,
                                  const SilhouetteOptions& options);
  const cv::Mat& image() const { return background_; }  // CV_32F
  bool empty() const { return background_.empty(); }
  const DarknessLevels& levels() const { return levels_; }
  void set_levels(const DarknessLevels& levels) { levels_ = levels; }

 private:
  cv::Mat background_;
  DarknessLevels levels_;
};

// One camera's frame prepared for the costs, over a region of interest (the insect's
// neighbourhood: distance transforms of the whole frame would dominate the cost per frame).
// Images are CV_32F over `roi`, whose offset places them in the full frame.
struct Silhouette {
  cv::Rect roi;
  cv::Size frame_size;
  cv::Mat darkness;
  cv::Mat body_sdf;
  cv::Mat wing_sdf;
  // With the edge correction: the darkness D that each pixel near a boundary sees behind the
  // edge (what the correction used), for per-point offsets (the exposure's smear, frame_fitter.h).
  cv::Mat edge_darkness;
  cv::Mat body_mask, wing_mask;  // CV_8U, 255 inside
  double light_gain = 1;
  double body_threshold = 0.7;   // what body_mask was thresholded at (EffectiveThresholds)
  double wing_threshold = 0.2;   // ... and wing_mask
  double noise = 0;              // σ of `darkness` (the smoothed noise, EffectiveThresholds)
  bool insect_visible = true;    // the camera's core darkness stands out of its noise
  double optical_blur_px = 0.8;  // the lens' blur the options assume (SilhouetteOptions)
  int dark_pixels = 0;           // pixels in the wing mask (0: the camera sees nothing)
};

// `frame` scaled to [0, 1] (CV_32F). An empty `roi` means the whole frame.
Silhouette MakeSilhouette(const cv::Mat& frame, const BackgroundModel& background,
                          const SilhouetteOptions& options, cv::Rect roi = {});

// `view` with its body mask and body SDF taken from the still parts of the frames around it:
// the per-pixel median of `nearby` (frames of the same camera spread over about a wingbeat,
// scaled to [0, 1], CV_32F) over the view's roi. The wings sweep through each pixel and leave
// the median; the body stays. Its threshold is half the body's typical darkness in that median
// (StillBodyDarkness; where a blurred edge crosses half of its plateau, at least the view's wing
// threshold + 0.1, at most body_threshold): where the membranes are about as dark as a grey
// body, two membranes over each other darker, or a wing's root over the thorax darker than the
// abdomen, the frame's own body mask (τ_body from the frames' darkest pixels) holds wings or
// loses part of the body. The darkness, wing mask and wing SDF stay the frame's.
Silhouette WithStillBody(const Silhouette& view, const std::vector<cv::Mat>& nearby,
                         const BackgroundModel& background, const SilhouetteOptions& options);

// The body's typical darkness in that median over the whole frame: the median of its pixels
// darker than half its core (the 200th darkest pixel); NaN for fewer than 3 frames.
double StillBodyDarkness(const std::vector<cv::Mat>& nearby, const BackgroundModel& background,
                         const SilhouetteOptions& options);

// The bounding box of the dark pixels of a whole frame (padded, clipped to the frame); empty
// when the camera sees nothing dark (darker than the wing threshold EffectiveThresholds gives).
cv::Rect DarkRegion(const cv::Mat& frame, const BackgroundModel& background,
                    const SilhouetteOptions& options, int padding_px);

// Signed distance (px) to the boundary of a binary mask: negative inside, positive outside.
cv::Mat SignedDistance(const cv::Mat& mask, double clamp_px);

}  // namespace wingbeat::fitting
