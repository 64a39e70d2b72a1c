#include "fitting/fit_batch.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <exception>
#include <limits>
#include <map>
#include <memory>

#include <nlohmann/json.hpp>

#include "core/conventions.h"
#include "core/error.h"
#include "core/json_io.h"
#include "core/wingbeats.h"

namespace wingbeat::fitting {
namespace {

// Relative cost margin an alternative start must win by to replace the prediction's fit.
constexpr double kBranchMargin = 0.01;
// Extra starts: each wing turned by this about its span axis, both ways.
constexpr double kPitchStartDeg = 30;
// The merge refits a frame's candidates where a wing differs by more than this between them.
constexpr double kMergeApartDeg = 5;
// The temporal refinement also starts a frame from its neighbours' interpolation when a wing
// of its own fit is this far from it.
constexpr double kTemporalSecondStartDeg = 3;
// ... and keeps a frame's own fit where the refit's mean overlap is this much lower (a guard
// against spreading a neighbour's tracking error: rig turned 40°, 180 frames, φ 16.8° RMS
// without it, 7.2° with it).
constexpr double kTemporalOverlapGuard = 0.03;

Eigen::Quaterniond Quat(const std::array<double, 4>& q) {
  return Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized();
}

double RotationAngle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return std::acos(std::clamp(0.5 * ((a.transpose() * b).trace() - 1), -1.0, 1.0));
}

// Whether either wing of `a` is more than `deg` from the same wing of `b`.
bool WingsApart(const ModelParameters& a, const ModelParameters& b, double deg) {
  for (int w = 0; w < 2; ++w)
    if (RotationAngle(a.WorldFromWing(w), b.WorldFromWing(w)) > DegToRad(deg)) return true;
  return false;
}

// Orders the calibrated cameras like the recording's and checks their image sizes.
CameraRig MatchRigToRecording(const CameraRig& rig, const Recording& rec) {
  CameraRig out;
  out.gravity_W = rig.gravity_W;
  for (int c = 0; c < rec.NumCameras(); ++c) {
    const RecordingCamera& rc = rec.camera(c);
    const Camera* match = nullptr;
    for (const auto& cam : rig.cameras)
      if (cam.name == rc.name) match = &cam;
    if (!match) {
      if (static_cast<int>(rig.cameras.size()) != rec.NumCameras())
        throw MakeError("fit: the calibration has no camera named '", rc.name, "'");
      match = &rig.cameras[c];  // unnamed match: same order
    }
    if (match->width != rc.source.width || match->height != rc.source.height)
      throw MakeError("fit: camera '", rc.name, "' records ", rc.source.width, "×",
                      rc.source.height, " frames but was calibrated at ", match->width, "×",
                      match->height);
    out.cameras.push_back(*match);
  }
  return out;
}

}  // namespace

void FitBatchOptions::Check() const {
  frame.Check();
  silhouette.Check();
  if (first_frame && end_frame && *end_frame <= *first_frame)
    throw MakeError("fit: the frame range is empty (end ≤ first)");
  if (checkpoint_every < 1) throw MakeError("fit: checkpoint_every must be ≥ 1");
  if (threads < 1) throw MakeError("fit: threads must be ≥ 1");
  if (!(confident_cost_ratio >= 0))
    throw MakeError("fit: confident_cost_ratio must be ≥ 0 (0: off), got ", confident_cost_ratio);
  if (!(redetect_overlap_drop >= 0 && redetect_overlap_drop < 1))
    throw MakeError("fit: redetect_overlap_drop must be in [0, 1) (0: off), got ", redetect_overlap_drop);
  if (!std::isfinite(temporal_wing_hidden_margin_px) ||
      !std::isfinite(temporal_body_hidden_margin_px))
    throw MakeError("fit: the temporal refinement's hidden margins must be finite");
  if (!(temporal_outline_min_span >= 0 && temporal_outline_min_span < 0.8))
    throw MakeError("fit: temporal_outline_min_span must be in [0, 0.8), got ",
                    temporal_outline_min_span);
  if (!(backward_if_inconsistent >= 0 && backward_if_inconsistent <= 1))
    throw MakeError("fit: backward_if_inconsistent must be in [0, 1], got ",
                    backward_if_inconsistent);
  if (temporal_sweeps < 0) throw MakeError("fit: temporal_sweeps must be ≥ 0, got ", temporal_sweeps);
  if (frame_cache_mb < 0) throw MakeError("fit: frame_cache_mb must be ≥ 0, got ", frame_cache_mb);
  if (temporal_cache_mb < 0)
    throw MakeError("fit: temporal_cache_mb must be ≥ 0, got ", temporal_cache_mb);
  if (!(temporal_membrane_edges_min_tip_distance_over_r >= 0))
    throw MakeError("fit: temporal_membrane_edges_min_tip_distance_over_r must be ≥ 0, got ",
                    temporal_membrane_edges_min_tip_distance_over_r);
  if (!(temporal_tolerance_deg >= 0) || !(temporal_tolerance_bend_over_r >= 0))
    throw MakeError("fit: the temporal refinement's tolerances must be ≥ 0, got ",
                    temporal_tolerance_deg, "° and ", temporal_tolerance_bend_over_r, " R");
  if (!(temporal_wing_rotation_deg > 0 && temporal_bend_over_r > 0 &&
        temporal_body_rotation_deg > 0 && temporal_body_translation_mm > 0 &&
        temporal_roll_from_wings_deg >= 0))
    throw MakeError("fit: the temporal refinement's scales must be positive");
  if (!(body_rotation_damping >= 0 && body_rotation_damping <= 1))
    throw MakeError("fit: body_rotation_damping must be in [0, 1], got ", body_rotation_damping);
  if (!(wingbeat_consistency_deg >= 0))
    throw MakeError("fit: wingbeat_consistency_deg must be ≥ 0 (0: off), got ", wingbeat_consistency_deg);
  if (!(wingbeat_overlap_tolerance >= 0 && ambiguity_cost_ratio >= 1))
    throw MakeError("fit: wingbeat_overlap_tolerance must be ≥ 0 and ambiguity_cost_ratio ≥ 1");
  auto_init.Check();
}

ModelParameters PredictNext(const ModelParameters& last, const ModelParameters* before_last,
                            double damping, double body_rotation_damping) {
  if (!before_last) return last;
  ModelParameters p = last;
  auto store = [](const Eigen::Quaterniond& q, std::array<double, 4>* out) {
    *out = {q.x(), q.y(), q.z(), q.w()};
  };
  auto extrapolate = [](const std::array<double, 4>& a, const std::array<double, 4>& b,
                        double damping) {
    const Eigen::Quaterniond qa = Quat(a), qb = Quat(b);
    // q and −q are the same rotation: take the step the short way round, or a sign flip
    // between two fits would extrapolate a near-full turn.
    Eigen::Quaterniond d = qa * qb.conjugate();
    if (d.w() < 0) d.coeffs() = -d.coeffs();
    Eigen::AngleAxisd step(d);
    step.angle() *= damping;
    return Eigen::Quaterniond(step) * qa;
  };
  // The body's rotation is not extrapolated by default: it turns by a fraction of a degree a
  // frame (the body angle's oscillation with the wingbeat) while the outline shows its roll
  // only to σ ≈ 2° a frame, so the difference of two fits is their noise, and a constant-
  // velocity step doubles it. Carried on, the roll wandered ±15° within a wingbeat and the
  // wings were lost (heavy rig with less noise: 60 frames flagged).
  store(extrapolate(last.body_rotation, before_last->body_rotation, body_rotation_damping),
        &p.body_rotation);
  for (int k = 0; k < 3; ++k)
    p.body_translation[k] +=
        damping * (last.body_translation[k] - before_last->body_translation[k]);
  for (int w = 0; w < 2; ++w) {
    store(extrapolate(last.wing_rotation[w], before_last->wing_rotation[w], damping),
          &p.wing_rotation[w]);
    p.wing_bend[w] += damping * (last.wing_bend[w] - before_last->wing_bend[w]);
  }
  return p;
}

FrameKinematics LoadInitialGuess(const std::filesystem::path& path, double* beta_ref,
                                 double wing_length_mm) {
  const nlohmann::json j = ReadJsonFile(path);
  if (j.value("format", std::string()) == "wingbeat-kinematics") {
    const KinematicSeries s = KinematicSeries::FromJson(j, path.string());
    if (s.frames.empty()) throw MakeError(path.string(), ": holds no frames");
    *beta_ref = s.beta_ref;
    return s.frames.front();
  }
  // A single frame: wrap it as a one-frame series so the same reader checks every field.
  nlohmann::json wrapped = {{"format", "wingbeat-kinematics"},
                            {"stroke_plane_ref_deg", j.value("stroke_plane_ref_deg", 0.0)},
                            {"gravity_W", {0, 0, -1}},
                            {"frame_rate_hz", 1},
                            {"wing_length_mm", wing_length_mm},
                            {"frames", nlohmann::json::array({j})}};
  wrapped["frames"][0]["frame"] = j.value("frame", 0);
  wrapped["frames"][0]["time_s"] = j.value("time_s", 0.0);
  const KinematicSeries s = KinematicSeries::FromJson(wrapped, path.string());
  *beta_ref = s.beta_ref;
  return s.frames.front();
}

FitBatch::FitBatch(Recording* recording, CameraRig rig, Morphology morphology,
                   FitBatchOptions options)
    : recording_(recording),
      options_(options),
      fitter_(MatchRigToRecording(rig, *recording), morphology, options.frame) {
  options_.Check();
  options_.auto_init.threads = options_.threads;  // the searches run on the batch's cores
  if (recording_->FrameRateHz() <= 0)
    throw MakeError(recording_->Manifest().manifest_path.string(),
                    ": no frame rate (set frame_rate_hz per camera): times are needed");
  EstimateBackgrounds();
}

void FitBatch::EstimateBackgrounds() {
  const int begin = recording_->SyncBegin(), end = recording_->SyncEnd();
  const int n = std::min(options_.silhouette.background_frames, end - begin);
  if (n < 3)
    throw MakeError(recording_->Manifest().manifest_path.string(), ": only ", end - begin,
                    " synchronized frames; the background model needs at least 3");
  std::vector<std::vector<cv::Mat>> frames(recording_->NumCameras());
  for (int i = 0; i < n; ++i) {
    const int k = begin + static_cast<int>((static_cast<long long>(i) * (end - begin - 1)) / std::max(1, n - 1));
    for (int c = 0; c < recording_->NumCameras(); ++c)
      frames[c].push_back(ToUnitFloat(recording_->Read(c, k), recording_->camera(c).bit_depth));
  }
  // The per-pixel medians, one camera per core (the frame reads above stay serial: a video
  // source decodes sequentially).
  backgrounds_.assign(frames.size(), BackgroundModel());
#pragma omp parallel for num_threads(options_.threads) schedule(dynamic)
  for (int c = 0; c < static_cast<int>(frames.size()); ++c)
    backgrounds_[c] = BackgroundModel::Estimate(frames[c], options_.silhouette);
  // A camera whose frames' core darkness (which sets τ_body) is well above the still body's
  // typical darkness (membranes over each other darker than a grey body, a wing's root over its
  // thorax) takes every body mask from the still frames.
  const int k0 = std::min(begin + 3 * kStillHalfWindow, end - 1);
  const std::vector<std::vector<cv::Mat>> nearby = NearbyFrames(k0);
  still_body_.assign(backgrounds_.size(), 0);
  for (size_t c = 0; c < backgrounds_.size(); ++c) {
    const double still = StillBodyDarkness(nearby[c], backgrounds_[c], options_.silhouette);
    still_body_[c] = still < kStillBodyRatio * backgrounds_[c].levels().body;
  }
}

