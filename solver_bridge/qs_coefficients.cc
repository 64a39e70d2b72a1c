// Revolving-plate CFD → quasi-steady coefficients (formulas in qs_coefficients.h).

#include "solver_bridge/qs_coefficients.h"

#include <algorithm>
#include <cmath>

#include <ceres/ceres.h>

#include "core/error.h"
#include "core/geometry.h"
#include "solver_bridge/ns/validation.h"

namespace wingbeat::aero {

void RevolvingPlateOptions::Check() const {
  auto positive = [](double v, const char* field) {
    if (!(v > 0) || !std::isfinite(v))
      throw MakeError("qs-coefficients: ", field, " must be positive and finite (got ", v, ")");
  };
  positive(reynolds, "reynolds");
  positive(aspect, "aspect");
  positive(cells_per_chord, "cells_per_chord");
  positive(far, "far");
  positive(travel, "travel");
  positive(cfl, "cfl");
  if (!(root >= 0)) throw MakeError("qs-coefficients: root must be >= 0 (got ", root, ")");
  if (!(ratio >= 1)) throw MakeError("qs-coefficients: ratio must be >= 1 (got ", ratio, ")");
  if (!(mean_from >= 0 && mean_from < travel))
    throw MakeError("qs-coefficients: mean_from must lie in [0, travel) (got ", mean_from, ")");
  if (alphas_deg.empty()) throw Error("qs-coefficients: no angles of attack");
  for (double a : alphas_deg)
    if (!(a >= 0 && a <= 90))
      throw MakeError("qs-coefficients: angle of attack ", a, " deg outside [0, 90]");
}

std::vector<RevolvingPlateSample> RevolvingPlateSamples(MPI_Comm comm,
                                                        const RevolvingPlateOptions& o,
                                                        const Progress& progress) {
  o.Check();
  std::vector<RevolvingPlateSample> out;
  for (size_t k = 0; k < o.alphas_deg.size(); ++k) {
    ns::PlateCase c;
    c.re = o.reynolds;
    c.alpha_deg = o.alphas_deg[k];
    c.span = o.aspect;
    c.root = o.root;
    c.revolving = true;
    c.h = 1.0 / o.cells_per_chord;
    c.far = o.far;
    c.ratio = o.ratio;
    c.t_end = o.travel;
    c.t_mean = o.mean_from;
    c.cfl = o.cfl;
    const std::string stage = "revolving plate, alpha " + std::to_string(int(c.alpha_deg)) + " deg";
    const Progress step_progress(
        [&](long done, long total, const std::string&) {
          progress.Report(long(k) * total + done, long(o.alphas_deg.size()) * total, stage);
        },
        nullptr);
    if (progress.StopRequested()) throw Error("qs-coefficients: stopped");
    const ns::PlateResult r = ns::PlateRun(comm, c, step_progress);
    const double R = c.root + c.span;
    const double i2 = (R * R * R - c.root * c.root * c.root) / 3;
    const double q = 0.5 * c.Omega() * c.Omega() * i2;  // ½ ρ Ω² c I₂, ρ = c = 1
    RevolvingPlateSample s;
    s.alpha_deg = c.alpha_deg;
    s.cl = r.mean_force_moving.z() / q;
    s.cd = -r.mean_force_moving.x() / q;
    if (!std::isfinite(s.cl) || !std::isfinite(s.cd))
      throw MakeError("qs-coefficients: the revolving plate at alpha ", c.alpha_deg,
                      " deg gave a non-finite force");
    s.cells = r.cells;
    s.steps = r.steps;
    s.seconds = r.seconds;
    out.push_back(s);
  }
  return out;
}

namespace {

// r = C_meas − (c0 + c1 sin(c2 α + c3))  (lift; drag uses −c1 cos, see Residual()).
struct TrigResidual {
  TrigResidual(double alpha, double value, bool cosine) : a(alpha), v(value), cos_form(cosine) {}
  template <typename T>
  bool operator()(const T* p, T* r) const {
    const T arg = p[2] * T(a) + p[3];
    r[0] = cos_form ? T(v) - (p[0] - p[1] * cos(arg)) : T(v) - (p[0] + p[1] * sin(arg));
    return true;
  }
  double a, v;
  bool cos_form;
};

double FitOne(const std::vector<RevolvingPlateSample>& s, bool drag, double p[4]) {
  ceres::Problem problem;
  for (const auto& x : s)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<TrigResidual, 1, 4>(
                                 new TrigResidual(DegToRad(x.alpha_deg), drag ? x.cd : x.cl, drag)),
                             nullptr, p);
  problem.SetParameterLowerBound(p, 2, 1.5);
  problem.SetParameterUpperBound(p, 2, 2.5);
  problem.SetParameterLowerBound(p, 3, DegToRad(-30));
  problem.SetParameterUpperBound(p, 3, DegToRad(30));
  ceres::Solver::Options opt;
  opt.max_num_iterations = 200;
  opt.function_tolerance = 1e-12;
  opt.parameter_tolerance = 1e-12;
  ceres::Solver::Summary summary;
  ceres::Solve(opt, &problem, &summary);
  if (!summary.IsSolutionUsable())
    throw MakeError("qs-coefficients: the ", drag ? "C_D" : "C_L", " fit failed: ",
                    summary.message);
  return std::sqrt(2 * summary.final_cost / double(s.size()));
}

}  // namespace

CoefficientFit FitForceCoefficients(const std::vector<RevolvingPlateSample>& samples,
                                    const std::string& name) {
  if (samples.size() < 4)
    throw MakeError("qs-coefficients: ", samples.size(), " samples; the fit needs at least 4");
  double lo = 1e9, hi = -1e9;
  for (const auto& s : samples) {
    if (!std::isfinite(s.cl) || !std::isfinite(s.cd) || !std::isfinite(s.alpha_deg))
      throw MakeError("qs-coefficients: sample at alpha ", s.alpha_deg, " deg is not finite");
    lo = std::min(lo, s.alpha_deg);
    hi = std::max(hi, s.alpha_deg);
  }
  if (hi - lo < 45)
    throw MakeError("qs-coefficients: the angles span ", hi - lo, " deg; the fit needs >= 45");
  // Start: the sin 2α / cos 2α shape through the data's extremes.
  double cl_max = 0, cd_min = 1e9, cd_max = -1e9;
  for (const auto& s : samples) {
    cl_max = std::max(cl_max, s.cl);
    cd_min = std::min(cd_min, s.cd);
    cd_max = std::max(cd_max, s.cd);
  }
  double l[4] = {0, cl_max, 2, 0};
  double d[4] = {0.5 * (cd_min + cd_max), 0.5 * (cd_max - cd_min), 2, 0};
  CoefficientFit fit;
  fit.rms_cl = FitOne(samples, false, l);
  fit.rms_cd = FitOne(samples, true, d);
  ForceCoefficients& c = fit.coefficients;
  c.name = name;
  c.l0 = l[0];
  c.l1 = l[1];
  c.l2 = l[2];
  c.l3 = l[3];
  c.d0 = d[0];
  c.d1 = d[1];
  c.d2 = d[2];
  c.d3 = d[3];
  return fit;
}

nlohmann::json CoefficientsJson(const ForceCoefficients& c) {
  nlohmann::json j;
  j["name"] = c.name;
  j["CL"] = {c.l0, c.l1, c.l2, RadToDeg(c.l3)};
  j["CD"] = {c.d0, c.d1, c.d2, RadToDeg(c.d3)};
  if (c.c_rot >= 0) j["C_rot"] = c.c_rot;
  return j;
}

}  // namespace wingbeat::aero
