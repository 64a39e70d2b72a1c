#pragma once
// Morphological and flow numbers of CONVENTIONS §7, in SI units for the flow and mm for
// the morphology. Φ in radians inside; the struct reports degrees where it says so.
//   U  = 2 Φ n r₂          mean flapping speed at r₂ (the CFD's reference velocity)
//   Re = U c̄ / ν
//   J  = |v_body| / (2 Φ n R)
//   mean tip speed = 2 Φ n R

namespace wingbeat {

struct FlightNumbers {
  double wing_length_mm = 0;     // R
  double wing_area_mm2 = 0;      // S
  double mean_chord_mm = 0;      // c̄ = S / R
  double r2_mm = 0;              // radius of gyration
  double frequency_hz = 0;       // n
  double amplitude_deg = 0;      // Φ
  double body_speed_m_s = 0;     // |v_body|
  double nu_m2_s = 1.56e-5;      // kinematic viscosity of air
  double reference_velocity_m_s = 0;  // U
  double mean_tip_speed_m_s = 0;
  double reynolds = 0;
  double advance_ratio = 0;      // J
  double reference_time_s = 0;   // c̄ / U
};

FlightNumbers ComputeFlightNumbers(double wing_length_mm, double wing_area_mm2, double r2_mm,
                                   double frequency_hz, double amplitude_deg,
                                   double body_speed_m_s, double nu_m2_s);

}  // namespace wingbeat