std::vector<std::vector<cv::Mat>> FitBatch::NearbyFrames(int k) {
  std::vector<std::vector<cv::Mat>> nearby(recording_->NumCameras());
  for (int j = -kStillHalfWindow; j <= kStillHalfWindow; ++j) {
    const int i = k + 3 * j;
    if (i < recording_->SyncBegin() || i >= recording_->SyncEnd()) continue;
    const std::vector<cv::Mat> frames = ReadFrames(i);
    for (size_t c = 0; c < nearby.size(); ++c) nearby[c].push_back(frames[c]);
  }
  return nearby;
}

void FitBatch::UseStillBodies(int k, bool every_camera, std::vector<Silhouette>* views) {
  if (!every_camera && std::find(still_body_.begin(), still_body_.end(), 1) == still_body_.end()) return;
  const std::vector<std::vector<cv::Mat>> nearby = NearbyFrames(k);
#pragma omp parallel for num_threads(options_.threads) schedule(dynamic)
  for (int c = 0; c < static_cast<int>(views->size()); ++c)
    if (every_camera || still_body_[c])
      (*views)[c] = WithStillBody((*views)[c], nearby[c], backgrounds_[c], options_.silhouette);
}

std::vector<cv::Mat> FitBatch::ReadFrames(int k) {
  const int n = recording_->NumCameras();
  std::vector<cv::Mat> raw(n), out(n);
  std::vector<int> missing;
  for (int c = 0; c < n; ++c) {
    if (auto it = frame_cache_.find({c, k}); it != frame_cache_.end())
      raw[c] = it->second;
    else
      missing.push_back(c);
  }
  std::vector<std::exception_ptr> errors(n);
#pragma omp parallel for num_threads(options_.threads) schedule(dynamic)
  for (int j = 0; j < n; ++j) {
    try {
      if (raw[j].empty()) raw[j] = recording_->Read(j, k);  // not cached
      out[j] = ToUnitFloat(raw[j], recording_->camera(j).bit_depth);
    } catch (...) {
      errors[j] = std::current_exception();
    }
  }
  frames_decoded_ += static_cast<long>(missing.size());
  for (int c = 0; c < n; ++c) {
    if (errors[c]) std::rethrow_exception(errors[c]);
    if (out[c].empty())
      throw MakeError("fit: camera '", recording_->camera(c).name, "' frame ", k, " is empty");
  }
  const size_t cap = static_cast<size_t>(options_.frame_cache_mb) << 20;
  for (int c : missing) {
    const size_t bytes = raw[c].total() * raw[c].elemSize();
    if (bytes > cap) continue;
    while (frame_cache_bytes_ + bytes > cap && !frame_cache_order_.empty()) {
      auto old = frame_cache_.find(frame_cache_order_.front());
      frame_cache_bytes_ -= old->second.total() * old->second.elemSize();
      frame_cache_.erase(old);
      frame_cache_order_.pop_front();
    }
    frame_cache_.emplace(std::make_pair(c, k), raw[c]);
    frame_cache_order_.emplace_back(c, k);
    frame_cache_bytes_ += bytes;
  }
  return out;
}

std::vector<Silhouette> FitBatch::Silhouettes(int k, const ModelParameters* predicted,
                                              const SilhouetteOptions* options) {
  const SilhouetteOptions& so = options ? *options : options_.silhouette;
  const int n = recording_->NumCameras();
  const std::vector<cv::Mat> frames = ReadFrames(k);
  std::vector<Silhouette> views(n);
#pragma omp parallel for num_threads(options_.threads) schedule(dynamic)
  for (int c = 0; c < n; ++c) {
    const cv::Rect roi = predicted ? fitter_.RoiFor(*predicted, c)
                                   : DarkRegion(frames[c], backgrounds_[c], so,
                                                options_.frame.roi_margin_px);
    views[c] = MakeSilhouette(frames[c], backgrounds_[c], so,
                              roi.empty() ? cv::Rect(0, 0, 1, 1) : roi);
  }
  UseStillBodies(k, false, &views);
  return views;
}

std::vector<Silhouette> FitBatch::StartSilhouettes(int k) {
  return Silhouettes(k, nullptr);  // the still bodies where tracking takes them
}

namespace {
// The right wing's φ over the frames (NaN where a frame is not valid): what wingbeats and the
// wingbeat frequency are found from.
void RightWingPhi(const std::vector<FrameKinematics>& frames, std::vector<double>* t,
                  std::vector<double>* phi) {
  for (const auto& f : frames) {
    t->push_back(f.time_s);
    phi->push_back(f.valid ? f.wings[0].phi : NAN);
  }
}

// A fit into the stored form: angles at β (ψ unwrapped near `psi_ref` when given), the
// covariance's standard deviations, the flag and validity, cost and overlaps.
void StoreFit(const FrameFitResult& r, double beta, const Eigen::Vector3d& up,
              const double* psi_ref, FrameKinematics* f) {
  r.parameters.ToFrame(beta, up, f, psi_ref);
  SetStandardDeviations(r, beta, up, f);
  f->flag = r.flag;
  f->valid = r.flag.empty();
  for (auto& w : f->wings) w.valid = f->valid;
  f->cost = r.cost;
  f->overlap_per_view = r.overlap;
}
}  // namespace

