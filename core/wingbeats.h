#pragma once
// Wingbeat segmentation from the positional angle φ (CONVENTIONS §7): a wingbeat starts at the
// foremost position (maximum φ) and runs to the next maximum. Flagged frames are NaN gaps.

#include <vector>

namespace wingbeat {

struct Wingbeat {
  double t_start = 0;  // s, sub-frame time of the φ maximum that starts it
  double t_end = 0;    // s, the next maximum
  int first_sample = 0, last_sample = 0;  // samples inside [t_start, t_end]
  double phi_max = 0, phi_min = 0;        // rad, sub-frame refined
  double t_phi_min = 0;                   // s, time of the rearmost position
  double Period() const { return t_end - t_start; }
  double Frequency() const { return 1.0 / Period(); }
  double Amplitude() const { return phi_max - phi_min; }  // Φ
};

struct WingbeatOptions {
  double min_frequency_hz = 20;
  double max_frequency_hz = 2000;
  double min_valid_fraction = 0.8;  // of the samples inside a wingbeat
  void Check() const;
};

// The dominant frequency of a gappy, possibly non-uniform series (least-squares periodogram).
double DominantFrequency(const std::vector<double>& t, const std::vector<double>& y,
                         double f_min, double f_max);

// Complete wingbeats (maximum to maximum) found in φ(t), in time order.
std::vector<Wingbeat> SegmentWingbeats(const std::vector<double>& t, const std::vector<double>& phi,
                                       const WingbeatOptions& options = {});

struct MeanStd {
  double mean = 0, std = 0;
  int count = 0;
};
MeanStd ComputeMeanStd(const std::vector<double>& values);

}  // namespace wingbeat
