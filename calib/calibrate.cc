#include "calib/calibrate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <queue>
#include <sstream>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/conventions.h"
#include "calib/board_frame.h"
#include "calib/triangulation.h"
#include "core/error.h"
#include "core/json_io.h"

namespace wingbeat {

// ---------------------------------------------------------------------------------------------
// Manifest and detection

CalibrationInput CalibrationInput::LoadManifest(const std::filesystem::path& path) {
  const nlohmann::json j = ReadJsonFile(path);
  const std::string o = path.string();
  CalibrationInput in;
  in.origin = o;
  if (j.contains("format") && j["format"] != "wingbeat-calibration-images")
    throw MakeError(o, ": format must be 'wingbeat-calibration-images'");
  in.target = TargetSpec::FromJson(RequireField(j, "target", o), o + ": target");
  const auto& cams = RequireField(j, "cameras", o);
  if (!cams.is_array() || cams.empty()) throw MakeError(o, ": 'cameras' must be a non-empty array");
  for (size_t i = 0; i < cams.size(); ++i) {
    const std::string co = o + ": cameras[" + std::to_string(i) + "]";
    CameraInfo c;
    c.name = RequireString(cams[i], "name", co);
    c.folder = cams[i].contains("folder") ? RequireString(cams[i], "folder", co) : c.name;
    c.nominal_focal_px = RequireNumber(cams[i], "nominal_focal_px", co + " ('" + c.name + "')");
    if (!(c.nominal_focal_px > 0))
      throw MakeError(co, " ('", c.name, "'): nominal_focal_px must be positive");
    for (const auto& other : in.cameras)
      if (other.name == c.name) throw MakeError(co, ": camera name '", c.name, "' repeated");
    in.cameras.push_back(c);
  }
  const auto& poses = RequireField(j, "poses", o);
  if (!poses.is_array() || poses.empty()) throw MakeError(o, ": 'poses' must be a non-empty array");
  for (const auto& p : poses) {
    if (!p.is_string()) throw MakeError(o, ": 'poses' must hold image file names");
    in.poses.push_back(p.get<std::string>());
  }
  if (j.contains("gravity")) {
    const auto& g = j["gravity"];
    in.gravity_frame = g.contains("frame") ? RequireString(g, "frame", o + ": gravity") : "target";
    in.gravity = RequireVector3(g, "direction", o + ": gravity");
    if (!(in.gravity.norm() > 0)) throw MakeError(o, ": gravity.direction must be non-zero");
    bool known = in.gravity_frame == "target";
    for (const auto& c : in.cameras) known = known || c.name == in.gravity_frame;
    if (!known)
      throw MakeError(o, ": gravity.frame '", in.gravity_frame,
                      "' is neither 'target' nor a camera name");
  }
  return in;
}

CalibrationInput DetectCalibrationImages(const std::filesystem::path& manifest_path,
                                         const CalibrationOptions& options,
                                         const Progress& progress) {
  CalibrationInput in = CalibrationInput::LoadManifest(manifest_path);
  const int nc = static_cast<int>(in.cameras.size()), np = static_cast<int>(in.poses.size());
  in.status.assign(nc, std::vector<ViewStatus>(np, ViewStatus::kMissing));
  std::vector<std::optional<TargetDetection>> found(nc * np);
  std::vector<cv::Size> sizes(nc * np);
  std::vector<std::string> read_errors(nc * np);
  const long total = static_cast<long>(nc) * np;
  long done = 0;
  progress.Report(0, total, "detecting");
#pragma omp parallel for schedule(dynamic)
  for (long k = 0; k < total; ++k) {
    const int c = static_cast<int>(k / np), p = static_cast<int>(k % np);
    const std::filesystem::path file =
        ResolveRelative(manifest_path, in.cameras[c].folder + "/" + in.poses[p]);
    if (std::filesystem::exists(file)) {
      const cv::Mat img = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
      if (img.empty()) {
        read_errors[k] = file.string() + ": cannot read image";
      } else {
        sizes[k] = img.size();
        found[k] = DetectTargetLabelled(img, in.target, options.detection);
        in.status[c][p] = found[k] ? ViewStatus::kDetected : ViewStatus::kNotFound;
      }
    }
#pragma omp critical
    progress.Report(++done, total, "detecting");
  }
  for (const auto& e : read_errors)
    if (!e.empty()) throw Error(e);
  int detected = 0, present = 0;
  for (int c = 0; c < nc; ++c) {
    for (int p = 0; p < np; ++p) {
      const long k = static_cast<long>(c) * np + p;
      if (in.status[c][p] == ViewStatus::kMissing) continue;
      ++present;
      auto& cam = in.cameras[c];
      if (cam.width == 0) {
        cam.width = sizes[k].width;
        cam.height = sizes[k].height;
      } else if (cam.width != sizes[k].width || cam.height != sizes[k].height) {
        throw MakeError(manifest_path.string(), ": camera '", cam.name, "': image ", in.poses[p],
                        " is ", sizes[k].width, "x", sizes[k].height, ", earlier images are ",
                        cam.width, "x", cam.height);
      }
      if (found[k]) {
        ++detected;
        TargetObservation ob{c, p, found[k]->points, {}};
        ob.labels_from_colours = found[k]->labels_from_colours;
        in.observations.push_back(ob);
      }
    }
  }
  if (present == 0)
    throw MakeError(manifest_path.string(),
                    ": none of the pose images exist (expected e.g. ",
                    ResolveRelative(manifest_path, in.cameras[0].folder + "/" + in.poses[0]).string(),
                    ")");
  if (detected == 0)
    throw MakeError(manifest_path.string(), ": the target (", in.target.TypeName(), " ",
                    in.target.rows, " rows x ", in.target.cols,
                    " cols) was not found in any of the ", present,
                    " images: the target spec does not match the images (for a chessboard, "
                    "rows/cols count inner corners)");
  return in;
}

void CalibrationOptions::Check() const {
  if (reference_pose < -1) throw MakeError("calibrate: reference pose must be >= 0");
  if (focal_prior_sigma_rel < 0 || focal_prior_sigma_rel > 1)
    throw MakeError("calibrate: focal prior sigma (relative) must be in [0, 1]");
  if (!(loss_scale_px > 0)) throw MakeError("calibrate: loss scale must be positive");
  if (outlier_rounds < 0) throw MakeError("calibrate: outlier rounds must be >= 0");
  if (!(outlier_threshold_sigma > 0)) throw MakeError("calibrate: outlier threshold must be > 0");
  if (num_threads < 1) throw MakeError("calibrate: num_threads must be >= 1");
}

// ---------------------------------------------------------------------------------------------
// Initialisation

namespace {

struct Candidate {
  int sym = 0;       // symmetry element applied to the detection's labels
  Rigid3d cam_from_target;
  double rms = 0;
};

std::vector<Candidate> PnpCandidates(const TargetSpec& target, const TargetObservation& o,
                                     const CalibrationInput::CameraInfo& cam, bool identity_only) {
  const auto model = target.ModelPoints();
  const auto syms = target.Symmetries();
  std::vector<cv::Point3d> obj;
  for (const auto& m : model) obj.emplace_back(m.x(), m.y(), m.z());
  const cv::Matx33d k(cam.nominal_focal_px, 0, 0.5 * (cam.width - 1), 0, cam.nominal_focal_px,
                      0.5 * (cam.height - 1), 0, 0, 1);
  std::vector<Candidate> out;
  for (size_t s = 0; s < (identity_only ? 1 : syms.size()); ++s) {
    std::vector<cv::Point2d> img;
    for (int i = 0; i < target.NumPoints(); ++i)
      img.emplace_back(o.points[syms[s][i]].x(), o.points[syms[s][i]].y());
    std::vector<cv::Mat> rvecs, tvecs;
    cv::Mat errs;
    try {
      cv::solvePnPGeneric(obj, img, k, cv::noArray(), rvecs, tvecs, false, cv::SOLVEPNP_IPPE,
                          cv::noArray(), cv::noArray(), errs);
    } catch (const cv::Exception&) {
      continue;
    }
    for (size_t i = 0; i < rvecs.size(); ++i) {
      cv::Mat rm;
      cv::Rodrigues(rvecs[i], rm);
      Eigen::Matrix3d r;
      cv::cv2eigen(rm, r);
      Eigen::Vector3d t;
      cv::cv2eigen(tvecs[i], t);
      if (t.z() <= 0) continue;
      Candidate c;
      c.sym = static_cast<int>(s);
      c.cam_from_target = Rigid3d(Eigen::Quaterniond(r).normalized(), t);
      c.rms = errs.empty() ? 0.0 : errs.at<double>(static_cast<int>(i));
      out.push_back(c);
    }
  }
  // Keep the near-ambiguous ones only.
  double best = std::numeric_limits<double>::infinity();
  for (const auto& c : out) best = std::min(best, c.rms);
  std::vector<Candidate> kept;
  for (const auto& c : out)
    if (c.rms <= 3 * best + 2.0) kept.push_back(c);
  return kept;
}

double AngleDeg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return RadToDeg(a.angularDistance(b));
}

struct PairEstimate {
  int a = 0, b = 0;
  int support = 0;        // shared poses agreeing
  int shared = 0;
  bool ambiguous = false;
  Rigid3d b_from_a;
};

Eigen::Quaterniond MeanRotation(const std::vector<Eigen::Quaterniond>& qs) {
  Eigen::Vector4d acc = Eigen::Vector4d::Zero();
  for (const auto& q : qs) {
    Eigen::Vector4d v = q.coeffs();
    if (v.dot(qs.front().coeffs()) < 0) v = -v;
    acc += v;
  }
  Eigen::Quaterniond m;
  m.coeffs() = acc.normalized();
  return m;
}

constexpr double kAgreeDeg = 2.0;

// Whether relabelling a view by `perm` (chosen by the rig) contradicts the colours that it and its
// pose's anchor view were labelled by: the §1a labels of two views of one pose differ by the
// identity (seen from the same side) or by the mirror that keeps the dark corner (seen from the
// other side, through the glass), both of which keep the origin's colour.
bool ColoursDisagree(const TargetSpec& target, const TargetObservation& anchor,
                     const TargetObservation& view, const std::vector<int>& perm) {
  return anchor.labels_from_colours && view.labels_from_colours &&
         !ClassifySymmetry(target, perm).keeps_origin_colour;
}

// Whether the reference pose's anchor view (its first camera in manifest order) was labelled by
// the board's colours.
bool ReferenceLabelsFromColours(const std::vector<TargetObservation>& obs, int reference_pose) {
  const TargetObservation* anchor = nullptr;
  for (const auto& o : obs)
    if (o.pose == reference_pose && (!anchor || o.camera < anchor->camera)) anchor = &o;
  return anchor && anchor->labels_from_colours;
}

// The rig's first estimate from per-view PnP: pairwise relative poses by consensus over the
// shared target poses, chained along a maximum-support spanning tree, then every pose's views
// relabelled to agree with the rig.
class RigInitializer {
 public:
  RigInitializer(const CalibrationInput& input, std::vector<TargetObservation>* observations,
                 std::vector<std::string>* warnings)
      : input_(input), obs_(*observations), warnings_(warnings),
        syms_(input.target.Symmetries()), nc_(static_cast<int>(input.cameras.size())),
        np_(static_cast<int>(input.poses.size())) {}

