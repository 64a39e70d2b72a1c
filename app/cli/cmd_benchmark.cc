// wingbeat benchmark: the fitting's accuracy on randomized synthetic recordings. Each recording's
// conditions are drawn from a seed of the dev or the test set (synth/random_scenario.h); each is
// rendered, calibrated, fitted, analysed and scored by the same commands a user runs (synth,
// calibrate, fit --errors, analyse), and the per-recording and pooled errors are printed against
// the fitting's targets.

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "app/cli/commands.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/kinematic_series.h"
#include "core/output_files.h"
#include "synth/random_scenario.h"

namespace wingbeat::cli {
namespace {

namespace fs = std::filesystem;

// The fitting's targets (issue 34): pooled RMS over the test set.
constexpr double kTargetPhiDeg = 1, kTargetThetaDeg = 1, kTargetPsiDeg = 2;
constexpr double kTargetDm = 0.01, kTargetRollDeg = 2, kTargetFittedPercent = 98;

// Sums of squared errors over compared frames (both wings), poolable across recordings.
struct ErrorSums {
  double phi = 0, theta = 0, psi = 0, dm = 0, roll = 0;
  int wing_samples = 0, frames = 0, over_10deg = 0;
  void Add(const ErrorSums& o) {
    phi += o.phi, theta += o.theta, psi += o.psi, dm += o.dm, roll += o.roll;
    wing_samples += o.wing_samples, frames += o.frames, over_10deg += o.over_10deg;
  }
  double Rms(double s, int n) const { return n > 0 ? std::sqrt(s / n) : NAN; }
  double Phi() const { return Rms(phi, wing_samples); }
  double Theta() const { return Rms(theta, wing_samples); }
  double Psi() const { return Rms(psi, wing_samples); }
  double Dm() const { return Rms(dm, wing_samples); }
  double Roll() const { return Rms(roll, frames); }
};

struct RecordingScore {
  uint64_t seed = 0;
  std::string conditions;
  ErrorSums errors;
  int frames_fitted = 0, frames_valid = 0;
  bool automatic_start = false;
  std::string start_failure;  // why the automatic start failed (then started from the truth)
  double fit_frames_per_s = 0;
  std::string analyse = "not run";
  std::string failure;  // why nothing was scored (empty when scored)
  double FittedPercent() const { return frames_fitted > 0 ? 100.0 * frames_valid / frames_fitted : 0; }
};

// Sends stdout to a file while alive (the commands' own reports go to each recording's logs).
class StdoutToFile {
 public:
  explicit StdoutToFile(const fs::path& path) {
    std::fflush(stdout);
    saved_ = dup(1);
    const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0 || saved_ < 0) throw MakeError(path.string(), ": cannot write the log");
    dup2(fd, 1);
    close(fd);
  }
  ~StdoutToFile() {
    std::fflush(stdout);
    dup2(saved_, 1);
    close(saved_);
  }
  StdoutToFile(const StdoutToFile&) = delete;
  StdoutToFile& operator=(const StdoutToFile&) = delete;

 private:
  int saved_ = -1;
};

// Runs one wingbeat subcommand in this process, its output into `log`.
void RunCommand(void (*add)(CLI::App&), const std::vector<std::string>& args, const fs::path& log) {
  CLI::App app{"wingbeat", "wingbeat"};
  add(app);
  std::vector<const char*> argv = {"wingbeat"};
  for (const std::string& a : args) argv.push_back(a.c_str());
  StdoutToFile redirect(log);
  try {
    app.parse(static_cast<int>(argv.size()), argv.data());
  } catch (const CLI::ParseError& e) {
    throw MakeError(args[0], ": ", e.what());
  }
}

// `fit --errors` CSV: frame,time_s,{right,left}_{dphi,dtheta,dpsi}_deg,_ddm_over_R, body
// position, axis, roll.
ErrorSums ReadErrors(const fs::path& csv) {
  std::ifstream in(csv);
  if (!in) throw MakeError(csv.string(), ": cannot read the fit's errors");
  std::string line;
  std::getline(in, line);
  ErrorSums s;
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) v.push_back(std::stod(cell));
    if (v.size() != 13) throw MakeError(csv.string(), ": expected 13 columns, got ", v.size());
    double worst = 0;
    for (int w = 0; w < 2; ++w) {
      const double* e = &v[2 + 4 * w];
      s.phi += e[0] * e[0], s.theta += e[1] * e[1], s.psi += e[2] * e[2], s.dm += e[3] * e[3];
      worst = std::max({worst, std::abs(e[0]), std::abs(e[1]), std::abs(e[2])});
      ++s.wing_samples;
    }
    s.roll += v[12] * v[12];
    ++s.frames;
    if (worst > 10) ++s.over_10deg;
  }
  return s;
}

