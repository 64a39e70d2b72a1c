#pragma once
// The GUI's document: everything the windows show and edit, without a single widget, so the
// logic is tested headless (tests/app/gui/). It holds the opened Recording, its CameraRig and
// Morphology, the KinematicSeries being edited (the same fits.json the CLI's `wingbeat fit`
// writes and reads: KinematicSeries::Save/Load, never a second format), the current frame,
// the dirty flag and the autosave file.
//
// Angles of the edited series are relative to its β_ref (series().beta_ref), as in fits.json.

#include <array>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <QImage>
#include <QObject>
#include <QString>
#include <QTimer>
#include <opencv2/core.hpp>

#include "calib/camera.h"
#include "calib/rig_alignment.h"
#include "core/analysis.h"
#include "core/kinematic_series.h"
#include "core/morphology.h"
#include "core/recording.h"
#include "core/recording_manifest.h"
#include "fitting/frame_fitter.h"
#include "fitting/insect_model.h"
#include "fitting/silhouette.h"

namespace wingbeat::gui {

enum class ViewMode {
  kRaw,          // the frame as recorded
  kContrast,     // min–max stretched (tiny dark wings on a bright background)
  kBackground,   // background-subtracted darkness D = 1 − I / (g B), CONVENTIONS-free display
  kResidual      // model vs silhouette: silhouette only, model only, both
};

// Everything a manual change of one frame's pose may touch, in display units (deg, mm, d_m/R).
struct PoseControls {
  double x_mm = 0, y_mm = 0, z_mm = 0;             // hinge midpoint in W
  double yaw_deg = 0, body_angle_deg = 0, roll_deg = 0;
  // [0] right, [1] left: φ θ ψ (deg, relative to the series' β_ref), d_m / R, and the hindwing
  // fold γ (deg, §6b; folds only with the morphology's hindwing boundary).
  std::array<double, 2> phi_deg{}, theta_deg{}, psi_deg{}, dm_over_r{}, gamma_deg{};
};

// The timeline's curves of one wing and one angle: raw per frame, smooth (if analysed).
struct TimelineCurve {
  std::vector<int> frames;
  std::vector<double> raw;                 // NaN = no value / flagged
  std::vector<int> smooth_frames;
  std::vector<double> smooth;
};
struct TimelineData {
  // [quantity: φ, θ, ψ, d_m/R][wing: right, left]
  std::array<std::array<TimelineCurve, 2>, 4> curves;
  std::vector<int> flagged;                // frames whose fit is flagged
  bool smoothed = false;                   // the smooth curves come from Analyse()
  QString note;                            // why there is no smooth curve, or which β
};

class Session : public QObject {
  Q_OBJECT

 public:
  explicit Session(QObject* parent = nullptr);
  ~Session() override;

  // Opens a manifest (recording.json); `results` overrides where the edited series lives
  // (default: fits.json beside the manifest, the CLI's default). On failure the session is
  // unchanged, the function returns false and *error is the message the dialog shows.
  bool Open(const std::filesystem::path& manifest, QString* error,
            const std::filesystem::path& results = {});
  bool IsOpen() const { return recording_ != nullptr; }
  void Close();

  const RecordingManifest& Manifest() const { return recording_->Manifest(); }
  Recording& recording() { return *recording_; }
  const CameraRig& rig() const { return fitter_->rig(); }
  const Morphology& morphology() const { return fitter_->morphology(); }
  const fitting::FrameFitter& fitter() const { return *fitter_; }
  const KinematicSeries& series() const { return series_; }
  // The synthetic truth carried into the calibration's world (CalibrationFromTruth, as
  // `wingbeat fit --guess-from-truth`): with a bundle-adjusted calibration the truth's world
  // (the renderer's) and the calibration's (the target's) differ by a rigid motion.
  const KinematicSeries* truth() const { return truth_ ? &*truth_ : nullptr; }
  // The alignment used (none: no cameras_true.json beside the truth, truth used as it is).
  const std::optional<RigAlignment>& TruthAlignment() const { return truth_alignment_; }
  // Why the truth was not used (empty when it was, or when there is none).
  const QString& TruthNote() const { return truth_note_; }
  int NumViews() const { return recording_ ? recording_->NumCameras() : 0; }
  int FrameBegin() const { return recording_->SyncBegin(); }
  int FrameEnd() const { return recording_->SyncEnd(); }
  int CurrentFrame() const { return current_; }
  Eigen::Vector3d Up() const { return -Manifest().gravity_W.normalized(); }

  // Moves to frame k (clamped to the synchronized range); reads the three frames.
  void SetCurrentFrame(int k);