  RigState Run(int reference_pose) {
    IndexObservations();
    FindPnpCandidates();
    std::vector<PairEstimate> pairs;
    for (int a = 0; a < nc_; ++a)
      for (int b = a + 1; b < nc_; ++b) {
        PairEstimate pe;
        if (EstimatePair(a, b, &pe)) pairs.push_back(pe);
      }
    ChainCameras(pairs);
    RigState state;
    state.world_from_target.assign(np_, Rigid3d());
    state.pose_active.assign(np_, false);
    root_from_target_.assign(np_, Rigid3d());
    drop_.assign(obs_.size(), false);
    for (int p = 0; p < np_; ++p) state.pose_active[p] = PlacePose(p);
    DropDisagreeingViews();
    return Finish(reference_pose, std::move(state));
  }

 private:
  struct Hyp {
    Rigid3d b_from_a;
    int pose;
  };

  // Anchor camera per pose: the first camera in manifest order that saw it.
  void IndexObservations() {
    anchor_.assign(np_, nc_);
    obs_index_.assign(nc_, std::vector<int>(np_, -1));
    for (size_t k = 0; k < obs_.size(); ++k) {
      obs_index_[obs_[k].camera][obs_[k].pose] = static_cast<int>(k);
      anchor_[obs_[k].pose] = std::min(anchor_[obs_[k].pose], obs_[k].camera);
    }
  }