namespace {

// The forward pass's state between two frames: everything the next frame's fit starts from.
struct ForwardState {
  int first = 0;          // the range's first frame (the automatic search may move it)
  size_t frames = 0;      // the series' frames it belongs to
  bool done = false;      // the forward pass is complete
  bool complete = false;  // the whole run is (the file holds its final results)
  bool second_attempt = false;
  std::vector<ModelParameters> history;
  std::deque<double> recent_overlap;
  double period_frames = 0, last_cost = 0, last_iou = 0;
  double psi_ref[2] = {0, 0};
  ModelParameters start_params;
};

nlohmann::json ParamsJson(const ModelParameters& p) {
  nlohmann::json j = nlohmann::json::array();
  for (double v : p.body_rotation) j.push_back(v);
  for (double v : p.body_translation) j.push_back(v);
  for (const auto& q : p.wing_rotation)
    for (double v : q) j.push_back(v);
  for (double v : p.wing_bend) j.push_back(v);
  return j;
}

ModelParameters ParamsFromJson(const nlohmann::json& j, const std::string& origin) {
  if (!j.is_array() || j.size() != 17 || !std::all_of(j.begin(), j.end(), [](const auto& v) {
        return v.is_number();
      }))
    throw MakeError(origin, ": resume state: a model is not 17 numbers");
  ModelParameters p;
  size_t i = 0;
  for (double& v : p.body_rotation) v = j[i++].get<double>();
  for (double& v : p.body_translation) v = j[i++].get<double>();
  for (auto& q : p.wing_rotation)
    for (double& v : q) v = j[i++].get<double>();
  for (double& v : p.wing_bend) v = j[i++].get<double>();
  return p;
}

// NaN and infinities are not JSON: null and "inf" / "-inf", read back as they were.
nlohmann::json Exact(double v) {
  if (std::isnan(v)) return nullptr;
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return v;
}
double Exact(const nlohmann::json& j) {
  if (j.is_null()) return NAN;
  if (j.is_string()) return j.get<std::string>() == "-inf" ? -INFINITY : INFINITY;
  return j.get<double>();
}

// The frames as fitted, every number as it is in memory (the results' own fields are in
// degrees and d_m / R, which do not convert back to the same doubles): what a resumed run
// continues from, so that it computes exactly what an uninterrupted run does.
nlohmann::json FramesExactJson(const std::vector<FrameKinematics>& frames) {
  nlohmann::json out = nlohmann::json::array();
  for (const FrameKinematics& f : frames) {
    const Eigen::Quaterniond& q = f.world_from_body.rotation;
    const Eigen::Vector3d& t = f.world_from_body.translation;
    const BodyUncertainty& b = f.body_sd;
    nlohmann::json wings = nlohmann::json::array();
    for (const WingFrame& w : f.wings)
      wings.push_back({w.valid, Exact(w.phi), Exact(w.theta), Exact(w.psi), Exact(w.d_max_mm),
                       Exact(w.sd_phi), Exact(w.sd_theta), Exact(w.sd_psi), Exact(w.sd_d_max_mm)});
    nlohmann::json overlap = nlohmann::json::array();
    for (double v : f.overlap_per_view) overlap.push_back(Exact(v));
    out.push_back({{"frame", f.frame}, {"time_s", Exact(f.time_s)}, {"valid", f.valid},
                   {"flag", f.flag}, {"cost", Exact(f.cost)},
                   {"body", {Exact(q.w()), Exact(q.x()), Exact(q.y()), Exact(q.z()), Exact(t.x()),
                             Exact(t.y()), Exact(t.z())}},
                   {"body_sd", {Exact(b.translation_mm.x()), Exact(b.translation_mm.y()),
                                Exact(b.translation_mm.z()), Exact(b.yaw), Exact(b.body_angle),
                                Exact(b.roll)}},
                   {"wings", wings}, {"overlap", overlap}});
  }
  return out;
}

std::vector<FrameKinematics> FramesExactFromJson(const nlohmann::json& j) {
  std::vector<FrameKinematics> out;
  for (const nlohmann::json& e : j) {
    FrameKinematics f;
    f.frame = e.at("frame").get<int>();
    f.time_s = Exact(e.at("time_s"));
    f.valid = e.at("valid").get<bool>();
    f.flag = e.at("flag").get<std::string>();
    f.cost = Exact(e.at("cost"));
    const nlohmann::json& b = e.at("body");
    f.world_from_body.rotation =
        Eigen::Quaterniond(Exact(b.at(0)), Exact(b.at(1)), Exact(b.at(2)), Exact(b.at(3)));
    f.world_from_body.translation = {Exact(b.at(4)), Exact(b.at(5)), Exact(b.at(6))};
    const nlohmann::json& sd = e.at("body_sd");
    f.body_sd.translation_mm = {Exact(sd.at(0)), Exact(sd.at(1)), Exact(sd.at(2))};
    f.body_sd.yaw = Exact(sd.at(3));
    f.body_sd.body_angle = Exact(sd.at(4));
    f.body_sd.roll = Exact(sd.at(5));
    for (int w = 0; w < 2; ++w) {
      const nlohmann::json& x = e.at("wings").at(w);
      WingFrame& wf = f.wings[w];
      wf.valid = x.at(0).get<bool>();
      wf.phi = Exact(x.at(1));
      wf.theta = Exact(x.at(2));
      wf.psi = Exact(x.at(3));
      wf.d_max_mm = Exact(x.at(4));
      wf.sd_phi = Exact(x.at(5));
      wf.sd_theta = Exact(x.at(6));
      wf.sd_psi = Exact(x.at(7));
      wf.sd_d_max_mm = Exact(x.at(8));
    }
    for (const nlohmann::json& v : e.at("overlap")) f.overlap_per_view.push_back(Exact(v));
    out.push_back(f);
  }
  return out;
}

// Doubles round-trip exactly through nlohmann::json's text.
nlohmann::json StateJson(const ForwardState& st) {
  nlohmann::json h = nlohmann::json::array();
  for (const auto& p : st.history) h.push_back(ParamsJson(p));
  return {{"first", st.first},
          {"frames", st.frames},
          {"forward_done", st.done},
          {"complete", st.complete},
          {"second_attempt", st.second_attempt},
          {"history", h},
          {"recent_overlap", std::vector<double>(st.recent_overlap.begin(), st.recent_overlap.end())},
          {"period_frames", st.period_frames},
          {"last_cost", st.last_cost},
          {"last_iou", st.last_iou},
          {"psi_ref", {st.psi_ref[0], st.psi_ref[1]}},
          {"start", ParamsJson(st.start_params)}};
}

ForwardState StateFromJson(const nlohmann::json& j, const std::string& origin) {
  try {
    ForwardState st;
    st.first = j.at("first").get<int>();
    st.frames = j.at("frames").get<size_t>();
    st.done = j.at("forward_done").get<bool>();
    st.complete = j.at("complete").get<bool>();
    st.second_attempt = j.at("second_attempt").get<bool>();
    for (const auto& h : j.at("history")) st.history.push_back(ParamsFromJson(h, origin));
    for (const auto& v : j.at("recent_overlap")) st.recent_overlap.push_back(v.get<double>());
    st.period_frames = j.at("period_frames").get<double>();
    st.last_cost = j.at("last_cost").get<double>();
    st.last_iou = j.at("last_iou").get<double>();
    st.psi_ref[0] = j.at("psi_ref").at(0).get<double>();
    st.psi_ref[1] = j.at("psi_ref").at(1).get<double>();
    st.start_params = ParamsFromJson(j.at("start"), origin);
    return st;
  } catch (const nlohmann::json::exception& e) {
    throw MakeError(origin, ": field 'resume' is not a resume state (", e.what(), ")");
  }
}

// Refuses to resume a results file made from other inputs, naming each that differs.
void CheckResumeInputs(const nlohmann::json& file, const std::map<std::string, std::string>& now,
                       const std::string& origin) {
  if (now.empty()) return;
  if (!file.contains("inputs") || !file.at("inputs").is_object())
    throw MakeError(origin, ": --resume: the file records no inputs (not written by a resumable "
                            "run of this version); fit again with --force");
  const nlohmann::json& was = file.at("inputs");
  auto old_value = [&](const std::string& key) {
    return was.contains(key) && was.at(key).is_string() ? was.at(key).get<std::string>()
                                                        : std::string("(none)");
  };
  // Keys "path: ..." name the files (a copy elsewhere is the same input): shown, not compared.
  auto compared = [](const std::string& key) { return key.rfind("path: ", 0) != 0; };
  std::string diff, paths;
  for (const auto& [key, value] : now) {
    if (!compared(key)) {
      if (old_value(key) != value)
        paths += "; " + key.substr(6) + ": " + old_value(key) + " then, " + value + " now";
      continue;
    }
    if (old_value(key) != value) diff += "; " + key + " was " + old_value(key) + ", now " + value;
  }
  for (auto it = was.begin(); it != was.end(); ++it)
    if (!now.count(it.key()) && compared(it.key()))
      diff += "; " + it.key() + " was " + it.value().dump() + ", now (none)";
  if (!diff.empty())
    throw MakeError(origin, ": --resume refused: the results were fitted from other inputs",
                    diff, paths, " (fit again with --force, or to another output)");
}

// The results file to resume, checked against the inputs and --first: its frames up to the
// last checkpoint as fitted (those after it are fitted again) into *series, the file's JSON
// into *checkpoint, and the forward state there.
ForwardState ReadCheckpoint(const std::filesystem::path& output, const FitBatchOptions& options,
                            KinematicSeries* series, nlohmann::json* checkpoint) {
  nlohmann::json file = ReadJsonFile(output);
  CheckResumeInputs(file, options.inputs, output.string());
  if (!file.contains("resume"))
    throw MakeError(output.string(), ": --resume: the file holds no resume state (not written by "
                                     "a resumable run of this version); fit again with --force");
  const ForwardState st = StateFromJson(file.at("resume"), output.string());
  if (options.first_frame && *options.first_frame != st.first)
    throw MakeError(output.string(), ": --resume: the interrupted run started at frame ", st.first,
                    ", not --first ", *options.first_frame,
                    "; resume without --first, or fit again with --force");
  *series = KinematicSeries::FromJson(file, output.string());
  if (st.complete) return st;
  try {
    series->frames = FramesExactFromJson(file.at("resume").at("frames_exact"));
  } catch (const nlohmann::json::exception& e) {
    throw MakeError(output.string(), ": field 'resume.frames_exact' is not a list of frames (",
                    e.what(), ")");
  }
  if (series->frames.size() != st.frames)
    throw MakeError(output.string(), ": resume state: ", st.frames, " frames, but ",
                    series->frames.size(), " in 'resume.frames_exact'");
  *checkpoint = std::move(file);
  return st;
}

// A run stopped between checkpoints: every frame fitted, with the last checkpoint's state (a
// resume fits the frames after it again from there).
void WriteStopped(const std::filesystem::path& output, const nlohmann::json& checkpoint,
                  const KinematicSeries& series) {
  nlohmann::json j = series.ToJson();
  if (checkpoint.contains("inputs")) j["inputs"] = checkpoint.at("inputs");
  j["resume"] = checkpoint.at("resume");
  WriteJsonFile(output, j);
}

// Writes the series with its inputs and the forward state, and returns the JSON written.
nlohmann::json WriteResults(const std::filesystem::path& output, const KinematicSeries& series,
                            const std::map<std::string, std::string>& inputs,
                            const ForwardState& st) {
  nlohmann::json j = series.ToJson();
  if (!inputs.empty()) j["inputs"] = inputs;
  j["resume"] = StateJson(st);
  if (!st.complete) j["resume"]["frames_exact"] = FramesExactJson(series.frames);
  WriteJsonFile(output, j);
  return j;
}

}  // namespace

FrameKinematics FitBatch::AutoInitialFrame(std::optional<int> k, AutoInitResult* report) {
  const int requested = k.value_or(options_.first_frame.value_or(recording_->SyncBegin()));
  const Eigen::Vector3d up = -recording_->Manifest().gravity_W.normalized();
  const AutoInitOptions& ao = options_.auto_init;
  // Some frames are ambiguous on their own (the clap: both wings over each other). Search
  // on from the requested frame until the fit explains the silhouettes well; the run then
  // starts there.
  AutoInitResult r;
  int frame = requested;
  const int last = k ? requested : std::min(recording_->SyncEnd() - 1, requested + ao.frames_ahead);
  for (;; ++frame) {
    try {
      r = AutoInitialize(fitter_, StartSilhouettes(frame), up, ao);
      r.frame = frame;
    } catch (const Error& e) {
      if (frame >= last) throw MakeError("fit: frame ", frame, ": ", e.what());
      continue;
    }
    if ((r.fit.flag.empty() && MeanOverlap(r.fit) >= ao.confident_overlap) || frame >= last) break;
  }
  if (report) *report = r;
  if (!r.fit.flag.empty() || MeanOverlap(r.fit) < ao.confident_overlap)
    throw MakeError("fit: the automatic first-frame search found no good fit in frames ", requested,
                    "–", frame, " (best: ", r.fit.flag.empty() ? "" : r.fit.flag + ", ",
                    "mean overlap ", MeanOverlap(r.fit), " < ", ao.confident_overlap,
                    "): give a first-frame guess (--guess, or adjust it in the GUI)");
  if (frame != requested) {
    options_.first_frame = frame;
    notes_.push_back("the automatic search found frame " + std::to_string(requested) +
                     " ambiguous; the fit starts at frame " + std::to_string(frame));
  }
  FrameKinematics f;
  f.frame = frame;
  f.time_s = frame / recording_->FrameRateHz();
  StoreFit(r.fit, DegToRad(options_.beta_ref_deg), up, nullptr, &f);
  return f;
}

FrameFitResult FitBatch::FitFrame(const std::vector<Silhouette>& views,
                                  const ModelParameters& predicted, const ModelParameters* last,
                                  const ModelParameters* periodic, double last_cost,
                                  double last_iou) {
  // Several starts, the lowest cost kept, one core each:
  //  * the motion prediction;
  //  * the last fit held still (a wing that stops at a stroke reversal overshoots it);
  //  * the prediction unbent (a wrong bending otherwise carries on from frame to frame);
  //  * each wing pitched ±30° about its own span axis: the fast pronation and supination
  //    turn a wing by up to ≈ 30° per frame about that axis, and near ψ ≈ 90° the two
  //    branches ψ and π − ψ look alike, so the prediction alone cannot tell which way it
  //    turns; both ways are fitted and the images decide. (Turning about the span is
  //    independent of the stroke plane the angles are stored against; the mirrored
  //    ψ → π − ψ start it replaced depended on it and helped less: hover ψ 10.8° vs 1.6° RMS.)
  std::vector<ModelParameters> starts = {predicted};
  if (last) starts.push_back(*last);
  ModelParameters unbent = predicted;
  unbent.wing_bend = {0, 0};
  starts.push_back(unbent);
  for (int w = 0; w < 2; ++w)
    for (double sign : {-1.0, 1.0}) {
      ModelParameters turned = predicted;
      const Eigen::Matrix3d r = turned.WorldFromWing(w);
      const Eigen::Quaterniond q(
          Eigen::AngleAxisd(sign * DegToRad(kPitchStartDeg), r.col(1)) * Eigen::Quaterniond(r));
      turned.wing_rotation[w] = {q.x(), q.y(), q.z(), q.w()};
      starts.push_back(turned);
    }
  // The wings one wingbeat ago (or ahead, tracking backward), with this frame's body:
  // recovers a wing lost in the last wingbeat where this one's prediction failed (and vice
  // versa) as the motion repeats.
  if (periodic) {
    ModelParameters p = predicted;
    p.wing_rotation = periodic->wing_rotation;
    p.wing_bend = periodic->wing_bend;
    starts.push_back(p);
  }
  std::vector<FrameFitResult> fits(starts.size());
  auto fit_starts = [&](int lo, int hi) {
#pragma omp parallel for num_threads(options_.threads) schedule(dynamic)
    for (int i = lo; i < hi; ++i) fits[i] = fitter_.Fit(views, starts[i], &predicted);
  };
  // Fast mode: the prediction and the last fit first; the other starts only when neither
  // looks like the last frame (cost within `confident_cost_ratio`, overlap within 0.02).
  const double lazy = options_.confident_cost_ratio;
  const int all = static_cast<int>(starts.size());
  const int first_round = lazy > 0 && last_cost > 0 ? std::min(2, all) : all;
  fit_starts(0, first_round);
  if (first_round < all) {
    int lowest = 0;
    for (int i = 1; i < first_round; ++i)
      if (fits[i].cost < fits[lowest].cost) lowest = i;
    const bool confident = fits[lowest].cost <= lazy * last_cost &&
                           MeanOverlap(fits[lowest]) >= last_iou - 0.02 && fits[0].flag.empty();
    if (confident) fits.resize(first_round);
    else fit_starts(first_round, all);
  }
  // Near-ties keep the branch closest to the prediction (the starts are in that order): a
  // mirrored pitch that explains the images equally well is the ambiguity itself, and
  // jumping to it on noise would swap branches silently.
  FrameFitResult best = fits[0];
  for (size_t i = 1; i < fits.size(); ++i)
    if (fits[i].cost < best.cost - kBranchMargin * best.cost) best = fits[i];
  // Per-wing choice: the starts mostly perturb one wing, and the other wing's noise would
  // hide a better branch of the first in the total. Each wing from the fit that explains
  // it best (near-ties keep the earlier start), refitted together once.
  std::array<size_t, 2> source{0, 0};
  if (options_.per_wing_choice)
    for (int w = 0; w < 2; ++w)
      for (size_t i = 1; i < fits.size(); ++i)
        if (fits[i].wing_cost[w] < fits[source[w]].wing_cost[w] * (1 - kBranchMargin))
          source[w] = i;
  if (source[0] != source[1]) {
    ModelParameters combined = fits[source[0]].parameters;
    combined.wing_rotation[1] = fits[source[1]].parameters.wing_rotation[1];
    combined.wing_bend[1] = fits[source[1]].parameters.wing_bend[1];
    const FrameFitResult refit = fitter_.Fit(views, combined, &predicted);
    if (refit.cost < best.cost - kBranchMargin * best.cost) best = refit;
  }
  return best;
}