  // Whether KinematicsAt(k) has a pose to offer (a fit, an edit or the truth) rather than
  // the default pose: without one a fit starts from the automatic first-frame search.
  bool HasPoseFor(int k) const;
  // The pose shown at frame k: the series' frame k, else the nearest fitted frame before it,
  // else after it, else the truth's frame k, else a default pose at the rig's common focus.
  FrameKinematics KinematicsAt(int k) const;
  fitting::ModelParameters ParametersAt(int k) const;
  bool HasFit(int k) const { return IndexOf(k) >= 0; }
  // Replaces / inserts frame f.frame (angles at series().beta_ref); marks the session dirty.
  void SetKinematics(const FrameKinematics& f);
  void SetParameters(int k, const fitting::ModelParameters& p);
  // Frames of a fit run replace the same frames of the edited series.
  void MergeFits(const KinematicSeries& fits);
  // Frame k from the synthetic truth (re-expressed at β_ref); false when there is no truth.
  bool GuessFromTruth(int k);

  // Moves frame k's body (pose kept) to the point triangulated from the centroids of the
  // opaque-body masks (D > τ_body) of every view: a start for hand adjustment without truth.
  // False (and the pose unchanged) when a view sees no body.
  bool PlaceBodyAtSilhouettes(int k);

  PoseControls ControlsAt(int k) const;
  void SetControls(int k, const PoseControls& c);
  // Drag a wing tip in view `view` to `pixel`: the wing turns about its base (minimal rotation,
  // so ψ is kept as far as possible) until its tip (bending is zero at the tip, §6) lies on the
  // pixel's ray, at distance R from the base. Returns false when the ray misses.
  bool DragWingTip(int view, int wing, const Eigen::Vector2d& pixel);

  // The model of frame k projected into every view.
  std::vector<fitting::ProjectedModel> Project(int k) const;

  // Images of the current frame for the views (Format_RGB32). kResidual colours: silhouette's
  // wing mask only = red, model only = blue, both = white, over the dimmed frame.
  QImage ViewImage(int view, ViewMode mode);
  // IoU of the model and the silhouette per view at the current frame (the fit's overlap).
  std::vector<double> Overlaps();
  const std::vector<fitting::BackgroundModel>& Backgrounds();

  TimelineData Timeline();  // smooth curves cached until the series changes

  // Files.
  bool IsDirty() const { return dirty_; }
  std::filesystem::path ResultsPath() const { return results_path_; }
  std::filesystem::path AutosavePath() const;
  // fits.json + fits.csv (KinematicSeries::Save / SaveCsv, as FitBatch writes them).
  bool Save(QString* error);
  bool SaveAs(const std::filesystem::path& path, QString* error);
  bool WriteAutosave(QString* error);
  bool HasNewerAutosave() const;
  bool RestoreAutosave(QString* error);
  void SetAutosaveIntervalMs(int ms) { autosave_timer_.setInterval(ms); }

  // The analysis outputs into `folder` (default <results folder>/analysis), exactly what
  // `wingbeat analyse` writes (kinematics.json, kinematics.csv, curves.csv, plots/) plus
  // `wingbeat export --format cfd` and `--format dltdv` into folder/export.
  bool ExportAnalysis(const std::filesystem::path& folder, QStringList* written, QString* error,
                      int wingbeats = 6);

 signals:
  void Opened();
  void FrameChanged(int k);
  void ModelChanged(int k);   // one frame's pose changed (redraw the views)
  void SeriesChanged();       // frames added/replaced (redraw the timeline)
  void DirtyChanged(bool dirty);
  void Autosaved(QString path);

 private:
  int IndexOf(int k) const;
  // Replaces frame f.frame's entry or inserts it in frame order.
  void Store(const FrameKinematics& f);
  void SetDirty(bool d);
  void InvalidateAnalysis() { analysis_.reset(); analysis_error_.clear(); }
  FrameKinematics DefaultPose(int k) const;
  cv::Mat FrameImage(int view);  // current frame, [0, 1] CV_32F

  std::unique_ptr<Recording> recording_;
  std::unique_ptr<fitting::FrameFitter> fitter_;
  std::optional<KinematicSeries> truth_;  // in the calibration's world
  std::optional<RigAlignment> truth_alignment_;
  QString truth_note_;
  KinematicSeries series_;
  std::filesystem::path results_path_;
  int current_ = 0;
  bool dirty_ = false;
  std::vector<cv::Mat> frames_;  // current frame per view, CV_32F
  int frames_of_ = INT32_MIN;
  std::vector<fitting::BackgroundModel> backgrounds_;
  std::optional<AnalysisResult> analysis_;
  std::string analysis_error_;
  QTimer autosave_timer_;
};

// The message a dialog shows for a failed open: what failed and why (the exception's text
// names the file / field / folder).
QString OpenErrorMessage(const std::filesystem::path& path, const std::string& reason);

// A manifest for three (or any number of) cameras from image folders or video files: a folder
// gets an image_sequence with its numbering pattern found from the file names
// (prefix + %0Nd + extension), a file becomes a video source. Camera names are cam1, cam2, …
// Paths are stored relative to the manifest's folder where possible. Throws wingbeat::Error
// naming the folder that has no frames or a numbering it cannot read.
RecordingManifest ManifestFromSources(const std::vector<std::filesystem::path>& sources,
                                      const std::filesystem::path& manifest_path,
                                      const std::filesystem::path& calibration,
                                      const std::filesystem::path& morphology,
                                      double frame_rate_hz);

}  // namespace wingbeat::gui