  void FindPnpCandidates() {
    cands_.assign(obs_.size(), {});
    cands_id_.assign(obs_.size(), {});
    for (size_t k = 0; k < obs_.size(); ++k) {
      cands_[k] = PnpCandidates(input_.target, obs_[k], input_.cameras[obs_[k].camera], false);
      for (const auto& c : cands_[k])
        if (c.sym == 0) cands_id_[k].push_back(c);
    }
  }

  // Hypotheses b_from_a from every combination in every shared pose (a: identity labels).
  std::vector<std::vector<Hyp>> PairHypotheses(int a, int b, const std::vector<int>& shared) const {
    std::vector<std::vector<Hyp>> per_pose(shared.size());
    for (size_t s = 0; s < shared.size(); ++s) {
      const int ka = obs_index_[a][shared[s]], kb = obs_index_[b][shared[s]];
      for (const auto& ca : cands_id_[ka])
        for (const auto& cb : cands_[kb])
          per_pose[s].push_back({cb.cam_from_target * ca.cam_from_target.Inverse(), shared[s]});
    }
    return per_pose;
  }

  // The relative pose of cameras a and b most shared poses agree with (within kAgreeDeg),
  // averaged over the closest combination of every agreeing pose. False: no shared pose.
  bool EstimatePair(int a, int b, PairEstimate* pe) const {
    std::vector<int> shared;
    for (int p = 0; p < np_; ++p)
      if (obs_index_[a][p] >= 0 && obs_index_[b][p] >= 0) shared.push_back(p);
    if (shared.empty()) return false;
    const std::vector<std::vector<Hyp>> per_pose = PairHypotheses(a, b, shared);
    int best_support = -1;
    double best_cost = 0;
    Rigid3d best;
    for (const auto& hyps : per_pose)
      for (const auto& h : hyps) {
        int support = 0;
        double cost = 0;
        for (const auto& other : per_pose) {
          double m = 1e9;
          for (const auto& o2 : other)
            m = std::min(m, AngleDeg(h.b_from_a.rotation, o2.b_from_a.rotation));
          if (m < kAgreeDeg) ++support, cost += m;
        }
        if (support > best_support || (support == best_support && cost < best_cost))
          best_support = support, best_cost = cost, best = h.b_from_a;
      }
    std::vector<Eigen::Quaterniond> qs;
    Eigen::Vector3d tsum = Eigen::Vector3d::Zero();
    for (const auto& hyps : per_pose) {
      const Hyp* closest = nullptr;
      double m = 1e9;
      for (const auto& h : hyps) {
        const double d = AngleDeg(best.rotation, h.b_from_a.rotation);
        if (d < m) m = d, closest = &h;
      }
      if (closest && m < kAgreeDeg) {
        qs.push_back(closest->b_from_a.rotation);
        tsum += closest->b_from_a.translation;
      }
    }
    pe->a = a;
    pe->b = b;
    pe->support = best_support;
    pe->shared = static_cast<int>(shared.size());
    pe->b_from_a = Rigid3d(MeanRotation(qs), tsum / static_cast<double>(qs.size()));
    pe->ambiguous = best_support < 2;
    return true;
  }

