#include "fitting/results_file.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat::fitting {
namespace {

nlohmann::json ParamsJson(const ModelParameters& p) {
  nlohmann::json j = nlohmann::json::array();
  for (double v : p.body_rotation) j.push_back(v);
  for (double v : p.body_translation) j.push_back(v);
  for (const auto& q : p.wing_rotation)
    for (double v : q) j.push_back(v);
  for (double v : p.wing_bend) j.push_back(v);
  // γ (fold_stage.h), which the prediction carries, where a wing is folded.
  if (p.wing_fold[0] != 0 || p.wing_fold[1] != 0)
    for (double v : p.wing_fold) j.push_back(v);
  return j;
}

ModelParameters ParamsFromJson(const nlohmann::json& j, const std::string& origin) {
  if (!j.is_array() || (j.size() != 17 && j.size() != 19) ||
      !std::all_of(j.begin(), j.end(), [](const auto& v) { return v.is_number(); }))
    throw MakeError(origin, ": resume state: a model is not 17 or 19 numbers (with γ)");
  ModelParameters p;
  size_t i = 0;
  for (double& v : p.body_rotation) v = j[i++].get<double>();
  for (double& v : p.body_translation) v = j[i++].get<double>();
  for (auto& q : p.wing_rotation)
    for (double& v : q) v = j[i++].get<double>();
  for (double& v : p.wing_bend) v = j[i++].get<double>();
  if (j.size() == 19)
    for (double& v : p.wing_fold) v = j[i++].get<double>();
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
    out.push_back(
        {{"frame", f.frame},
         {"time_s", Exact(f.time_s)},
         {"valid", f.valid},
         {"flag", f.flag},
         {"cost", Exact(f.cost)},
         {"body",
          {Exact(q.w()), Exact(q.x()), Exact(q.y()), Exact(q.z()), Exact(t.x()), Exact(t.y()),
           Exact(t.z())}},
         {"body_sd",
          {Exact(b.translation_mm.x()), Exact(b.translation_mm.y()), Exact(b.translation_mm.z()),
           Exact(b.yaw), Exact(b.body_angle), Exact(b.roll)}},
         {"wings", wings},
         {"overlap", overlap}});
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
  for (const auto& p : st.track.history) h.push_back(ParamsJson(p));
  return {{"first", st.first},
          {"frames", st.frames},
          {"forward_done", st.done},
          {"complete", st.complete},
          {"second_attempt", st.second_attempt},
          {"history", h},
          {"recent_overlap",
           std::vector<double>(st.track.recent_overlap.begin(), st.track.recent_overlap.end())},
          {"period_frames", st.period_frames},
          {"last_cost", st.track.last_cost},
          {"last_iou", st.track.last_iou},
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
    for (const auto& h : j.at("history")) st.track.history.push_back(ParamsFromJson(h, origin));
    for (const auto& v : j.at("recent_overlap")) st.track.recent_overlap.push_back(v.get<double>());
    st.period_frames = j.at("period_frames").get<double>();
    st.track.last_cost = j.at("last_cost").get<double>();
    st.track.last_iou = j.at("last_iou").get<double>();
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
    throw MakeError(origin,
                    ": --resume: the file records no inputs (not written by a resumable "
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
    throw MakeError(origin, ": --resume refused: the results were fitted from other inputs", diff,
                    paths, " (fit again with --force, or to another output)");
}

}  // namespace

ResultsFile::ResultsFile(std::filesystem::path output, std::map<std::string, std::string> inputs)
    : output_(std::move(output)), inputs_(std::move(inputs)) {}

bool ResultsFile::InSecondAttempt(const std::filesystem::path& output) {
  if (!std::filesystem::exists(output)) return false;
  const nlohmann::json file = ReadJsonFile(output);
  return file.contains("resume") && file.at("resume").is_object() &&
         file.at("resume").value("second_attempt", false);
}

ForwardState ResultsFile::Resume(const std::optional<int>& first_frame, KinematicSeries* series) {
  nlohmann::json file = ReadJsonFile(output_);
  CheckResumeInputs(file, inputs_, output_.string());
  if (!file.contains("resume"))
    throw MakeError(output_.string(),
                    ": --resume: the file holds no resume state (not written by "
                    "a resumable run of this version); fit again with --force");
  const ForwardState st = StateFromJson(file.at("resume"), output_.string());
  if (first_frame && *first_frame != st.first)
    throw MakeError(output_.string(), ": --resume: the interrupted run started at frame ", st.first,
                    ", not --first ", *first_frame,
                    "; resume without --first, or fit again with --force");
  *series = KinematicSeries::FromJson(file, output_.string());
  if (st.complete) return st;
  try {
    series->frames = FramesExactFromJson(file.at("resume").at("frames_exact"));
  } catch (const nlohmann::json::exception& e) {
    throw MakeError(output_.string(), ": field 'resume.frames_exact' is not a list of frames (",
                    e.what(), ")");
  }
  if (series->frames.size() != st.frames)
    throw MakeError(output_.string(), ": resume state: ", st.frames, " frames, but ",
                    series->frames.size(), " in 'resume.frames_exact'");
  checkpoint_ = std::move(file);
  return st;
}

void ResultsFile::Start(const ForwardState& state) {
  checkpoint_ = nlohmann::json();
  if (!inputs_.empty()) checkpoint_["inputs"] = inputs_;
  checkpoint_["resume"] = StateJson(state);
  checkpoint_["resume"]["frames_exact"] = nlohmann::json::array();
}

void ResultsFile::Checkpoint(const KinematicSeries& series, const ForwardState& state) {
  checkpoint_ = Write(series, state);
}

void ResultsFile::WriteStopped(const KinematicSeries& series) const {
  nlohmann::json j = series.ToJson();
  if (checkpoint_.contains("inputs")) j["inputs"] = checkpoint_.at("inputs");
  j["resume"] = checkpoint_.at("resume");
  WriteJsonFile(output_, j);
}

void ResultsFile::WriteFinal(const KinematicSeries& series, ForwardState state) const {
  state.complete = true;
  Write(series, state);
  std::filesystem::path csv = output_;
  csv.replace_extension(".csv");
  series.SaveCsv(csv);
}

nlohmann::json ResultsFile::Write(const KinematicSeries& series, const ForwardState& st) const {
  nlohmann::json j = series.ToJson();
  if (!inputs_.empty()) j["inputs"] = inputs_;
  j["resume"] = StateJson(st);
  if (!st.complete) j["resume"]["frames_exact"] = FramesExactJson(series.frames);
  WriteJsonFile(output_, j);
  return j;
}

}  // namespace wingbeat::fitting
