#pragma once
// Low-Re quasi-steady force coefficients fitted from the bundled CFD of revolving plates
// (issue 7; Dickinson et al. 1999's fits are for Re ~ 100+).
//
// Case: a rectangular flat plate, chord 1, span A (the wing's aspect ratio R/c̄), root r0 from
// the axis, started impulsively at angle of attack α and revolving at Ω about the vertical,
// Re = U c/ν with U = Ω r_ref at r_ref = r0 + 0.75 A (ns::PlateCase). Blade-element
// normalisation, the one the QS backend integrates strip by strip:
//   F = ½ ρ Ω² c C(α) I₂,  I₂ = ∫_{r0}^{r0+A} r² dr = ((r0 + A)³ − r0³)/3
// (a steady revolving plate has no rotational or added-mass part), so with the mean force over
// the averaging window in the frame moving with the plate (x along the motion, z up):
//   C_L = F_z / (½ ρ Ω² c I₂),   C_D = −F_x / (½ ρ Ω² c I₂).
// Fit (Dickinson et al. 1999's form, least squares with Ceres):
//   C_L = l0 + l1 sin(l2 α + l3),   C_D = d0 − d1 cos(d2 α + d3),
// with l2, d2 ∈ [1.5, 2.5] and l3, d3 ∈ [−30°, 30°] so that seven angles pin four constants.

#include <string>
#include <vector>

#include <mpi.h>
#include <nlohmann/json.hpp>

#include "core/progress.h"
#include "solver_bridge/aero.h"

namespace wingbeat::aero {

struct RevolvingPlateOptions {
  double reynolds = 10;
  double aspect = 3;           // span / chord
  double root = 0.25;          // axis to root, chords
  double cells_per_chord = 12; // near-field resolution
  double far = 4;              // far-field margin, chords (closed box, fluid at rest)
  double ratio = 1.3;          // max stretching
  double travel = 4;           // run length: chords travelled at r_ref (= t_end)
  double mean_from = 2.5;      // forces averaged over travel in [mean_from, travel]
  double cfl = 0.5;
  std::vector<double> alphas_deg{0, 15, 30, 45, 60, 75, 90};
  void Check() const;          // throws wingbeat::Error naming the field
};

struct RevolvingPlateSample {
  double alpha_deg = 0, cl = 0, cd = 0;
  long cells = 0;
  int steps = 0;
  double seconds = 0;
};

// One CFD run per angle (collective over comm).
std::vector<RevolvingPlateSample> RevolvingPlateSamples(MPI_Comm comm,
                                                        const RevolvingPlateOptions& o,
                                                        const Progress& progress = Progress());

struct CoefficientFit {
  ForceCoefficients coefficients;
  double rms_cl = 0, rms_cd = 0;  // fit residuals
};
// Needs ≥ 4 samples spanning ≥ 45° of α; throws otherwise or when the fit fails.
CoefficientFit FitForceCoefficients(const std::vector<RevolvingPlateSample>& samples,
                                    const std::string& name);

// {"name", "CL": [l0,l1,l2,l3_deg], "CD": [d0,d1,d2,d3_deg]}: what ForceCoefficients::Load reads.
nlohmann::json CoefficientsJson(const ForceCoefficients& c);

}  // namespace wingbeat::aero