  // Maximum-support spanning tree from camera 0 (Prim); every camera must be reached.
  void ChainCameras(const std::vector<PairEstimate>& pairs) {
    cam_from_root_.assign(nc_, Rigid3d());
    std::vector<bool> done(nc_, false);
    done[0] = true;
    int num_done = 1;
    while (num_done < nc_) {
      const PairEstimate* best = nullptr;
      for (const auto& pe : pairs) {
        if (done[pe.a] == done[pe.b]) continue;
        if (!best || pe.support > best->support ||
            (pe.support == best->support && pe.shared > best->shared))
          best = &pe;
      }
      if (!best) break;
      if (done[best->a]) {
        cam_from_root_[best->b] = best->b_from_a * cam_from_root_[best->a];
        done[best->b] = true;
      } else {
        cam_from_root_[best->a] = best->b_from_a.Inverse() * cam_from_root_[best->b];
        done[best->a] = true;
      }
      if (best->ambiguous && warnings_)
        warnings_->push_back("cameras '" + input_.cameras[best->a].name + "' and '" +
                             input_.cameras[best->b].name +
                             "' are linked through a single shared pose: their relative pose and "
                             "the target's 180-degree labelling cannot be cross-checked; add "
                             "poses seen by both");
      ++num_done;
    }
    if (num_done < nc_) ThrowUnconnected(done);
  }

  [[noreturn]] void ThrowUnconnected(const std::vector<bool>& done) const {
    std::string linked, unlinked;
    for (int c = 0; c < nc_; ++c) {
      std::string& list = done[c] ? linked : unlinked;
      list += (list.empty() ? "'" : ", '") + input_.cameras[c].name + "'";
    }
    throw MakeError(input_.origin, ": the pose graph does not connect all cameras: camera(s) ",
                    unlinked, " share no detected target pose with camera(s) ", linked,
                    ". Each camera needs at least one pose (better several) in which the target "
                    "is detected by it and by another camera.");
  }

  // For each identity candidate of pose p's anchor view, the other views' candidates closest to
  // it through the rig (nullptr: none within 5°); the anchor candidate with the least total
  // disagreement wins (ties broken by its PnP fit).
  using Choice = std::vector<std::pair<int, const Candidate*>>;
  Rigid3d ChooseAnchorCandidate(int p, Choice* best_choice) const {
    const int ka = obs_index_[anchor_[p]][p];
    const Rigid3d root_from_a = cam_from_root_[anchor_[p]].Inverse();
    double best_total = std::numeric_limits<double>::infinity();
    Rigid3d best_pose;
    for (const auto& ca : cands_id_[ka]) {
      const Rigid3d rt = root_from_a * ca.cam_from_target;
      double total = ca.rms * 1e-3;
      Choice choice;
      for (int c = 0; c < nc_; ++c) {
        const int kb = obs_index_[c][p];
        if (kb < 0 || c == anchor_[p]) continue;
        const Candidate* bc = nullptr;
        double m = 1e9;
        for (const auto& cb : cands_[kb]) {
          const double d =
              AngleDeg((cam_from_root_[c].Inverse() * cb.cam_from_target).rotation, rt.rotation);
          if (d < m) m = d, bc = &cb;
        }
        total += std::min(m, 30.0);
        choice.emplace_back(kb, m < 5.0 ? bc : nullptr);
      }
      if (total < best_total) best_total = total, *best_choice = choice, best_pose = rt;
    }
    return best_pose;
  }

  // Pose p in the root frame, its views relabelled to agree with the rig; views that disagree
  // by more than 5° are dropped. False: the pose has no usable view.
  bool PlacePose(int p) {
    if (anchor_[p] >= nc_) return false;
    const int ka = obs_index_[anchor_[p]][p];
    Choice best_choice;
    const Rigid3d best_pose = ChooseAnchorCandidate(p, &best_choice);
    if (cands_id_[ka].empty()) {
      drop_[ka] = true;
      return false;
    }
    std::vector<Eigen::Quaterniond> qs{best_pose.rotation};
    Eigen::Vector3d tsum = best_pose.translation;
    for (const auto& [kb, bc] : best_choice) {
      if (!bc) {
        drop_[kb] = true;
        if (warnings_)
          warnings_->push_back("pose '" + input_.poses[p] + "' in camera '" +
                               input_.cameras[obs_[kb].camera].name +
                               "': its view disagrees with the rig by more than 5 degrees; skipped");
        continue;
      }
      Relabel(p, ka, kb, *bc);
      const Rigid3d rt = cam_from_root_[obs_[kb].camera].Inverse() * bc->cam_from_target;
      qs.push_back(rt.rotation);
      tsum += rt.translation;
    }
    root_from_target_[p] = Rigid3d(MeanRotation(qs), tsum / static_cast<double>(qs.size()));
    return true;
  }

