#include "app/gui/main_window.h"

#include <cmath>
#include <cstdio>

#include <QAction>
#include <QApplication>
#include <QCheckBox>
#include <QCloseEvent>
#include <QComboBox>
#include <QDockWidget>
#include <QDoubleSpinBox>
#include <QFileDialog>
#include <QFormLayout>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QKeySequence>
#include <QLabel>
#include <QMenuBar>
#include <QMessageBox>
#include <QProgressBar>
#include <QPushButton>
#include <QScrollArea>
#include <QShortcut>
#include <QSlider>
#include <QSpinBox>
#include <QSplitter>
#include <QStatusBar>
#include <QVBoxLayout>

#include "app/gui/calibration_view.h"
#include "app/gui/dialogs.h"
#include "app/gui/image_view.h"
#include "app/gui/timeline_widget.h"

namespace wingbeat::gui {

namespace fs = std::filesystem;

MainWindow::MainWindow(QWidget* parent) : QMainWindow(parent) {
  BuildUi();
  connect(&session_, &Session::FrameChanged, this, [this](int) {
    UpdateControls();
    Redraw(true);
    timeline_->SetCurrentFrame(session_.CurrentFrame());
  });
  connect(&session_, &Session::ModelChanged, this, [this](int k) {
    if (k != session_.CurrentFrame()) return;
    UpdateControls();
    Redraw(mode_->currentIndex() == static_cast<int>(ViewMode::kResidual));
  });
  // While a fit delivers frames, the timeline (which re-runs the analysis) redraws at most
  // every 250 ms; otherwise at once.
  timeline_timer_.setSingleShot(true);
  timeline_timer_.setInterval(250);
  connect(&timeline_timer_, &QTimer::timeout, this, [this] { UpdateTimeline(); });
  connect(&session_, &Session::SeriesChanged, this, [this] {
    if (!worker_) UpdateTimeline();
    else if (!timeline_timer_.isActive()) timeline_timer_.start();
  });
  connect(&session_, &Session::DirtyChanged, this, [this](bool) { UpdateTitle(); });
  connect(&session_, &Session::Autosaved, this,
          [this](const QString& p) { statusBar()->showMessage("autosaved to " + p, 4000); });
  connect(&play_timer_, &QTimer::timeout, this, [this] {
    if (!session_.IsOpen()) return;
    int k = session_.CurrentFrame() + 1;
    if (k >= session_.FrameEnd()) k = session_.FrameBegin();
    session_.SetCurrentFrame(k);
  });
  UpdateTitle();
}

MainWindow::~MainWindow() {
  if (worker_) {
    worker_->Cancel();
    worker_->wait();
  }
}

void MainWindow::BuildUi() {
  auto* file = menuBar()->addMenu("&File");
  file->addAction("&Open recording...", QKeySequence::Open, this, [this] { OpenDialog(); });
  file->addAction("&New recording from camera folders...", QKeySequence::New, this, [this] { NewRecording(); });
  file->addAction("&Save results", QKeySequence::Save, this, [this] { Save(); });
  file->addAction("Save results &as...", QKeySequence::SaveAs, this, [this] {
    const QString p = QFileDialog::getSaveFileName(this, "Save results", "fits.json", "fits (*.json)");
    QString error;
    if (!p.isEmpty() && !session_.SaveAs(p.toStdString(), &error)) Warn("Save", error);
  });
  file->addAction("&Export analysis...", this, [this] { ExportAnalysis(); });
  file->addSeparator();
  file->addAction("&Quit", QKeySequence::Quit, this, [this] { close(); });
  auto* view = menuBar()->addMenu("&View");
  view->addAction("&Calibration...", this, [this] { ShowCalibration(false); });
  view->addAction("&Reset zoom", this, [this] { for (auto* v : views_) v->ResetZoom(); });

  auto* central = new QSplitter(Qt::Vertical, this);
  auto* row = new QWidget(central);
  auto* row_layout = new QHBoxLayout(row);
  row_layout->setContentsMargins(2, 2, 2, 2);
  for (int c = 0; c < 3; ++c) {
    views_[c] = new ImageView(c, row);
    row_layout->addWidget(views_[c]);
    connect(views_[c], &ImageView::TipDragged, this, [this](int v, int w, QPointF px, bool done) {
      dragging_ = !done;
      session_.DragWingTip(v, w, Eigen::Vector2d(px.x(), px.y()));
      if (done) {
        UpdateTimeline();
        Redraw(true);
      }
    });
  }
  timeline_ = new TimelineWidget(central);
  connect(timeline_, &TimelineWidget::FrameClicked, this, [this](int k) { session_.SetCurrentFrame(k); });
  central->addWidget(row);
  central->addWidget(timeline_);
  central->setStretchFactor(0, 3);
  central->setStretchFactor(1, 1);
  setCentralWidget(central);

  auto* dock = new QDockWidget("Controls", this);
  dock->setFeatures(QDockWidget::NoDockWidgetFeatures);
  auto* scroll = new QScrollArea(dock);
  scroll->setWidget(BuildControls());
  scroll->setWidgetResizable(true);
  scroll->setMinimumWidth(330);
  dock->setWidget(scroll);
  addDockWidget(Qt::RightDockWidgetArea, dock);

  // Keyboard stepping.
  auto key = [this](QKeySequence seq, int step) {
    auto* s = new QShortcut(seq, this);
    connect(s, &QShortcut::activated, this, [this, step] {
      if (session_.IsOpen()) session_.SetCurrentFrame(session_.CurrentFrame() + step);
    });
  };
  key(Qt::Key_Right, 1);
  key(Qt::Key_Left, -1);
  key(Qt::Key_Period, 1);
  key(Qt::Key_Comma, -1);
  key(Qt::Key_PageDown, 10);
  key(Qt::Key_PageUp, -10);
  auto* space = new QShortcut(Qt::Key_Space, this);
  connect(space, &QShortcut::activated, this, [this] { play_->toggle(); });
  statusBar()->addPermanentWidget(frame_status_ = new QLabel(this));
  resize(1600, 950);
}

namespace {

// A spin box for the pose controls: typed values apply on Enter, not per keystroke.
QDoubleSpinBox* PoseSpinBox(QWidget* parent, double lo, double hi, double step, int decimals) {
  auto* s = new QDoubleSpinBox(parent);
  s->setRange(lo, hi);
  s->setSingleStep(step);
  s->setDecimals(decimals);
  s->setKeyboardTracking(false);
  return s;
}

}  // namespace

QWidget* MainWindow::BuildControls() {
  auto* panel = new QWidget;
  auto* v = new QVBoxLayout(panel);
  v->addWidget(BuildFrameGroup(panel));
  v->addWidget(BuildBodyGroup(panel));
  for (int w = 0; w < 2; ++w) v->addWidget(BuildWingGroup(panel, w));
  v->addWidget(BuildFitGroup(panel));
  v->addWidget(BuildResultsGroup(panel));
  v->addStretch(1);
  return panel;
}

QGroupBox* MainWindow::BuildFrameGroup(QWidget* panel) {
  auto* nav = new QGroupBox("Frame", panel);
  auto* ng = new QGridLayout(nav);
  frame_slider_ = new QSlider(Qt::Horizontal, nav);
  frame_spin_ = new QSpinBox(nav);
  play_ = new QPushButton("Play", nav);
  play_->setCheckable(true);
  play_fps_ = new QDoubleSpinBox(nav);
  play_fps_->setRange(0.5, 200);
  play_fps_->setValue(15);
  play_fps_->setSuffix(" frames/s");
  mode_ = new QComboBox(nav);
  mode_->addItems({"Raw", "Contrast stretched", "Background subtracted", "Residual (model vs silhouette)"});
  overlay_ = new QCheckBox("Model overlay", nav);
  overlay_->setChecked(true);
  ng->addWidget(frame_slider_, 0, 0, 1, 2);
  ng->addWidget(frame_spin_, 0, 2);
  ng->addWidget(play_, 1, 0);
  ng->addWidget(play_fps_, 1, 1, 1, 2);
  ng->addWidget(mode_, 2, 0, 1, 2);
  ng->addWidget(overlay_, 2, 2);
  connect(frame_slider_, &QSlider::valueChanged, this, [this](int k) { session_.SetCurrentFrame(k); });
  connect(frame_spin_, &QSpinBox::valueChanged, this, [this](int k) { session_.SetCurrentFrame(k); });
  connect(play_, &QPushButton::toggled, this, [this](bool on) {
    play_->setText(on ? "Pause" : "Play");
    if (on) play_timer_.start(static_cast<int>(1000 / play_fps_->value()));
    else play_timer_.stop();
  });
  connect(play_fps_, &QDoubleSpinBox::valueChanged, this,
          [this](double fps) { play_timer_.setInterval(static_cast<int>(1000 / fps)); });
  connect(mode_, &QComboBox::currentIndexChanged, this, [this] { Redraw(true); });
  connect(overlay_, &QCheckBox::toggled, this, [this] { Redraw(false); });
  return nav;
}

QGroupBox* MainWindow::BuildBodyGroup(QWidget* panel) {
  auto* body = new QGroupBox("Body pose (hinge midpoint in W; angles)", panel);
  auto* bf = new QFormLayout(body);
  const char* body_names[6] = {"x (mm)", "y (mm)", "z (mm)", "yaw (deg)", "body angle (deg)", "roll (deg)"};
  for (int i = 0; i < 6; ++i) {
    body_[i] = i < 3 ? PoseSpinBox(body, -1000, 1000, 0.01, 4) : PoseSpinBox(body, -360, 360, 1, 2);
    bf->addRow(body_names[i], body_[i]);
    connect(body_[i], &QDoubleSpinBox::valueChanged, this, [this] { ControlsEdited(); });
  }
  return body;
}

QGroupBox* MainWindow::BuildWingGroup(QWidget* panel, int w) {
  const char* wing_names[5] = {"phi (deg)", "theta (deg)", "psi (deg)", "d_m / R",
                               "gamma fold (deg)"};
  auto* g = new QGroupBox(w == 0 ? "Right wing (orange)" : "Left wing (cyan)", panel);
  auto* gl = new QGridLayout(g);
  for (int q = 0; q < 5; ++q) {
    const bool bend = q == 3;
    wing_[w][q] = bend ? PoseSpinBox(g, -0.5, 0.5, 0.01, 3) : PoseSpinBox(g, -400, 400, 1, 2);
    wing_slider_[w][q] = new QSlider(Qt::Horizontal, g);
    wing_slider_[w][q]->setRange(bend ? -300 : -1800, bend ? 300 : 1800);  // 0.1 deg / 0.001
    gl->addWidget(new QLabel(wing_names[q], g), q, 0);
    gl->addWidget(wing_slider_[w][q], q, 1);
    gl->addWidget(wing_[w][q], q, 2);
    const double unit = bend ? 1000.0 : 10.0;
    if (q == 4) {
      wing_[w][q]->setRange(-180, 180);
      wing_slider_[w][q]->setRange(-1800, 1800);
      const QString tip = "the hindwing's fold about its leading edge (+: toward the dorsal "
                          "side); folds only with wing.hindwing_boundary_xi_eta_mm";
      wing_[w][q]->setToolTip(tip);
      wing_slider_[w][q]->setToolTip(tip);
    }
    connect(wing_[w][q], &QDoubleSpinBox::valueChanged, this, [this] { ControlsEdited(); });
    connect(wing_slider_[w][q], &QSlider::valueChanged, this, [this, w, q, unit](int s) {
      if (updating_controls_) return;
      wing_[w][q]->setValue(s / unit);
    });
  }
  return g;
}

QGroupBox* MainWindow::BuildFitGroup(QWidget* panel) {
  auto* fit = new QGroupBox("Fit (the fitting library, as `wingbeat fit`)", panel);
  auto* fg = new QGridLayout(fit);
  truth_button_ = new QPushButton("Guess this frame from truth", fit);
  auto* place = new QPushButton("Move the body onto the silhouettes", fit);
  connect(place, &QPushButton::clicked, this, [this] {
    if (!session_.PlaceBodyAtSilhouettes(session_.CurrentFrame()))
      Warn("Place body", "A view sees no opaque body in this frame.");
    UpdateTimeline();
  });
  fit_buttons_[0] = new QPushButton("Fit this frame", fit);
  fit_buttons_[1] = new QPushButton("Fit forward from here", fit);
  fit_wingbeats_ = new QSpinBox(fit);
  fit_wingbeats_->setRange(0, 1000);
  fit_wingbeats_->setValue(6);
  fit_wingbeats_->setSuffix(" wingbeats");
  fit_buttons_[2] = new QPushButton("Fit range", fit);
  range_from_ = new QSpinBox(fit);
  range_to_ = new QSpinBox(fit);
  cancel_ = new QPushButton("Cancel", fit);
  cancel_->setEnabled(false);
  progress_ = new QProgressBar(fit);
  fit_status_ = new QLabel(fit);
  fit_status_->setWordWrap(true);
  follow_fit_ = new QCheckBox("Show each frame as it is fitted", fit);
  follow_fit_->setChecked(true);
  fg->addWidget(truth_button_, 0, 0, 1, 3);
  fg->addWidget(place, 1, 0, 1, 3);
  fg->addWidget(fit_buttons_[0], 2, 0, 1, 3);
  fg->addWidget(fit_buttons_[1], 3, 0, 1, 2);
  fg->addWidget(fit_wingbeats_, 3, 2);
  fg->addWidget(fit_buttons_[2], 4, 0);
  fg->addWidget(range_from_, 4, 1);
  fg->addWidget(range_to_, 4, 2);
  fg->addWidget(progress_, 5, 0, 1, 2);
  fg->addWidget(cancel_, 5, 2);
  fg->addWidget(follow_fit_, 6, 0, 1, 3);
  fg->addWidget(fit_status_, 7, 0, 1, 3);
  connect(truth_button_, &QPushButton::clicked, this, [this] {
    if (!session_.GuessFromTruth(session_.CurrentFrame()))
      QMessageBox::information(this, "Truth", "This recording has no ground truth for this frame.");
  });
  connect(fit_buttons_[0], &QPushButton::clicked, this,
          [this] { StartFit(session_.CurrentFrame(), session_.CurrentFrame() + 1, 0); });
  connect(fit_buttons_[1], &QPushButton::clicked, this, [this] {
    StartFit(session_.CurrentFrame(), std::nullopt, fit_wingbeats_->value());
  });
  connect(fit_buttons_[2], &QPushButton::clicked, this, [this] {
    StartFit(range_from_->value(), range_to_->value() + 1, 0);
  });
  connect(cancel_, &QPushButton::clicked, this, [this] {
    if (worker_) worker_->Cancel();
    fit_status_->setText("cancelling after the current frame...");
  });
  return fit;
}

QGroupBox* MainWindow::BuildResultsGroup(QWidget* panel) {
  auto* out = new QGroupBox("Results", panel);
  auto* ol = new QVBoxLayout(out);
  auto* save = new QPushButton("Save results (fits.json + fits.csv)", out);
  auto* exp = new QPushButton("Analyse && export (kinematics, curves, plots, CFD, DLTdv)", out);
  auto* calib = new QPushButton("Calibration view...", out);
  ol->addWidget(save);
  ol->addWidget(exp);
  ol->addWidget(calib);
  connect(save, &QPushButton::clicked, this, [this] { Save(); });
  connect(exp, &QPushButton::clicked, this, [this] { ExportAnalysis(); });
  connect(calib, &QPushButton::clicked, this, [this] { ShowCalibration(false); });
  return out;
}

bool MainWindow::OpenRecording(const QString& path, const QString& results, bool quiet) {
  if (!MaybeSave()) return false;
  QString error;
  if (!session_.Open(path.toStdString(), &error, results.toStdString())) {
    if (!quiet) QMessageBox::critical(this, "Open recording", error);
    else qWarning("%s", qPrintable(error));
    return false;
  }
  {
    const QSignalBlocker b1(frame_slider_), b2(frame_spin_), b3(range_from_), b4(range_to_);
    for (QSpinBox* s : {frame_spin_, range_from_, range_to_})
      s->setRange(session_.FrameBegin(), session_.FrameEnd() - 1);
    frame_slider_->setRange(session_.FrameBegin(), session_.FrameEnd() - 1);
    range_from_->setValue(session_.FrameBegin());
    range_to_->setValue(session_.FrameEnd() - 1);
  }
  truth_button_->setEnabled(session_.truth() != nullptr);
  if (const auto& a = session_.TruthAlignment())
    truth_button_->setToolTip(QString("truth carried into the calibration's world through the true "
                                      "cameras: %1 deg, %2 mm (rms %3 um)")
                                  .arg(RadToDeg(Eigen::AngleAxisd(a->to_from_from.rotation).angle()), 0, 'f', 2)
                                  .arg(a->to_from_from.translation.norm(), 0, 'f', 3)
                                  .arg(1000 * a->rms_mm, 0, 'f', 2));
  if (!session_.TruthNote().isEmpty()) Warn("Truth", session_.TruthNote());
  if (!quiet && session_.HasNewerAutosave()) {
    const auto answer = QMessageBox::question(
        this, "Autosave",
        QString("An autosave newer than the results file exists:\n%1\n\nRestore it?")
            .arg(QString::fromStdString(session_.AutosavePath().string())));
    if (answer == QMessageBox::Yes && !session_.RestoreAutosave(&error))
      Warn("Autosave", error);
  }
  for (auto* v : views_) v->ResetZoom();
  UpdateControls();
  UpdateTimeline();
  Redraw(true);
  UpdateTitle();
  return true;
}

void MainWindow::OpenDialog() {
  const QString p = QFileDialog::getOpenFileName(this, "Open recording", {}, "Recording manifest (*.json)");
  if (!p.isEmpty()) OpenRecording(p);
}

void MainWindow::NewRecording() {
  NewRecordingDialog d(this);
  if (d.exec() == QDialog::Accepted) OpenRecording(QString::fromStdString(d.ManifestPath().string()));
}

void MainWindow::Redraw(bool images_too) {
  if (!session_.IsOpen()) return;
  const auto t0 = std::chrono::steady_clock::now();
  const int k = session_.CurrentFrame();
  const ViewMode mode = static_cast<ViewMode>(mode_->currentIndex());
  const std::vector<fitting::ProjectedModel> models = session_.Project(k);
  std::vector<double> iou;
  if (!dragging_ && images_too) iou = session_.Overlaps();
  for (int c = 0; c < std::min<int>(3, session_.NumViews()); ++c) {
    if (images_too) views_[c]->SetImage(session_.ViewImage(c, mode));
    views_[c]->SetModel(overlay_->isChecked() ? std::optional(models[c]) : std::nullopt);
    QString title = QString("%1   frame %2").arg(QString::fromStdString(session_.recording().camera(c).name)).arg(k);
    if (c < static_cast<int>(iou.size())) title += QString("   IoU model/silhouette %1").arg(iou[c], 0, 'f', 2);
    title += session_.HasFit(k) ? "   [in results]" : "   [not fitted: shows nearest]";
    views_[c]->SetTitle(title);
    views_[c]->repaint();
  }
  last_redraw_ms_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  frame_status_->setText(QString("redraw %1 ms").arg(last_redraw_ms_, 0, 'f', 1));
}

void MainWindow::UpdateControls() {
  if (!session_.IsOpen()) return;
  updating_controls_ = true;
  const int k = session_.CurrentFrame();
  const QSignalBlocker b1(frame_slider_), b2(frame_spin_);
  frame_slider_->setValue(k);
  frame_spin_->setValue(k);
  const PoseControls c = session_.ControlsAt(k);
  const double body[6] = {c.x_mm, c.y_mm, c.z_mm, c.yaw_deg, c.body_angle_deg, c.roll_deg};
  for (int i = 0; i < 6; ++i) {
    const QSignalBlocker b(body_[i]);
    body_[i]->setValue(body[i]);
  }
  for (int w = 0; w < 2; ++w) {
    const double vals[5] = {c.phi_deg[w], c.theta_deg[w], c.psi_deg[w], c.dm_over_r[w],
                            c.gamma_deg[w]};
    for (int q = 0; q < 5; ++q) {
      const QSignalBlocker b(wing_[w][q]), bs(wing_slider_[w][q]);
      wing_[w][q]->setValue(vals[q]);
      wing_slider_[w][q]->setValue(static_cast<int>(std::lround(vals[q] * (q == 3 ? 1000 : 10))));
    }
  }
  updating_controls_ = false;
}

void MainWindow::ControlsEdited() {
  if (updating_controls_ || !session_.IsOpen()) return;
  PoseControls c;
  c.x_mm = body_[0]->value();
  c.y_mm = body_[1]->value();
  c.z_mm = body_[2]->value();
  c.yaw_deg = body_[3]->value();
  c.body_angle_deg = body_[4]->value();
  c.roll_deg = body_[5]->value();
  for (int w = 0; w < 2; ++w) {
    c.phi_deg[w] = wing_[w][0]->value();
    c.theta_deg[w] = wing_[w][1]->value();
    c.psi_deg[w] = wing_[w][2]->value();
    c.dm_over_r[w] = wing_[w][3]->value();
    c.gamma_deg[w] = wing_[w][4]->value();
  }
  session_.SetControls(session_.CurrentFrame(), c);
  UpdateTimeline();
}

void MainWindow::UpdateTimeline() {
  if (!session_.IsOpen()) return;
  timeline_->SetData(session_.Timeline(), session_.FrameBegin(), session_.FrameEnd());
  timeline_->SetCurrentFrame(session_.CurrentFrame());
}

void MainWindow::UpdateTitle() {
  QString t = "wingbeat-gui";
  if (session_.IsOpen())
    t += " - " + QString::fromStdString(session_.Manifest().manifest_path.string()) + " -> " +
         QString::fromStdString(session_.ResultsPath().filename().string()) + (session_.IsDirty() ? " *" : "");
  setWindowTitle(t);
}

void MainWindow::StartFit(int first, std::optional<int> end, int wingbeats) {
  if (!session_.IsOpen() || worker_) return;
  FitRequest r;
  r.manifest = session_.Manifest().manifest_path;
  r.rig = session_.rig();
  r.morphology = session_.morphology();
  r.initial = session_.KinematicsAt(first);
  r.auto_start = !session_.HasPoseFor(first);
  r.beta_ref = session_.series().beta_ref;
  r.first = first;
  r.end = end;
  r.wingbeats = wingbeats;
  worker_ = std::make_unique<FitWorker>(r);
  for (auto* b : fit_buttons_) b->setEnabled(false);
  cancel_->setEnabled(true);
  progress_->setRange(0, 0);
  fit_status_->setText("preparing (background model)...");
  fit_started_ = std::chrono::steady_clock::now();
  connect(worker_.get(), &FitWorker::ProgressChanged, this, [this](long done, long total, const QString& stage) {
    progress_->setRange(0, static_cast<int>(total));
    progress_->setValue(static_cast<int>(done));
    fit_status_->setText(QString("%1 %2 / %3").arg(stage).arg(done).arg(total));
  });
  // Frames as they are fitted: into the session's series (timeline), the views follow.
  frames_shown_during_fit_ = 0;
  connect(worker_.get(), &FitWorker::FramesFitted, this, [this] {
    if (!worker_) return;
    const KinematicSeries part = worker_->TakeFitted();
    if (part.frames.empty()) return;
    if (worker_->isRunning()) frames_shown_during_fit_ += static_cast<int>(part.frames.size());
    session_.MergeFits(part);
    if (follow_fit_->isChecked()) session_.SetCurrentFrame(part.frames.back().frame);
  });
  connect(worker_.get(), &QThread::finished, this, [this] {
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - fit_started_).count();
    const KinematicSeries result = worker_->result();
    const QString error = worker_->error();
    const bool cancelled = worker_->Cancelled();
    worker_->TakeFitted();  // the result has them all
    worker_.reset();
    for (auto* b : fit_buttons_) b->setEnabled(true);
    cancel_->setEnabled(false);
    progress_->setRange(0, 1);
    progress_->setValue(1);
    if (!error.isEmpty()) {
      fit_status_->setText("fit failed (the frames fitted before it are kept, unsaved)");
      Warn("Fit", "The fit failed:\n\n" + error);
      return;
    }
    int flagged = 0;
    for (const auto& f : result.frames) flagged += f.valid ? 0 : 1;
    session_.MergeFits(result);
    if (follow_fit_->isChecked() && !result.frames.empty())
      session_.SetCurrentFrame(result.frames.back().frame);
    fit_status_->setText(QString("%1fitted %2 frames in %3 s, %4 flagged (unsaved: Save writes %5)")
                             .arg(cancelled ? "cancelled: " : "")
                             .arg(result.frames.size()).arg(s, 0, 'f', 1).arg(flagged)
                             .arg(QString::fromStdString(session_.ResultsPath().filename().string())));
    Redraw(true);
  });
  worker_->start();
}

