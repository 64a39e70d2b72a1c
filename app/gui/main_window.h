#pragma once
// The main window: three synchronized camera views with the model overlay, the timeline, and a
// side panel with frame navigation / playback, the view mode, the manual pose controls, the
// fitting buttons (worker thread, progress, cancel) and the export button. All state lives in
// the Session; this class only wires widgets to it.

#include <array>
#include <chrono>
#include <memory>

#include <QMainWindow>
#include <QTimer>

#include "app/gui/fit_worker.h"
#include "app/gui/session.h"

class QCheckBox;
class QComboBox;
class QGroupBox;
class QDoubleSpinBox;
class QLabel;
class QProgressBar;
class QPushButton;
class QSlider;
class QSpinBox;

namespace wingbeat::gui {

class ImageView;
class TimelineWidget;

class MainWindow : public QMainWindow {
  Q_OBJECT

 public:
  explicit MainWindow(QWidget* parent = nullptr);
  ~MainWindow() override;
  Session& session() { return session_; }
  // Opens with a dialog on failure (unless `quiet`); offers to restore a newer autosave.
  bool OpenRecording(const QString& path, const QString& results = {}, bool quiet = false);
  void ShowCalibration(bool modal);
  QWidget* CalibrationWindow() const { return calibration_window_; }
  // Fitting entry points (also used by the screenshot script and tests of the wiring).
  void StartFit(int first, std::optional<int> end, int wingbeats);
  bool FitRunning() const { return worker_ != nullptr; }
  // Frames merged into the session while the last fit ran (before it finished).
  int FramesShownDuringFit() const { return frames_shown_during_fit_; }
  double LastRedrawMs() const { return last_redraw_ms_; }
  // Scripted runs (screenshots, --fit-wingbeats): problems go to stderr, no modal boxes.
  void SetScripted(bool s) { scripted_ = s; }

 protected:
  void closeEvent(QCloseEvent* e) override;

 private:
  void BuildUi();
  QWidget* BuildControls();
  QGroupBox* BuildFrameGroup(QWidget* panel);
  QGroupBox* BuildBodyGroup(QWidget* panel);
  QGroupBox* BuildWingGroup(QWidget* panel, int w);  // w: 0 right, 1 left
  QGroupBox* BuildFitGroup(QWidget* panel);
  QGroupBox* BuildResultsGroup(QWidget* panel);
  void Redraw(bool images_too);
  void UpdateControls();
  void UpdateTimeline();
  void ControlsEdited();
  void UpdateTitle();
  bool Save();
  void ExportAnalysis();
  void NewRecording();
  void OpenDialog();
  bool MaybeSave();  // false: the user cancelled
  void Warn(const QString& title, const QString& text);

  Session session_;
  std::array<ImageView*, 3> views_{};
  TimelineWidget* timeline_ = nullptr;
  QSlider* frame_slider_ = nullptr;
  QSpinBox* frame_spin_ = nullptr;
  QPushButton* play_ = nullptr;
  QDoubleSpinBox* play_fps_ = nullptr;
  QTimer play_timer_;
  QTimer timeline_timer_;
  QComboBox* mode_ = nullptr;
  QCheckBox* overlay_ = nullptr;
  // Body: x, y, z (mm), yaw, body angle, roll (deg); wings: φ θ ψ (deg), d_m/R.
  std::array<QDoubleSpinBox*, 6> body_{};
  // Per wing: φ, θ, ψ, d_m/R, γ.
  std::array<std::array<QDoubleSpinBox*, 5>, 2> wing_{};
  std::array<std::array<QSlider*, 5>, 2> wing_slider_{};
  QPushButton* truth_button_ = nullptr;
  QSpinBox* fit_wingbeats_ = nullptr;
  QSpinBox* range_from_ = nullptr;
  QSpinBox* range_to_ = nullptr;
  std::array<QPushButton*, 3> fit_buttons_{};
  QPushButton* cancel_ = nullptr;
  QProgressBar* progress_ = nullptr;
  QLabel* fit_status_ = nullptr;
  QCheckBox* follow_fit_ = nullptr;  // move to each frame as it is fitted
  QLabel* frame_status_ = nullptr;
  std::unique_ptr<FitWorker> worker_;
  std::chrono::steady_clock::time_point fit_started_;
  bool updating_controls_ = false;
  bool dragging_ = false;
  double last_redraw_ms_ = 0;
  QWidget* calibration_window_ = nullptr;
  bool scripted_ = false;
  int frames_shown_during_fit_ = 0;
};

}  // namespace wingbeat::gui