  // New label i of view kb is the detection's point syms[sym][i].
  void Relabel(int p, int ka, int kb, const Candidate& bc) {
    std::vector<Eigen::Vector2d> relabelled(obs_[kb].points.size());
    for (size_t i = 0; i < relabelled.size(); ++i)
      relabelled[i] = obs_[kb].points[syms_[bc.sym][i]];
    obs_[kb].points = relabelled;
    if (warnings_ && ColoursDisagree(input_.target, obs_[ka], obs_[kb], syms_[bc.sym]))
      warnings_->push_back("pose '" + input_.poses[p] + "': camera '" +
                           input_.cameras[obs_[kb].camera].name + "' reads the board's colours "
                           "differently from camera '" + input_.cameras[anchor_[p]].name +
                           "' (a misread corner colour); its labels follow the rig");
  }

  void DropDisagreeingViews() {
    std::vector<TargetObservation> kept;
    for (size_t k = 0; k < obs_.size(); ++k)
      if (!drop_[k]) kept.push_back(obs_[k]);
    obs_ = kept;
  }

  // The world is the reference pose's target frame; the cameras start as pinholes at the
  // nominal focal length and the image centre.
  RigState Finish(int reference_pose, RigState state) const {
    if (!state.pose_active[reference_pose])
      throw MakeError(input_.origin, ": reference pose '", input_.poses[reference_pose],
                      "' has no usable view");
    const Rigid3d target_r_from_root = root_from_target_[reference_pose].Inverse();
    for (int p = 0; p < np_; ++p)
      if (state.pose_active[p])
        state.world_from_target[p] = target_r_from_root * root_from_target_[p];
    state.world_from_target[reference_pose] = Rigid3d();
    state.reference_pose = reference_pose;
    for (int c = 0; c < nc_; ++c) {
      const auto& ci = input_.cameras[c];
      state.cameras.push_back(Camera::Pinhole(ci.name, ci.width, ci.height, ci.nominal_focal_px,
                                              0.5 * (ci.width - 1), 0.5 * (ci.height - 1),
                                              cam_from_root_[c] * root_from_target_[reference_pose]));
    }
    return state;
  }

  const CalibrationInput& input_;
  std::vector<TargetObservation>& obs_;
  std::vector<std::string>* warnings_;
  const std::vector<std::vector<int>> syms_;
  const int nc_, np_;
  std::vector<int> anchor_;
  std::vector<std::vector<int>> obs_index_;
  std::vector<std::vector<Candidate>> cands_, cands_id_;  // cands_id_: identity labels only
  std::vector<Rigid3d> cam_from_root_, root_from_target_;
  std::vector<bool> drop_;
};

}  // namespace

RigState InitializeRig(const CalibrationInput& input, int reference_pose,
                       std::vector<TargetObservation>* observations,
                       std::vector<std::string>* warnings) {
  return RigInitializer(input, observations, warnings).Run(reference_pose);
}

// ---------------------------------------------------------------------------------------------
// The job