void MainWindow::Warn(const QString& title, const QString& text) {
  if (scripted_) std::fprintf(stderr, "%s: %s\n", qPrintable(title), qPrintable(text));
  else QMessageBox::warning(this, title, text);
}

bool MainWindow::Save() {
  QString error;
  if (!session_.Save(&error)) {
    Warn("Save", error);
    return false;
  }
  statusBar()->showMessage("saved " + QString::fromStdString(session_.ResultsPath().string()), 5000);
  return true;
}

void MainWindow::ExportAnalysis() {
  if (!session_.IsOpen()) return;
  if (session_.IsDirty()) {
    const auto a = QMessageBox::question(this, "Export",
                                         "Save the results first (the analysis reads what is saved)?",
                                         QMessageBox::Save | QMessageBox::Cancel);
    if (a != QMessageBox::Save || !Save()) return;
  }
  const fs::path folder = session_.ResultsPath().parent_path() / "analysis";
  if (fs::exists(folder) &&
      QMessageBox::question(this, "Export", QString("%1 exists. Overwrite its files?")
                                                .arg(QString::fromStdString(folder.string()))) != QMessageBox::Yes)
    return;
  QApplication::setOverrideCursor(Qt::WaitCursor);
  QStringList written;
  QString error;
  const bool ok = session_.ExportAnalysis(folder, &written, &error);
  QApplication::restoreOverrideCursor();
  if (!ok) {
    Warn("Export", error);
    return;
  }
  QMessageBox::information(this, "Export", QString("Wrote %1 files:\n\n%2").arg(written.size()).arg(written.join("\n")));
}

