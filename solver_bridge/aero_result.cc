// What every backend shares: cycle means, the Table-1 row, phases found from the kinematics,
// the result's JSON/CSV/text, presets, coefficient sets and the backend registry.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/geometry.h"
#include "core/json_io.h"
#include "solver_bridge/aero.h"

namespace wingbeat::aero {
namespace {

using nlohmann::json;

CycleMean Mean(const std::vector<ForceSample>& s) {
  CycleMean m;
  if (s.empty()) return m;
  for (const ForceSample& f : s) {
    m.force_uN += f.force_uN;
    m.pressure_uN += f.pressure_uN;
    m.viscous_uN += f.viscous_uN;
    m.added_mass_uN += f.added_mass_uN;
    m.lift_uN += f.lift_uN;
    m.drag_uN += f.drag_uN;
    m.power_uW += f.power_uW;
    m.hindwing_force_uN += f.hindwing_force_uN;
    m.hindwing_power_uW += f.hindwing_power_uW;
  }
  const double k = 1.0 / s.size();
  m.hindwing_force_uN *= k;
  m.hindwing_power_uW *= k;
  m.force_uN *= k;
  m.pressure_uN *= k;
  m.viscous_uN *= k;
  m.added_mass_uN *= k;
  m.lift_uN *= k;
  m.drag_uN *= k;
  m.power_uW *= k;
  return m;
}

// A wing's (or both wings') means per part: the hindwing behind the boundary, the forewing the
// rest.
json PartsJson(const CycleMean& m) {
  const Eigen::Vector3d fore = m.force_uN - m.hindwing_force_uN;
  return {{"forewing", {{"force_uN", Vec3ToJson(fore)}, {"vertical_uN", fore.z()},
                        {"power_uW", m.power_uW - m.hindwing_power_uW}}},
          {"hindwing", {{"force_uN", Vec3ToJson(m.hindwing_force_uN)},
                        {"vertical_uN", m.hindwing_force_uN.z()},
                        {"power_uW", m.hindwing_power_uW}}}};
}

json MeanJson(const CycleMean& m) {
  return {{"force_uN", Vec3ToJson(m.force_uN)},
          {"vertical_uN", m.vertical_uN()},
          {"horizontal_uN", m.horizontal_uN()},
          {"pressure_uN", Vec3ToJson(m.pressure_uN)},
          {"viscous_uN", Vec3ToJson(m.viscous_uN)},
          {"added_mass_uN", Vec3ToJson(m.added_mass_uN)},
          {"lift_uN", m.lift_uN},
          {"drag_uN", m.drag_uN},
          {"power_uW", m.power_uW}};
}

// First index ≥ i0 where the sequence has a local maximum (v[k-1] < v[k] ≥ v[k+1]); -1 if none.
int FirstLocalMax(const std::vector<double>& v, int i0, int i1) {
  for (int k = std::max(i0, 1); k < std::min(i1, int(v.size()) - 1); ++k)
    if (v[k] > v[k - 1] && v[k] >= v[k + 1]) return k;
  return -1;
}

}  // namespace

std::vector<Phase> FindPhases(const AeroCase& c, int samples) {
  const double T = c.Period();
  std::vector<double> z(samples + 1), phi(samples + 1), psi_rate(samples + 1);
  for (int i = 0; i <= samples; ++i) {
    const double t = T * i / samples;
    const KinematicState s = c.At(t);
    const WingAxes<double> ax = c.WingAxesAt(Side::kRight, s);
    z[i] = ax.e_r.z();  // tip height above the base, in R
    phi[i] = s.wings[0].phi;
    psi_rate[i] = -s.wings[0].psi_d;  // pitch-down rate (the wing rotating open)
  }
  const int i_phi_min = int(std::min_element(phi.begin(), phi.end()) - phi.begin());
  // Rowing: to the lowest tip point of the back sweep.
  const int i_row = int(std::min_element(z.begin(), z.begin() + std::max(1, i_phi_min) + 1) -
                        z.begin());
  // Clap and move up: to the first tip-height maximum after the rearmost position.
  int i_top = FirstLocalMax(z, std::max(i_phi_min, i_row + 1), samples);
  if (i_top < 0) i_top = std::max(i_phi_min, i_row + 1);
  // Fling: the first pitch-down peak after the top, ending where the rate halves.
  int i_fling = -1;
  const int i_peak = FirstLocalMax(psi_rate, i_top, samples);
  if (i_peak >= 0 && psi_rate[i_peak] > 0) {
    for (int k = i_peak; k < samples; ++k)
      if (psi_rate[k] < 0.5 * psi_rate[i_peak]) {
        i_fling = k;
        break;
      }
  }
  if (i_fling < 0) i_fling = (i_top + samples) / 2;
  i_fling = std::clamp(i_fling, i_top, samples);
  std::vector<Phase> out(4);
  out[0] = {"rowing", 0.0, double(i_row) / samples};
  out[1] = {"clap_up", out[0].t1_over_T, double(i_top) / samples};
  out[2] = {"fling", out[1].t1_over_T, double(i_fling) / samples};
  out[3] = {"forth_sweep", out[2].t1_over_T, 1.0};
  return out;
}

void Summarise(const AeroCase& c, AeroResult* r) {
  const TimeHistory& h = r->history;
  r->wings[0] = Mean(h.wings[0]);
  r->wings[1] = Mean(h.wings[1]);
  r->body = Mean(h.body);
  r->total = Mean(h.total);
  std::vector<ForceSample> sum(h.wings[0].size());
  for (size_t i = 0; i < sum.size(); ++i) {
    const ForceSample &a = h.wings[0][i], &b = h.wings[1][i];
    ForceSample& s = sum[i];
    s.force_uN = a.force_uN + b.force_uN;
    s.pressure_uN = a.pressure_uN + b.pressure_uN;
    s.viscous_uN = a.viscous_uN + b.viscous_uN;
    s.added_mass_uN = a.added_mass_uN + b.added_mass_uN;
    s.lift_uN = a.lift_uN + b.lift_uN;
    s.drag_uN = a.drag_uN + b.drag_uN;
    s.power_uW = a.power_uW + b.power_uW;
    s.hindwing_force_uN = a.hindwing_force_uN + b.hindwing_force_uN;
    s.hindwing_power_uW = a.hindwing_power_uW + b.hindwing_power_uW;
  }
  r->wings_sum = Mean(sum);

  // Table 1: F_w = |mean wing force|, η its angle from vertical, F_w,h its horizontal part,
  // D_b the mean body drag (against the body's velocity), P_m the mean power of both wings,
  // specific power P_m / (F_w − D_b) (µW/µN = W/N).
  TableRow& t = r->table;
  const Eigen::Vector3d F = r->wings_sum.force_uN;
  t.F_w_uN = F.norm();
  t.eta_deg = RadToDeg(std::atan2(F.head<2>().norm(), F.z()));
  t.F_wh_uN = -F.x();
  t.vertical_uN = F.z();
  const double vb = c.body_velocity_mm_s.norm();
  t.D_b_uN = vb > 0 ? -r->body.force_uN.dot(c.body_velocity_mm_s) / vb : 0.0;
  t.P_m_uW = r->wings_sum.power_uW;
  const double carried = t.F_w_uN - t.D_b_uN;
  t.specific_power_W_N = carried > 0 ? t.P_m_uW / carried : std::nan("");

  // Phase shares of the wings' vertical force and power (uniform periodic samples).
  r->phases = FindPhases(c);
  const size_t n = sum.size();
  double fv_total = 0, p_total = 0;
  for (const ForceSample& s : sum) {
    fv_total += s.Vertical();
    p_total += s.power_uW;
  }
  for (Phase& p : r->phases) {
    double fv = 0, pw = 0, am = 0;
    int count = 0;
    for (size_t i = 0; i < n; ++i) {
      const double u = h.t_over_T[i];
      const bool last = p.t1_over_T >= 1.0;
      if (u >= p.t0_over_T && (u < p.t1_over_T || (last && u <= 1.0))) {
        fv += sum[i].Vertical();
        pw += sum[i].power_uW;
        am += sum[i].added_mass_uN.z();
        ++count;
      }
    }
    p.vertical_share = fv_total != 0 ? fv / fv_total : 0;
    p.power_share = p_total != 0 ? pw / p_total : 0;
    p.mean_vertical_uN = count ? fv / count : 0;
    p.mean_power_uW = count ? pw / count : 0;
    p.mean_added_mass_vertical_uN = count ? am / count : 0;
  }
}

json AeroResult::ToJson() const {
  json j;
  j["format"] = "wingbeat-aero";
  j["version"] = 1;
  j["conventions"] = kConventionsVersion;
  j["units"] = {{"force", "uN"}, {"power", "uW"}, {"time", "s"}, {"angle", "deg"},
                {"frame", "L: x backward, y right, z up (insect frame at the mean heading)"}};
  j["backend"] = backend;
  j["case"] = case_name;
  j["coefficients"] = coefficients;
  j["reference"] = {{"frequency_hz", frequency_hz},
                    {"Re", reynolds},
                    {"U_m_s", reference_velocity_m_s},
                    {"mean_chord_mm", mean_chord_mm},
                    {"force_scale_uN", force_scale_uN},
                    {"power_scale_uW", power_scale_uW}};
  j["cycles_run"] = cycles_run;
  j["cycle_change"] = cycle_change;
  j["seconds"] = seconds;
  j["weight_estimate_uN"] = weight_estimate_uN;
  j["warnings"] = warnings;
  j["mean"] = {{"right", MeanJson(wings[0])},
               {"left", MeanJson(wings[1])},
               {"wings", MeanJson(wings_sum)},
               {"body", MeanJson(body)},
               {"total", MeanJson(total)}};
  if (parts_resolved)
    j["mean_parts"] = {{"right", PartsJson(wings[0])},
                       {"left", PartsJson(wings[1])},
                       {"wings", PartsJson(wings_sum)}};
  auto coef = [&](double v) { return force_scale_uN > 0 ? v / force_scale_uN : 0.0; };
  j["mean_coefficients"] = {{"C_V_wings", coef(wings_sum.vertical_uN())},
                            {"C_H_wings", coef(wings_sum.horizontal_uN())},
                            {"C_L_right", coef(wings[0].lift_uN)},
                            {"C_D_right", coef(wings[0].drag_uN)},
                            {"C_P_wings", power_scale_uW > 0 ? wings_sum.power_uW / power_scale_uW
                                                             : 0.0}};
  j["table1"] = {{"F_w_uN", table.F_w_uN},     {"eta_deg", table.eta_deg},
                 {"F_wh_uN", table.F_wh_uN},   {"D_b_uN", table.D_b_uN},
                 {"P_m_uW", table.P_m_uW},     {"specific_power_W_N", table.specific_power_W_N},
                 {"vertical_uN", table.vertical_uN}};
  json ph = json::array();
  for (const Phase& p : phases)
    ph.push_back({{"name", p.name},
                  {"t0_over_T", p.t0_over_T},
                  {"t1_over_T", p.t1_over_T},
                  {"vertical_share", p.vertical_share},
                  {"power_share", p.power_share},
                  {"mean_vertical_uN", p.mean_vertical_uN},
                  {"mean_power_uW", p.mean_power_uW},
                  {"mean_added_mass_vertical_uN", p.mean_added_mass_vertical_uN}});
  j["phases"] = ph;
  j["history_csv_columns"] = "see the CSV written beside this file";
  return j;
}

void AeroResult::CheckPhysical() const {
  const std::string origin = "aero (" + backend + ", " + case_name + "): ";
  const std::pair<const char*, double> fields[] = {
      {"F_w", table.F_w_uN},     {"eta", table.eta_deg},        {"F_w,h", table.F_wh_uN},
      {"D_b", table.D_b_uN},     {"P_m", table.P_m_uW},         {"W/N", table.specific_power_W_N},
      {"vertical force", table.vertical_uN}};
  for (const auto& [name, v] : fields)
    if (!std::isfinite(v))
      throw MakeError(origin, "Table-1 ", name, " is ", v,
                      ", not a finite number; nothing is written");
  // Over a cycle the wings put energy into the air, never take it out.
  if (table.P_m_uW < 0 || table.specific_power_W_N < 0)
    throw MakeError(origin, "the mean mechanical power P_m is ", table.P_m_uW,
                    " uW, negative; nothing is written");
  for (size_t i = 0; i < history.total.size(); ++i)
    if (!history.total[i].force_uN.allFinite() || !std::isfinite(history.total[i].power_uW))
      throw MakeError(origin, "the force or power at t/T = ", history.t_over_T[i],
                      " is not finite; nothing is written");
}

void AeroResult::SaveJson(const std::filesystem::path& path) const {
  WriteJsonFile(path, ToJson());
}

void AeroResult::SaveCsv(const std::filesystem::path& path) const {
  std::ostringstream o;
  o.precision(9);
  o << "t_s,t_over_T";
  for (const char* p : {"right", "left", "total"})
    o << "," << p << "_Fx_uN," << p << "_Fy_uN," << p << "_Fz_uN," << p << "_vertical_uN," << p
      << "_horizontal_uN," << p << "_lift_uN," << p << "_drag_uN," << p << "_pressure_vertical_uN,"
      << p << "_viscous_vertical_uN," << p << "_added_mass_vertical_uN," << p << "_power_uW";
  o << ",right_alpha_r2_deg,body_drag_uN\n";
  const TimeHistory& h = history;
  for (size_t i = 0; i < h.t_s.size(); ++i) {
    o << h.t_s[i] << "," << h.t_over_T[i];
    for (const std::vector<ForceSample>* v : {&h.wings[0], &h.wings[1], &h.total}) {
      const ForceSample& f = (*v)[i];
      o << "," << f.force_uN.x() << "," << f.force_uN.y() << "," << f.force_uN.z() << ","
        << f.Vertical() << "," << f.Horizontal() << "," << f.lift_uN << "," << f.drag_uN << ","
        << f.pressure_uN.z() << "," << f.viscous_uN.z() << "," << f.added_mass_uN.z() << ","
        << f.power_uW;
    }
    o << "," << h.wings[0][i].alpha_r2_deg << "," << (h.body.empty() ? 0.0 : h.body[i].drag_uN)
      << "\n";
  }
  WriteTextFileAtomically(path, o.str());
}

std::string AeroResult::TableText() const {
  char buf[512];
  std::string s;
  std::snprintf(buf, sizeof buf, "%-18s %8s %8s %9s %8s %8s %8s %9s %8s\n", "case (backend)",
                "Re", "F_w uN", "F_w,h uN", "eta deg", "D_b uN", "P_m uW", "P/W W/N", "F_v uN");
  s += buf;
  const std::string label = case_name + " (" + (backend == "quasi-steady" ? "qs" : backend) + ")";
  std::snprintf(buf, sizeof buf, "%-18s %8.2f %8.3f %9.4f %8.1f %8.4f %8.3f %9.2f %8.3f\n",
                label.c_str(), reynolds, table.F_w_uN, table.F_wh_uN, table.eta_deg,
                table.D_b_uN, table.P_m_uW, table.specific_power_W_N, table.vertical_uN);
  s += buf;
  return s;
}

Preset PresetFromName(const std::string& name) {
  if (name == "quick") return Preset::kQuick;
  if (name == "standard") return Preset::kStandard;
  if (name == "fine") return Preset::kFine;
  throw MakeError("aero: --preset must be quick, standard or fine, not '", name, "'");
}
const char* PresetName(Preset p) {
  return p == Preset::kQuick ? "quick" : p == Preset::kStandard ? "standard" : "fine";
}

// ---------------------------------------------------------------------------------------------
double ForceCoefficients::CL(double a) const { return l0 + l1 * std::sin(l2 * a + l3); }
double ForceCoefficients::CD(double a) const { return d0 - d1 * std::cos(d2 * a + d3); }

ForceCoefficients ForceCoefficients::Dickinson1999() {
  // Dickinson, Lehmann & Sane (1999), revolving Drosophila wing, Re ~ 100–200 (α in degrees in
  // the paper: C_L = 0.225 + 1.58 sin(2.13α − 7.20), C_D = 1.92 − 1.55 cos(2.04α − 9.82)).
  ForceCoefficients c;
  c.name = "dickinson1999";
  c.l0 = 0.225;
  c.l1 = 1.58;
  c.l2 = 2.13;
  c.l3 = DegToRad(-7.20);
  c.d0 = 1.92;
  c.d1 = 1.55;
  c.d2 = 2.04;
  c.d3 = DegToRad(-9.82);
  return c;
}

ForceCoefficients ForceCoefficients::LowRe() {
  // Fitted from the bundled CFD: a rectangular plate of aspect ratio 2.66 (the sample's R/c̄)
  // revolving at Re 10.46 (the sample's), 16 cells per chord, seven angles 0–90°, forces
  // averaged over 2–3.5 chords of travel, blade-element normalisation (qs_coefficients.h):
  //   wingbeat cfd qs-coefficients --kinematics out/sample/analysis/kinematics.json --grid 16
  //     --travel 3.5 --mean-from 2 -o benchmarks/qs_coefficients_re10.5_ar2.66.json
  // Samples: C_L 0.00/0.61/1.01/1.15/0.98/0.57/0.00 and C_D 2.28/2.42/2.79/3.30/3.76/4.17/4.33
  // at 0/15/…/90°; fit rms 0.011 (C_L), 0.012 (C_D). Other Re or planforms: run the command
  // and pass the file with --coefficients FILE.
  ForceCoefficients c;
  c.name = "cfd-revolving-re10.5-ar2.66";
  c.l0 = -0.2138;
  c.l1 = 1.3617;
  c.l2 = 1.7986;
  c.l3 = DegToRad(9.63);
  c.d0 = 3.3041;
  c.d1 = 1.0280;
  c.d2 = 1.9182;
  c.d3 = DegToRad(2.41);
  return c;
}

ForceCoefficients ForceCoefficients::Load(const std::filesystem::path& path) {
  const json j = ReadJsonFile(path);
  const std::string o = path.string();
  ForceCoefficients c;
  c.name = j.contains("name") && j["name"].is_string() ? j["name"].get<std::string>() : o;
  const Eigen::VectorXd l = RequireVector(j, "CL", 4, o), d = RequireVector(j, "CD", 4, o);
  c.l0 = l[0];
  c.l1 = l[1];
  c.l2 = l[2];
  c.l3 = DegToRad(l[3]);
  c.d0 = d[0];
  c.d1 = d[1];
  c.d2 = d[2];
  c.d3 = DegToRad(d[3]);
  c.c_rot = NumberOr(j, "C_rot", -1, o);
  // C_L = l0 + l1 sin(l2 α + l3), C_D = d0 − d1 cos(d2 α + d3): coefficients of order one,
  // α's multiplier of order two, the phases in degrees. Far beyond that, the file is wrong.
  for (int i = 0; i < 4; ++i) {
    const double bound = i < 2 ? 100 : i == 2 ? 10 : 360;
    if (std::abs(l[i]) > bound)
      throw MakeError(o, ": field 'CL[", i, "]' = ", l[i], " is outside [-", bound, ", ", bound, "]");
    if (std::abs(d[i]) > bound)
      throw MakeError(o, ": field 'CD[", i, "]' = ", d[i], " is outside [-", bound, ", ", bound, "]");
  }
  // A drag coefficient below zero pushes the wing along its motion: power out of the air.
  for (int deg = 0; deg <= 90; ++deg) {
    const double cd = c.d0 - c.d1 * std::cos(c.d2 * DegToRad(deg) + c.d3);
    if (!(cd >= 0))
      throw MakeError(o, ": field 'CD' gives C_D = ", cd, " at alpha = ", deg,
                      " deg; a drag coefficient must not be negative");
  }
  if (c.c_rot != -1 && !(c.c_rot >= 0 && c.c_rot <= 100))
    throw MakeError(o, ": field 'C_rot' = ", c.c_rot, " is outside [0, 100]");
  return c;
}

ForceCoefficients ForceCoefficients::Select(const std::string& spec, double reynolds) {
  if (spec == "auto") return reynolds >= 75 ? Dickinson1999() : LowRe();
  if (spec == "dickinson" || spec == "dickinson1999") return Dickinson1999();
  if (spec == "low-re") return LowRe();
  std::error_code ec;
  if (std::filesystem::exists(spec, ec)) return Load(spec);
  throw MakeError("aero: --coefficients: '", spec,
                  "' is neither auto, dickinson, low-re nor an existing JSON file");
}

void LiftDrag(const Eigen::Vector3d& v, ForceSample* f) {
  const double vn = v.norm();
  if (vn <= 0) {
    f->drag_uN = 0;
    f->lift_uN = f->force_uN.norm();
    return;
  }
  const Eigen::Vector3d u = v / vn;
  f->drag_uN = -f->force_uN.dot(u);
  const Eigen::Vector3d perp = f->force_uN + f->drag_uN * u;
  f->lift_uN = perp.z() < 0 ? -perp.norm() : perp.norm();
}

AeroResult ResultFor(const AeroCase& c, std::string backend, std::string coefficients) {
  AeroResult r;
  r.backend = std::move(backend);
  r.case_name = c.name;
  r.coefficients = std::move(coefficients);
  r.frequency_hz = c.frequency_hz;
  r.reynolds = c.reynolds;
  r.reference_velocity_m_s = c.reference_velocity_m_s;
  r.mean_chord_mm = c.mean_chord_mm;
  r.force_scale_uN = c.ForceScaleUN();
  r.power_scale_uW = c.PowerScaleUW();
  r.weight_estimate_uN = c.weight_estimate_uN;
  r.warnings = c.warnings;
  return r;
}

}  // namespace wingbeat::aero
