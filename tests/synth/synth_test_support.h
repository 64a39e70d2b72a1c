#pragma once
// Shared by the renderer's tests: a camera looking straight down and noise-free imaging.

#include "calib/camera.h"
#include "synth/imaging.h"

namespace wingbeat::synth::render_test {

// A camera 200 mm above the origin looking down, ≈ 8 µm per pixel.
inline Camera DownCamera() {
  return Camera::Pinhole("down", 400, 300, 25000, 202.5, 147.5,
                         LookAt({0, 0, 200}, {0, 0, 0}, {1, 0, 0}));
}

// No noise, flicker, vignetting or motion blur.
inline ImagingOptions CleanImaging() {
  ImagingOptions o;
  o.noise_scale = 0;
  o.flicker = 0;
  o.vignetting = 0;
  o.motion_blur_samples = 1;
  o.shutter_s = 0;
  return o;
}

}  // namespace wingbeat::synth::render_test
