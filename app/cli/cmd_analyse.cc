// wingbeat analyse: per-frame kinematics (fits.json, or a synthetic truth.json) → the regressed
// stroke plane, wingbeats, n, Φ, J, Re, smooth series and mean ± s.d. curves; writes
// kinematics.json, kinematics.csv, curves.csv and plots/, and prints the Table-1-style summary.

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "app/cli/commands.h"
#include "app/cli/validators.h"
#include "app/plots/plots.h"
#include "core/analysis.h"
#include "core/analysis_io.h"
#include "core/error.h"
#include "core/output_files.h"
#include "core/recording_manifest.h"
#include "core/truth_io.h"

namespace wingbeat::cli {
namespace {

namespace fs = std::filesystem;

struct AnalyseOpts {
  std::string input, morphology, recording, output;
  int wingbeats = 6;
  int harmonics = 0;
  std::string smoothing = "fourier";
  std::optional<double> nu;
  std::optional<double> stroke_plane_deg;
  bool force = false;
};

// The manifest to take the morphology and viscosity from: --recording, else the one the series
// names (fits.json's "recording", or the synthetic recording a truth.json sits in).
std::optional<RecordingManifest> FindManifest(const AnalyseOpts& o, const KinematicSeries& s) {
  if (!o.recording.empty()) return RecordingManifest::Load(o.recording);
  if (!s.recording.empty()) {
    std::error_code ec;
    fs::path p = s.recording;
    if (p.is_relative() && !fs::exists(p, ec)) p = fs::path(o.input).parent_path() / p;
    if (fs::exists(p, ec)) return RecordingManifest::Load(p);
  }
  return std::nullopt;
}

// The summary's physical numbers are finite and positive (speeds and ratios not negative)
// before anything is written.
void CheckPhysical(const AnalysisResult& r, const std::string& input) {
  const FlightNumbers& n = r.numbers;
  std::vector<std::pair<std::string, double>> positive = {
      {"wing length R", n.wing_length_mm}, {"wing area S", n.wing_area_mm2},
      {"mean chord", n.mean_chord_mm},     {"r2", n.r2_mm},
      {"frequency n", n.frequency_hz},     {"amplitude Phi", n.amplitude_deg},
      {"U", n.reference_velocity_m_s},     {"nu", n.nu_m2_s},
      {"Re", n.reynolds},                  {"mean tip speed", n.mean_tip_speed_m_s},
      {"c/U", n.reference_time_s}};
  for (const auto& w : r.wings) {
    positive.emplace_back(std::string(SideName(w.side)) + " wing's n", w.frequency_hz.mean);
    positive.emplace_back(std::string(SideName(w.side)) + " wing's Phi", w.amplitude_deg.mean);
  }
  for (const auto& [name, v] : positive)
    if (!std::isfinite(v) || !(v > 0))
      throw MakeError("analyse: ", input, ": the analysis gives ", name, " = ", v,
                      ", not a finite positive number; nothing is written");
  const std::pair<const char*, double> not_negative[] = {
      {"the body speed", n.body_speed_m_s}, {"the advance ratio J", n.advance_ratio}};
  for (const auto& [name, v] : not_negative)
    if (!std::isfinite(v) || v < 0)
      throw MakeError("analyse: ", input, ": the analysis gives ", name, " = ", v,
                      ", not a finite number >= 0; nothing is written");
  if (!std::isfinite(r.beta))
    throw MakeError("analyse: ", input, ": the stroke plane is not finite; nothing is written");
}

void Run(const AnalyseOpts& o) {
  const KinematicSeries series = LoadKinematicsOrTruth(o.input);
  const std::optional<RecordingManifest> manifest = FindManifest(o, series);
  fs::path morph_path = o.morphology;
  if (morph_path.empty()) {
    if (!manifest || manifest->morphology.empty())
      throw MakeError("analyse: ", o.input,
                      ": give --morphology M.json (no recording manifest naming one was found)");
    morph_path = manifest->Resolve(manifest->morphology);
  }
  const Morphology morphology = Morphology::Load(morph_path);

  AnalysisOptions opt;
  opt.wingbeats = o.wingbeats;
  opt.harmonics = o.harmonics;
  if (o.smoothing == "fourier") {
    opt.smoothing = SmoothingMethod::kFourier;
  } else if (o.smoothing == "spline") {
    opt.smoothing = SmoothingMethod::kSpline;
  } else {
    throw MakeError("analyse: --smoothing must be fourier or spline, not '", o.smoothing, "'");
  }
  opt.nu_m2_s = o.nu ? *o.nu : manifest ? manifest->air_kinematic_viscosity_m2_s : 1.56e-5;
  opt.stroke_plane_deg = o.stroke_plane_deg;

  const fs::path out = o.output.empty() ? fs::path(o.input).parent_path() / "analysis"
                                        : fs::path(o.output);
  std::vector<fs::path> targets = {out / "kinematics.json", out / "kinematics.csv",
                                   out / "curves.csv"};
  for (const auto& stem : plots::AnalysisPlotStems())
    for (const char* ext : {".png", ".svg"}) targets.push_back(out / "plots" / (stem + ext));
  CheckOutputFiles(targets, o.force);

  const AnalysisResult r = Analyse(series, morphology, opt);
  CheckPhysical(r, o.input);
  fs::create_directories(out);
  r.Save(out / "kinematics.json");
  WriteFramesCsv(r, out / "kinematics.csv");
  WriteCurvesCsv(r, out / "curves.csv");
  const std::vector<fs::path> plot_files = plots::WriteAnalysisPlots(r, out / "plots");

  std::printf("input        %s (%s, %zu frames, %.0f fps)\n", o.input.c_str(),
              series.source.c_str(), series.frames.size(), series.frame_rate_hz);
  std::printf("morphology   %s\n", morph_path.string().c_str());
  if (opt.stroke_plane_deg) {
    std::printf("stroke plane beta = %.2f deg (imposed)\n", RadToDeg(r.beta));
  } else {
    std::printf("stroke plane beta = %.2f deg (foremost and rearmost tip positions: %d points, "
                "rms %.4f mm)\n",
                RadToDeg(r.beta), r.stroke_plane.line.num_points, r.stroke_plane.line.rms_distance);
  }
  for (const auto& w : r.wings)
    std::printf("%-5s wing   %zu wingbeats: n = %.1f +- %.1f Hz, Phi = %.1f +- %.1f deg\n",
                SideName(w.side), w.wingbeats.size(), w.frequency_hz.mean, w.frequency_hz.std,
                w.amplitude_deg.mean, w.amplitude_deg.std);
  std::printf("body         angle %.1f deg, speed %.4f m/s, U = %.4f m/s, c = %.4f mm\n\n",
              r.body.body_angle.mean, r.numbers.body_speed_m_s, r.numbers.reference_velocity_m_s,
              r.numbers.mean_chord_mm);
  std::fputs(r.SummaryTable().c_str(), stdout);
  std::printf("\nwrote %s/{kinematics.json, kinematics.csv, curves.csv} and %zu plots in %s\n",
              out.string().c_str(), plot_files.size(), (out / "plots").string().c_str());
}

}  // namespace

void AddAnalyseCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "analyse",
      "Analyse per-frame kinematics (fits.json, or a synthetic truth/truth.json): regress the\n"
      "stroke plane, find the wingbeats, compute n, Phi, J, Re, smooth series with derivatives\n"
      "and mean +- s.d. curves over t/T. Writes OUT_DIR/kinematics.json, kinematics.csv,\n"
      "curves.csv and plots/ (PNG + SVG), and prints the Table-1-style summary.");
  auto o = std::make_shared<AnalyseOpts>();
  cmd->add_option("kinematics", o->input, "fits.json or a synthetic truth.json")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--morphology", o->morphology,
                  "morphology.json (default: the one the recording manifest names)");
  cmd->add_option("--recording", o->recording,
                  "recording.json: morphology and air viscosity defaults");
  cmd->add_option("-o,--output", o->output, "output folder (default: <input folder>/analysis)");
  cmd->add_option("--wingbeats", o->wingbeats, "wingbeats analysed (0: all complete ones)")
      ->check(IntIn(0, 100000, "the number of wingbeats"))
      ->capture_default_str();
  cmd->add_option("--harmonics", o->harmonics, "Fourier harmonics (0: chosen by GCV)")
      ->check(IntIn(0, 50, "the number of harmonics"))
      ->capture_default_str();
  cmd->add_option("--smoothing", o->smoothing, "fourier (in wingbeat phase) or spline (in t)")
      ->capture_default_str();
  cmd->add_option("--nu", o->nu, "kinematic viscosity of air, m^2/s (default: manifest or 1.56e-5)")
      ->check(FiniteIn(kMinViscosity, kMaxViscosity, "the kinematic viscosity (m^2/s)"));
  cmd->add_option("--stroke-plane", o->stroke_plane_deg,
                  "impose the stroke-plane angle beta (deg) instead of regressing it")
      ->check(FiniteIn(-90, 90, "the stroke-plane angle"));
  cmd->add_flag("--force", o->force, "overwrite existing outputs");
  cmd->callback([o] { Run(*o); });
}

}  // namespace wingbeat::cli