bool FitBatch::Redetect(int k, const ModelParameters& predicted, const Eigen::Vector3d& up,
                        const std::deque<double>& recent_overlap, FrameFitResult* best) {
  // Re-detection: a wing lost behind the body or the other wing does not come back from
  // starts near the prediction (they all inherit the loss). When the mean overlap falls well
  // below its best of the last 10 frames, or the frame is flagged, each wing's orientation is
  // searched afresh over the whole dark region (auto_initialize.h) and fitted from there;
  // the lowest cost among the fits that explain about as much of the silhouettes as the
  // best of them wins (the cost alone favours the hidden wing).
  bool lost = best->flag == "low_overlap";
  if (!recent_overlap.empty())
    lost = lost || *std::max_element(recent_overlap.begin(), recent_overlap.end()) -
                           MeanOverlap(*best) > options_.redetect_overlap_drop;
  if (options_.redetect_overlap_drop > 0 && lost) {
    const std::vector<Silhouette> wide = Silhouettes(k, nullptr);
    const AutoInitOptions& ao = options_.auto_init;
    const auto found = SearchWingOrientations(fitter_, wide, best->parameters, up, ao);
    std::vector<ModelParameters> retry = {best->parameters};
    for (int w = 0; w < 2; ++w)
      for (const Eigen::Matrix3d& r : found[w]) {
        ModelParameters p = best->parameters;
        const Eigen::Quaterniond q(r);
        p.wing_rotation[w] = {q.x(), q.y(), q.z(), q.w()};
        p.wing_bend[w] = 0;
        retry.push_back(p);
      }
    std::vector<FrameFitResult> refits(retry.size());
#pragma omp parallel for num_threads(options_.threads) schedule(dynamic)
    for (int i = 0; i < static_cast<int>(retry.size()); ++i)
      refits[i] = fitter_.Fit(wide, retry[i], &predicted);
    double top = 0;
    for (const auto& f : refits) top = std::max(top, MeanOverlap(f));
    size_t chosen = 0;  // the tracked fit, refitted on the same region
    for (size_t i = 1; i < refits.size(); ++i)
      if (MeanOverlap(refits[i]) >= top - ao.overlap_tolerance &&
          (MeanOverlap(refits[chosen]) < top - ao.overlap_tolerance ||
           refits[i].cost < refits[chosen].cost * (1 - kBranchMargin)))
        chosen = i;
    ++redetections_;
    if (chosen != 0) {
      *best = refits[chosen];
      ++recoveries_;
      return true;  // a velocity across the jump would throw the next prediction off
    }
  }
  return false;
}

KinematicSeries FitBatch::Run(const FrameKinematics& initial, const std::filesystem::path& output,
                              const Progress& progress) {
  both_ways_after_all_ = false;
  second_attempt_ = false;
  // A run interrupted in its second attempt resumes there.
  bool resume_second = false;
  if (options_.resume && std::filesystem::exists(output)) {
    const nlohmann::json file = ReadJsonFile(output);
    resume_second = file.contains("resume") && file.at("resume").is_object() &&
                    file.at("resume").value("second_attempt", false);
  }
  KinematicSeries series;
  if (!resume_second) {
    series = Track(initial, output, progress);
    if (!both_ways_after_all_ || progress.StopRequested()) return series;
  }
  // The quick forward pass lost wings: the whole run again as `wingbeat fit` runs by default,
  // both ways and every start (the frames are cached: it costs the fits alone).
  const FitBatchOptions asked = options_;
  options_.bidirectional = true;
  options_.backward_if_inconsistent = 0;
  options_.confident_cost_ratio = FitBatchOptions().confident_cost_ratio;
  options_.resume = resume_second;
  second_attempt_ = true;
  try {
    series = Track(initial, output, progress);
  } catch (...) {
    options_ = asked;
    second_attempt_ = false;
    throw;
  }
  options_ = asked;
  second_attempt_ = false;
  // The first pass's notes on the start come again: once each.
  std::vector<std::string> once;
  for (const std::string& note : notes_)
    if (std::find(once.begin(), once.end(), note) == once.end()) once.push_back(note);
  notes_ = std::move(once);
  return series;
}