namespace {

// Each view's status (detected, not found, missing), the observations checked against the
// cameras, poses and target.
std::vector<std::vector<ViewStatus>> ViewStatuses(const CalibrationInput& input) {
  const int nc = static_cast<int>(input.cameras.size());
  const int np = static_cast<int>(input.poses.size());
  const std::string& o = input.origin;
  std::vector<std::vector<ViewStatus>> status = input.status;
  if (status.empty()) status.assign(nc, std::vector<ViewStatus>(np, ViewStatus::kMissing));
  for (const auto& ob : input.observations) {
    if (ob.camera < 0 || ob.camera >= nc || ob.pose < 0 || ob.pose >= np ||
        static_cast<int>(ob.points.size()) != input.target.NumPoints())
      throw MakeError(o, ": malformed observation (camera ", ob.camera, ", pose ", ob.pose, ")");
    status[ob.camera][ob.pose] = ViewStatus::kDetected;
  }
  return status;
}

// Every camera needs detected views; the error says whether its images were missing or the
// target was not found in them.
void CheckEveryCameraHasViews(const CalibrationInput& input,
                              const std::vector<std::vector<ViewStatus>>& status) {
  const int np = static_cast<int>(input.poses.size());
  for (size_t c = 0; c < input.cameras.size(); ++c) {
    int det = 0, nf = 0;
    for (int p = 0; p < np; ++p) {
      det += status[c][p] == ViewStatus::kDetected;
      nf += status[c][p] == ViewStatus::kNotFound;
    }
    if (det > 0) continue;
    if (nf == 0)
      throw MakeError(input.origin, ": camera '", input.cameras[c].name, "': all ", np,
                      " pose images are missing (folder '", input.cameras[c].folder,
                      "'); every camera needs views of the target");
    throw MakeError(input.origin, ": camera '", input.cameras[c].name,
                    "': the target was not found in any of its ", nf,
                    " images; every camera needs detected views of the target");
  }
}

// The reference pose: the one asked for, else the first seen by every camera, else the one seen
// by most.
int ChooseReferencePose(const CalibrationInput& input, int asked) {
  const int nc = static_cast<int>(input.cameras.size());
  const int np = static_cast<int>(input.poses.size());
  const std::string& o = input.origin;
  std::vector<int> seen(np, 0);
  for (const auto& ob : input.observations) ++seen[ob.pose];
  if (asked >= np) throw MakeError(o, ": reference pose ", asked, " out of range (", np, " poses)");
  if (asked >= 0 && seen[asked] == 0)
    throw MakeError(o, ": reference pose ", asked, " ('", input.poses[asked],
                    "') was not detected by any camera");
  if (asked >= 0) return asked;
  int ref = static_cast<int>(std::max_element(seen.begin(), seen.end()) - seen.begin());
  for (int p = 0; p < np; ++p)
    if (seen[p] == nc) return p;
  return ref;
}

BundleAdjusterOptions BundleOptions(const CalibrationInput& input, const CalibrationOptions& options) {
  BundleAdjusterOptions ba;
  ba.loss = options.loss;
  ba.loss_scale_px = options.loss_scale_px;
  ba.fix_intrinsics = options.fix_intrinsics;
  ba.fix_distortion = options.fix_distortion;
  ba.estimate_k2_k3 = options.estimate_k2_k3;
  ba.estimate_tangential = options.estimate_tangential;
  if (options.focal_prior_sigma_rel > 0) {
    for (const auto& c : input.cameras) ba.focal_prior_nominal_px.push_back(c.nominal_focal_px);
    // One σ for all: relative to the mean nominal focal length.
    double mean = 0;
    for (double f : ba.focal_prior_nominal_px) mean += f / static_cast<double>(input.cameras.size());
    ba.focal_prior_sigma_px = options.focal_prior_sigma_rel * mean;
  }
  ba.outlier_rounds = options.outlier_rounds;
  ba.outlier_threshold_sigma = options.outlier_threshold_sigma;
  ba.num_threads = options.num_threads;
  ba.compute_covariance = options.compute_covariance;
  return ba;
}

// Gravity, given in the target frame or a camera's, turned to −Z by the smallest rotation;
// the cameras and target poses follow. Returns world_from_reference_target's rotation.
Eigen::Quaterniond AlignGravity(const CalibrationInput& input, RigState* state) {
  Eigen::Vector3d g = input.gravity.normalized();
  if (input.gravity_frame != "target") {
    for (size_t c = 0; c < input.cameras.size(); ++c)
      if (input.cameras[c].name == input.gravity_frame)
        g = state->cameras[c].cam_from_world.rotation.conjugate() * g;
  }
  const Eigen::Quaterniond align = Eigen::Quaterniond::FromTwoVectors(g, Eigen::Vector3d(0, 0, -1));
  const Rigid3d world_from_old(align, Eigen::Vector3d::Zero());
  for (auto& cam : state->cameras) cam.cam_from_world = cam.cam_from_world * world_from_old.Inverse();
  for (auto& wt : state->world_from_target) wt = world_from_old * wt;
  return align;
}

// Per camera and pose: which cameras saw it, σ of the intrinsics, the reprojection RMS and
// maximum over the inliers, and the outliers.
void ReprojectionStatistics(const CalibrationInput& input,
                            const std::vector<std::vector<ViewStatus>>& status,
                            const std::vector<TargetObservation>& obs, const RigState& state,
                            CalibrationResult* result) {
  const int nc = static_cast<int>(input.cameras.size());
  const int np = static_cast<int>(input.poses.size());
  const auto model = input.target.ModelPoints();
  result->cameras.resize(nc);
  result->poses.resize(np);
  std::vector<double> cam_ss(nc, 0), pose_ss(np, 0);
  std::vector<long> pose_n(np, 0);
  for (int c = 0; c < nc; ++c) {
    result->cameras[c].name = input.cameras[c].name;
    if (result->adjustment.covariance_ok && c < static_cast<int>(result->adjustment.sigma.size())) {
      result->cameras[c].sigma = result->adjustment.sigma[c];
      result->cameras[c].sigma_ok = true;
    }
  }
  for (int p = 0; p < np; ++p) {
    auto& pr = result->poses[p];
    pr.name = input.poses[p];
    for (int c = 0; c < nc; ++c) {
      if (status[c][p] == ViewStatus::kDetected) pr.seen_by.push_back(input.cameras[c].name);
      if (status[c][p] == ViewStatus::kNotFound) pr.not_found.push_back(input.cameras[c].name);
      if (status[c][p] == ViewStatus::kMissing) pr.missing.push_back(input.cameras[c].name);
    }
  }
  for (const auto& ob : obs) {
    auto& cr = result->cameras[ob.camera];
    auto& pr = result->poses[ob.pose];
    ++cr.views;
    pr.used = true;
    for (size_t i = 0; i < ob.points.size(); ++i) {
      if (!ob.inlier.empty() && !ob.inlier[i]) {
        ++cr.outliers;
        continue;
      }
      const double r2 = (state.cameras[ob.camera].Project(state.world_from_target[ob.pose] *
                                                          model[i]) - ob.points[i]).squaredNorm();
      cam_ss[ob.camera] += r2;
      pose_ss[ob.pose] += r2;
      ++cr.points;
      ++pose_n[ob.pose];
      cr.max_px = std::max(cr.max_px, std::sqrt(r2));
      pr.max_px = std::max(pr.max_px, std::sqrt(r2));
    }
  }
  for (int c = 0; c < nc; ++c)
    if (result->cameras[c].points)
      result->cameras[c].rms_px = std::sqrt(cam_ss[c] / (2.0 * result->cameras[c].points));
  for (int p = 0; p < np; ++p)
    if (pose_n[p]) result->poses[p].rms_px = std::sqrt(pose_ss[p] / (2.0 * pose_n[p]));
}

// 3-D check: every corner seen (as inlier) by ≥ 2 cameras triangulated, and the distances of
// neighbouring corners against the target's pitch.
void PitchCheck(const CalibrationInput& input, const std::vector<TargetObservation>& obs,
                CalibrationResult* result) {
  const auto model = input.target.ModelPoints();
  double all_ss = 0;
  long all_n = 0;
  for (size_t p = 0; p < input.poses.size(); ++p) {
    std::vector<std::vector<PointObservation>> per_point(model.size());
    for (const auto& ob : obs) {
      if (ob.pose != static_cast<int>(p)) continue;
      for (size_t i = 0; i < ob.points.size(); ++i)
        if (ob.inlier.empty() || ob.inlier[i])
          per_point[i].push_back({&result->rig.cameras[ob.camera], ob.points[i]});
    }
    std::vector<std::optional<Eigen::Vector3d>> xyz(model.size());
    for (size_t i = 0; i < model.size(); ++i)
      if (per_point[i].size() >= 2) xyz[i] = TriangulatePoint(per_point[i]).point_W;
    auto& pr = result->poses[p];
    double ss = 0;
    for (const auto& nb : input.target.NeighbourPairs()) {
      if (!xyz[nb.a] || !xyz[nb.b]) continue;
      const double e_um = 1000.0 * ((*xyz[nb.a] - *xyz[nb.b]).norm() - nb.distance_mm);
      ss += e_um * e_um;
      ++pr.pitch_pairs;
      pr.pitch_max_um = std::max(pr.pitch_max_um, std::abs(e_um));
    }
    if (pr.pitch_pairs) pr.pitch_rms_um = std::sqrt(ss / pr.pitch_pairs);
    all_ss += ss;
    all_n += pr.pitch_pairs;
    result->pitch_max_um = std::max(result->pitch_max_um, pr.pitch_max_um);
  }
  if (all_n) result->pitch_rms_um = std::sqrt(all_ss / all_n);
}

}  // namespace

