#pragma once
// What a backlit high-speed camera does to the light: a bright, vignetted background (with a
// slight per-frame flicker of the LED), optical blur, shot and read noise, 8- or 12-bit
// quantization. Shared by the insect and the calibration-target renderers.

#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

namespace wingbeat::synth {

struct ImagingOptions {
  int bit_depth = 8;                  // 8 (CV_8U) or 12 (CV_16U, 0..4095)
  double background_level = 0.80;     // backlight at the image centre, fraction of full scale
  double vignetting = 0.15;           // relative darkening at the image corners (quadratic)
  double flicker = 0.002;             // relative std of the light level from frame to frame
  double blur_sigma_px = 0.8;         // Gaussian optical blur
  double shutter_s = 20e-6;           // exposure time (motion blur)
  int motion_blur_samples = 6;        // sub-instants averaged across the exposure (1 = none)
  double noise_scale = 1.0;           // multiplies shot and read noise; 0 = noise-free
  double full_well_electrons = 12000; // electrons at full scale (sets the shot noise)
  double read_noise_fraction = 0.003; // read-noise std as a fraction of full scale
  // Sensor defects, fixed per camera (ComposeFrame's sensor_seed): each pixel's gain and each
  // column's offset (fixed-pattern noise), and soft dark shadows of dust on the sensor window.
  double pixel_gain_std = 0;          // relative std of the pixels' gains
  double column_offset_std = 0;       // std of the columns' offsets, fraction of full scale
  int dust_spots = 0;
  double dust_max_darkening = 0.2;    // the deepest a dust shadow darkens the light (fraction)
  double dust_max_radius_px = 10;     // ... and the widest it is (radius at 1/e², px)

  void Check() const;
  double FullScale() const { return bit_depth == 8 ? 255.0 : 4095.0; }
  // Standard deviation (DN) of the recorded value of a pixel whose noise-free value is `dn`.
  double NoiseStdDn(double dn) const;
  bool Noisy() const { return noise_scale > 0; }
  bool HasSensorDefects() const {
    return pixel_gain_std > 0 || column_offset_std > 0 || dust_spots > 0;
  }
};

// The seed of one camera's sensor defects (fixed-pattern noise and dust): fixed by the camera's
// name, so calibration and insect frames of a camera share them.
uint64_t SensorSeed(const std::string& camera_name);

// A deterministic 64-bit seed from a base seed and up to three indices (camera, frame, ...).
uint64_t MixSeed(uint64_t seed, uint64_t a, uint64_t b = 0, uint64_t c = 0);

// Noise-free background light (DN) at a pixel; `level` includes the flicker factor.
struct Backlight {
  double level_dn = 0;
  double cx = 0, cy = 0;       // vignetting centre (the principal point)
  double inv_r2 = 0;           // 1 / (half-diagonal)²
  double vignetting = 0;
  double At(double u, double v) const {
    const double r2 = ((u - cx) * (u - cx) + (v - cy) * (v - cy)) * inv_r2;
    return level_dn * (1.0 - vignetting * r2);
  }
};
Backlight MakeBacklight(int width, int height, double cx, double cy,
                        const ImagingOptions& options, uint64_t frame_seed);

// The recorded frame: backlight × transmittance (given over `roi`, 1 elsewhere; already
// blurred with BlurTransmittance, which commutes with the smooth backlight), then noise and
// quantization.
// `signal` (optional) receives the noise-free value in DN (CV_32F). Returns CV_8U or CV_16U.
// Sensor defects (when the options have them) follow `sensor_seed` (SensorSeed).
cv::Mat ComposeFrame(int width, int height, const Backlight& light, const cv::Mat& transmittance,
                     const cv::Rect& roi, const ImagingOptions& options, uint64_t noise_seed,
                     cv::Mat* signal = nullptr, uint64_t sensor_seed = 0);

// Gaussian blur of a transmittance patch in place (no-op for sigma ≤ 0). The patch must carry
// a margin of clear (1.0) pixels; its border is replicated.
void BlurTransmittance(cv::Mat* transmittance, double sigma_px);

}  // namespace wingbeat::synth