KinematicSeries FitBatch::Track(const FrameKinematics& initial, const std::filesystem::path& output,
                                const Progress& progress) {
  const RecordingManifest& manifest = recording_->Manifest();
  const Eigen::Vector3d up = -manifest.gravity_W.normalized();
  const double beta = DegToRad(options_.beta_ref_deg);
  const double fps = recording_->FrameRateHz();
  KinematicSeries series;
  series.source = "fit";
  series.recording = manifest.manifest_path.string();
  series.beta_ref = beta;
  series.gravity_W = manifest.gravity_W;
  series.frame_rate_hz = fps;
  series.wing_length_mm = fitter_.morphology().wing.WingLength();

  int first = options_.first_frame.value_or(recording_->SyncBegin());
  const int end = std::min(options_.end_frame.value_or(recording_->SyncEnd()), recording_->SyncEnd());
  if (first < recording_->SyncBegin() || first >= end)
    throw MakeError("fit: first frame ", first, " is outside the synchronized range [",
                    recording_->SyncBegin(), ", ", recording_->SyncEnd(), ")");

  std::vector<ModelParameters> history;  // valid fits, newest last
  std::deque<double> recent_overlap;  // mean over the views, of the last valid frames
  redetections_ = recoveries_ = reconciled_frames_ = ambiguous_frames_ = 0;
  ModelParameters start_params = ModelParameters::FromFrame(initial, beta, up);
  double psi_ref[2] = {initial.wings[0].psi, initial.wings[1].psi};
  double period_frames = 0;  // from the wingbeats fitted so far (0: not known yet)
  double last_cost = 0, last_iou = 0;  // of the last valid frame's fit
  // The forward state as of the last checkpoint, and the results JSON written with it.
  auto state_now = [&](bool done) {
    ForwardState st;
    st.first = first;
    st.frames = series.frames.size();
    st.done = done;
    st.second_attempt = second_attempt_;
    st.history = history;
    st.recent_overlap = recent_overlap;
    st.period_frames = period_frames;
    st.last_cost = last_cost;
    st.last_iou = last_iou;
    st.psi_ref[0] = psi_ref[0];
    st.psi_ref[1] = psi_ref[1];
    st.start_params = start_params;
    return st;
  };
  // The last checkpoint written (a resume continues from its state and frames).
  nlohmann::json checkpoint;
  auto write_checkpoint = [&](bool done) {
    checkpoint = WriteResults(output, series, options_.inputs, state_now(done));
  };
  bool forward_done = false;
  if (options_.resume && std::filesystem::exists(output)) {
    const ForwardState st = ReadCheckpoint(output, options_, &series, &checkpoint);
    if (st.complete) {
      notes_.push_back(output.string() + " is complete: nothing to resume");
      return series;
    }
    first = st.first;
    history = st.history;
    recent_overlap = st.recent_overlap;
    period_frames = st.period_frames;
    last_cost = st.last_cost;
    last_iou = st.last_iou;
    psi_ref[0] = st.psi_ref[0];
    psi_ref[1] = st.psi_ref[1];
    start_params = st.start_params;
    forward_done = st.done;
  } else {
    // Nothing fitted yet: a resume starts from the beginning.
    if (!options_.inputs.empty()) checkpoint["inputs"] = options_.inputs;
    checkpoint["resume"] = StateJson(state_now(false));
    checkpoint["resume"]["frames_exact"] = nlohmann::json::array();
  }
  const int start = series.frames.empty() ? first : series.frames.back().frame + 1;

  const long total = end - start;
  bool stopped = false;
  for (int k = start; k < end && !forward_done; ++k) {
    if (progress.StopRequested()) {
      stopped = true;
      break;
    }
    const ModelParameters predicted =
        history.empty() ? start_params
                        : PredictNext(history.back(),
                                      history.size() > 1 ? &history[history.size() - 2] : nullptr,
                                      0.9, options_.body_rotation_damping);
    const std::vector<Silhouette> views = Silhouettes(k, &predicted);
    const ModelParameters* periodic = nullptr;
    ModelParameters then;
    if (period_frames > 0 && options_.periodic_start) {
      const int ago = k - static_cast<int>(std::lround(period_frames));
      for (auto it = series.frames.rbegin(); it != series.frames.rend(); ++it)
        if (it->frame <= ago) {
          if (it->frame == ago && it->valid) {
            then = ModelParameters::FromFrame(*it, beta, up);
            periodic = &then;
          }
          break;
        }
    }
    FrameFitResult best = FitFrame(views, predicted, history.empty() ? nullptr : &history.back(),
                                   periodic, last_cost, last_iou);
    if (Redetect(k, predicted, up, recent_overlap, &best)) history.clear();
    // A first frame that fits badly from the user's guess: the guess was far off. Start over
    // from the automatic search; if that fails too the frame stays flagged (and the run goes on
    // from the guess, whose later frames will say the same).
    if (k == first && history.empty() && series.frames.empty() && options_.recover_bad_guess &&
        (best.flag == "low_overlap" ||
         (best.flag.empty() && MeanOverlap(best) < options_.auto_init.confident_overlap))) {
      try {
        const AutoInitOptions& ao = options_.auto_init;
        const AutoInitResult report = AutoInitialize(fitter_, StartSilhouettes(k), up, ao);
        if (!report.fit.flag.empty() || MeanOverlap(report.fit) < MeanOverlap(best) + 0.02)
          throw MakeError("the automatic search does no better (mean overlap ",
                          MeanOverlap(report.fit), ")");
        notes_.push_back("frame " + std::to_string(k) + ": the first-frame guess fits badly (mean overlap " +
                         std::to_string(MeanOverlap(best)) + "); using the automatic search instead (" +
                         std::to_string(MeanOverlap(report.fit)) + ")");
        best = report.fit;
        start_params = best.parameters;
        FrameKinematics g;
        best.parameters.ToFrame(beta, up, &g);
        for (int w = 0; w < 2; ++w) psi_ref[w] = g.wings[w].psi;
      } catch (const Error& e) {
        notes_.push_back(std::string("frame ") + std::to_string(k) +
                         ": the first-frame guess fits badly and " + e.what());
      }
    }
    FrameKinematics f;
    f.frame = k;
    f.time_s = k / fps;
    StoreFit(best, beta, up, psi_ref, &f);
    series.frames.push_back(f);
    if (f.valid) {
      recent_overlap.push_back(MeanOverlap(best));
      if (recent_overlap.size() > 10) recent_overlap.pop_front();
      last_cost = best.cost;
      last_iou = MeanOverlap(best);
      history.push_back(best.parameters);
      if (history.size() > 3) history.erase(history.begin());
      for (int w = 0; w < 2; ++w) psi_ref[w] = f.wings[w].psi;
    }
    // Both ways: the backward pass reports the second half.
    progress.Report(k - start + 1, options_.bidirectional ? 2 * total - 1 : total, "fitting");

    // Enough wingbeats? Count complete ones in the right wing's φ so far (and keep the
    // period for the periodic start).
    if ((k - first) % 10 == 9) {
      std::vector<double> t, phi;
      RightWingPhi(series.frames, &t, &phi);
      try {
        const auto beats = SegmentWingbeats(t, phi);
        if (!beats.empty()) {
          double sum = 0;
          for (const auto& b : beats) sum += b.Period();
          period_frames = sum / beats.size() * fps;
        }
        if (options_.wingbeats > 0 && !options_.end_frame &&
            static_cast<int>(beats.size()) >= options_.wingbeats &&
            f.time_s > beats[options_.wingbeats - 1].t_end + 3.0 / fps)
          break;
      } catch (const Error&) {
        // Too few frames yet to find a frequency: keep fitting.
      }
    }
    if ((k - first + 1) % options_.checkpoint_every == 0) write_checkpoint(false);
  }
  if (stopped || progress.StopRequested()) {
    if (!forward_done) WriteStopped(output, checkpoint, series);
    return series;
  }
  if (!forward_done) write_checkpoint(true);
  ran_backward_ = options_.bidirectional;
  bool reconciled = false;
  if (!ran_backward_ && options_.backward_if_inconsistent > 0 &&
      options_.wingbeat_consistency_deg > 0 && !progress.StopRequested()) {
    // Forward only: where many frames leave the other wingbeats or are flagged, the pass
    // lost wings somewhere (a turned rig); Run() then starts again both ways.
    ReconcileWingbeats(&series, period_frames, up, /*flag_ambiguous=*/false, progress);
    reconciled = true;
    int flagged = 0;
    for (const auto& f : series.frames) flagged += !f.valid;
    const int n = static_cast<int>(series.frames.size());
    if (reconciled_frames_ + flagged > options_.backward_if_inconsistent * n) {
      notes_.push_back("the quick forward pass left the other wingbeats in " +
                       std::to_string(reconciled_frames_) + " of " + std::to_string(n) +
                       " frames and flagged " + std::to_string(flagged) +
                       ": fitted again both ways, with every start");
      both_ways_after_all_ = true;
      return series;
    }
  }
  // From here the file holds the forward pass's checkpoint until the final results.
  if (ran_backward_ && !progress.StopRequested())
    TrackBackwardAndMerge(&series, period_frames, up, progress);
  if (options_.wingbeat_consistency_deg > 0 && !reconciled && !progress.StopRequested())
    ReconcileWingbeats(&series, period_frames, up, /*flag_ambiguous=*/false, progress);
  if (options_.temporal_sweeps > 0 && !progress.StopRequested())
    RefineTemporally(&series, period_frames, up, progress);
  if (options_.wingbeat_consistency_deg > 0 && !progress.StopRequested())
    ReconcileWingbeats(&series, period_frames, up, /*flag_ambiguous=*/true, progress);
  if (progress.StopRequested()) return series;  // the file keeps the forward checkpoint
  ForwardState final_state = state_now(true);
  final_state.complete = true;
  WriteResults(output, series, options_.inputs, final_state);
  std::filesystem::path csv = output;
  csv.replace_extension(".csv");
  series.SaveCsv(csv);
  return series;
}

void FitBatch::TrackBackwardAndMerge(KinematicSeries* series, double period_frames,
                                     const Eigen::Vector3d& up, const Progress& progress) {
  const double beta = series->beta_ref;
  std::vector<FrameKinematics>& frames = series->frames;
  const int n = static_cast<int>(frames.size());
  int last = n - 1;
  while (last >= 0 && !frames[last].valid) --last;
  if (last < 2) return;
  // Backward from the last valid frame, started from the better (on the same silhouettes) of
  // the forward pass's fit and the automatic search there: the forward pass may have lost a
  // wing long before its end.
  std::vector<std::optional<ModelParameters>> back(n);
  back[last] = ModelParameters::FromFrame(frames[last], beta, up);
  try {
    const AutoInitOptions& ao = options_.auto_init;
    const std::vector<Silhouette> wide = Silhouettes(frames[last].frame, nullptr);
    const AutoInitResult a = AutoInitialize(fitter_, wide, up, ao);
    const FrameFitResult fw = fitter_.Fit(wide, *back[last], &*back[last]);
    if (a.fit.flag.empty() && a.fit.cost < fw.cost * (1 - kBranchMargin)) back[last] = a.fit.parameters;
  } catch (const Error&) {
    // No automatic start there: the forward fit it is.
  }
  std::vector<ModelParameters> history = {*back[last]};
  double last_cost = frames[last].cost, last_iou = 0;
  for (double o : frames[last].overlap_per_view) last_iou += o / frames[last].overlap_per_view.size();
  const int period = static_cast<int>(std::lround(period_frames));
  std::deque<double> recent_overlap;
  for (int i = last - 1; i >= 0; --i) {
    if (progress.StopRequested()) return;  // the forward series stands
    const int k = frames[i].frame;
    const ModelParameters predicted =
        PredictNext(history.back(), history.size() > 1 ? &history[history.size() - 2] : nullptr,
                    0.9, options_.body_rotation_damping);
    const ModelParameters* periodic = nullptr;  // one wingbeat ahead, from this pass
    if (period > 0 && options_.periodic_start && i + period < n &&
        frames[i + period].frame == k + period && back[i + period])
      periodic = &*back[i + period];
    FrameFitResult r =
        FitFrame(Silhouettes(k, &predicted), predicted, &history.back(), periodic, last_cost, last_iou);
    if (Redetect(k, predicted, up, recent_overlap, &r)) history.clear();
    progress.Report(n + (last - i), n + last, "fitting backward");
    if (!r.flag.empty()) continue;
    recent_overlap.push_back(MeanOverlap(r));
    if (recent_overlap.size() > 10) recent_overlap.pop_front();
    back[i] = r.parameters;
    history.push_back(r.parameters);
    if (history.size() > 3) history.erase(history.begin());
    last_cost = r.cost;
    last_iou = MeanOverlap(r);
  }
  // Merge. Where the passes disagree (a wing > 5° apart), the candidates (forward, backward,
  // and each wing from the other pass) are refitted on the same silhouettes (the whole dark
  // region); those within `overlap_tolerance` of the best overlap stay in the running (the
  // cost alone prefers a wing lost behind the body: frame 13 of a 20°-turned rig, 280 at
  // overlap 0.56 against 308 at 0.73 for the truth's branch). Then one candidate per frame by
  // dynamic programming over the sequence, minimising
  //   Σ_i cost_i + λ Σ_i Σ_w ∠(R_w,i , R_w,i−1 R_w,i−2ᵀ R_w,i−1)²      (degrees)
  // the second term penalising departures from constant angular velocity: a pass that jumps
  // between branches pays for it where both explain the images about equally well.
  struct Candidate {
    ModelParameters parameters;
    double cost = 0;
    int fit = -1;  // index into `refits` of this frame; −1: the forward fit as it stands
  };
  std::vector<std::vector<Candidate>> candidates(n);
  std::vector<std::vector<FrameFitResult>> refits(n);
  for (int i = 0; i < n; ++i) {
    FrameKinematics& f = frames[i];
    const bool forward = f.valid;
    ModelParameters fw;
    if (forward) fw = ModelParameters::FromFrame(f, beta, up);
    const bool differs = back[i] && (!forward || WingsApart(fw, *back[i], kMergeApartDeg));
    std::vector<ModelParameters> starts;
    if (forward) starts.push_back(fw);
    if (differs) {
      if (forward)
        for (int w = 0; w < 2; ++w) {
          ModelParameters mix = fw;
          mix.wing_rotation[w] = back[i]->wing_rotation[w];
          mix.wing_bend[w] = back[i]->wing_bend[w];
          starts.push_back(mix);
        }
      starts.push_back(*back[i]);
    }
    // The wings one wingbeat before and after (both passes), with this frame's body: where
    // both passes went the same wrong way for a few frames, the same phase of a neighbouring
    // wingbeat often did not, and the programme below can take the whole stretch from there.
    if (period > 0 && !starts.empty()) {
      // A copy: the pushes below may move `starts`.
      const ModelParameters body_from = starts.front();
      for (int j : {i - period, i + period}) {
        if (j < 0 || j >= n || frames[j].frame != f.frame + (j - i)) continue;
        std::vector<ModelParameters> sources;
        if (frames[j].valid) sources.push_back(ModelParameters::FromFrame(frames[j], beta, up));
        if (back[j]) sources.push_back(*back[j]);
        for (const ModelParameters& src : sources) {
          ModelParameters p = body_from;
          p.wing_rotation = src.wing_rotation;
          p.wing_bend = src.wing_bend;
          bool is_new = true;
          for (const ModelParameters& s : starts) is_new = is_new && WingsApart(p, s, kMergeApartDeg);
          if (is_new) starts.push_back(p);
        }
      }
    }
    // The forward fit (else the backward one) with one wing replaced by the mirror image of
    // the other: a wing lost for a few frames (edge-on behind the body on a turned rig) while
    // the other is well seen gets a start on its own branch. Only a start: the images decide,
    // and it adds nothing where the two wings already move alike.
    if (options_.mirrored_starts && !starts.empty()) {
      const ModelParameters pass = starts.front();  // a copy: the pushes may move `starts`
      for (int w = 0; w < 2; ++w) {
        const ModelParameters p = MirroredWing(pass, w, beta, up);
        bool is_new = true;
        for (const ModelParameters& s : starts) is_new = is_new && WingsApart(p, s, kMergeApartDeg);
        if (is_new) starts.push_back(p);
      }
    }
    if (starts.empty()) continue;
    if (forward && starts.size() == 1) {
      candidates[i].push_back({fw, 0, -1});
      continue;
    }
    const std::vector<Silhouette> wide = Silhouettes(f.frame, nullptr);
    refits[i].resize(starts.size());
#pragma omp parallel for num_threads(options_.threads) schedule(dynamic)
    for (int c = 0; c < static_cast<int>(starts.size()); ++c)
      refits[i][c] = fitter_.Fit(wide, starts[c], &starts[c]);
    double top = 0;
    for (const auto& r : refits[i])
      if (r.flag.empty()) top = std::max(top, MeanOverlap(r));
    for (size_t c = 0; c < refits[i].size(); ++c)
      if (refits[i][c].flag.empty() &&
          MeanOverlap(refits[i][c]) >= top - options_.auto_init.overlap_tolerance)
        candidates[i].push_back({refits[i][c].parameters, refits[i][c].cost, static_cast<int>(c)});
  }
  // The dynamic programme over the frames that have candidates, states = (previous, current).
  std::vector<int> seq;
  for (int i = 0; i < n; ++i)
    if (!candidates[i].empty()) seq.push_back(i);
  std::vector<int> choice(n, 0);
  if (seq.size() >= 3) {
    const double lambda = options_.smoothness_weight;
    auto departure = [&](const Candidate& a, const Candidate& b, const Candidate& c) {
      double sum = 0;
      for (int w = 0; w < 2; ++w) {
        const Eigen::Matrix3d ra = a.parameters.WorldFromWing(w), rb = b.parameters.WorldFromWing(w);
        const Eigen::Matrix3d predicted = rb * ra.transpose() * rb;
        const double deg = RadToDeg(RotationAngle(predicted, c.parameters.WorldFromWing(w)));
        sum += deg * deg;
      }
      return lambda * sum;
    };
    // best[t][a][b]: the lowest total over seq[0..t] ending in candidate a at seq[t−1] and b at
    // seq[t]; from[t][a][b]: the candidate at seq[t−2] it came from.
    const size_t m = seq.size();
    std::vector<std::vector<std::vector<double>>> best(m);
    std::vector<std::vector<std::vector<int>>> from(m);
    auto& c0 = candidates[seq[0]];
    auto& c1 = candidates[seq[1]];
    best[1].assign(c0.size(), std::vector<double>(c1.size()));
    from[1].assign(c0.size(), std::vector<int>(c1.size(), -1));
    for (size_t a = 0; a < c0.size(); ++a)
      for (size_t b = 0; b < c1.size(); ++b) best[1][a][b] = c0[a].cost + c1[b].cost;
    for (size_t t = 2; t < m; ++t) {
      const auto& ca = candidates[seq[t - 2]];
      const auto& cb = candidates[seq[t - 1]];
      const auto& cc = candidates[seq[t]];
      best[t].assign(cb.size(), std::vector<double>(cc.size(), INFINITY));
      from[t].assign(cb.size(), std::vector<int>(cc.size(), -1));
      for (size_t b = 0; b < cb.size(); ++b)
        for (size_t c = 0; c < cc.size(); ++c)
          for (size_t a = 0; a < ca.size(); ++a) {
            const double v = best[t - 1][a][b] + cc[c].cost + departure(ca[a], cb[b], cc[c]);
            if (v < best[t][b][c]) {
              best[t][b][c] = v;
              from[t][b][c] = static_cast<int>(a);
            }
          }
    }
    size_t bb = 0, bc = 0;
    for (size_t b = 0; b < best[m - 1].size(); ++b)
      for (size_t c = 0; c < best[m - 1][b].size(); ++c)
        if (best[m - 1][b][c] < best[m - 1][bb][bc]) {
          bb = b;
          bc = c;
        }
    choice[seq[m - 1]] = static_cast<int>(bc);
    choice[seq[m - 2]] = static_cast<int>(bb);
    for (size_t t = m - 1; t >= 2; --t) {
      const int a = from[t][choice[seq[t - 1]]][choice[seq[t]]];
      choice[seq[t - 2]] = a;
    }
  } else {
    for (int i : seq)
      for (size_t c = 1; c < candidates[i].size(); ++c)
        if (candidates[i][c].cost < candidates[i][choice[i]].cost) choice[i] = static_cast<int>(c);
  }
  merged_frames_ = 0;
  double psi_ref[2] = {NAN, NAN};
  for (int i = 0; i < n; ++i) {
    FrameKinematics& f = frames[i];
    if (!candidates[i].empty()) {
      const Candidate& chosen = candidates[i][choice[i]];
      // Index 0 of the refits is the forward fit (when there was one): keep it as it stands.
      const bool forward_kept = chosen.fit < 0 || (f.valid && chosen.fit == 0);
      if (!forward_kept) {
        StoreFit(refits[i][chosen.fit], beta, up, std::isfinite(psi_ref[0]) ? psi_ref : nullptr, &f);
        ++merged_frames_;
      }
    }
    if (f.valid) {
      for (int w = 0; w < 2; ++w) {
        if (std::isfinite(psi_ref[w])) f.wings[w].psi = UnwrapNear(f.wings[w].psi, psi_ref[w]);
        psi_ref[w] = f.wings[w].psi;
      }
    }
  }
}

