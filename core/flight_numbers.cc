#include "core/flight_numbers.h"

#include <cmath>

#include "core/error.h"
#include "core/geometry.h"

namespace wingbeat {

FlightNumbers ComputeFlightNumbers(double wing_length_mm, double wing_area_mm2, double r2_mm,
                                   double frequency_hz, double amplitude_deg,
                                   double body_speed_m_s, double nu_m2_s) {
  auto positive = [](double v, const char* name) {
    if (!(v > 0) || !std::isfinite(v))
      throw MakeError("flight numbers: ", name, " must be a positive number, got ", v);
  };
  positive(wing_length_mm, "wing length R");
  positive(wing_area_mm2, "wing area S");
  positive(r2_mm, "r2");
  positive(frequency_hz, "frequency n");
  positive(amplitude_deg, "amplitude Phi");
  positive(nu_m2_s, "kinematic viscosity");
  if (!(body_speed_m_s >= 0)) throw MakeError("flight numbers: body speed must be ≥ 0");
  FlightNumbers f;
  f.wing_length_mm = wing_length_mm;
  f.wing_area_mm2 = wing_area_mm2;
  f.mean_chord_mm = wing_area_mm2 / wing_length_mm;
  f.r2_mm = r2_mm;
  f.frequency_hz = frequency_hz;
  f.amplitude_deg = amplitude_deg;
  f.body_speed_m_s = body_speed_m_s;
  f.nu_m2_s = nu_m2_s;
  const double phi_rad = DegToRad(amplitude_deg);
  f.reference_velocity_m_s = 2 * phi_rad * frequency_hz * r2_mm * 1e-3;
  f.mean_tip_speed_m_s = 2 * phi_rad * frequency_hz * wing_length_mm * 1e-3;
  f.reynolds = f.reference_velocity_m_s * f.mean_chord_mm * 1e-3 / nu_m2_s;
  f.advance_ratio = body_speed_m_s / f.mean_tip_speed_m_s;
  f.reference_time_s = f.mean_chord_mm * 1e-3 / f.reference_velocity_m_s;
  return f;
}

}  // namespace wingbeat