CalibrationResult Calibrate(const CalibrationInput& input, const CalibrationOptions& options,
                            const Progress& progress) {
  options.Check();
  if (input.cameras.empty()) throw MakeError(input.origin, ": no cameras");
  for (const auto& c : input.cameras)
    if (c.width <= 0 || c.height <= 0)
      throw MakeError(input.origin, ": camera '", c.name, "': image size unknown (no image was read)");
  const std::vector<std::vector<ViewStatus>> status = ViewStatuses(input);
  CheckEveryCameraHasViews(input, status);
  const int ref = ChooseReferencePose(input, options.reference_pose);

  CalibrationResult result;
  progress.Report(0, 3, "initialising");
  std::vector<TargetObservation> obs = input.observations;
  RigState state = InitializeRig(input, ref, &obs, &result.warnings);
  result.world_frame_rule =
      WorldFrameRule(input.target, ReferenceLabelsFromColours(input.observations, ref),
                     input.gravity_frame, &result.warnings);
  result.board_colours_apply = LabelsFromColoursPossible(input.target);
  result.detected_views = static_cast<int>(input.observations.size());
  for (const auto& ob : input.observations) result.colour_views += ob.labels_from_colours;

  progress.Report(1, 3, "bundle adjustment");
  result.adjustment = AdjustBundle(input.target, obs, BundleOptions(input, options), &state);
  progress.Report(2, 3, "report");
  const Eigen::Quaterniond align = AlignGravity(input, &state);
  result.rig.cameras = state.cameras;
  result.rig.gravity_W = Eigen::Vector3d(0, 0, -1);
  result.world_from_target = state.world_from_target;
  result.reference_pose = ref;
  result.world_from_reference_target = align;
  ReprojectionStatistics(input, status, obs, state, &result);
  PitchCheck(input, obs, &result);
  for (size_t p = 0; p < input.poses.size(); ++p)
    if (!result.poses[p].used && !result.poses[p].seen_by.empty())
      result.warnings.push_back("pose '" + input.poses[p] + "' was detected but not used");
  result.observations = obs;
  progress.Report(3, 3, "done");
  return result;
}

// ---------------------------------------------------------------------------------------------
// Report

namespace {
nlohmann::json NumOrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }
}  // namespace