bool WingbeatConsensus(const std::vector<FrameKinematics>& frames, int i, double period_frames,
                       FrameKinematics* consensus, int* wingbeats) {
  const int n = static_cast<int>(frames.size());
  *consensus = frames[i];
  if (wingbeats) *wingbeats = 0;
  if (!(period_frames > 4) || !frames[i].valid) return false;
  // Linear between valid consecutive frames a, a + 1.
  auto pair_at = [&](double x, int* a, double* t) {
    *a = static_cast<int>(std::floor(x));
    *t = x - *a;
    return *a >= 0 && *a + 1 < n && frames[*a].valid && frames[*a + 1].valid &&
           frames[*a + 1].frame == frames[*a].frame + 1;
  };
  // The same phase of another wingbeat near x0: the shift within ±2 frames (quarter steps)
  // that best matches both wings' φ over ±4 frames around i. Each wingbeat is searched from
  // the last one found, so the period's error does not add up.
  auto mismatch = [&](double x) {
    double sum = 0;
    int used = 0;
    for (int d = -4; d <= 4; ++d) {
      if (i + d < 0 || i + d >= n || !frames[i + d].valid ||
          frames[i + d].frame != frames[i].frame + d)
        continue;
      int a;
      double t;
      if (!pair_at(x + d, &a, &t)) continue;
      for (int w = 0; w < 2; ++w) {
        const double e = (1 - t) * frames[a].wings[w].phi + t * frames[a + 1].wings[w].phi -
                         frames[i + d].wings[w].phi;
        sum += e * e;
        ++used;
      }
    }
    return used >= 8 ? sum / used : std::numeric_limits<double>::infinity();
  };
  auto align = [&](double x0, double* found) {
    double best = std::numeric_limits<double>::infinity();
    for (double x = x0 - 2; x <= x0 + 2 + 1e-9; x += 0.25) {
      const double m = mismatch(x);
      if (m < best) {
        best = m;
        *found = x;
      }
    }
    if (!std::isfinite(best)) return false;
    // The parabola through the best step and its neighbours, to a fraction of a step.
    const double lo = mismatch(*found - 0.25), hi = mismatch(*found + 0.25);
    const double curvature = lo + hi - 2 * best;
    if (std::isfinite(lo) && std::isfinite(hi) && curvature > 0)
      *found += std::clamp(0.125 * (lo - hi) / curvature, -0.25, 0.25);
    return true;
  };
  std::vector<double> phases;
  for (int dir : {-1, 1}) {
    // A wingbeat with a gap (flagged frames) at this phase is stepped over. Six wingbeats each
    // way at most: the neighbours are what the frame should resemble (an insect's wingbeats
    // drift over a long recording), and the work per frame stays bounded.
    int steps = 0;
    for (double x = i + dir * period_frames, found = 0; x > -3 && x < n + 2 && steps < 6;
         x += dir * period_frames, ++steps) {
      if (!align(x, &found)) continue;
      // Aligned by the frames around it, the phase itself may fall on a gap or past either end
      // of the record: then it has nothing to interpolate (it once read past the frames' end).
      int a;
      double t;
      if (pair_at(found, &a, &t)) phases.push_back(found);
      x = found;
    }
  }
  if (phases.size() < 3) return false;
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  for (int w = 0; w < 2; ++w) {
    std::vector<double> phi, theta, psi, dm;
    for (double x : phases) {
      int a;
      double t;
      pair_at(x, &a, &t);  // true: checked above
      const WingFrame &wa = frames[a].wings[w], &wb = frames[a + 1].wings[w];
      phi.push_back((1 - t) * wa.phi + t * wb.phi);
      theta.push_back((1 - t) * wa.theta + t * wb.theta);
      const double psi_a = UnwrapNear(wa.psi, frames[i].wings[w].psi);
      psi.push_back((1 - t) * psi_a + t * UnwrapNear(wb.psi, psi_a));
      dm.push_back((1 - t) * wa.d_max_mm + t * wb.d_max_mm);
    }
    WingFrame& c = consensus->wings[w];
    c.phi = median(phi);
    c.theta = median(theta);
    c.psi = median(psi);
    c.d_max_mm = median(dm);
  }
  if (wingbeats) *wingbeats = static_cast<int>(phases.size());
  return true;
}

double WingbeatDeviationDeg(const FrameKinematics& f, const FrameKinematics& consensus) {
  double dev = 0;
  for (int w = 0; w < 2; ++w) {
    const WingFrame &a = f.wings[w], &b = consensus.wings[w];
    dev = std::max({dev, std::abs(a.phi - b.phi), std::abs(a.theta - b.theta),
                    std::abs(UnwrapNear(a.psi, b.psi) - b.psi)});
  }
  return RadToDeg(dev);
}