struct BenchmarkOpts {
  std::string set = "dev", out = "benchmark_out", size = "896x488";
  int count = 0, threads = 2, wingbeats = 6, poses = 15;
  std::vector<uint64_t> seeds;
  bool quick = false, keep_frames = false, list = false, force = false;
  std::string fit_args;  // extra fit arguments, separated by spaces
};

// Fits from an automatic start, else (counted as not automatic) from the truth's first frame.
void FitRecording(const BenchmarkOpts& o, const fs::path& dir, RecordingScore* score) {
  std::vector<std::string> args = {"fit", (dir / "recording.json").string(), "--force", "-q",
                                   "--wingbeats", std::to_string(o.wingbeats), "--threads",
                                   std::to_string(o.threads), "--errors", (dir / "errors.csv").string()};
  std::istringstream extra(o.fit_args);
  for (std::string a; extra >> a;) args.push_back(a);
  const auto t0 = std::chrono::steady_clock::now();
  try {
    RunCommand(AddFitCommand, args, dir / "fit.log");
    score->automatic_start = true;
  } catch (const Error& e) {
    score->start_failure = e.what();
    args.push_back("--guess-from-truth");
    RunCommand(AddFitCommand, args, dir / "fit_from_truth.log");
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const KinematicSeries fits = KinematicSeries::Load(dir / "fits.json");
  score->frames_fitted = static_cast<int>(fits.frames.size());
  for (const auto& f : fits.frames) score->frames_valid += f.valid ? 1 : 0;
  score->fit_frames_per_s = score->frames_fitted / std::max(s, 1e-9);
  score->errors = ReadErrors(dir / "errors.csv");
}

RecordingScore RunRecording(const BenchmarkOpts& o, uint64_t seed, const fs::path& dir) {
  RecordingScore score;
  score.seed = seed;
  synth::ScenarioDrawOptions draw;
  draw.wingbeats = o.wingbeats;
  draw.target_poses = o.poses;
  if (std::sscanf(o.size.c_str(), "%dx%d", &draw.width, &draw.height) != 2)
    throw MakeError("benchmark: --size must be WxH (e.g. 896x488), not '", o.size, "'");
  const synth::RandomScenario sc = synth::DrawScenario(seed, draw);
  score.conditions = sc.values.Summary();
  if (fs::exists(dir)) fs::remove_all(dir);
  bool scored = false;  // rendered, calibrated, fitted and scored; what fails after is analyse's
  try {
    synth::WriteSynthRecording(dir, sc.recording);
    nlohmann::json j = {{"seed", seed}, {"set", o.set}, {"values", sc.values.ToJson()}};
    WriteJsonFile(dir / "scenario.json", j);
    RunCommand(AddCalibrateCommand,
               {"calibrate", (dir / "calibration" / "calibration_images.json").string(), "-o",
                (dir / "calibration.json").string(), "--force", "-q"},
               dir / "calibrate.log");
    FitRecording(o, dir, &score);
    scored = true;
    RunCommand(AddAnalyseCommand,
               {"analyse", (dir / "fits.json").string(), "-o", (dir / "analysis").string(),
                "--force", "--wingbeats", std::to_string(o.wingbeats)},
               dir / "analyse.log");
    score.analyse = "ok";
  } catch (const Error& e) {
    if (scored) score.analyse = std::string("failed: ") + e.what();
    else score.failure = e.what();
  }
  if (!o.keep_frames) {
    for (const char* d : {"cam1", "cam2", "cam3", "calibration"}) fs::remove_all(dir / d);
    fs::remove_all(dir / "analysis" / "plots");
  }
  return score;
}

const char* kHeader =
    "  seed   phi    theta  psi    d_m/R   roll   fitted  >10deg  auto  frames/s  analyse\n"
    "         (RMS, deg; d_m/R; body roll deg; unflagged frames > 10 deg off; fit command's speed)\n";

std::string Row(const RecordingScore& r) {
  char buf[512];
  if (!r.failure.empty()) {
    std::snprintf(buf, sizeof(buf), "  %-6llu failed: %s\n", static_cast<unsigned long long>(r.seed),
                  r.failure.c_str());
    return buf;
  }
  const ErrorSums& e = r.errors;
  std::snprintf(buf, sizeof(buf), "  %-6llu %-6.2f %-6.2f %-6.2f %-7.4f %-6.2f %5.1f %%  %-7d %-5s %-9.1f %s\n",
                static_cast<unsigned long long>(r.seed), e.Phi(), e.Theta(), e.Psi(), e.Dm(), e.Roll(),
                r.FittedPercent(), e.over_10deg, r.automatic_start ? "yes" : "no",
                r.fit_frames_per_s, r.analyse == "ok" ? "ok" : "failed");
  return buf;
}

std::string Check(double value, double target, bool at_most = true) {
  const bool ok = at_most ? value <= target : value >= target;
  return ok ? "meets" : "MISSES";
}

// The pooled figures against the targets; returns the JSON summary.
nlohmann::json PrintPooled(const std::vector<RecordingScore>& rows) {
  ErrorSums all;
  int fitted = 0, valid = 0, automatic = 0, failed = 0, analysed = 0;
  double fps = 0;
  for (const RecordingScore& r : rows) {
    if (!r.failure.empty()) {
      ++failed;
      continue;
    }
    all.Add(r.errors);
    fitted += r.frames_fitted, valid += r.frames_valid;
    automatic += r.automatic_start ? 1 : 0;
    analysed += r.analyse == "ok" ? 1 : 0;
    fps += r.fit_frames_per_s;
  }
  const int scored = static_cast<int>(rows.size()) - failed;
  const double pct = fitted > 0 ? 100.0 * valid / fitted : 0;
  std::printf("\npooled over %d recordings (%d failed outright, %d frames compared)\n", scored,
              failed, all.frames);
  std::printf("  phi    %6.2f deg   target <= %.0f deg    %s\n", all.Phi(), kTargetPhiDeg, Check(all.Phi(), kTargetPhiDeg).c_str());
  std::printf("  theta  %6.2f deg   target <= %.0f deg    %s\n", all.Theta(), kTargetThetaDeg, Check(all.Theta(), kTargetThetaDeg).c_str());
  std::printf("  psi    %6.2f deg   target <= %.0f deg    %s\n", all.Psi(), kTargetPsiDeg, Check(all.Psi(), kTargetPsiDeg).c_str());
  std::printf("  d_m/R  %6.4f       target <= %.2f      %s\n", all.Dm(), kTargetDm, Check(all.Dm(), kTargetDm).c_str());
  std::printf("  roll   %6.2f deg   target <= %.0f deg    %s\n", all.Roll(), kTargetRollDeg, Check(all.Roll(), kTargetRollDeg).c_str());
  std::printf("  fitted %6.1f %%     target >= %.0f %%     %s\n", pct, kTargetFittedPercent, Check(pct, kTargetFittedPercent, false).c_str());
  std::printf("  unflagged frames > 10 deg off: %d (target 0)   %s\n", all.over_10deg, all.over_10deg == 0 ? "meets" : "MISSES");
  std::printf("  started automatically: %d of %zu   %s\n", automatic, rows.size(),
              automatic == static_cast<int>(rows.size()) ? "meets" : "MISSES");
  std::printf("  analysed: %d of %zu; mean fit speed %.1f frames/s\n", analysed, rows.size(),
              scored > 0 ? fps / scored : 0.0);
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {{"recordings", rows.size()}, {"failed", failed}, {"frames_compared", all.frames},
          {"rms_phi_deg", num(all.Phi())}, {"rms_theta_deg", num(all.Theta())},
          {"rms_psi_deg", num(all.Psi())}, {"rms_dm_over_R", num(all.Dm())},
          {"rms_body_roll_deg", num(all.Roll())}, {"fitted_percent", pct},
          {"unflagged_over_10deg", all.over_10deg}, {"started_automatically", automatic},
          {"analysed", analysed}, {"mean_fit_frames_per_s", scored > 0 ? fps / scored : 0.0}};
}

nlohmann::json RowJson(const RecordingScore& r) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {{"seed", r.seed}, {"conditions", r.conditions}, {"failure", r.failure},
          {"rms_phi_deg", num(r.errors.Phi())}, {"rms_theta_deg", num(r.errors.Theta())},
          {"rms_psi_deg", num(r.errors.Psi())}, {"rms_dm_over_R", num(r.errors.Dm())},
          {"rms_body_roll_deg", num(r.errors.Roll())}, {"fitted_percent", r.FittedPercent()},
          {"unflagged_over_10deg", r.errors.over_10deg}, {"automatic_start", r.automatic_start},
          {"start_failure", r.start_failure},
          {"fit_frames_per_s", r.fit_frames_per_s}, {"analyse", r.analyse}};
}

