// wingbeat aero: forces and power of the analysed wingbeat (kinematics.json from `analyse`).
// Builds the aerodynamic case (both bending wings, body ellipsoids, slow ascent), runs the
// chosen backend, prints Cheng & Sun's Table-1 row, the phase shares and the counterfactuals
// (§6 normal hovering, §4.3 steady revolving at chosen instants), and writes aero.json,
// aero_history.csv and plots.

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "app/cli/commands.h"
#include "app/cli/progress_bar.h"
#include "app/cli/validators.h"
#include "app/plots/aero_plots.h"
#include "core/analysis.h"
#include "core/error.h"
#include "core/geometry.h"
#include "core/json_io.h"
#include "core/output_files.h"
#include "solver_bridge/aero.h"
#include "solver_bridge/ns_backend.h"

namespace wingbeat::cli {
namespace {

namespace fs = std::filesystem;
using namespace wingbeat::aero;

// A counterfactual's time history: "<kind>_<value>_history.csv".
std::string HistoryName(const char* kind, double value) {
  char name[64];
  std::snprintf(name, sizeof name, "%s_%g_history.csv", kind, value);
  return name;
}
// The normal-hovering case at mid-stroke angle of attack `alpha_deg`.
std::string HoverHistoryName(double alpha_deg) { return HistoryName("normal_hovering", alpha_deg); }
// The last revolution of the steady revolving case at t/T = `u`.
std::string SteadyHistoryName(double u) { return HistoryName("steady", u); }

struct AeroOpts {
  std::string input, output, backend = "quasi-steady", preset = "quick";
  std::string coefficients = "auto";
  std::string normal_hovering = "35,45,55";
  std::string steady_instants = "0.09,0.12,0.15,0.18";
  int cycles = 0, warm_cycles = -1;
  int steady_revolutions = 2;
  double cells_per_chord = 0, stretch = 0, cfl = 0;
  double clap_gap = AeroCase{}.clap_gap_c;
  double rho = 1.184;
  double nu = 0;
  std::string plate_model = "sharp";
  bool no_plots = false, no_body = false, force = false, quiet = false, no_qs_comparison = false;
  // ns: each counterfactual is a full NS run, so they run only when asked for explicitly.
  bool hovering_given = false, steady_given = false;
};

std::vector<double> ParseList(const std::string& s, const char* option) {
  std::vector<double> out;
  if (s.empty() || s == "none") return out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    try {
      size_t used = 0;
      out.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw MakeError("aero: ", option, ": '", item, "' is not a number");
    }
  }
  return out;
}

// The Re range a preset's grid / a coefficient set is meant for; outside it, a warning.
void CheckReynolds(const AeroCase& c, const std::string& backend, Preset preset,
                   const std::string& coefficients, std::vector<std::string>* warnings) {
  char buf[256];
  // ns: the backend warns from its actual grid (cells per chord vs Re, ns_backend.h).
  (void)preset;
  const ForceCoefficients k = ForceCoefficients::Select(coefficients, c.reynolds);
  if (backend != "ns" && k.name == ForceCoefficients::LowRe().name &&
      (c.reynolds < 2 || c.reynolds > 50)) {
    std::snprintf(buf, sizeof buf,
                  "Re = %.1f is far from the Re 10.5 the low-Re coefficients were fitted at (wingbeat cfd qs-coefficients fits a set for this Re)", c.reynolds);
    warnings->push_back(buf);
  }
  if (backend != "ns" && k.name == ForceCoefficients::Dickinson1999().name && c.reynolds < 50) {
    std::snprintf(buf, sizeof buf,
                  "Re = %.1f: Dickinson et al. (1999) coefficients are for Re ~ 100+", c.reynolds);
    warnings->push_back(buf);
  }
}

// What a run does: the backend, and which counterfactuals (for NS each is a full NS run, so
// they run only when asked for explicitly).
struct AeroPlan {
  Preset preset = Preset::kQuick;
  std::unique_ptr<AeroBackend> backend;
  bool ns = false, skip_counterfactuals = false;
  std::vector<double> alphas, instants;
};

AeroPlan PlanRun(const AeroOpts& o) {
  AeroPlan p;
  p.preset = PresetFromName(o.preset);
  p.backend = MakeAeroBackend(o.backend);
  p.ns = p.backend->Name() == "ns";
  const bool skip_hover = p.ns && !o.hovering_given, skip_steady = p.ns && !o.steady_given;
  p.skip_counterfactuals = skip_hover || skip_steady;
  if (!skip_hover) p.alphas = ParseList(o.normal_hovering, "--normal-hovering");
  if (!skip_steady) p.instants = ParseList(o.steady_instants, "--steady-at");
  for (double u : p.instants)
    if (!(u >= 0 && u < 1)) throw MakeError("aero: --steady-at: t/T ", u, " is outside [0, 1)");
  // NS: the first revolution holds the start from rest, which the mean must not include.
  if (p.ns && !p.instants.empty() && o.steady_revolutions < 2)
    throw MakeError("aero --backend ns: --steady-revolutions must be at least 2 (the first "
                    "revolution is the start from rest; Cheng & Sun revolve it more than once)");
  return p;
}

// Under mpirun (the ns backend) every rank runs the solver; rank 0 alone prints and writes.
bool SilenceOtherRanks(bool ns) {
  const bool root = !ns || NsIsRootRank();
  if (!root && (!std::freopen("/dev/null", "w", stdout) || !std::freopen("/dev/null", "w", stderr)))
    throw Error("aero: cannot silence the output of the other MPI ranks");
  return root;
}

AeroCase LoadCase(const AeroOpts& o, const AeroPlan& p) {
  const AnalysisResult analysis = AnalysisResult::Load(o.input);
  if (const std::string note = analysis.ConventionsNote(fs::path(o.input).string()); !note.empty())
    std::fprintf(stderr, "note: %s\n", note.c_str());
  CaseOptions copt;
  copt.rho_kg_m3 = o.rho;
  copt.nu_m2_s = o.nu;
  copt.include_body_translation = !o.no_body;
  AeroCase c = CaseFromAnalysis(analysis, copt);
  c.origin = o.input;
  c.clap_gap_c = o.clap_gap;
  CheckReynolds(c, p.backend->Name(), p.preset, o.coefficients, &c.warnings);
  return c;
}

// Every file the run writes, checked before any work starts.
void CheckAeroOutputs(const AeroOpts& o, const fs::path& out, const AeroPlan& p) {
  std::vector<fs::path> targets = {out / "aero.json", out / "aero_history.csv"};
  for (double a : p.alphas) targets.push_back(out / HoverHistoryName(a));
  for (double u : p.instants) targets.push_back(out / SteadyHistoryName(u));
  if (!o.no_plots)
    for (const char* stem : {"aero_forces", "aero_power", "aero_force_vectors"})
      for (const char* ext : {".png", ".svg"})
        targets.push_back(out / "plots" / (std::string(stem) + ext));
  CheckOutputFiles(targets, o.force);
}

AeroOptions BackendOptions(const AeroOpts& o, Preset preset) {
  AeroOptions aopt;
  aopt.preset = preset;
  aopt.cycles = o.cycles;
  aopt.coefficients = o.coefficients;
  aopt.include_body = !o.no_body;
  aopt.plate_model = o.plate_model;
  aopt.cells_per_chord = o.cells_per_chord;
  aopt.stretch_ratio = o.stretch;
  aopt.cfl = o.cfl;
  aopt.warm_cycles = o.warm_cycles;
  return aopt;
}

void PrintCase(const AeroOpts& o, const AeroCase& c) {
  std::printf("case         %s: n = %.1f Hz, Phi = %.1f deg, beta = %.1f deg, J = %.3f\n",
              o.input.c_str(), c.frequency_hz, RadToDeg(c.amplitude_rad), RadToDeg(c.beta_rad),
              c.advance_ratio);
  std::printf("scales       c = %.4f mm, U = 2 Phi n r2 = %.4f m/s, c/U = %.3g s, Re = %.2f, "
              "rho = %.3f kg/m^3, nu = %.3g m^2/s\n",
              c.mean_chord_mm, c.reference_velocity_m_s, c.reference_time_s, c.reynolds,
              c.rho_kg_m3, c.nu_m2_s);
  std::printf("body         mean velocity (%.2f, %.2f, %.2f) mm/s in L (x back, z up)\n",
              c.body_velocity_mm_s.x(), c.body_velocity_mm_s.y(), c.body_velocity_mm_s.z());
  for (const auto& w : c.warnings) std::fprintf(stderr, "wingbeat: warning: %s\n", w.c_str());
}

// The NS run's grid, time steps, cycle means and the clap's contact.
void PrintNsInfo(const NsRunInfo& info, const AeroCase& c, const std::string& plate_model,
                 bool skipped_counterfactuals) {
  std::string crossing, cyc, warm;
  char buf[256];
  if (info.wing_crossing_max > 0) {
    std::snprintf(buf, sizeof buf,
                  "\n             clap contact: the wing surfaces would cross the midplane by "
                  "up to %.3f c (t/T %.3f-%.3f); held %.3f c apart",
                  info.wing_crossing_max, info.wing_crossing_t_over_T[0],
                  info.wing_crossing_t_over_T[1], c.clap_gap_c);
    crossing = buf;
  }
  for (double v : info.cycle_vertical_uN) cyc += (cyc.empty() ? "" : ", ") + std::to_string(v);
  if (info.warm_cycles > 0) {
    std::snprintf(buf, sizeof buf,
                  "\n             first %d wingbeats on a coarser grid (h = c/%.1f, %ld cells, "
                  "%d steps, %.0f s), the rest on this one",
                  info.warm_cycles, 1.0 / info.warm_h, info.warm_cells, info.warm_steps,
                  info.warm_seconds);
    warm = buf;
  }
  std::printf("ns grid      %s\n             h = c/%.1f, far field %.0f c, wings as %s plates, "
              "dt = %.4g-%.4g c/U (%d steps, ~%d per cycle), max CFL %.2f%s\n             mean "
              "vertical force of the wings per cycle: %s uN (last-cycle change %.2f%%)\n"
              "             wings' closest approach %.3f c = %.2f h at t/T = %.3f%s%s\n\n",
              info.grid.c_str(), info.cells_per_chord, info.far, plate_model.c_str(), info.dt_min,
              info.dt_max, info.steps, info.steps_per_cycle, info.max_cfl, warm.c_str(),
              cyc.c_str(), 100 * info.vertical_change, info.wing_gap_min,
              info.wing_gap_min / info.h, info.wing_gap_t_over_T, crossing.c_str(),
              skipped_counterfactuals ? "\n             counterfactuals not given are skipped "
                                        "(pass --normal-hovering / --steady-at to run them with NS)"
                                      : "");
}

nlohmann::json NsInfoJson(const NsRunInfo& info, const AeroCase& c) {
  return {{"grid", info.grid}, {"cells", info.cells}, {"steps", info.steps},
          {"steps_per_cycle", info.steps_per_cycle}, {"h_c", info.h},
          {"dt_min_c_over_U", info.dt_min}, {"dt_max_c_over_U", info.dt_max}, {"far_c", info.far},
          {"max_cfl", info.max_cfl}, {"cycle_vertical_uN", info.cycle_vertical_uN},
          {"warm_cycles", info.warm_cycles}, {"warm_h_c", info.warm_h},
          {"warm_cells", info.warm_cells}, {"warm_steps", info.warm_steps},
          {"warm_seconds", info.warm_seconds}, {"vertical_change", info.vertical_change},
          {"wing_gap_min_c", info.wing_gap_min}, {"wing_gap_t_over_T", info.wing_gap_t_over_T},
          {"clap_gap_c", c.clap_gap_c},
          {"wing_crossing_without_contact_c", info.wing_crossing_max},
          {"wing_crossing_t_over_T", info.wing_crossing_t_over_T}};
}

// The weight balance, the per-wing and per-part means, and beside an NS run the quasi-steady
// ratio.
void PrintSummary(const AeroCase& c, const AeroResult& r, const std::optional<AeroResult>& qs) {
  const double carried = r.table.F_w_uN - r.table.D_b_uN;
  std::printf("\nweight estimate (Cheng & Sun eq. 4.1) %.3f uN; F_w - D_b = %.3f uN (%.0f%% of it); "
              "specific power %.2f W/N (Cheng & Sun 2.43)\n",
              c.weight_estimate_uN, carried,
              c.weight_estimate_uN > 0 ? 100 * carried / c.weight_estimate_uN : 0.0,
              r.table.specific_power_W_N);
  std::printf("per wing     right: vertical %.4f uN, power %.4f uW; left: vertical %.4f uN, "
              "power %.4f uW; added mass (both) %.4f uN vertical\n",
              r.wings[0].vertical_uN(), r.wings[0].power_uW, r.wings[1].vertical_uN(),
              r.wings[1].power_uW, r.wings_sum.added_mass_uN.z());
  std::printf("parts        pressure %.4f uN, viscous %.4f uN (vertical, both wings)\n",
              r.wings_sum.pressure_uN.z(), r.wings_sum.viscous_uN.z());
  if (r.parts_resolved) {
    const CycleMean& w = r.wings_sum;
    std::printf("fore/hind    forewings: vertical %.4f uN, power %.4f uW; hindwings: vertical "
                "%.4f uN, power %.4f uW (both wings)\n",
                w.vertical_uN() - w.hindwing_force_uN.z(), w.power_uW - w.hindwing_power_uW,
                w.hindwing_force_uN.z(), w.hindwing_power_uW);
  }
  std::printf("\n");
  if (qs)
    std::printf("qs / ns      vertical force %.3f, power %.3f (coefficients %s)\n\n",
                r.table.vertical_uN != 0 ? qs->table.vertical_uN / r.table.vertical_uN : 0.0,
                r.table.P_m_uW != 0 ? qs->table.P_m_uW / r.table.P_m_uW : 0.0,
                qs->coefficients.c_str());
}

void PrintPhases(const AeroResult& r, bool ns) {
  std::printf("%-12s %7s %7s %10s %10s %11s %9s %14s\n", "phase", "t0/T", "t1/T", "F_v share",
              "P share", "F_v mean uN", "P mean uW", "added mass uN");
  for (const Phase& p : r.phases)
    std::printf("%-12s %7.3f %7.3f %9.1f%% %9.1f%% %11.4f %9.4f %14.4f\n", p.name.c_str(),
                p.t0_over_T, p.t1_over_T, 100 * p.vertical_share, 100 * p.power_share,
                p.mean_vertical_uN, p.mean_power_uW, p.mean_added_mass_vertical_uN);
  std::printf("(added mass: the flat-plate estimate's vertical force, phase mean, both wings%s)\n",
              ns ? "; part of the NS force, not added to it" : "; included in F_v");
}

// The comparison of the two backends on the same kinematics: the quasi-steady model
// takes seconds, so an NS run reports it beside its own row, and the ratio.
std::optional<AeroResult> QuasiSteadyComparison(const AeroCase& c, const AeroOptions& aopt,
                                                const AeroResult& r, nlohmann::json* j) {
  AeroOptions qopt = aopt;
  qopt.cycles = 0;
  AeroResult qs = MakeAeroBackend("quasi-steady")->Run(c, qopt, Progress());
  qs.CheckPhysical();
  const std::string row = qs.TableText();
  std::fputs(row.substr(row.find('\n') + 1).c_str(), stdout);
  (*j)["quasi_steady_comparison"] = {
      {"coefficients", qs.coefficients},
      {"table1", qs.ToJson()["table1"]},
      {"vertical_ratio_qs_over_ns",
       r.table.vertical_uN != 0 ? qs.table.vertical_uN / r.table.vertical_uN : 0.0},
      {"power_ratio_qs_over_ns", r.table.P_m_uW != 0 ? qs.table.P_m_uW / r.table.P_m_uW : 0.0}};
  return qs;
}

// Cheng & Sun §6: normal hovering with the same Φ, n, Re at each mid-stroke α.
std::vector<AeroResult> NormalHovering(const AeroCase& c, const AeroResult& r, const AeroPlan& p,
                                       const AeroOptions& aopt, nlohmann::json* j) {
  std::vector<AeroResult> hover;
  if (p.alphas.empty()) return hover;
  std::printf("\nnormal-hovering counterfactual (Cheng & Sun section 6: horizontal stroke plane, same "
              "Phi, n, Re; %s):\n%8s %12s %12s %10s %13s\n",
              p.ns ? "run like the recorded case, from rest" : "quasi-steady",
              "alpha_m", "F_v uN", "P_m uW", "ratio", "cycle change");
  nlohmann::json jh = nlohmann::json::array();
  for (double a : p.alphas) {
    AeroResult hr = p.backend->Run(NormalHoveringCase(c, a), aopt, Progress());
    hr.CheckPhysical();
    const double ratio = r.table.vertical_uN != 0 ? hr.table.vertical_uN / r.table.vertical_uN : 0;
    std::printf("%8.1f %12.4f %12.4f %10.3f %12.2f%%\n", a, hr.table.vertical_uN,
                hr.table.P_m_uW, ratio, 100 * hr.cycle_change);
    jh.push_back({{"alpha_mid_deg", a}, {"vertical_uN", hr.table.vertical_uN},
                  {"P_m_uW", hr.table.P_m_uW}, {"ratio_to_recorded", ratio},
                  {"cycles_run", hr.cycles_run}, {"cycle_change", hr.cycle_change},
                  {"pressure_vertical_uN", hr.wings_sum.pressure_uN.z()},
                  {"viscous_vertical_uN", hr.wings_sum.viscous_uN.z()},
                  {"added_mass_vertical_uN", hr.wings_sum.added_mass_uN.z()},
                  {"lift_uN", hr.wings_sum.lift_uN}, {"drag_uN", hr.wings_sum.drag_uN},
                  {"history_csv", HoverHistoryName(a)}});
    hover.push_back(std::move(hr));
  }
  (*j)["normal_hovering"] = jh;
  return hover;
}

// The steady force at one instant: the last revolution's mean lift and drag (relative to the
// wing's velocity, which turns with it; Cheng & Sun: "after the wing revolved for more than one
// revolution, the flow became steady"), applied to the instant's velocity direction: drag
// against v, lift perpendicular with the instant's lift direction. `range`: the spread of |F|
// over that revolution, relative to its mean.
double SteadyVertical(const AeroResult& sr, const ForceSample& inst, double* range) {
  double lift = 0, drag = 0, f_min = 1e300, f_max = 0, f_mean = 0;
  for (const ForceSample& f : sr.history.wings[0]) {
    const double n = double(sr.history.wings[0].size());
    lift += std::abs(f.lift_uN) / n;
    drag += f.drag_uN / n;
    f_mean += f.force_uN.norm() / n;
    f_min = std::min(f_min, f.force_uN.norm());
    f_max = std::max(f_max, f.force_uN.norm());
  }
  if (f_mean > 0) *range = (f_max - f_min) / f_mean;
  const Eigen::Vector3d v = inst.velocity_r2_mm_s;
  if (!(v.norm() > 0)) return 0;
  const Eigen::Vector3d vu = v.normalized();
  const Eigen::Vector3d f_perp = inst.force_uN - inst.force_uN.dot(vu) * vu;
  const Eigen::Vector3d lu = f_perp.norm() > 0 ? f_perp.normalized() : Eigen::Vector3d::UnitZ();
  return (-drag * vu + lift * lu).z();
}

// Cheng & Sun §4.3: steady revolving at each instant's speed and angle of attack at r₂, the
// right wing alone. Returns each instant's t/T and its revolving run.
std::vector<std::pair<double, AeroResult>> SteadyComparison(const AeroCase& c, const AeroResult& r,
                                                            const AeroPlan& p,
                                                            const AeroOptions& aopt,
                                                            int revolutions, nlohmann::json* j) {
  std::vector<std::pair<double, AeroResult>> runs;
  if (p.instants.empty()) return runs;
  std::printf("\nsteady comparison (Cheng & Sun section 4.3: revolving at the instant's speed and "
              "alpha at r2, the right wing alone, %d revolutions; steady: the last "
              "revolution's mean, |F| range: its spread over it):\n%7s %9s %8s %12s %12s "
              "%8s %10s\n", revolutions,
              "t/T", "V m/s", "alpha", "unsteady uN", "steady uN", "ratio", "|F| range");
  nlohmann::json js = nlohmann::json::array();
  const size_t m = r.history.t_over_T.size();
  for (double u : p.instants) {
    const RevolvingSpec spec = InstantAtR2(c, Side::kRight, u * c.Period());
    const ForceSample& inst = r.history.wings[0][std::min(m - 1, size_t(std::lround(u * m)))];
    double steady_v = 0, range = 0;
    if (spec.speed_r2_m_s > 1e-9) {
      AeroOptions sopt = aopt;
      sopt.cycles = revolutions;
      sopt.warm_cycles = 0;  // a lone revolving wing: no wake of earlier wingbeats to carry
      sopt.samples_per_cycle = 16;
      sopt.include_body = false;
      AeroResult sr = p.backend->Run(RevolvingCase(c, spec), sopt, Progress());
      sr.CheckPhysical();
      steady_v = SteadyVertical(sr, inst, &range);
      runs.emplace_back(u, std::move(sr));
    }
    const double ratio = inst.Vertical() != 0 ? steady_v / inst.Vertical() : 0;
    std::printf("%7.3f %9.4f %8.1f %12.4f %12.4f %8.3f %9.1f%%\n", u, spec.speed_r2_m_s,
                RadToDeg(spec.alpha_rad), inst.Vertical(), steady_v, ratio, 100 * range);
    js.push_back({{"t_over_T", u}, {"speed_r2_m_s", spec.speed_r2_m_s},
                  {"alpha_deg", RadToDeg(spec.alpha_rad)},
                  {"vertical_unsteady_uN", inst.Vertical()}, {"vertical_steady_uN", steady_v},
                  {"revolutions", revolutions}, {"steady_force_range_last_revolution", range},
                  {"history_csv", SteadyHistoryName(u)}});
  }
  (*j)["steady_comparison"] = js;
  return runs;
}

// aero.json, the histories and the plots (rank 0).
void WriteAeroOutputs(const AeroOpts& o, const fs::path& out, const AeroCase& c,
                      const AeroResult& r, const nlohmann::json& j, const AeroPlan& p,
                      const std::vector<AeroResult>& hover,
                      const std::vector<std::pair<double, AeroResult>>& steady_runs) {
  fs::create_directories(out);
  WriteJsonFile(out / "aero.json", j);
  r.SaveCsv(out / "aero_history.csv");
  for (size_t i = 0; i < hover.size(); ++i) hover[i].SaveCsv(out / HoverHistoryName(p.alphas[i]));
  for (const auto& [u, sr] : steady_runs) sr.SaveCsv(out / SteadyHistoryName(u));
  size_t plots_written = 0;
  if (!o.no_plots) {
    const AeroResult* cmp = nullptr;
    for (const AeroResult& h : hover) cmp = &h;  // the last α_m (largest by default)
    plots_written += plots::PlotAeroForces(r, out / "plots" / "aero_forces", cmp).size();
    plots_written += plots::PlotAeroPower(r, out / "plots" / "aero_power").size();
    plots_written += plots::PlotForceVectors(c, r, out / "plots" / "aero_force_vectors").size();
  }
  std::printf("\nwrote %s/{aero.json, aero_history.csv} and %zu plots\n", out.string().c_str(),
              plots_written);
}

void Run(const AeroOpts& o) {
  const AeroPlan p = PlanRun(o);
  const bool root = SilenceOtherRanks(p.ns);
  const AeroCase c = LoadCase(o, p);
  const fs::path out = o.output.empty() ? fs::path(o.input).parent_path() / "aero" : fs::path(o.output);
  CheckAeroOutputs(o, out, p);
  const AeroOptions aopt = BackendOptions(o, p.preset);
  PrintCase(o, c);

  ProgressBar bar(!o.quiet && root);
  NsRunInfo ns_info;
  AeroResult r = p.ns ? RunNs(c, NsPresetOptions(aopt), bar.MakeProgress(), &ns_info)
                      : p.backend->Run(c, aopt, bar.MakeProgress());
  bar.Finish();
  r.CheckPhysical();
  for (size_t k = c.warnings.size(); k < r.warnings.size(); ++k)
    std::fprintf(stderr, "wingbeat: warning: %s\n", r.warnings[k].c_str());
  std::printf("backend      %s, preset %s, coefficients %s, %d cycles (cycle-to-cycle change "
              "%.2e), %.2f s\n\n",
              r.backend.c_str(), PresetName(p.preset), r.coefficients.c_str(), r.cycles_run,
              r.cycle_change, r.seconds);
  if (p.ns) PrintNsInfo(ns_info, c, o.plate_model, p.skip_counterfactuals);
  std::fputs(r.TableText().c_str(), stdout);
  nlohmann::json j = r.ToJson();
  std::optional<AeroResult> qs;
  if (p.ns && !o.no_qs_comparison) qs = QuasiSteadyComparison(c, aopt, r, &j);
  PrintSummary(c, r, qs);
  PrintPhases(r, p.ns);
  if (p.ns) j["ns"] = NsInfoJson(ns_info, c);
  const std::vector<AeroResult> hover = NormalHovering(c, r, p, aopt, &j);
  const auto steady_runs = SteadyComparison(c, r, p, aopt, o.steady_revolutions, &j);
  if (root) WriteAeroOutputs(o, out, c, r, j, p, hover, steady_runs);
}

}  // namespace

void AddAeroCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "aero",
      "Aerodynamic forces and power of the analysed wingbeat (kinematics.json from 'analyse'):\n"
      "both bending wings and the body in slow ascent, per wing and total, in uN/uW and as\n"
      "coefficients; Cheng & Sun's Table-1 row (F_w, F_w,h, eta, D_b, P_m, W/N), the phase shares\n"
      "(rowing, clap_up, fling, forth_sweep), the normal-hovering counterfactual and the steady\n"
      "revolving comparison. Writes OUT/aero.json, aero_history.csv and plots/.");
  auto o = std::make_shared<AeroOpts>();
  cmd->add_option("kinematics", o->input, "kinematics.json written by 'wingbeat analyse'")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--backend", o->backend, "quasi-steady (qs) or ns")->capture_default_str();
  cmd->add_option("--preset", o->preset, "quick, standard or fine (resolution)")
      ->capture_default_str();
  cmd->add_option("--coefficients", o->coefficients,
                  "QS force coefficients: auto, dickinson, low-re or a JSON file "
                  "{\"CL\":[l0,l1,l2,l3_deg],\"CD\":[d0,d1,d2,d3_deg]}")
      ->capture_default_str();
  cmd->add_option("--plate", o->plate_model,
                  "ns: wings as zero-thickness surfaces (sharp) or 1.05 h slabs (slab)")
      ->check(CLI::IsMember({"sharp", "slab"}))
      ->capture_default_str();
  cmd->add_option("--cells-per-chord", o->cells_per_chord,
                  "ns: near-field cells per mean chord instead of the preset's (grid studies)")
      ->check(FinitePositive("the cells per chord"));
  cmd->add_option("--stretch", o->stretch,
                  "ns: maximum growth of the stretched far-field cells instead of the preset's")
      ->check(FiniteIn(1.0, 2.0, "the stretching ratio"));
  cmd->add_option("--cfl", o->cfl, "ns: CFL number the adaptive time step keeps instead of 0.5")
      ->check(FiniteIn(0.01, 1.0, "the CFL number"));
  cmd->add_option("--clap-gap", o->clap_gap,
                  "ns: the wings' surfaces are held this far apart (mean chords) where they would "
                  "pass through each other at the clap; negative: no contact")
      ->check(FiniteIn(-1.0, 0.5, "the clap gap"))
      ->capture_default_str();
  cmd->add_option("--cycles", o->cycles,
                  "wingbeats run (0: the preset's), warm ones included; the last is analysed")
      ->check(IntIn(0, 1000, "the number of wingbeats"));
  cmd->add_option("--warm-cycles", o->warm_cycles,
                  "ns: wingbeats first run on a 2x coarser grid, whose flow starts the run on the "
                  "preset's (-1: the preset's, 3 for standard and fine; 0: from rest)")
      ->check(IntIn(-1, 1000, "the number of warm wingbeats"));
  auto* nh = cmd->add_option("--normal-hovering", o->normal_hovering,
                  "mid-stroke angles of attack (deg) of the normal-hovering counterfactual, "
                  "comma-separated, or none (ns: none unless given)")
      ->capture_default_str();
  cmd->add_option("--steady-revolutions", o->steady_revolutions,
                  "revolutions of each steady revolving case; the force is the last one's mean")
      ->check(CLI::Range(1, 20))
      ->capture_default_str();
  auto* sa = cmd->add_option("--steady-at", o->steady_instants,
                  "t/T instants of the steady revolving comparison, comma-separated, or none "
                  "(ns: none unless given)")
      ->capture_default_str();
  cmd->add_option("--rho", o->rho, "air density, kg/m^3")
      ->check(FiniteIn(kMinDensity, kMaxDensity, "the air density (kg/m^3)"))
      ->capture_default_str();
  cmd->add_option("--nu", o->nu, "kinematic viscosity of air, m^2/s (default: the analysis')")
      ->check(FiniteIn(kMinViscosity, kMaxViscosity, "the kinematic viscosity (m^2/s)"));
  cmd->add_option("-o,--output", o->output, "output folder (default: <input folder>/aero)");
  cmd->add_flag("--no-body", o->no_body, "leave out the body (and its translation)");
  cmd->add_flag("--no-plots", o->no_plots, "skip the plots");
  cmd->add_flag("--no-qs-comparison", o->no_qs_comparison,
                "ns: do not also run the quasi-steady model on the same case");
  cmd->add_flag("--quiet", o->quiet, "no progress bar");
  cmd->add_flag("--force", o->force, "overwrite existing outputs");
  cmd->callback([o, nh, sa] {
    o->hovering_given = nh->count() > 0;
    o->steady_given = sa->count() > 0;
    Run(*o);
  });
}

}  // namespace wingbeat::cli