void FitBatch::ReconcileWingbeats(KinematicSeries* series, double period_frames,
                                  const Eigen::Vector3d& up, bool flag_ambiguous,
                                  const Progress& progress) {
  std::vector<FrameKinematics>& frames = series->frames;
  const double beta = series->beta_ref;
  const double threshold = options_.wingbeat_consistency_deg;
  // The period from the passes, else (the right wing's φ too broken to count wingbeats) from
  // the periodogram of what was fitted: the alignment absorbs its error.
  if (!(period_frames > 4)) {
    std::vector<double> t, phi;
    RightWingPhi(frames, &t, &phi);
    try {
      const WingbeatOptions wo;
      period_frames = series->frame_rate_hz /
                      DominantFrequency(t, phi, wo.min_frequency_hz, wo.max_frequency_hz);
    } catch (const Error&) {
      return;  // too little of φ to find a frequency
    }
  }
  // The frame's body stays as fitted (the consensus differs in the wings only): the passes'
  // body stage from scratch turned single frames' roll by 5–10° on the heavy rigs.
  FrameFitterOptions wings_only = fitter_.options();
  wings_only.fit_body = false;
  const FrameFitter fitter(fitter_.rig(), fitter_.morphology(), wings_only);
  for (size_t i = 0; i < frames.size(); ++i) {
    if (progress.StopRequested()) return;
    FrameKinematics& f = frames[i];
    FrameKinematics consensus;
    if (!WingbeatConsensus(frames, static_cast<int>(i), period_frames, &consensus) ||
        WingbeatDeviationDeg(f, consensus) <= threshold)
      continue;
    const ModelParameters own = ModelParameters::FromFrame(f, beta, up);
    const ModelParameters alt = ModelParameters::FromFrame(consensus, beta, up);
    const std::vector<Silhouette> wide = Silhouettes(f.frame, nullptr);
    FrameFitResult r_own, r_alt;
#pragma omp parallel sections num_threads(std::min(2, options_.threads))
    {
#pragma omp section
      r_own = fitter.Fit(wide, own, &own);
#pragma omp section
      r_alt = fitter.Fit(wide, alt, &alt);
    }
    if (!r_alt.flag.empty()) continue;
    if (r_alt.cost < r_own.cost &&
        MeanOverlap(r_alt) >= MeanOverlap(r_own) - options_.wingbeat_overlap_tolerance) {
      const double psi_ref[2] = {consensus.wings[0].psi, consensus.wings[1].psi};
      const BodyUncertainty body_sd = f.body_sd;  // not refitted, so its σ stands
      StoreFit(r_alt, beta, up, psi_ref, &f);
      f.body_sd = body_sd;
      ++reconciled_frames_;
    } else if (flag_ambiguous && WingsApart(r_alt.parameters, own, threshold) &&
               r_alt.cost < options_.ambiguity_cost_ratio * r_own.cost) {
      // Both explain the images: the one the other wingbeats agree with costs a little more.
      // The frame keeps its own fit, marked, rather than a silent choice between branches.
      f.flag = "ambiguous";
      f.valid = false;
      for (auto& w : f.wings) w.valid = false;
      ++ambiguous_frames_;
    }
  }
}

ModelParameters MirroredWing(const ModelParameters& p, int to, double beta,
                             const Eigen::Vector3d& up) {
  FrameKinematics f;
  p.ToFrame(beta, up, &f);
  const WingFrame& from = f.wings[1 - to];
  WingFrame& mirrored = f.wings[to];
  mirrored.phi = from.phi;
  mirrored.theta = from.theta;
  mirrored.psi = from.psi;
  mirrored.d_max_mm = from.d_max_mm;
  ModelParameters m = ModelParameters::FromFrame(f, beta, up);
  m.body_rotation = p.body_rotation;
  m.body_translation = p.body_translation;
  m.wing_rotation[1 - to] = p.wing_rotation[1 - to];
  m.wing_bend[1 - to] = p.wing_bend[1 - to];
  return m;
}

std::array<double, 7> ThirdDifferenceRow(int i, int n) {
  static constexpr double c[4] = {-1, 3, -3, 1};
  std::array<double, 7> row{};
  for (int j = std::max(0, i - 3); j <= std::min(i, n - 4); ++j)  // windows [j, j+3] holding i
    for (int k = j; k < j + 4; ++k) row[k - i + 3] += c[i - j] * c[k - j];
  return row;
}

std::vector<double> WingbeatMean(const std::vector<double>& y, const std::vector<int>& run_start,
                                 const std::vector<int>& run_length, int h) {
  std::vector<double> out = y;
  for (int i = 0; i < static_cast<int>(y.size()); ++i) {
    if (run_length[i] < 2 * h + 1) continue;
    const int lo = std::clamp(i - h, run_start[i], run_start[i] + run_length[i] - 1 - 2 * h);
    double ref = y[i];
    for (int k = lo; k <= lo + 2 * h && !std::isfinite(ref); ++k) ref = y[k];
    if (!std::isfinite(ref)) continue;
    double sum = 0;
    int n = 0;
    for (int k = lo; k <= lo + 2 * h; ++k)
      if (std::isfinite(y[k])) sum += std::remainder(y[k] - ref, 2 * kPi), ++n;
    out[i] = ref + sum / n;
  }
  return out;
}

namespace {

// Σ_k a_k q_k over quaternions taken on q_ref's side, normalised (the weights sum to 1 and
// the rotations are close: a chordal mean).
std::array<double, 4> WeightedQuaternion(const std::vector<std::pair<double, Eigen::Quaterniond>>& terms,
                                         const Eigen::Quaterniond& ref) {
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  for (const auto& [a, q] : terms) sum += a * (q.coeffs().dot(ref.coeffs()) < 0 ? -q.coeffs() : q.coeffs());
  if (sum.norm() < 1e-9) return {ref.x(), ref.y(), ref.z(), ref.w()};
  sum.normalize();
  return {sum[0], sum[1], sum[2], sum[3]};
}

// The conditional mean of sample i given its neighbours: −Σ_{k≠i} P_ik x_k / P_ii (`row`: P's
// row i, ThirdDifferenceRow).
ModelParameters TemporalPrior(const std::vector<ModelParameters>& x, int i,
                              const std::array<double, 7>& row) {
  ModelParameters prior = x[i];
  std::vector<std::pair<double, Eigen::Quaterniond>> body_q, wing_q[2];
  for (auto& v : prior.body_translation) v = 0;
  prior.wing_bend = {0, 0};
  for (int d = -3; d <= 3; ++d) {
    if (d == 0 || row[d + 3] == 0) continue;
    const double a = -row[d + 3] / row[3];
    const ModelParameters& xk = x[i + d];
    body_q.push_back({a, Quat(xk.body_rotation)});
    for (int c = 0; c < 3; ++c) prior.body_translation[c] += a * xk.body_translation[c];
    for (int w = 0; w < 2; ++w) {
      wing_q[w].push_back({a, Quat(xk.wing_rotation[w])});
      prior.wing_bend[w] += a * xk.wing_bend[w];
    }
  }
  prior.body_rotation = WeightedQuaternion(body_q, Quat(x[i].body_rotation));
  for (int w = 0; w < 2; ++w)
    prior.wing_rotation[w] = WeightedQuaternion(wing_q[w], Quat(x[i].wing_rotation[w]));
  return prior;
}

// The prior's body turned about its long axis to `roll` (yaw and body angle kept), about the
// ellipsoids' centroid, so the body's outline stays where the neighbours put it and only the
// hinges move.
void WithRoll(double roll, const Eigen::Vector3d& centroid_b, const Eigen::Vector3d& up,
              ModelParameters* p) {
  const Rigid3d pose = p->WorldFromBody();
  BodyAngles<double> a = BodyAnglesFromPose<double>(pose.RotationMatrix(), up);
  a.roll = roll;
  const Eigen::Quaterniond q(WorldFromBodyRotation<double>(a, up));
  const Eigen::Vector3d t = pose * centroid_b - q * centroid_b;
  p->body_rotation = {q.x(), q.y(), q.z(), q.w()};
  p->body_translation = {t.x(), t.y(), t.z()};
}
}  // namespace

namespace {
// What the temporal refinement's cached silhouettes widen the prior's roi by (px): a frame's
// prior moves by more than this only in the first sweeps.
constexpr int kCachedRoiMarginPx = 16;

size_t SilhouetteBytes(const Silhouette& s) {
  size_t bytes = 0;
  for (const cv::Mat* m : {&s.darkness, &s.body_sdf, &s.wing_sdf, &s.edge_darkness, &s.body_mask,
                           &s.wing_mask})
    bytes += m->total() * m->elemSize();
  return bytes;
}
}  // namespace