std::vector<uint64_t> ChooseSeeds(const BenchmarkOpts& o) {
  const std::vector<uint64_t> all = synth::BenchmarkSeeds(synth::BenchmarkSetFromName(o.set));
  if (!o.seeds.empty()) {
    for (uint64_t s : o.seeds)
      if (std::find(all.begin(), all.end(), s) == all.end())
        throw MakeError("benchmark: seed ", s, " is not in the ", o.set, " set");
    return o.seeds;
  }
  const int n = o.count > 0 ? std::min<int>(o.count, static_cast<int>(all.size()))
                            : static_cast<int>(all.size());
  return std::vector<uint64_t>(all.begin(), all.begin() + n);
}

// benchmark.json and each recording's folder (replaced whole) exist only with --force, and
// never as something else than a file and a folder.
void CheckOutputs(const BenchmarkOpts& o, const std::vector<uint64_t>& seeds) {
  const fs::path out = o.out;
  CheckOutputFile(out / "benchmark.json", o.force);
  for (uint64_t seed : seeds) {
    const fs::path dir = out / (o.set + "_" + std::to_string(seed));
    std::error_code ec;
    const fs::file_status st = fs::symlink_status(dir, ec);
    if (st.type() == fs::file_type::not_found) continue;
    if (st.type() != fs::file_type::directory)
      throw MakeError(dir.string(), ": exists and is not a folder (it is never replaced)");
    if (!o.force) throw MakeError(dir.string(), ": exists; pass --force to replace it");
  }
}

