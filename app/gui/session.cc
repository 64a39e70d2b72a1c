#include "app/gui/session.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <regex>

#include <opencv2/imgproc.hpp>

#include "app/plots/plots.h"
#include "calib/dltdv_points.h"
#include "calib/rig_loader.h"
#include "core/analysis_io.h"
#include "core/error.h"
#include "core/frame_source.h"
#include "core/truth_io.h"

namespace wingbeat::gui {

namespace fs = std::filesystem;

QString OpenErrorMessage(const fs::path& path, const std::string& reason) {
  return QString("Cannot open %1:\n\n%2")
      .arg(QString::fromStdString(path.string()), QString::fromStdString(reason));
}

Session::Session(QObject* parent) : QObject(parent) {
  autosave_timer_.setInterval(60 * 1000);
  connect(&autosave_timer_, &QTimer::timeout, this, [this] {
    QString error;
    if (dirty_) WriteAutosave(&error);
  });
}

Session::~Session() = default;

void Session::Close() {
  autosave_timer_.stop();
  recording_.reset();
  fitter_.reset();
  truth_.reset();
  truth_alignment_.reset();
  truth_note_.clear();
  series_ = KinematicSeries();
  frames_.clear();
  frames_of_ = INT32_MIN;
  backgrounds_.clear();
  InvalidateAnalysis();
  dirty_ = false;
}

namespace {

// The recording's calibration exists and matches its cameras' frames, and it has a frame rate.
CameraRig CheckedRig(const Recording& rec) {
  const RecordingManifest& m = rec.Manifest();
  if (m.calibration.empty() && m.dlt.empty())
    throw MakeError(m.manifest_path.string(), ": no calibration; run wingbeat calibrate first");
  if (!m.calibration.empty() && !fs::exists(m.Resolve(m.calibration)))
    throw MakeError(m.manifest_path.string(), ": its calibration ",
                    m.Resolve(m.calibration).string(),
                    " does not exist; run wingbeat calibrate first");
  CameraRig rig = LoadRigForRecording(m);
  for (int c = 0; c < rec.NumCameras(); ++c) {
    const auto& rc = rec.camera(c);
    const Camera& cam = rig.cameras.at(c);
    if (cam.width != rc.source.width || cam.height != rc.source.height)
      throw MakeError("camera '", rc.name, "' records ", rc.source.width, "x",
                      rc.source.height, " frames but was calibrated at ", cam.width, "x",
                      cam.height);
  }
  if (rec.FrameRateHz() <= 0)
    throw MakeError(m.manifest_path.string(), ": no frame rate (set frame_rate_hz per camera)");
  return rig;
}

// A synthetic recording's truth carried into the calibration's world, as `wingbeat fit
// --guess-from-truth` does; left out (with the reason in *note) when it cannot be carried.
struct TruthInRig {
  std::optional<KinematicSeries> truth;
  std::optional<RigAlignment> alignment;
  QString note;
};
TruthInRig LoadTruth(const RecordingManifest& m, const Morphology& morphology,
                     const CameraRig& rig) {
  TruthInRig t;
  if (m.truth.empty() || !fs::exists(m.Resolve(m.truth))) return t;
  t.truth = LoadSyntheticTruth(m.Resolve(m.truth));
  const fs::path true_cameras = TrueCamerasBeside(m.Resolve(m.truth));
  if (!fs::exists(true_cameras)) return t;
  try {
    t.alignment = CalibrationFromTruth(*t.truth, morphology.body, CameraRig::Load(true_cameras), rig);
    for (auto& f : t.truth->frames) f.world_from_body = t.alignment->to_from_from * f.world_from_body;
  } catch (const std::exception& e) {
    // A truth in another world would put the model off the insect: leave it out.
    t.truth.reset();
    t.alignment.reset();
    t.note = QString("truth not used: %1: %2")
                 .arg(QString::fromStdString(true_cameras.string()), e.what());
  }
  return t;
}

// The saved results, or an empty series with the metadata FitBatch::Run gives a new one
// (β_ref = the CLI's default 0).
KinematicSeries LoadOrStartSeries(const fs::path& results_path, const Recording& rec,
                                  const Morphology& morphology) {
  if (fs::exists(results_path)) return KinematicSeries::Load(results_path);
  KinematicSeries series;
  series.source = "fit";
  series.recording = rec.Manifest().manifest_path.string();
  series.beta_ref = 0;
  series.gravity_W = rec.Manifest().gravity_W;
  series.frame_rate_hz = rec.FrameRateHz();
  series.wing_length_mm = morphology.wing.WingLength();
  return series;
}

}  // namespace

bool Session::Open(const fs::path& manifest_path, QString* error, const fs::path& results) {
  try {
    if (!fs::exists(manifest_path)) throw MakeError(manifest_path.string(), ": no such file");
    if (fs::is_directory(manifest_path)) {
      // A folder: its recording.json, the usual name.
      const fs::path inside = manifest_path / "recording.json";
      if (!fs::exists(inside))
        throw MakeError(manifest_path.string(),
                        ": is a folder without a recording.json; create a recording from its "
                        "camera folders with File > New recording");
      return Open(inside, error, results);
    }
    auto rec = std::make_unique<Recording>(Recording::Open(fs::absolute(manifest_path)));
    const RecordingManifest& m = rec->Manifest();
    const CameraRig rig = CheckedRig(*rec);
    if (m.morphology.empty()) throw MakeError(m.manifest_path.string(), ": no morphology file");
    const Morphology morphology = Morphology::Load(m.Resolve(m.morphology));
    TruthInRig truth = LoadTruth(m, morphology, rig);
    const fs::path results_path = results.empty() ? m.Resolve("fits.json") : fs::absolute(results);
    KinematicSeries series = LoadOrStartSeries(results_path, *rec, morphology);
    auto fitter = std::make_unique<fitting::FrameFitter>(rig, morphology, fitting::FrameFitterOptions{});

    Close();
    recording_ = std::move(rec);
    fitter_ = std::move(fitter);
    truth_ = std::move(truth.truth);
    truth_alignment_ = truth.alignment;
    truth_note_ = truth.note;
    series_ = std::move(series);
    std::sort(series_.frames.begin(), series_.frames.end(),
              [](const auto& a, const auto& b) { return a.frame < b.frame; });
    results_path_ = results_path;
    current_ = FrameBegin();
    autosave_timer_.start();
    emit Opened();
    emit SeriesChanged();
    SetCurrentFrame(FrameBegin());
    emit DirtyChanged(false);
    return true;
  } catch (const std::exception& e) {
    if (error) *error = OpenErrorMessage(manifest_path, e.what());
    return false;
  }
}

void Session::SetCurrentFrame(int k) {
  if (!IsOpen()) return;
  k = std::clamp(k, FrameBegin(), FrameEnd() - 1);
  current_ = k;
  emit FrameChanged(k);
}

cv::Mat Session::FrameImage(int view) {
  if (frames_of_ != current_) {
    frames_.assign(NumViews(), cv::Mat());
    for (int c = 0; c < NumViews(); ++c)
      frames_[c] = ToUnitFloat(recording_->Read(c, current_), recording_->camera(c).bit_depth);
    frames_of_ = current_;
  }
  return frames_.at(view);
}

int Session::IndexOf(int k) const {
  const auto it = std::lower_bound(series_.frames.begin(), series_.frames.end(), k,
                                   [](const FrameKinematics& f, int v) { return f.frame < v; });
  if (it == series_.frames.end() || it->frame != k) return -1;
  return static_cast<int>(it - series_.frames.begin());
}

FrameKinematics Session::DefaultPose(int k) const {
  // The point nearest to every camera's optical axis (least squares):
  //   Σ_c (I − d_c d_cᵀ) X = Σ_c (I − d_c d_cᵀ) C_c
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const auto& cam : rig().cameras) {
    const Eigen::Vector3d d =
        (cam.cam_from_world.rotation.conjugate() * Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Matrix3d p = Eigen::Matrix3d::Identity() - d * d.transpose();
    a += p;
    b += p * cam.CenterInWorld();
  }
  FrameKinematics f;
  f.frame = k;
  f.time_s = k / series_.frame_rate_hz;
  f.valid = true;
  const BodyAngles<double> angles{0.0, DegToRad(45.0), 0.0};
  f.world_from_body = Rigid3d(WorldFromBodyRotation<double>(angles, Up()), a.ldlt().solve(b));
  for (auto& w : f.wings) {
    w.valid = true;
    w.psi = DegToRad(90.0);
  }
  return f;
}

bool Session::HasPoseFor(int k) const {
  for (const auto& g : series_.frames)
    if (g.valid || g.frame == k) return true;
  if (truth_)
    for (const auto& g : truth_->frames)
      if (g.frame == k) return true;
  return false;
}

FrameKinematics Session::KinematicsAt(int k) const {
  const int i = IndexOf(k);
  if (i >= 0) return series_.frames[i];
  FrameKinematics f;
  bool found = false;
  // Nearest fitted frame before k, else after.
  for (const auto& g : series_.frames)
    if (g.frame < k && g.valid) { f = g; found = true; }
  if (!found)
    for (const auto& g : series_.frames)
      if (g.frame > k && g.valid) { f = g; found = true; break; }
  if (!found && truth_) {
    for (const auto& g : truth_->frames) {
      if (g.frame != k) continue;
      const fitting::ModelParameters p =
          fitting::ModelParameters::FromFrame(g, truth_->beta_ref, Up());
      f = g;
      p.ToFrame(series_.beta_ref, Up(), &f);
      found = true;
    }
  }
  if (!found) f = DefaultPose(k);
  f.frame = k;
  f.time_s = k / series_.frame_rate_hz;
  return f;
}

fitting::ModelParameters Session::ParametersAt(int k) const {
  return fitting::ModelParameters::FromFrame(KinematicsAt(k), series_.beta_ref, Up());
}

void Session::Store(const FrameKinematics& f) {
  const int i = IndexOf(f.frame);
  if (i >= 0) {
    series_.frames[i] = f;
  } else {
    const auto it = std::lower_bound(series_.frames.begin(), series_.frames.end(), f.frame,
                                     [](const FrameKinematics& g, int v) { return g.frame < v; });
    series_.frames.insert(it, f);
  }
}

void Session::SetKinematics(const FrameKinematics& f) {
  Store(f);
  InvalidateAnalysis();
  SetDirty(true);
  emit ModelChanged(f.frame);
}

void Session::SetParameters(int k, const fitting::ModelParameters& p) {
  FrameKinematics f = KinematicsAt(k);
  const double psi_ref[2] = {f.wings[0].psi, f.wings[1].psi};
  p.ToFrame(series_.beta_ref, Up(), &f, psi_ref);
  // A hand-set pose is a pose the user vouches for.
  f.valid = true;
  f.flag.clear();
  for (auto& w : f.wings) w.valid = true;
  SetKinematics(f);
}

void Session::MergeFits(const KinematicSeries& fits) {
  const Eigen::Vector3d up = Up();
  for (FrameKinematics f : fits.frames) {
    if (std::abs(fits.beta_ref - series_.beta_ref) > 1e-12) {
      // Re-express at the edited series' stroke plane.
      const auto p = fitting::ModelParameters::FromFrame(f, fits.beta_ref, up);
      p.ToFrame(series_.beta_ref, up, &f);
    }
    Store(f);
  }
  InvalidateAnalysis();
  SetDirty(true);
  emit SeriesChanged();
  emit ModelChanged(current_);
}

bool Session::GuessFromTruth(int k) {
  if (!truth_) return false;
  for (const auto& g : truth_->frames) {
    if (g.frame != k) continue;
    SetParameters(k, fitting::ModelParameters::FromFrame(g, truth_->beta_ref, Up()));
    emit SeriesChanged();
    return true;
  }
  return false;
}

bool Session::PlaceBodyAtSilhouettes(int k) {
  if (!IsOpen()) return false;
  SetCurrentFrame(k);
  // Least-squares point nearest to every centroid ray (o_c, d_c):
  //   Σ_c (I − d_c d_cᵀ) X = Σ_c (I − d_c d_cᵀ) o_c
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (int c = 0; c < NumViews(); ++c) {
    const fitting::Silhouette sil =
        fitting::MakeSilhouette(FrameImage(c), Backgrounds()[c], fitting::SilhouetteOptions{});
    const cv::Moments mo = cv::moments(sil.body_mask, true);
    if (mo.m00 < 4) return false;
    const Eigen::Vector2d centroid(sil.roi.x + mo.m10 / mo.m00, sil.roi.y + mo.m01 / mo.m00);
    Eigen::Vector3d o, d;
    rig().cameras[c].PixelRay(centroid, &o, &d);
    const Eigen::Matrix3d p = Eigen::Matrix3d::Identity() - d * d.transpose();
    a += p;
    b += p * o;
  }
  FrameKinematics f = KinematicsAt(k);
  f.world_from_body.translation = a.ldlt().solve(b);
  f.valid = true;
  f.flag.clear();
  SetKinematics(f);
  return true;
}

PoseControls Session::ControlsAt(int k) const {
  const FrameKinematics f = KinematicsAt(k);
  PoseControls c;
  c.x_mm = f.world_from_body.translation.x();
  c.y_mm = f.world_from_body.translation.y();
  c.z_mm = f.world_from_body.translation.z();
  const BodyAngles<double> a = BodyAnglesFromPose<double>(f.world_from_body.RotationMatrix(), Up());
  c.yaw_deg = RadToDeg(a.yaw);
  c.body_angle_deg = RadToDeg(a.body_angle);
  c.roll_deg = RadToDeg(a.roll);
  const double r = morphology().wing.WingLength();
  for (int w = 0; w < 2; ++w) {
    c.phi_deg[w] = RadToDeg(f.wings[w].phi);
    c.theta_deg[w] = RadToDeg(f.wings[w].theta);
    c.psi_deg[w] = RadToDeg(f.wings[w].psi);
    c.dm_over_r[w] = std::isfinite(f.wings[w].d_max_mm) ? f.wings[w].d_max_mm / r : 0.0;
    c.gamma_deg[w] = std::isfinite(f.wings[w].gamma) ? RadToDeg(f.wings[w].gamma) : 0.0;
  }
  return c;
}

void Session::SetControls(int k, const PoseControls& c) {
  FrameKinematics f = KinematicsAt(k);
  const BodyAngles<double> a{DegToRad(c.yaw_deg), DegToRad(c.body_angle_deg), DegToRad(c.roll_deg)};
  f.world_from_body = Rigid3d(WorldFromBodyRotation<double>(a, Up()),
                              Eigen::Vector3d(c.x_mm, c.y_mm, c.z_mm));
  const double r = morphology().wing.WingLength();
  for (int w = 0; w < 2; ++w) {
    f.wings[w].phi = DegToRad(c.phi_deg[w]);
    f.wings[w].theta = DegToRad(c.theta_deg[w]);
    f.wings[w].psi = DegToRad(c.psi_deg[w]);
    f.wings[w].d_max_mm = c.dm_over_r[w] * r;
    f.wings[w].gamma = DegToRad(c.gamma_deg[w]);
    f.wings[w].valid = true;
  }
  f.valid = true;
  f.flag.clear();
  SetKinematics(f);
}

bool Session::DragWingTip(int view, int wing, const Eigen::Vector2d& pixel) {
  if (!IsOpen() || view < 0 || view >= NumViews() || wing < 0 || wing > 1) return false;
  fitting::ModelParameters p = ParametersAt(current_);
  const BodyMorphology& body = morphology().body;
  const Eigen::Vector3d base = p.WorldFromBody() * (wing == 0 ? body.right_hinge_b : body.left_hinge_b);
  const double r = morphology().wing.WingLength();
  const Eigen::Matrix3d r_wing = p.WorldFromWing(wing);
  const Eigen::Vector3d e_r = r_wing.col(1);
  const Eigen::Vector3d tip = base + r * e_r;
  Eigen::Vector3d o, d;
  rig().cameras[view].PixelRay(pixel, &o, &d);
  // |o + t d − base|² = R²:  t² + 2 t d·(o − base) + |o − base|² − R² = 0
  const Eigen::Vector3d ob = o - base;
  const double half_b = d.dot(ob), c = ob.squaredNorm() - r * r;
  const double disc = half_b * half_b - c;
  Eigen::Vector3d target;
  if (disc >= 0) {
    const double t1 = -half_b - std::sqrt(disc), t2 = -half_b + std::sqrt(disc);
    const Eigen::Vector3d a1 = o + t1 * d, a2 = o + t2 * d;
    target = (a1 - tip).norm() < (a2 - tip).norm() ? a1 : a2;
  } else {
    target = o + (-half_b) * d;  // the ray misses the sphere: its point nearest the base
  }
  const Eigen::Vector3d e_new = (target - base).normalized();
  if (!e_new.allFinite()) return false;
  const Eigen::Quaterniond turn = Eigen::Quaterniond::FromTwoVectors(e_r, e_new);
  const Eigen::Quaterniond q(turn.toRotationMatrix() * r_wing);
  p.wing_rotation[wing] = {q.x(), q.y(), q.z(), q.w()};
  SetParameters(current_, p);
  return disc >= 0;
}

std::vector<fitting::ProjectedModel> Session::Project(int k) const {
  std::vector<fitting::ProjectedModel> out;
  if (!IsOpen()) return out;
  const fitting::ModelParameters p = ParametersAt(k);
  for (int c = 0; c < NumViews(); ++c) out.push_back(fitter_->Project(p, c));
  return out;
}

const std::vector<fitting::BackgroundModel>& Session::Backgrounds() {
  if (backgrounds_.empty() && IsOpen()) {
    // As FitBatch estimates them: frames spread evenly through the synchronized range.
    const fitting::SilhouetteOptions opt;
    const int begin = FrameBegin(), end = FrameEnd();
    const int n = std::min(opt.background_frames, end - begin);
    std::vector<std::vector<cv::Mat>> frames(NumViews());
    for (int i = 0; i < n; ++i) {
      const int k = begin + static_cast<int>((static_cast<long long>(i) * (end - begin - 1)) /
                                             std::max(1, n - 1));
      for (int c = 0; c < NumViews(); ++c)
        frames[c].push_back(ToUnitFloat(recording_->Read(c, k), recording_->camera(c).bit_depth));
    }
    for (auto& f : frames) backgrounds_.push_back(fitting::BackgroundModel::Estimate(f, opt));
  }
  return backgrounds_;
}

namespace {

QImage GreyImage(const cv::Mat& f32) {
  cv::Mat u8;
  f32.convertTo(u8, CV_8U, 255.0);
  QImage img(u8.cols, u8.rows, QImage::Format_RGB32);
  for (int y = 0; y < u8.rows; ++y) {
    auto* line = reinterpret_cast<QRgb*>(img.scanLine(y));
    const uchar* src = u8.ptr<uchar>(y);
    for (int x = 0; x < u8.cols; ++x) line[x] = qRgb(src[x], src[x], src[x]);
  }
  return img;
}

std::vector<cv::Point> ToInt(const std::vector<cv::Point2f>& pts) {
  std::vector<cv::Point> out;
  for (const auto& p : pts) out.emplace_back(cvRound(p.x), cvRound(p.y));
  return out;
}

}  // namespace

QImage Session::ViewImage(int view, ViewMode mode) {
  if (!IsOpen()) return {};
  const cv::Mat frame = FrameImage(view);
  switch (mode) {
    case ViewMode::kRaw: return GreyImage(frame);
    case ViewMode::kContrast: {
      double lo = 0, hi = 1;
      cv::minMaxLoc(frame, &lo, &hi);
      cv::Mat s = (frame - lo) / std::max(hi - lo, 1e-6);
      return GreyImage(s);
    }
    case ViewMode::kBackground: {
      const fitting::Silhouette sil =
          fitting::MakeSilhouette(frame, Backgrounds()[view], fitting::SilhouetteOptions{});
      // Darkness, stretched (membranes ≈ 0.3–0.5 would look faint), insect bright on black.
      cv::Mat s = cv::min(sil.darkness / 0.8, 1.0);
      return GreyImage(s);
    }
    case ViewMode::kResidual: {
      const fitting::Silhouette sil =
          fitting::MakeSilhouette(frame, Backgrounds()[view], fitting::SilhouetteOptions{});
      const fitting::ProjectedModel model = fitter_->Project(ParametersAt(current_), view);
      cv::Mat model_mask = cv::Mat::zeros(frame.size(), CV_8U);
      for (const auto& part : model.body_parts)
        if (part.size() >= 3) cv::fillPoly(model_mask, std::vector<std::vector<cv::Point>>{ToInt(part)}, 255);
      for (const auto& w : model.wings)
        if (w.size() >= 3) cv::fillPoly(model_mask, std::vector<std::vector<cv::Point>>{ToInt(w)}, 255);
      QImage img = GreyImage(frame * 0.45);
      for (int y = 0; y < frame.rows; ++y) {
        auto* line = reinterpret_cast<QRgb*>(img.scanLine(y));
        const uchar* s = sil.wing_mask.ptr<uchar>(y);
        const uchar* m = model_mask.ptr<uchar>(y);
        for (int x = 0; x < frame.cols; ++x) {
          if (s[x] && m[x]) line[x] = qRgb(235, 235, 235);
          else if (s[x]) line[x] = qRgb(230, 40, 40);
          else if (m[x]) line[x] = qRgb(60, 110, 255);
        }
      }
      return img;
    }
  }
  return {};
}

std::vector<double> Session::Overlaps() {
  std::vector<double> out;
  if (!IsOpen()) return out;
  const fitting::ModelParameters p = ParametersAt(current_);
  for (int c = 0; c < NumViews(); ++c) {
    const fitting::Silhouette sil = fitting::MakeSilhouette(
        FrameImage(c), Backgrounds()[c], fitting::SilhouetteOptions{}, fitter_->RoiFor(p, c));
    out.push_back(fitter_->Overlap(fitter_->Project(p, c), sil));
  }
  return out;
}

TimelineData Session::Timeline() {
  TimelineData t;
  if (!IsOpen()) return t;
  const double r = morphology().wing.WingLength();
  for (const auto& f : series_.frames) {
    if (!f.valid) t.flagged.push_back(f.frame);
    for (int w = 0; w < 2; ++w) {
      const WingFrame& wf = f.wings[w];
      const bool ok = f.valid && wf.valid;
      const double v[4] = {RadToDeg(wf.phi), RadToDeg(wf.theta), RadToDeg(wf.psi), wf.d_max_mm / r};
      for (int q = 0; q < 4; ++q) {
        t.curves[q][w].frames.push_back(f.frame);
        t.curves[q][w].raw.push_back(ok ? v[q] : NAN);
      }
    }
  }
  int valid = 0;
  for (const auto& f : series_.frames) valid += f.valid ? 1 : 0;
  if (!analysis_ && analysis_error_.empty()) {
    if (valid < 10) {
      analysis_error_ = "no smooth curves: fewer than 10 fitted frames";
    } else {
      try {
        AnalysisOptions opt;
        opt.wingbeats = 0;  // every complete wingbeat
        opt.nu_m2_s = Manifest().air_kinematic_viscosity_m2_s;
        analysis_ = Analyse(series_, morphology(), opt);
      } catch (const std::exception& e) {
        analysis_error_ = std::string("no smooth curves: ") + e.what();
      }
    }
  }
  if (analysis_) {
    // Raw and smooth both relative to the regressed stroke plane, so they compare.
    const AnalysisResult& a = *analysis_;
    t.smoothed = true;
    t.note = QString("angles relative to the regressed stroke plane beta = %1 deg")
                 .arg(RadToDeg(a.beta), 0, 'f', 1);
    for (int w = 0; w < 2; ++w) {
      const WingAnalysis& wa = a.wings[w];
      const AngleSeries* s[4] = {&wa.phi, &wa.theta, &wa.psi, &wa.dm_over_r};
      for (int q = 0; q < 4; ++q) {
        TimelineCurve& c = t.curves[q][w];
        c.frames = a.frame;
        c.raw = s[q]->raw;
        c.smooth_frames.clear();
        c.smooth.clear();
        for (size_t i = 0; i < a.frame.size(); ++i) {
          const double time = a.time_s[i];
          if (time < a.SpanBegin() || time > a.SpanEnd()) continue;
          c.smooth_frames.push_back(a.frame[i]);
          c.smooth.push_back(a.Smooth(*s[q], time).value);
        }
      }
    }
  } else {
    t.note = QString::fromStdString(analysis_error_) +
             QString(" (angles relative to beta_ref = %1 deg)").arg(RadToDeg(series_.beta_ref), 0, 'f', 1);
  }
  return t;
}

fs::path Session::AutosavePath() const {
  fs::path p = results_path_;
  p.replace_extension(".autosave.json");
  return p;
}

void Session::SetDirty(bool d) {
  if (d == dirty_) return;
  dirty_ = d;
  emit DirtyChanged(d);
}

bool Session::Save(QString* error) { return SaveAs(results_path_, error); }

bool Session::SaveAs(const fs::path& path, QString* error) {
  try {
    if (!path.parent_path().empty()) fs::create_directories(path.parent_path());
    series_.Save(path);
    fs::path csv = path;
    csv.replace_extension(".csv");
    series_.SaveCsv(csv);
    results_path_ = path;
    std::error_code ec;
    fs::remove(AutosavePath(), ec);
    SetDirty(false);
    return true;
  } catch (const std::exception& e) {
    if (error) *error = QString("Cannot save %1:\n\n%2").arg(QString::fromStdString(path.string()), e.what());
    return false;
  }
}

bool Session::WriteAutosave(QString* error) {
  try {
    series_.Save(AutosavePath());
    emit Autosaved(QString::fromStdString(AutosavePath().string()));
    return true;
  } catch (const std::exception& e) {
    if (error) *error = e.what();
    return false;
  }
}

bool Session::HasNewerAutosave() const {
  std::error_code ec;
  if (!fs::exists(AutosavePath(), ec)) return false;
  if (!fs::exists(results_path_, ec)) return true;
  return fs::last_write_time(AutosavePath(), ec) > fs::last_write_time(results_path_, ec);
}

bool Session::RestoreAutosave(QString* error) {
  try {
    KinematicSeries s = KinematicSeries::Load(AutosavePath());
    std::sort(s.frames.begin(), s.frames.end(),
              [](const auto& a, const auto& b) { return a.frame < b.frame; });
    series_ = std::move(s);
    InvalidateAnalysis();
    dirty_ = false;
    SetDirty(true);  // restored, not yet saved to the results file
    emit SeriesChanged();
    emit ModelChanged(current_);
    return true;
  } catch (const std::exception& e) {
    if (error) *error = QString("Cannot restore the autosave:\n\n%1").arg(e.what());
    return false;
  }
}

bool Session::ExportAnalysis(const fs::path& folder_in, QStringList* written, QString* error,
                             int wingbeats) {
  try {
    if (!IsOpen()) throw Error("no recording is open");
    const fs::path out = folder_in.empty() ? results_path_.parent_path() / "analysis" : folder_in;
    // The same options `wingbeat analyse` uses by default.
    AnalysisOptions opt;
    opt.wingbeats = wingbeats;
    opt.nu_m2_s = Manifest().air_kinematic_viscosity_m2_s;
    const AnalysisResult r = Analyse(series_, morphology(), opt);
    fs::create_directories(out);
    std::vector<fs::path> files = {out / "kinematics.json", out / "kinematics.csv",
                                   out / "curves.csv"};
    r.Save(files[0]);
    WriteFramesCsv(r, files[1]);
    WriteCurvesCsv(r, files[2]);
    for (const auto& p : plots::WriteAnalysisPlots(r, out / "plots")) files.push_back(p);
    // `wingbeat export --format cfd` (dt = the frame interval) and `--format dltdv`.
    const fs::path ex = out / "export";
    fs::create_directories(ex);
    const double dt = r.fits.frame_rate_hz > 0 ? 1.0 / r.fits.frame_rate_hz : 0;
    const ResampledKinematics k = ResampleSmooth(r, dt, r.SpanBegin(), r.SpanEnd());
    k.SaveCsv(ex / "kinematics_cfd.csv");
    k.SaveJson(ex / "kinematics_cfd.json");
    const TrackedPoints points = ComputeTrackedPoints(r.fits, r.morphology);
    WriteDltdvXyzPts(points, ex / "xyzpts.csv");
    WriteDltdvXyPts(points, rig(), ex / "xypts.csv", DltImageOrigin::kDltdv);
    for (const char* n : {"kinematics_cfd.csv", "kinematics_cfd.json", "xyzpts.csv", "xypts.csv"})
      files.push_back(ex / n);
    if (written)
      for (const auto& f : files) written->push_back(QString::fromStdString(f.string()));
    return true;
  } catch (const std::exception& e) {
    if (error) *error = QString("Analysis / export failed:\n\n%1").arg(e.what());
    return false;
  }
}

RecordingManifest ManifestFromSources(const std::vector<fs::path>& sources,
                                      const fs::path& manifest_path, const fs::path& calibration,
                                      const fs::path& morphology, double frame_rate_hz) {
  if (sources.empty()) throw Error("new recording: no camera folders or files given");
  const fs::path dir = fs::absolute(manifest_path).parent_path();
  auto relative = [&](const fs::path& p) {
    const fs::path abs = fs::absolute(p).lexically_normal();
    const fs::path rel = abs.lexically_relative(dir);
    return (!rel.empty() && *rel.begin() != "..") ? rel.generic_string() : abs.string();
  };
  RecordingManifest m;
  m.manifest_path = fs::absolute(manifest_path);
  m.name = dir.filename().string();
  for (size_t i = 0; i < sources.size(); ++i) {
    const fs::path& src = sources[i];
    CameraStreamSpec cam;
    cam.name = "cam" + std::to_string(i + 1);
    if (src.empty()) throw MakeError("new recording: ", cam.name, ": no folder or file given");
    if (!fs::exists(src)) throw MakeError(src.string(), ": does not exist");
    if (fs::is_directory(src)) {
      static const std::vector<std::string> kExt = {".png", ".tif", ".tiff", ".bmp",
                                                     ".jpg", ".jpeg", ".pgm"};
      std::vector<fs::path> images;
      for (const auto& e : fs::directory_iterator(src)) {
        if (!e.is_regular_file()) continue;
        std::string ext = e.path().extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
        if (std::find(kExt.begin(), kExt.end(), ext) != kExt.end()) images.push_back(e.path());
      }
      if (images.empty())
        throw MakeError(src.string(), ": no frames (", cam.name,
                        "): the folder holds no .png, .tif, .bmp, .jpg or .pgm images");
      std::sort(images.begin(), images.end());
      const std::string first = images.front().filename().string();
      static const std::regex kNumbered(R"(^(.*?)(\d+)(\.[A-Za-z]+)$)");
      std::smatch match;
      if (!std::regex_match(first, match, kNumbered))
        throw MakeError(images.front().string(),
                        ": the file name has no frame number (expected e.g. frame_000000.png)");
      cam.source.type = "image_sequence";
      cam.source.folder = relative(src);
      cam.source.pattern = match[1].str() + "%0" + std::to_string(match[2].length()) + "d" + match[3].str();
      cam.source.first_number = std::stoi(match[2].str());
    } else {
      cam.source.type = "video";
      cam.source.path = relative(src);
    }
    if (frame_rate_hz > 0) cam.frame_rate_hz = frame_rate_hz;
    m.cameras.push_back(cam);
  }
  if (!calibration.empty()) m.calibration = relative(calibration);
  if (!morphology.empty()) m.morphology = relative(morphology);
  return m;
}

}  // namespace wingbeat::gui