void MainWindow::ShowCalibration(bool modal) {
  if (!session_.IsOpen()) return;
  fs::path images = FindCalibrationImages(session_.Manifest().manifest_path);
  if (images.empty() && !modal) {
    const QString p = QFileDialog::getOpenFileName(this, "calibration_images.json", {}, "*.json");
    if (p.isEmpty()) return;
    images = p.toStdString();
  }
  const auto& m = session_.Manifest();
  auto* d = new CalibrationDialog(images, m.calibration.empty() ? fs::path() : m.Resolve(m.calibration), this);
  d->setAttribute(Qt::WA_DeleteOnClose);
  if (!d->ShowPose(0)) {
    d->close();
    return;
  }
  calibration_window_ = d;
  connect(d, &QObject::destroyed, this, [this] { calibration_window_ = nullptr; });
  d->show();
}

bool MainWindow::MaybeSave() {
  if (!session_.IsDirty()) return true;
  const auto a = QMessageBox::question(
      this, "Unsaved changes",
      "The results have unsaved changes (an autosave is kept). Save them to " +
          QString::fromStdString(session_.ResultsPath().string()) + "?",
      QMessageBox::Save | QMessageBox::Discard | QMessageBox::Cancel);
  if (a == QMessageBox::Cancel) return false;
  if (a == QMessageBox::Save) return Save();
  return true;
}

void MainWindow::closeEvent(QCloseEvent* e) {
  if (worker_) {
    worker_->Cancel();
    worker_->wait();
  }
  if (MaybeSave()) e->accept();
  else e->ignore();
}

}  // namespace wingbeat::gui