void Run(BenchmarkOpts o) {
  if (o.quick) {  // the CI subset: two dev recordings of one wingbeat, small images
    o.set = "dev";
    if (o.count == 0 && o.seeds.empty()) o.seeds = synth::QuickSeeds();
    o.wingbeats = 1;
    o.size = "448x244";
    o.poses = 8;
  }
  const std::vector<uint64_t> seeds = ChooseSeeds(o);
  if (o.list) {
    for (uint64_t seed : seeds)
      std::printf("  %-6llu %s\n", static_cast<unsigned long long>(seed),
                  synth::DrawScenario(seed).values.Summary().c_str());
    return;
  }
  const fs::path out = o.out;
  CheckOutputs(o, seeds);
  fs::create_directories(out);
  std::printf("benchmark: %s set, %zu recordings of %d wingbeats at %s (%s)\n", o.set.c_str(),
              seeds.size(), o.wingbeats, o.size.c_str(),
              o.set == "dev" ? "tune on this set" : "scored only: never tune on the test set");
  std::printf("%s", kHeader);
  std::vector<RecordingScore> rows;
  nlohmann::json jrows = nlohmann::json::array();
  for (uint64_t seed : seeds) {
    rows.push_back(RunRecording(o, seed, out / (o.set + "_" + std::to_string(seed))));
    std::printf("%s", Row(rows.back()).c_str());
    std::fflush(stdout);
    jrows.push_back(RowJson(rows.back()));
    // Written as it goes, so an interrupted run keeps its rows.
    WriteJsonFile(out / "benchmark.json", {{"set", o.set}, {"wingbeats", o.wingbeats},
                                           {"size", o.size}, {"recordings", jrows}});
  }
  std::printf("\nconditions\n");
  for (const RecordingScore& r : rows)
    std::printf("  %-6llu %s%s%s%s%s\n", static_cast<unsigned long long>(r.seed), r.conditions.c_str(),
                r.start_failure.empty() ? "" : "; no automatic start: ", r.start_failure.c_str(),
                r.analyse.rfind("failed", 0) == 0 ? "; analyse " : "",
                r.analyse.rfind("failed", 0) == 0 ? r.analyse.c_str() : "");
  const nlohmann::json pooled = PrintPooled(rows);
  WriteJsonFile(out / "benchmark.json",
                {{"set", o.set}, {"wingbeats", o.wingbeats}, {"size", o.size},
                 {"recordings", jrows}, {"pooled", pooled}});
  std::printf("wrote %s\n", (out / "benchmark.json").c_str());
}

}  // namespace

void AddBenchmarkCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "benchmark",
      "Measure the fitting on randomized synthetic recordings: each recording's conditions\n"
      "(imaging, image formation, morphology, rig, heading, kinematics) are drawn from a seed of\n"
      "the dev set (seeds 1000-1099: tune on these only) or the test set (seeds 2000-2015:\n"
      "scored, never tuned on). Each is rendered, calibrated, fitted, analysed and scored\n"
      "against its truth in the true stroke plane; prints per-recording and pooled errors\n"
      "against the targets and writes OUT/benchmark.json.");
  auto o = std::make_shared<BenchmarkOpts>();
  cmd->add_option("--set", o->set, "dev or test")->check(CLI::IsMember({"dev", "test"}))->capture_default_str();
  cmd->add_flag("--quick", o->quick, "two dev recordings (seeds 1095, 1021) of one wingbeat at 448x244 (for CI)");
  cmd->add_option("--count", o->count, "only the set's first N recordings")->check(CLI::PositiveNumber);
  cmd->add_option("--seeds", o->seeds, "only these seeds of the set")->delimiter(',');
  cmd->add_option("-o,--output", o->out, "folder for the recordings and benchmark.json")->capture_default_str();
  cmd->add_option("--wingbeats", o->wingbeats, "complete wingbeats per recording")
      ->check(CLI::Range(1, 50))->capture_default_str();
  cmd->add_option("--size", o->size, "image size WxH")->capture_default_str();
  cmd->add_option("--threads", o->threads, "fit threads")->capture_default_str();
  cmd->add_option("--fit-args", o->fit_args,
                  "extra arguments for every fit, in quotes (e.g. \"--fast --redetect 0.03\")");
  cmd->add_flag("--list", o->list, "print each recording's conditions and stop");
  cmd->add_flag("--keep-frames", o->keep_frames, "keep the rendered images (large)");
  cmd->add_flag("--force", o->force,
                "replace benchmark.json and the recordings' folders of an earlier run");
  cmd->callback([o] { Run(*o); });
}

}  // namespace wingbeat::cli
