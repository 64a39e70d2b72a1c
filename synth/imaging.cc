#include "synth/imaging.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace wingbeat::synth {
namespace {

uint64_t SplitMix(uint64_t& state) {
  uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Inverse normal CDF (Acklam's rational approximation, |error| < 1.2e-9).
double InverseNormal(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,
                             -2.759285104469687e+02, 1.383577518672690e+02,
                             -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02,
                             -1.556989798598866e+02, 6.680131188771972e+01,
                             -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01,
                             -2.400758277161838e+00, -2.549732539343734e+00,
                             4.374664141464968e+00, 2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01,
                             2.445134137142996e+00, 3.754408661907416e+00};
  const double lo = 0.02425, hi = 1 - lo;
  if (p < lo) {
    const double q = std::sqrt(-2 * std::log(p));
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  if (p > hi) {
    const double q = std::sqrt(-2 * std::log(1 - p));
    return -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

// Standard normal deviates by table look-up of 16-bit uniforms: four per 64-bit draw, fast
// enough for full frames. The tails stop at ±4.3σ, irrelevant for camera noise.
struct NormalTable {
  std::array<float, 65536> v;
  NormalTable() {
    for (int i = 0; i < 65536; ++i) v[i] = static_cast<float>(InverseNormal((i + 0.5) / 65536.0));
  }
};
const NormalTable& Normals() {
  static const NormalTable table;
  return table;
}

// The sensor's fixed pattern: each pixel's gain (pixel gain × dust shadow) and each column's
// offset (DN), drawn from `sensor_seed`.
struct SensorPattern {
  cv::Mat gain;                 // CV_32F, height × width
  std::vector<float> offset;    // per column
};
SensorPattern MakeSensorPattern(int width, int height, const ImagingOptions& o, uint64_t sensor_seed) {
  SensorPattern p;
  p.gain.create(height, width, CV_32F);
  const auto& normals = Normals().v;
  uint64_t state = MixSeed(sensor_seed, 0x9a1);
  uint64_t bits = 0;
  int left = 0;
  auto normal = [&] {
    if (left == 0) {
      bits = SplitMix(state);
      left = 4;
    }
    const float n = normals[bits & 0xFFFF];
    bits >>= 16;
    --left;
    return n;
  };
  const float g = static_cast<float>(o.pixel_gain_std);
  for (int v = 0; v < height; ++v) {
    float* row = p.gain.ptr<float>(v);
    for (int u = 0; u < width; ++u) row[u] = g > 0 ? std::max(0.0f, 1.0f + g * normal()) : 1.0f;
  }
  const float c = static_cast<float>(o.column_offset_std * o.FullScale());
  p.offset.assign(width, 0.0f);
  if (c > 0)
    for (int u = 0; u < width; ++u) p.offset[u] = c * normal();
  uint64_t ds = MixSeed(sensor_seed, 0xd057);
  auto uniform = [&ds] { return static_cast<double>(SplitMix(ds) >> 11) / static_cast<double>(1ull << 53); };
  for (int i = 0; i < o.dust_spots; ++i) {
    const double cx = uniform() * width, cy = uniform() * height;
    const double radius = 1.0 + uniform() * (o.dust_max_radius_px - 1.0);
    const double depth = o.dust_max_darkening * (0.15 + 0.85 * uniform());
    const int reach = static_cast<int>(std::ceil(1.5 * radius));
    for (int v = std::max(0, static_cast<int>(cy) - reach); v < std::min(height, static_cast<int>(cy) + reach + 1); ++v) {
      float* row = p.gain.ptr<float>(v);
      for (int u = std::max(0, static_cast<int>(cx) - reach); u < std::min(width, static_cast<int>(cx) + reach + 1); ++u) {
        const double r2 = ((u - cx) * (u - cx) + (v - cy) * (v - cy)) / (radius * radius);
        row[u] *= static_cast<float>(1.0 - depth * std::exp(-2.0 * r2));
      }
    }
  }
  return p;
}

}  // namespace

void ImagingOptions::Check() const {
  if (bit_depth != 8 && bit_depth != 12)
    throw MakeError("imaging: bit depth must be 8 or 12, got ", bit_depth);
  if (!(background_level > 0 && background_level <= 1))
    throw MakeError("imaging: background level must be in (0, 1], got ", background_level);
  if (!(vignetting >= 0 && vignetting < 1))
    throw MakeError("imaging: vignetting must be in [0, 1), got ", vignetting);
  if (!(flicker >= 0 && flicker < 0.2)) throw MakeError("imaging: flicker must be in [0, 0.2)");
  if (!(blur_sigma_px >= 0 && blur_sigma_px < 20))
    throw MakeError("imaging: blur sigma must be in [0, 20) px");
  if (!(shutter_s >= 0 && shutter_s < 1)) throw MakeError("imaging: shutter must be in [0, 1) s");
  if (motion_blur_samples < 1 || motion_blur_samples > 64)
    throw MakeError("imaging: motion-blur samples must be in [1, 64]");
  if (!(noise_scale >= 0)) throw MakeError("imaging: noise scale must be ≥ 0");
  if (!(full_well_electrons > 0)) throw MakeError("imaging: full well must be positive");
  if (!(read_noise_fraction >= 0)) throw MakeError("imaging: read noise must be ≥ 0");
  if (!(pixel_gain_std >= 0 && pixel_gain_std < 0.2) || !(column_offset_std >= 0 && column_offset_std < 0.2))
    throw MakeError("imaging: fixed-pattern noise must be in [0, 0.2)");
  if (dust_spots < 0 || dust_spots > 1000 || !(dust_max_darkening >= 0 && dust_max_darkening < 1) ||
      !(dust_max_radius_px >= 1 && dust_max_radius_px < 200))
    throw MakeError("imaging: dust must be 0–1000 spots, darkening in [0, 1), radius in [1, 200) px");
}

uint64_t SensorSeed(const std::string& camera_name) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a
  for (unsigned char c : camera_name) h = (h ^ c) * 1099511628211ull;
  return MixSeed(0x5e5502, h);
}

double ImagingOptions::NoiseStdDn(double dn) const {
  const double fs = FullScale();
  const double read = read_noise_fraction * fs;
  const double shot2 = std::max(dn, 0.0) * fs / full_well_electrons;  // Poisson in electrons
  return noise_scale * std::sqrt(read * read + shot2);
}

uint64_t MixSeed(uint64_t seed, uint64_t a, uint64_t b, uint64_t c) {
  uint64_t s = seed;
  uint64_t h = SplitMix(s);
  for (uint64_t x : {a, b, c}) {
    s = h ^ (x + 0x632BE59BD9B4E019ull);
    h = SplitMix(s);
  }
  return h;
}

Backlight MakeBacklight(int width, int height, double cx, double cy,
                        const ImagingOptions& options, uint64_t frame_seed) {
  Backlight b;
  double f = 1.0;
  if (options.flicker > 0) {
    uint64_t s = frame_seed;
    f += options.flicker * Normals().v[SplitMix(s) & 0xFFFF];
  }
  b.level_dn = options.background_level * options.FullScale() * f;
  b.cx = cx;
  b.cy = cy;
  const double half_diag2 = 0.25 * (static_cast<double>(width) * width +
                                    static_cast<double>(height) * height);
  b.inv_r2 = 1.0 / half_diag2;
  b.vignetting = options.vignetting;
  return b;
}

void BlurTransmittance(cv::Mat* t, double sigma_px) {
  if (sigma_px <= 0 || t->empty()) return;
  const int k = 2 * static_cast<int>(std::ceil(3.5 * sigma_px)) + 1;
  cv::GaussianBlur(*t, *t, cv::Size(k, k), sigma_px, sigma_px, cv::BORDER_REPLICATE);
}

cv::Mat ComposeFrame(int width, int height, const Backlight& light, const cv::Mat& transmittance,
                     const cv::Rect& roi_in, const ImagingOptions& options, uint64_t noise_seed,
                     cv::Mat* signal, uint64_t sensor_seed) {
  SensorPattern sensor;
  if (options.HasSensorDefects()) sensor = MakeSensorPattern(width, height, options, sensor_seed);
  const bool eight = options.bit_depth == 8;
  cv::Mat out(height, width, eight ? CV_8U : CV_16U);
  if (signal) signal->create(height, width, CV_32F);
  const cv::Rect roi = transmittance.empty() ? cv::Rect() : roi_in;
  const float fs = static_cast<float>(options.FullScale());
  const bool noisy = options.Noisy();
  // σ² = a + b · signal (read noise + Poisson shot noise).
  const double read = options.noise_scale * options.read_noise_fraction * options.FullScale();
  const float na = static_cast<float>(read * read);
  const float nb = static_cast<float>(options.noise_scale * options.noise_scale *
                                      options.FullScale() / options.full_well_electrons);
  const auto& normals = Normals().v;
  uint64_t state = noise_seed;
  uint64_t bits = 0;
  int left = 0;
  for (int v = 0; v < height; ++v) {
    const bool row_in = v >= roi.y && v < roi.y + roi.height;
    const float* trow = row_in ? transmittance.ptr<float>(v - roi.y) : nullptr;
    float* srow = signal ? signal->ptr<float>(v) : nullptr;
    uint8_t* o8 = eight ? out.ptr<uint8_t>(v) : nullptr;
    uint16_t* o16 = eight ? nullptr : out.ptr<uint16_t>(v);
    const float* grow = sensor.gain.empty() ? nullptr : sensor.gain.ptr<float>(v);
    const double dv2 = (v - light.cy) * (v - light.cy);
    for (int u = 0; u < width; ++u) {
      const double r2 = ((u - light.cx) * (u - light.cx) + dv2) * light.inv_r2;
      float s = static_cast<float>(light.level_dn * (1.0 - light.vignetting * r2));
      if (trow && u >= roi.x && u < roi.x + roi.width) s *= trow[u - roi.x];
      if (grow) s = s * grow[u] + sensor.offset[u];
      if (srow) srow[u] = s;
      if (noisy) {
        if (left == 0) {
          bits = SplitMix(state);
          left = 4;
        }
        const float n = normals[bits & 0xFFFF];
        bits >>= 16;
        --left;
        s += std::sqrt(na + nb * std::max(s, 0.0f)) * n;
      }
      const float q = std::clamp(std::nearbyint(s), 0.0f, fs);
      if (eight) o8[u] = static_cast<uint8_t>(q);
      else o16[u] = static_cast<uint16_t>(q);
    }
  }
  return out;
}

}  // namespace wingbeat::synth
