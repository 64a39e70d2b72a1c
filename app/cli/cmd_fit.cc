// wingbeat fit: headless per-frame fitting of the body and both wings, frame after frame, for a
// number of wingbeats or a frame range; resumable; prints the accuracy when the recording has
// ground truth (synthetic recordings).

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <string>

#include "app/cli/commands.h"
#include "app/cli/progress_bar.h"
#include "app/cli/validators.h"
#include "calib/rig_alignment.h"
#include "calib/rig_loader.h"
#include "core/error.h"
#include "core/morphology.h"
#include "core/output_files.h"
#include "core/recording.h"
#include "core/truth_io.h"
#include "fitting/accuracy.h"
#include "fitting/fit_batch.h"

namespace wingbeat::cli {
namespace {

namespace fs = std::filesystem;

struct FitOpts {
  std::string recording, output, guess, calibration, errors;
  bool guess_from_truth = false, resume = false, force = false, quiet = false;
  int wingbeats = 6, threads = 2, checkpoint_every = 20;
  std::optional<int> temporal;
  bool fast = false, one_way = false;
  std::optional<int> first, end;
  double beta = 0, redetect = 0, optical_blur = 0.8;
  double wingbeat_consistency = fitting::WingbeatConsistencyOptions{}.max_deviation_deg;
  std::string edge_correction = "refinement";
  std::string roll_from_wings = "all";
  std::string body_edges = "located";
  std::string membrane_steps = "on";
  double roll_from_wings_sigma = 1;
};

// What is fitted: the recording, its calibration, the start, the frames, the threads.
void AddInputOptions(CLI::App* cmd, FitOpts* o) {
  cmd->add_option("recording", o->recording, "recording.json")->required();
  cmd->add_option("-o,--output", o->output, "results file (default: fits.json beside the manifest)");
  cmd->add_option("--guess", o->guess, "initial guess of the first frame (JSON)");
  cmd->add_flag("--guess-from-truth", o->guess_from_truth,
                "start from the recording's ground truth (synthetic recordings)");
  cmd->add_option("--calibration", o->calibration, "calibration.json (default: the manifest's)");
  cmd->add_option("--wingbeats", o->wingbeats, "stop after this many complete wingbeats (0: all)")
      ->check(IntIn(0, 100000, "the number of wingbeats"))
      ->capture_default_str();
  cmd->add_option("--first", o->first, "first synchronized frame")
      ->check(IntIn(-10000000, 100000000, "the first frame"));
  cmd->add_option("--end", o->end, "end frame (exclusive)")
      ->check(IntIn(-10000000, 100000000, "the end frame"));
  cmd->add_option("--beta", o->beta, "stroke plane (deg) the stored angles refer to")
      ->check(FiniteIn(-90, 90, "the stroke-plane angle"))
      ->capture_default_str();
  cmd->add_option("--threads", o->threads, "threads")
      ->check(IntIn(1, 256, "the number of threads"))
      ->capture_default_str();
}

// How the frames are tracked: the passes, re-detection, the wingbeats' consistency, the
// temporal refinement.
void AddTrackingOptions(CLI::App* cmd, FitOpts* o) {
  cmd->add_flag("--fast", o->fast,
                "fast mode: forward only, and the other starts only where the prediction and the "
                "last fit fail, then the temporal refinement (about 2x faster); both ways after "
                "all where the forward pass leaves the other wingbeats in over 5% of the frames");
  cmd->add_option("--redetect", o->redetect,
                  "search the wings afresh where the mean overlap drops by more than this below "
                  "its recent best (e.g. 0.03; slow, for hard camera angles; 0: off)")
      ->check(FiniteIn(0, 1, "the overlap drop"))
      ->capture_default_str();
  cmd->add_option("--wingbeat-consistency", o->wingbeat_consistency,
                  "refit frames whose wings differ by more than this (deg) from the same phase of "
                  "the other wingbeats; flag them 'ambiguous' where both fit about equally (0: off)")
      ->check(FiniteIn(0, 180, "the consistency threshold"))
      ->capture_default_str();
  cmd->add_flag("--one-way", o->one_way,
                "forward only: skip the backward pass and merge (about 2x faster; --fast "
                "implies it)");
  cmd->add_option("--temporal", o->temporal,
                  "temporal refinement: at most this many Gauss-Seidel sweeps refitting each "
                  "frame with its neighbours' smoothness prior, until no frame moves by more "
                  "than 0.1 deg or 0.001 R (default 30; 0: off)")
      ->check(IntIn(0, 10000, "the number of sweeps"));
}

// What the model is fitted to in the images: edges, the body's outline, the membranes, the roll.
void AddImageOptions(CLI::App* cmd, FitOpts* o) {
  cmd->add_option("--edge-correction", o->edge_correction,
                  "where the membranes' thresholded edges are corrected for blur and the "
                  "darkness behind them: off, refinement (the temporal refinement only), or all "
                  "(the passes too; this can flip wings on blurry, turned rigs)")
      ->capture_default_str()
      ->check(CLI::IsMember({"off", "refinement", "all"}));
  cmd->add_option("--optical-blur", o->optical_blur,
                  "the lens' blur (Gaussian sigma, px) that --edge-correction assumes")
      ->capture_default_str()
      ->check(FiniteIn(0.0, 20.0, "the optical blur"));
  cmd->add_option("--body-edges", o->body_edges,
                  "what the body's outline is fitted to: located (the steepest fall of the "
                  "darkness near each contour point, whatever the blur and whatever lies beside "
                  "it) or threshold (the body mask's boundary, which moves with both)")
      ->capture_default_str()
      ->check(CLI::IsMember({"located", "threshold"}));
  cmd->add_option("--membrane-steps", o->membrane_steps,
                  "where each wing's membrane edge (wing.membrane_xi_eta_mm in the morphology; "
                  "docs/formats.md) is fitted to the edge the darkness shows: on (everywhere "
                  "it can be located, in place of the wing mask's boundary inside the hair "
                  "brim), hidden (only where the wing lies over the other) or off")
      ->capture_default_str()
      ->check(CLI::IsMember({"on", "hidden", "off"}));
  cmd->add_option("--roll-from-wings", o->roll_from_wings,
                  "where the body's roll is fitted with the wings (through their hinges) as well "
                  "as from its outline: off, refinement (the temporal refinement only) or all (the "
                  "passes too, within --roll-from-wings-sigma of the outline's roll)")
      ->capture_default_str()
      ->check(CLI::IsMember({"off", "refinement", "all"}));
  cmd->add_option("--roll-from-wings-sigma", o->roll_from_wings_sigma,
                  "with --roll-from-wings all: how far (1 sigma, deg) the wings may move each "
                  "frame's roll off the outline's in the passes (larger removes more of the "
                  "outline's bias where the wing model matches the images; the marginal hairs it "
                  "lacks bias it then)")
      ->capture_default_str()
      ->check(FiniteIn(0.01, 90.0, "the roll sigma"));
}

// The results files: resume, checkpoints, overwriting, progress, the per-frame errors.
void AddOutputOptions(CLI::App* cmd, FitOpts* o) {
  cmd->add_flag("--resume", o->resume,
                "continue an interrupted run from its results file (the same recording, "
                "calibration, morphology and options; the same results as an uninterrupted run)");
  cmd->add_option("--checkpoint-every", o->checkpoint_every,
                  "write the results file (a resume point) every N frames")
      ->check(IntIn(1, 100000, "the checkpoint interval"))
      ->capture_default_str();
  cmd->add_flag("--force", o->force, "overwrite an existing results file");
  cmd->add_flag("-q,--quiet", o->quiet, "no progress bar");
  cmd->add_option("--errors", o->errors,
                  "per-frame errors against the truth (CSV; synthetic recordings only)");
}

// The results file and the CSV beside it, checked (and their folder made) before any work.
fs::path PrepareOutputs(const FitOpts& o, const RecordingManifest& m) {
  const fs::path output = o.output.empty() ? m.Resolve("fits.json") : fs::path(o.output);
  fs::path csv = output;
  csv.replace_extension(".csv");
  if (o.resume && o.force) throw Error("fit: --resume and --force exclude each other");
  if (o.resume) {
    // The run's own results file and the CSV made from it are continued and replaced.
    CheckOutputFiles({output, csv}, /*force=*/true);
  } else {
    if (fs::exists(output) && !o.force && fs::is_regular_file(output))
      throw MakeError(output.string(), ": exists; pass --resume to continue it or --force to replace it");
    CheckOutputFiles({output, csv}, o.force);
  }
  if (!o.errors.empty()) CheckOutputFile(o.errors, o.force);
  if (fs::exists(output) && o.force) fs::remove(output);
  // A results file in a folder not made yet: make it (as analyse and aero do).
  if (output.has_parent_path() && !fs::exists(output.parent_path()))
    fs::create_directories(output.parent_path());
  return output;
}

// The manifest with --calibration in place of its own, which must exist.
RecordingManifest WithCalibration(const FitOpts& o, const RecordingManifest& m) {
  RecordingManifest with = m;
  if (!o.calibration.empty()) {
    with.calibration = fs::absolute(o.calibration).string();
    with.dlt.clear();
  }
  if (with.calibration.empty() && with.dlt.empty())
    throw MakeError(m.manifest_path.string(), ": no calibration; run wingbeat calibrate first");
  if (with.dlt.empty() && !fs::exists(m.Resolve(with.calibration)))
    throw MakeError(m.manifest_path.string(), ": its calibration ",
                    m.Resolve(with.calibration).string(),
                    " does not exist; run wingbeat calibrate first, or pass --calibration");
  return with;
}

fitting::FitBatchOptions BatchOptions(const FitOpts& o) {
  fitting::FitBatchOptions options;
  options.wingbeats = o.wingbeats;
  options.first_frame = o.first;
  options.end_frame = o.end;
  options.beta_ref_deg = o.beta;
  options.threads = o.threads;
  options.resume = o.resume;
  options.checkpoint_every = o.checkpoint_every;
  if (o.fast) options.tracking.confident_cost_ratio = 1.3;
  options.tracking.redetect_overlap_drop = o.redetect;
  // Both ways by default: the backward pass keeps wings the forward one loses (a turned rig)
  // and improves the sample, for twice the time.
  options.tracking.bidirectional = !o.one_way && !o.fast;
  // --fast goes both ways after all where its forward pass left the other wingbeats.
  if (o.fast && !o.one_way) options.tracking.backward_if_inconsistent = 0.05;
  // Forward only (--one-way, --fast) it still runs: it needs no second pass.
  options.consistency.max_deviation_deg = o.wingbeat_consistency;
  options.refinement.sweeps = o.temporal.value_or(30);
  options.silhouette.optical_blur_px = o.optical_blur;
  options.silhouette.edge_correction = o.edge_correction == "all";
  options.refinement.edge_correction = o.edge_correction != "off";
  // The body edges and membrane steps apply to the passes and the refinement alike.
  for (fitting::FrameFitterOptions* frame : {&options.frame, &options.refinement.frame}) {
    frame->body_edge_from_darkness = o.body_edges == "located";
    if (o.membrane_steps == "off") frame->membrane_step_weight = 0;
    frame->membrane_edges = o.membrane_steps == "on";
  }
  options.frame.roll_from_wings_deg = o.roll_from_wings == "all" ? o.roll_from_wings_sigma : 0;
  if (o.roll_from_wings == "off") options.refinement.frame.roll_from_wings_deg = 0;
  return options;
}

// What the results depend on: a resume with any of these changed is refused.
std::map<std::string, std::string> ResultInputs(const FitOpts& o, Recording& rec,
                                                const RecordingManifest& with_calibration) {
  const RecordingManifest& m = rec.Manifest();
  std::map<std::string, std::string> in;
  std::string cams;
  for (int c = 0; c < rec.NumCameras(); ++c) {
    const RecordingCamera& cam = rec.camera(c);
    const cv::Mat first_image = rec.Read(c, rec.SyncBegin());
    cams += cam.name + " " + std::to_string(cam.source.num_frames) + " frames " +
            TextDigest(std::string(reinterpret_cast<const char*>(first_image.data),
                                   first_image.total() * first_image.elemSize())) + "; ";
  }
  in["recording"] = TextDigest(FileDigest(m.manifest_path) + cams);
  in["path: recording"] = fs::absolute(m.manifest_path).lexically_normal().string();
  const fs::path calib = with_calibration.dlt.empty() ? m.Resolve(with_calibration.calibration)
                                                      : m.Resolve(with_calibration.dlt);
  in["calibration"] = FileDigest(calib);
  in["morphology"] = FileDigest(m.Resolve(m.morphology));
  if (!o.guess.empty()) in["guess"] = FileDigest(o.guess);
  in["guess_from_truth"] = o.guess_from_truth ? "yes" : "no";
  auto number = [](double v) {
    char text[64];
    std::snprintf(text, sizeof text, "%.17g", v);
    return std::string(text);
  };
  auto frame = [](const std::optional<int>& k) { return k ? std::to_string(*k) : "(none)"; };
  in["--wingbeats"] = std::to_string(o.wingbeats);
  in["--first"] = frame(o.first);
  in["--end"] = frame(o.end);
  in["--beta"] = number(o.beta);
  in["--fast"] = o.fast ? "yes" : "no";
  in["--one-way"] = o.one_way ? "yes" : "no";
  in["--temporal"] = std::to_string(o.temporal.value_or(30));
  in["--redetect"] = number(o.redetect);
  in["--wingbeat-consistency"] = number(o.wingbeat_consistency);
  in["--edge-correction"] = o.edge_correction;
  in["--optical-blur"] = number(o.optical_blur);
  in["--body-edges"] = o.body_edges;
  in["--membrane-steps"] = o.membrane_steps;
  in["--roll-from-wings"] = o.roll_from_wings + " " + number(o.roll_from_wings_sigma);
  in["--checkpoint-every"] = std::to_string(o.checkpoint_every);
  return in;
}

// A synthetic recording's truth lives in the renderer's world; a bundle adjustment of its
// target images has its own (the board's). Relate them through the true cameras beside the
// truth (body points projected by those, triangulated by the calibration).
Rigid3d TruthToCalibration(const RecordingManifest& m, const KinematicSeries& truth,
                           const Morphology& morphology, const CameraRig& rig) {
  const fs::path true_cameras = TrueCamerasBeside(m.Resolve(m.truth));
  if (!fs::exists(true_cameras)) return Rigid3d();
  const RigAlignment a = CalibrationFromTruth(truth, morphology.body, CameraRig::Load(true_cameras), rig);
  const double angle = RadToDeg(Eigen::AngleAxisd(a.to_from_from.rotation).angle());
  if (angle > 1e-6 || a.to_from_from.translation.norm() > 1e-9)
    std::printf("truth world -> calibration world: %.2f deg, %.3f mm (rms %.2f um over %d points)\n",
                angle, a.to_from_from.translation.norm(), 1000 * a.rms_mm, a.points);
  return a.to_from_from;
}

// The first frame from --guess or the truth, its wings at the fit's stroke plane; false
// without either (the automatic search then finds it).
bool GivenStart(const FitOpts& o, const RecordingManifest& m, const Morphology& morphology,
                const std::optional<KinematicSeries>& truth, const Rigid3d& calibration_from_truth,
                int first, FrameKinematics* initial) {
  if (!o.guess.empty()) {
    double beta_guess = 0;
    *initial = fitting::LoadInitialGuess(o.guess, &beta_guess, morphology.wing.WingLength());
    const fitting::ModelParameters p =
        fitting::ModelParameters::FromFrame(*initial, beta_guess, -m.gravity_W.normalized());
    p.ToFrame(DegToRad(o.beta), -m.gravity_W.normalized(), initial);
    return true;
  }
  if (!o.guess_from_truth) return false;
  if (!truth) throw MakeError(m.manifest_path.string(), ": --guess-from-truth but no truth file");
  const FrameKinematics* t = nullptr;
  for (const auto& f : truth->frames)
    if (f.frame == first) t = &f;
  if (!t) throw MakeError("truth has no frame ", first);
  FrameKinematics guess = *t;
  guess.world_from_body = calibration_from_truth * guess.world_from_body;
  const fitting::ModelParameters p =
      fitting::ModelParameters::FromFrame(guess, truth->beta_ref, -m.gravity_W.normalized());
  p.ToFrame(DegToRad(o.beta), -m.gravity_W.normalized(), initial);
  return true;
}

// What the silhouettes are thresholded at, from each camera's own background and noise.
void PrintThresholds(const fitting::FitBatch& batch, const fitting::FitBatchOptions& options,
                     const Recording& rec) {
  for (size_t c = 0; c < batch.backgrounds().size(); ++c) {
    const fitting::DarknessLevels& l = batch.backgrounds()[c].levels();
    const fitting::DarknessThresholds t = fitting::EffectiveThresholds(options.silhouette, l);
    std::printf("camera %s: darkness noise %.4f, insect core %.2f, membranes %.2f -> "
                "thresholds body %.2f, wing %.2f (smoothing %.2f px)%s\n",
                rec.camera(static_cast<int>(c)).name.c_str(), l.noise, l.body, l.membrane, t.body,
                t.wing, t.smoothing_px, t.insect_visible ? "" : "; no insect visible");
  }
}

void PrintRunReport(const fitting::FitBatch& batch, const KinematicSeries& fits, double seconds,
                    const fs::path& output) {
  for (const std::string& note : batch.notes()) std::printf("note: %s\n", note.c_str());
  if (batch.refined_frames() > 0)
    std::printf("temporal refinement: %d frames refitted in %d sweeps\n",
                batch.refined_frames(), batch.refinement_sweeps());
  if (batch.ran_backward())
    std::printf("backward pass: %d frames changed in the merge\n", batch.merged_frames());
  if (batch.reconciled_frames() > 0 || batch.ambiguous_frames() > 0)
    std::printf("consistency with the other wingbeats: %d frames refitted from them, %d "
                "flagged ambiguous\n",
                batch.reconciled_frames(), batch.ambiguous_frames());
  if (batch.redetections() > 0)
    std::printf("wings searched afresh in %d frames (a view's overlap dropped), %d recovered\n",
                batch.redetections(), batch.recoveries());
  int flagged = 0;
  for (const auto& f : fits.frames) flagged += f.valid ? 0 : 1;
  std::printf("fitted %zu frames in %.1f s (%.1f frames/s), %d flagged\nwrote %s\n",
              fits.frames.size(), seconds, fits.frames.size() / std::max(seconds, 1e-9), flagged,
              output.c_str());
}

// The accuracy against a synthetic recording's truth, scored in the truth's world.
void ScoreAgainstTruth(const KinematicSeries& fits, const KinematicSeries& truth,
                       const Rigid3d& calibration_from_truth, const std::string& errors) {
  KinematicSeries in_truth_world = fits;
  const Rigid3d truth_from_calibration = calibration_from_truth.Inverse();
  for (auto& f : in_truth_world.frames) f.world_from_body = truth_from_calibration * f.world_from_body;
  const fitting::FitAccuracy accuracy = fitting::CompareWithTruth(in_truth_world, truth);
  std::printf("%s", accuracy.Table().c_str());
  if (!errors.empty()) {
    accuracy.WriteCsv(errors);
    std::printf("wrote %s\n", errors.c_str());
  }
}

void RunFit(const FitOpts& o) {
  Recording rec = Recording::Open(o.recording);
  const RecordingManifest& m = rec.Manifest();
  const fs::path output = PrepareOutputs(o, m);
  const RecordingManifest with_calibration = WithCalibration(o, m);
  const CameraRig rig = LoadRigForRecording(with_calibration);
  if (m.morphology.empty()) throw MakeError(m.manifest_path.string(), ": no morphology file");
  const Morphology morphology = Morphology::Load(m.Resolve(m.morphology));
  fitting::FitBatchOptions options = BatchOptions(o);
  options.inputs = ResultInputs(o, rec, with_calibration);

  const int first = o.first.value_or(rec.SyncBegin());
  std::optional<KinematicSeries> truth;
  if (!m.truth.empty() && fs::exists(m.Resolve(m.truth))) truth = LoadSyntheticTruth(m.Resolve(m.truth));
  if (!o.errors.empty() && !truth)
    throw MakeError(m.manifest_path.string(), ": --errors needs a synthetic recording's truth file");
  const Rigid3d calibration_from_truth =
      truth ? TruthToCalibration(m, *truth, morphology, rig) : Rigid3d();
  FrameKinematics initial;
  const bool given = GivenStart(o, m, morphology, truth, calibration_from_truth, first, &initial);

  fitting::FitBatch batch(&rec, rig, morphology, options);
  PrintThresholds(batch, options, rec);
  if (!given && !(o.resume && fs::exists(output))) {
    const auto t0 = std::chrono::steady_clock::now();
    fitting::AutoInitResult report;
    initial = batch.AutoInitialFrame(std::nullopt, &report);
    std::printf("%s (%.2f s)\n", report.Summary().c_str(),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  ProgressBar bar(!o.quiet);
  const auto start = std::chrono::steady_clock::now();
  const KinematicSeries fits = batch.Run(initial, output, bar.MakeProgress());
  bar.Finish();
  PrintRunReport(batch, fits,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
                 output);
  if (truth) ScoreAgainstTruth(fits, *truth, calibration_from_truth, o.errors);
}

}  // namespace

void AddFitCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "fit",
      "Fit the body pose and both wings (phi, theta, psi, d_m) to every frame of a recording\n"
      "with Ceres. The first frame starts from an automatic search (body from the silhouettes'\n"
      "opaque cores, wings from a coarse orientation search), or from a guess (--guess, a frame\n"
      "object as in fits.json; --guess-from-truth for synthetic recordings). Writes fits.json\n"
      "and fits.csv; prints the accuracy when the recording has ground truth.");
  auto o = std::make_shared<FitOpts>();
  AddInputOptions(cmd, o.get());
  AddTrackingOptions(cmd, o.get());
  AddImageOptions(cmd, o.get());
  AddOutputOptions(cmd, o.get());
  cmd->callback([o] { RunFit(*o); });
}

}  // namespace wingbeat::cli