nlohmann::json CalibrationResult::ReportJson() const {
  static const char* kNames[kNumIntrinsics] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};
  nlohmann::json cams = nlohmann::json::array();
  for (size_t c = 0; c < cameras.size(); ++c) {
    const auto& cr = cameras[c];
    const auto& cam = rig.cameras[c];
    nlohmann::json params, sig;
    for (int k = 0; k < kNumIntrinsics; ++k) {
      params[kNames[k]] = cam.intrinsics[k];
      sig[kNames[k]] = cr.sigma_ok ? NumOrNull(cr.sigma.intrinsics[k]) : nlohmann::json();
    }
    cams.push_back({{"name", cr.name},
                    {"views", cr.views},
                    {"points", cr.points},
                    {"outliers", cr.outliers},
                    {"rms_px", cr.rms_px},
                    {"max_px", cr.max_px},
                    {"intrinsics", params},
                    {"intrinsics_sigma", sig},
                    {"rotation_sigma_deg", cr.sigma_ok ? Vec3ToJson(cr.sigma.rotation_deg) : nlohmann::json()},
                    {"translation_sigma_mm", cr.sigma_ok ? Vec3ToJson(cr.sigma.translation_mm) : nlohmann::json()},
                    {"camera", cam.ToJson()}});
  }
  nlohmann::json poses_j = nlohmann::json::array();
  for (size_t p = 0; p < poses.size(); ++p) {
    const auto& pr = poses[p];
    nlohmann::json pj = {{"name", pr.name},       {"seen_by", pr.seen_by},
                         {"not_found", pr.not_found}, {"missing", pr.missing},
                         {"used", pr.used},       {"rms_px", pr.rms_px},
                         {"max_px", pr.max_px},   {"pitch_pairs", pr.pitch_pairs},
                         {"pitch_rms_um", pr.pitch_rms_um}, {"pitch_max_um", pr.pitch_max_um}};
    if (pr.used) {
      pj["world_from_target"] = {{"rotation_wxyz", ToJsonWxyz(world_from_target[p].rotation)},
                                 {"translation_mm", Vec3ToJson(world_from_target[p].translation)}};
    }
    poses_j.push_back(pj);
  }
  return {{"format", "wingbeat-calibration-report"},
          {"version", 1},
          {"conventions", kConventionsVersion},
          {"rms_definition", "per-coordinate RMS: sqrt(sum(du^2 + dv^2) / (2 N)) over inliers"},
          {"reference_pose", poses.empty() ? "" : poses[reference_pose].name},
          {"world_frame_rule", world_frame_rule},
          {"board_colours_read", {{"views", colour_views}, {"of", detected_views}}},
          {"world_from_reference_target_wxyz", ToJsonWxyz(world_from_reference_target)},
          {"initial_rms_px", adjustment.initial_rms_px},
          {"final_rms_px", adjustment.final_rms_px},
          {"outliers", adjustment.num_outliers},
          {"iterations", adjustment.iterations},
          {"converged", adjustment.converged},
          {"covariance", adjustment.covariance_note},
          {"pitch_check", {{"rms_um", pitch_rms_um}, {"max_um", pitch_max_um}}},
          {"warnings", warnings},
          {"cameras", cams},
          {"poses", poses_j}};
}

std::string CalibrationResult::ReportTable() const {
  std::ostringstream out;
  char buf[512];
  out << "Target views (x = detected, . = not found, - = no image)\n";
  std::snprintf(buf, sizeof buf, "  %-16s", "pose");
  out << buf;
  for (const auto& c : cameras) {
    std::snprintf(buf, sizeof buf, " %8s", c.name.c_str());
    out << buf;
  }
  out << "   rms px   max px  pitch rms um  max um\n";
  for (size_t p = 0; p < poses.size(); ++p) {
    const auto& pr = poses[p];
    std::snprintf(buf, sizeof buf, "  %-16s", pr.name.c_str());
    out << buf;
    for (const auto& c : cameras) {
      const char* m = "-";
      for (const auto& s : pr.seen_by) m = s == c.name ? "x" : m;
      for (const auto& s : pr.not_found) m = s == c.name ? "." : m;
      std::snprintf(buf, sizeof buf, " %8s", m);
      out << buf;
    }
    if (pr.used) {
      std::snprintf(buf, sizeof buf, " %8.3f %8.3f %13.3f %7.3f%s\n", pr.rms_px, pr.max_px,
                    pr.pitch_rms_um, pr.pitch_max_um,
                    static_cast<int>(p) == reference_pose ? "  (reference)" : "");
      out << buf;
    } else {
      out << "   (skipped)\n";
    }
  }
  out << "\nCameras\n";
  std::snprintf(buf, sizeof buf, "  %-8s %5s %6s %5s %8s %8s %12s %10s %10s %10s %12s\n", "camera",
                "views", "points", "outl", "rms px", "max px", "f px", "+-", "cx", "cy", "k1");
  out << buf;
  for (size_t c = 0; c < cameras.size(); ++c) {
    const auto& cr = cameras[c];
    const auto& k = rig.cameras[c].intrinsics;
    std::snprintf(buf, sizeof buf, "  %-8s %5d %6d %5d %8.3f %8.3f %12.1f %10.1f %10.1f %10.1f %12.4g\n",
                  cr.name.c_str(), cr.views, cr.points, cr.outliers, cr.rms_px, cr.max_px,
                  0.5 * (k[kFx] + k[kFy]), cr.sigma_ok ? cr.sigma.intrinsics[kFx] : NAN, k[kCx],
                  k[kCy], k[kK1]);
    out << buf;
  }
  std::snprintf(buf, sizeof buf,
                "\nRMS %.3f px (initial %.3f), %d outliers dropped; 3-D pitch check RMS %.3f um, "
                "max %.3f um; covariance: %s\n",
                adjustment.final_rms_px, adjustment.initial_rms_px, adjustment.num_outliers,
                pitch_rms_um, pitch_max_um, adjustment.covariance_note.c_str());
  out << buf;
  if (!poses.empty()) {
    out << "World frame: pose '" << poses[reference_pose].name << "' labelled by "
        << world_frame_rule;
    if (board_colours_apply)
      out << " (board colours read in " << colour_views << " of " << detected_views << " views)";
    out << ", gravity -Z\n";
  }
  for (const auto& w : warnings) out << "warning: " << w << "\n";
  return out.str();
}

}  // namespace wingbeat