void FitBatch::RefineTemporally(KinematicSeries* series, double period_frames,
                                const Eigen::Vector3d& up, const Progress& progress) {
  const double beta = series->beta_ref;
  std::vector<FrameKinematics>& frames = series->frames;
  const int n = static_cast<int>(frames.size());
  // Runs of consecutive valid frames: the differences never reach across a gap.
  std::vector<int> run_start(n, -1), run_length(n, 0);
  for (int i = 0; i < n;) {
    if (!frames[i].valid) {
      ++i;
      continue;
    }
    int j = i;
    while (j + 1 < n && frames[j + 1].valid && frames[j + 1].frame == frames[j].frame + 1) ++j;
    for (int k = i; k <= j; ++k) {
      run_start[k] = i;
      run_length[k] = j - i + 1;
    }
    i = j + 1;
  }
  std::vector<ModelParameters> x(n);
  std::vector<std::array<double, 7>> rows(n);  // P's row of each frame in a run of ≥ 4
  for (int i = 0; i < n; ++i) {
    if (frames[i].valid) x[i] = ModelParameters::FromFrame(frames[i], beta, up);
    if (run_length[i] >= 4) rows[i] = ThirdDifferenceRow(i - run_start[i], run_length[i]);
  }
  // One fitter per prior strength: the conditional prior's scale is σ / √P_ii.
  // (Built here, before the parallel sweeps only look them up; P_ii is an integer.)
  std::map<int, std::unique_ptr<FrameFitter>> fitters;
  for (int i = 0; i < n; ++i) {
    if (run_length[i] < 4) continue;
    const int p_ii = static_cast<int>(rows[i][3]);
    auto& f = fitters[p_ii];
    if (f) continue;
    FrameFitterOptions o = fitter_.options();
    const double s = 1 / std::sqrt(static_cast<double>(p_ii));
    o.prior_wing_rotation_deg = options_.temporal_wing_rotation_deg * s;
    o.prior_bend_over_r = options_.temporal_bend_over_r * s;
    o.prior_body_rotation_deg = options_.temporal_body_rotation_deg * s;
    o.prior_body_translation_mm = options_.temporal_body_translation_mm * s;
    o.roll_from_wings_deg = options_.temporal_roll_from_wings_deg;
    o.wing_hidden_margin_px = options_.temporal_wing_hidden_margin_px;
    o.outline_min_span = options_.temporal_outline_min_span;
    o.body_hidden_margin_px = options_.temporal_body_hidden_margin_px;
    o.hide_outline_on_body_mask = options_.temporal_hide_outline_on_body_mask;
    o.membrane_edges_min_tip_distance_over_r =
        options_.temporal_membrane_edges_min_tip_distance_over_r;
    f = std::make_unique<FrameFitter>(fitter_.rig(), fitter_.morphology(), o);
  }
  // The roll averaged over one wingbeat, from the fits the refinement starts from.
  std::vector<double> roll_trend;
  const int half_window = static_cast<int>(std::floor(period_frames / 2));
  const Eigen::Vector3d centroid_b = fitter_.morphology().body.EllipsoidCentroid();
  if (options_.temporal_roll_over_wingbeat && half_window >= 3) {
    std::vector<double> roll(n, NAN);
    // Where the passes fitted the roll with the wings, only those frames' rolls: the others
    // (the clap) kept the outline's, which is biased.
    const bool passes_fit_roll = fitter_.options().roll_from_wings_deg > 0;
    for (int i = 0; i < n; ++i)
      if (frames[i].valid && (!passes_fit_roll || fitter_.RollFromWings(x[i])))
        roll[i] = BodyAnglesFromPose<double>(x[i].WorldFromBody().RotationMatrix(), up).roll;
    roll_trend = WingbeatMean(roll, run_start, run_length, half_window);
  }
  SilhouetteOptions refine_silhouette = options_.silhouette;
  refine_silhouette.edge_correction |= options_.temporal_edge_correction;
  // The exposure's smear of each outline point, from the neighbours' fits (OutlineSmear).
  std::vector<double> exposure_frames;  // shutter × frame rate per camera
  for (int c = 0; c < recording_->NumCameras(); ++c)
    exposure_frames.push_back(recording_->camera(c).shutter_s * recording_->camera(c).frame_rate_hz);
  const bool smear_on = options_.temporal_exposure_smear && refine_silhouette.edge_correction &&
                        *std::max_element(exposure_frames.begin(), exposure_frames.end()) > 0;
  auto exposure_smear = [&](int i) {
    OutlineSmear out;
    out.silhouette = refine_silhouette;
    const bool before = i > 0 && frames[i - 1].valid, after = i + 1 < n && frames[i + 1].valid;
    if (!before && !after) return out;
    const ModelParameters& a = before ? x[i - 1] : x[i];
    const ModelParameters& b = after ? x[i + 1] : x[i];
    const double steps = (before ? 1 : 0) + (after ? 1 : 0);  // frames between a and b
    for (int c = 0; c < recording_->NumCameras(); ++c) {
      const ProjectedModel pa = fitter_.Project(a, c), pb = fitter_.Project(b, c);
      std::array<std::vector<Eigen::Vector2d>, 2> view;
      for (int w = 0; w < 2; ++w)
        for (size_t k = 0; k < pa.wings[w].size(); ++k) {
          const cv::Point2f d = (pb.wings[w][k] - pa.wings[w][k]) * (exposure_frames[c] / steps);
          view[w].emplace_back(d.x, d.y);
        }
      out.per_view.push_back(std::move(view));
    }
    return out;
  };
  std::vector<char> changed(n, 0);
  // The guard compares with the overlap before any refinement, so it cannot creep sweep by sweep.
  std::vector<double> own_overlap(n, 0);
  for (int i = 0; i < n; ++i)
    for (double o : frames[i].overlap_per_view) own_overlap[i] += o / frames[i].overlap_per_view.size();
  const long total = static_cast<long>(options_.temporal_sweeps) * n;
  const double wing_length = fitter_.morphology().wing.WingLength();
  // How far each frame moved in the last sweep: either wing's rotation (deg), d_m / R.
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> moved_deg(n, inf), moved_bend(n, inf);
  refinement_sweeps_ = 0;
  // Each frame's silhouettes, kept from sweep to sweep. Making them (decoding the frames, the
  // darkness, the distance fields, the edge correction) cost 4.5× the refits themselves at
  // 896 × 488 (18.3 s against 4.1 s for 1751 refits, most of them of the clap's frames late in
  // the refinement). Made over the prior's roi widened by kCachedRoiMarginPx, they serve the
  // later sweeps while the prior's roi stays inside; up to `temporal_cache_mb` in all.
  const int num_cameras = recording_->NumCameras();
  std::vector<std::vector<Silhouette>> cached(n);
  size_t cached_bytes = 0;
  const size_t cache_cap = static_cast<size_t>(options_.temporal_cache_mb) << 20;
  refinement_silhouettes_ = 0;
  for (int sweep = 0; sweep < options_.temporal_sweeps; ++sweep) {
    // A frame is refitted while it or a frame sharing a Δ³ window with it still moves.
    std::vector<char> active(n, 0);
    int n_active = 0;
    for (int i = 0; i < n; ++i) {
      for (int d = -3; d <= 3 && !active[i]; ++d)
        active[i] = i + d >= 0 && i + d < n &&
                    (moved_deg[i + d] > options_.temporal_tolerance_deg ||
                     moved_bend[i + d] > options_.temporal_tolerance_bend_over_r);
      n_active += active[i];
    }
    if (n_active == 0) break;
    ++refinement_sweeps_;
    std::fill(moved_deg.begin(), moved_deg.end(), 0.0);
    std::fill(moved_bend.begin(), moved_bend.end(), 0.0);
    // Four colours: frames 4 apart share no Δ³ window, so one colour's frames are independent.
    for (int colour = 0; colour < 4; ++colour) {
      if (progress.StopRequested()) return;  // the series as it stands is consistent
      std::vector<int> todo;
      for (int i = colour; i < n; i += 4)
        if (run_length[i] >= 4 && active[i]) todo.push_back(i);
      // A chunk at a time: the priors and silhouettes serially (the frame sources decode in
      // order), the fits in parallel, the results stored serially.
      const int chunk = 4 * options_.threads;
      for (size_t c0 = 0; c0 < todo.size(); c0 += chunk) {
        const int m = static_cast<int>(std::min(todo.size() - c0, static_cast<size_t>(chunk)));
        std::vector<ModelParameters> priors(m);
        std::vector<std::vector<Silhouette>> views(m);
        std::vector<OutlineSmear> smears(m);
        // Frames whose cached silhouettes do not cover the prior's roi are read here, their
        // views made below, in parallel over frames and cameras. (The widened roi leaves the
        // fits as they were on the sample, at 416 × 320 and 896 × 488; on one heavy rig a few
        // clap frames moved, ψ 2.004° → 1.95° RMS.)
        std::vector<int> misses;
        std::vector<std::vector<cv::Mat>> images(m);
        std::vector<std::vector<cv::Rect>> rois(m);
        std::vector<char> covered(m, 0);
#pragma omp parallel for num_threads(options_.threads) schedule(dynamic)
        for (int t = 0; t < m; ++t) {
          const int i = todo[c0 + t];
          priors[t] = TemporalPrior(x, i, rows[i]);
          if (!roll_trend.empty() && std::isfinite(roll_trend[i]))
            WithRoll(roll_trend[i], centroid_b, up, &priors[t]);
          if (smear_on) smears[t] = exposure_smear(i);
          bool inside = static_cast<int>(cached[i].size()) == num_cameras;
          for (int c = 0; c < num_cameras && inside; ++c) {
            const cv::Rect need = fitter_.RoiFor(priors[t], c);
            inside = (need & cached[i][c].roi) == need;
          }
          covered[t] = inside;
        }
        for (int t = 0; t < m; ++t) {
          const int i = todo[c0 + t];
          if (covered[t]) {
            views[t] = cached[i];
            continue;
          }
          misses.push_back(t);
          ++refinement_silhouettes_;
          images[t] = ReadFrames(frames[i].frame);
          for (int c = 0; c < num_cameras; ++c) {
            cv::Rect roi = fitter_.RoiFor(priors[t], c);
            if (roi.empty()) roi = cv::Rect(0, 0, 1, 1);
            const int g = kCachedRoiMarginPx;
            roi = cv::Rect(roi.x - g, roi.y - g, roi.width + 2 * g, roi.height + 2 * g) &
                  cv::Rect(0, 0, images[t][c].cols, images[t][c].rows);
            rois[t].push_back(roi);
          }
          views[t].resize(num_cameras);
        }
        const int jobs = static_cast<int>(misses.size()) * num_cameras;
#pragma omp parallel for num_threads(options_.threads) schedule(dynamic)
        for (int j = 0; j < jobs; ++j) {
          const int t = misses[j / num_cameras], c = j % num_cameras;
          views[t][c] = MakeSilhouette(images[t][c], backgrounds_[c], refine_silhouette, rois[t][c]);
        }
        for (int t : misses) UseStillBodies(frames[todo[c0 + t]].frame, false, &views[t]);
        for (int t : misses) {
          const int i = todo[c0 + t];
          size_t bytes = 0;
          for (const Silhouette& v : views[t]) bytes += SilhouetteBytes(v);
          size_t old_bytes = 0;
          for (const Silhouette& v : cached[i]) old_bytes += SilhouetteBytes(v);
          if (cached_bytes - old_bytes + bytes <= cache_cap) {
            cached[i] = views[t];
            cached_bytes += bytes - old_bytes;
          }
          images[t].clear();
        }
        std::vector<FrameFitResult> results(m);
#pragma omp parallel for num_threads(options_.threads) schedule(dynamic)
        for (int t = 0; t < m; ++t) {
          const int i = todo[c0 + t];
          const ModelParameters& prior = priors[t];
          const OutlineSmear* smear = smears[t].per_view.empty() ? nullptr : &smears[t];
          const FrameFitter& fitter = *fitters.at(static_cast<int>(rows[i][3]));
          // From the frame's own fit and, where a wing is more than a few degrees from it, from
          // the neighbours' interpolation (close starts reach the same minimum); the lower
          // joint cost wins (both carry the same prior).
          FrameFitResult best = fitter.Fit(views[t], x[i], &prior, smear);
          if (WingsApart(x[i], prior, kTemporalSecondStartDeg)) {
            const FrameFitResult other = fitter.Fit(views[t], prior, &prior, smear);
            if (other.flag.empty() && (!best.flag.empty() || other.cost + other.body_cost <
                                                                 best.cost + best.body_cost))
              best = other;
          }
          results[t] = std::move(best);
        }
        for (int t = 0; t < m; ++t) {
          const int i = todo[c0 + t];
          const FrameFitResult& best = results[t];
          if (!best.flag.empty()) continue;  // keep the frame as it was
          // A frame the neighbours pull away from its silhouettes (they are on a wrong branch
          // there) keeps its own fit: the prior must not spread a tracking error.
          if (MeanOverlap(best) < own_overlap[i] - kTemporalOverlapGuard) continue;
          for (int w = 0; w < 2; ++w) {
            const double turn = RotationAngle(x[i].WorldFromWing(w), best.parameters.WorldFromWing(w));
            const double bend = std::abs(best.parameters.wing_bend[w] - x[i].wing_bend[w]);
            moved_deg[i] = std::max(moved_deg[i], RadToDeg(turn));
            moved_bend[i] = std::max(moved_bend[i], bend / wing_length);
          }
          x[i] = best.parameters;
          FrameKinematics& f = frames[i];
          const double psi_ref[2] = {f.wings[0].psi, f.wings[1].psi};
          StoreFit(best, beta, up, psi_ref, &f);
          changed[i] = 1;
        }
      }
      progress.Report(static_cast<long>(sweep) * n + std::min(n, (colour + 1) * n / 4), total,
                      "temporal refinement");
    }
  }
  progress.Report(total, total, "temporal refinement");  // converged before the last sweep
  refined_frames_ = 0;
  for (char c : changed) refined_frames_ += c;
}

}  // namespace wingbeat::fitting
