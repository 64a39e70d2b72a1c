// QtTest suite of the GUI's logic (app/gui: Session, FitWorker, overlay, calibration view),
// headless on the offscreen platform. The recording is sample_frames/ through manifests in a
// scratch folder (nothing is written into sample_frames/): one with the renderer's true
// cameras (truth/cameras_true.json), one with sample_frames' own bundle-adjusted
// calibration.json, whose world is the target's, not the truth's.

#include <chrono>
#include <cmath>
#include <filesystem>
#include <cstdlib>
#include <fstream>
#include <functional>

#include <QPainter>
#include <QSignalSpy>
#include <QTemporaryDir>
#include <QtTest>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "app/gui/calibration_view.h"
#include "app/gui/fit_worker.h"
#include "app/gui/overlay.h"
#include "app/gui/session.h"
#include "calib/rig_alignment.h"
#include "core/json_io.h"
#include "core/truth_io.h"
#include "fitting/accuracy.h"
#include "fitting/insect_model.h"

using namespace wingbeat;
using namespace wingbeat::gui;
namespace fs = std::filesystem;

namespace {

const fs::path kSample = fs::path(WINGBEAT_SOURCE_DIR) / "sample_frames";

int CountFrames(const fs::path& folder) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(folder)) n += e.path().extension() == ".png" ? 1 : 0;
  return n;
}

// sample_frames/recording.json with absolute paths and the true rig.
fs::path WriteTrueCameraManifest(const fs::path& dir) {
  nlohmann::json m = ReadJsonFile(kSample / "recording.json");
  for (auto& c : m["cameras"]) c["source"]["folder"] = (kSample / c["source"]["folder"].get<std::string>()).string();
  m["calibration"] = (kSample / "truth" / "cameras_true.json").string();
  m["morphology"] = (kSample / "morphology.json").string();
  m["truth"] = (kSample / "truth" / "truth.json").string();
  const fs::path p = dir / "recording.json";
  std::ofstream(p) << m.dump(1);
  return p;
}

// sample_frames/recording.json with absolute paths and a bundle-adjusted calibration of its
// target images (`wingbeat calibrate`, written here: the checkout's own calibration.json is
// the demo's output and not tracked).
fs::path WriteCalibratedManifest(const fs::path& dir, const fs::path& calibration) {
  const fs::path p = WriteTrueCameraManifest(dir);
  nlohmann::json m = ReadJsonFile(p);
  m["calibration"] = calibration.string();
  const fs::path q = dir / "recording_calibrated.json";
  std::ofstream(q) << m.dump(1);
  return q;
}

double Dist(const cv::Point2f& a, const Eigen::Vector2d& b) { return std::hypot(a.x - b.x(), a.y - b.y()); }

}  // namespace

class GuiTest : public QObject {
  Q_OBJECT

 private:
  QTemporaryDir dir_;
  fs::path manifest_, calibrated_, calibration_;

  // Fits [first, end) from the truth's pose of `first` in a worker, merging the frames into
  // the session as they come (what MainWindow does); `on_frames` runs in this thread.
  struct Delivery {
    bool worker_running;
    size_t series_frames;
  };
  std::vector<Delivery> FitWhileMerging(Session& s, FitWorker& w, const std::function<void()>& on_frames = {}) {
    std::vector<Delivery> deliveries;
    QEventLoop loop;
    connect(&w, &FitWorker::FramesFitted, &loop, [&] {
      const KinematicSeries part = w.TakeFitted();
      if (part.frames.empty()) return;
      const bool running = w.isRunning();
      s.MergeFits(part);
      deliveries.push_back({running, s.series().frames.size()});
      if (on_frames) on_frames();
    });
    connect(&w, &QThread::finished, &loop, &QEventLoop::quit, Qt::QueuedConnection);
    w.start();
    QTimer::singleShot(120000, &loop, &QEventLoop::quit);
    loop.exec();
    w.wait();
    QCoreApplication::processEvents();  // deliveries queued before finished
    return deliveries;
  }

  FitRequest RequestFrom(const Session& s, const fs::path& manifest, int first, int end) {
    FitRequest r;
    r.manifest = manifest;
    r.rig = s.rig();
    r.morphology = s.morphology();
    r.initial = s.KinematicsAt(first);
    r.beta_ref = s.series().beta_ref;
    r.first = first;
    r.end = end;
    return r;
  }

 private slots:
  void initTestCase() {
    QVERIFY(dir_.isValid());
    manifest_ = WriteTrueCameraManifest(dir_.path().toStdString());
    calibration_ = fs::path(dir_.path().toStdString()) / "calibration.json";
    const std::string cmd = std::string(WINGBEAT_CLI) + " calibrate " +
                            (kSample / "calibration" / "calibration_images.json").string() +
                            " -o " + calibration_.string() + " > /dev/null 2>&1";
    QCOMPARE(std::system(cmd.c_str()), 0);
    calibrated_ = WriteCalibratedManifest(dir_.path().toStdString(), calibration_);
  }

  // With the bundle-adjusted calibration, "Guess from truth" carries the truth through the
  // true cameras into the calibration's world (CalibrationFromTruth, as `wingbeat fit
  // --guess-from-truth`): the truth's body points then project, through the calibration, onto
  // the pixels the renderer put them at (true cameras), and the model covers the silhouette.
  void GuessFromTruthWithBundleAdjustedCalibration() {
    Session s;
    QString error;
    QVERIFY2(s.Open(calibrated_, &error), qPrintable(error));
    QVERIFY2(s.truth() != nullptr, qPrintable(s.TruthNote()));
    QVERIFY(s.TruthAlignment().has_value());
    const RigAlignment& a = *s.TruthAlignment();
    const double angle_deg = RadToDeg(Eigen::AngleAxisd(a.to_from_from.rotation).angle());
    qInfo("truth -> calibration world: %.2f deg, %.3f mm, rms %.3f um over %d points", angle_deg,
          a.to_from_from.translation.norm(), 1000 * a.rms_mm, a.points);
    QVERIFY2(a.rms_mm < 0.002, qPrintable(QString("rms %1 mm").arg(a.rms_mm)));  // < 2 µm
    // The same transform the CLI computes.
    const KinematicSeries raw = LoadSyntheticTruth(kSample / "truth" / "truth.json");
    const CameraRig true_rig = CameraRig::Load(kSample / "truth" / "cameras_true.json");
    const RigAlignment cli = CalibrationFromTruth(raw, s.morphology().body, true_rig, s.rig());
    QVERIFY((cli.to_from_from.translation - a.to_from_from.translation).norm() < 1e-12);
    const int k = 20;
    s.SetCurrentFrame(k);
    QVERIFY(s.GuessFromTruth(k));
    const FrameKinematics* t = nullptr;
    for (const auto& f : raw.frames)
      if (f.frame == k) t = &f;
    QVERIFY(t);
    const BodyMorphology& body = s.morphology().body;
    double worst_px = 0;
    for (const Eigen::Vector3d& x_b : {body.head_b, body.abdomen_tip_b, body.right_hinge_b, body.left_hinge_b})
      for (int c = 0; c < 3; ++c) {
        const Eigen::Vector2d rendered = true_rig.cameras[c].Project(t->world_from_body * x_b);
        const Eigen::Vector2d shown = s.rig().cameras[c].Project(s.KinematicsAt(k).world_from_body * x_b);
        worst_px = std::max(worst_px, (rendered - shown).norm());
      }
    qInfo("truth body points: calibration vs true-camera projection, worst %.3f px", worst_px);
    QVERIFY2(worst_px < 0.5, qPrintable(QString("%1 px").arg(worst_px)));
    const std::vector<double> iou = s.Overlaps();
    for (double v : iou) QVERIFY2(v > 0.6, qPrintable(QString("IoU %1").arg(v)));
    // The truth's pose taken as it is (no alignment) lands off the insect in these views.
    FrameKinematics unaligned = s.KinematicsAt(k);
    unaligned.world_from_body = t->world_from_body;
    s.SetKinematics(unaligned);
    double best_unaligned = 0;
    for (double v : s.Overlaps()) best_unaligned = std::max(best_unaligned, v);
    qInfo("IoU aligned %.2f %.2f %.2f, unaligned at most %.2f", iou[0], iou[1], iou[2], best_unaligned);
    QVERIFY2(best_unaligned < 0.3, qPrintable(QString("unaligned IoU %1").arg(best_unaligned)));
  }

  // The true cameras' manifest: the truth's world is the calibration's (identity alignment).
  void TruthAlignmentIdentityWithTrueCameras() {
    Session s;
    QString error;
    QVERIFY(s.Open(manifest_, &error));
    QVERIFY(s.TruthAlignment().has_value());
    const Rigid3d& t = s.TruthAlignment()->to_from_from;
    QVERIFY2(t.translation.norm() < 1e-6 && Eigen::AngleAxisd(t.rotation).angle() < 1e-6,
             qPrintable(QString("%1 mm").arg(t.translation.norm())));
  }

  // A fit's frames reach the session's series while the worker still runs (the views and
  // timeline redraw on SeriesChanged), in order, and at the end equal the final result, which
  // the backward pass and the refinement revised (delivered again, whole).
  void FramesArriveDuringTheFit() {
    Session s;
    QString error;
    QVERIFY(s.Open(calibrated_, &error));
    QVERIFY(s.GuessFromTruth(50));
    const size_t before = s.series().frames.size();  // frame 50's guess
    FitWorker w(RequestFrom(s, calibrated_, 50, 54));
    QSignalSpy series_changed(&s, &Session::SeriesChanged);
    const auto deliveries = FitWhileMerging(s, w);
    QVERIFY2(w.error().isEmpty(), qPrintable(w.error()));
    QCOMPARE(w.result().frames.size(), size_t(4));
    int during = 0;
    for (size_t i = 0; i < deliveries.size(); ++i) {
      during += deliveries[i].worker_running ? 1 : 0;
      // New frames in order; the last delivery, the revised result, may bring none.
      if (i > 0) QVERIFY(deliveries[i].series_frames >= deliveries[i - 1].series_frames);
    }
    qInfo("%zu deliveries, %d while the worker ran", deliveries.size(), during);
    // The checkpoint trails the fit by one frame: frames 50..52 arrive while it runs.
    QVERIFY2(during >= 2, qPrintable(QString("%1 deliveries during the fit").arg(during)));
    QVERIFY(series_changed.count() >= during);
    QCOMPARE(s.series().frames.size(), before + 3);  // 51, 52, 53 new; 50 replaced
    for (const FrameKinematics& f : w.result().frames) {
      QVERIFY(s.HasFit(f.frame));
      QVERIFY(std::abs(s.KinematicsAt(f.frame).wings[0].phi - f.wings[0].phi) < 1e-9);
    }
  }

  // Cancel from the GUI thread at the first frames shown: the fit stops at the next frame and
  // the frames fitted so far stay in the session.
  void CancelAfterFramesShown() {
    Session s;
    QString error;
    QVERIFY(s.Open(calibrated_, &error));
    QVERIFY(s.GuessFromTruth(60));
    FitWorker w(RequestFrom(s, calibrated_, 60, 160));
    FitWhileMerging(s, w, [&w] { w.Cancel(); });
    QVERIFY(w.Cancelled());
    QVERIFY2(w.error().isEmpty(), qPrintable(w.error()));
    const size_t n = w.result().frames.size();
    QVERIFY2(n >= 2 && n <= 4, qPrintable(QString("%1 frames after cancel").arg(n)));
    for (const FrameKinematics& f : w.result().frames) QVERIFY(s.HasFit(f.frame));
    QVERIFY(!s.HasFit(60 + static_cast<int>(n)));
  }

  void OpensSampleAndStepsFrames() {
    Session s;
    QString error;
    QSignalSpy frames(&s, &Session::FrameChanged);
    QVERIFY2(s.Open(manifest_, &error), qPrintable(error));
    QCOMPARE(s.NumViews(), 3);
    QCOMPARE(s.FrameEnd() - s.FrameBegin(), CountFrames(kSample / "cam1"));
    QVERIFY(s.truth() != nullptr);
    QVERIFY(!s.IsDirty());
    s.SetCurrentFrame(5);
    QCOMPARE(s.CurrentFrame(), 5);
    s.SetCurrentFrame(100000);  // clamped
    QCOMPARE(s.CurrentFrame(), s.FrameEnd() - 1);
    QVERIFY(frames.count() >= 3);
    QCOMPARE(s.ResultsPath(), fs::path(dir_.path().toStdString()) / "fits.json");
  }

  // The truth's pose projected through the true cameras covers the silhouette: the overlay, the
  // residual view and the IoU agree with the renderer (model and renderer share the planform).
  void TruthOverlayMatchesSilhouette() {
    Session s;
    QString error;
    QVERIFY2(s.Open(manifest_, &error), qPrintable(error));
    s.SetCurrentFrame(20);
    QVERIFY(s.GuessFromTruth(20));
    QVERIFY(s.IsDirty());
    const std::vector<double> iou = s.Overlaps();
    QCOMPARE(iou.size(), size_t(3));
    for (double v : iou) QVERIFY2(v > 0.6, qPrintable(QString("IoU %1").arg(v)));
    // A wrong pose (body moved 0.35 mm, ≥ 0.28 mm ≈ 35 px across every view) must overlap far less.
    PoseControls c = s.ControlsAt(20);
    c.x_mm += 0.2;
    c.y_mm += 0.2;
    c.z_mm += 0.2;
    s.SetControls(20, c);
    for (double v : s.Overlaps()) QVERIFY2(v < 0.3, qPrintable(QString("IoU %1").arg(v)));
    for (ViewMode m : {ViewMode::kRaw, ViewMode::kContrast, ViewMode::kBackground, ViewMode::kResidual}) {
      const QImage img = s.ViewImage(0, m);
      QCOMPARE(img.width(), s.rig().cameras[0].width);
    }
  }

  // The overlay draws each membrane's edge (the synthetic morphology has one) inside its wing:
  // every pixel it adds lies within 1.5 px of a wing's planform.
  void OverlayDrawsTheMembraneInsideTheWing() {
    Session s;
    QString error;
    QVERIFY2(s.Open(manifest_, &error), qPrintable(error));
    QVERIFY(s.GuessFromTruth(20));
    const auto models = s.Project(20);
    for (int c = 0; c < 3; ++c) {
      const fitting::ProjectedModel& with = models[c];
      QVERIFY(with.membranes[0].size() >= 3 && with.membranes[1].size() >= 3);
      fitting::ProjectedModel without = with;
      without.membranes = {};
      auto paint = [&](const fitting::ProjectedModel& m) {
        QImage img(s.rig().cameras[c].width, s.rig().cameras[c].height, QImage::Format_RGB32);
        img.fill(Qt::white);
        QPainter p(&img);
        PaintOverlay(p, m, 1.0);
        p.end();
        return img;
      };
      const QImage a = paint(with), b = paint(without);
      int added = 0, outside = 0;
      for (int y = 0; y < a.height(); ++y)
        for (int x = 0; x < a.width(); ++x) {
          if (a.pixel(x, y) == b.pixel(x, y)) continue;
          ++added;
          const cv::Point2f q{float(x), float(y)};
          if (cv::pointPolygonTest(with.wings[0], q, true) < -1.5 &&
              cv::pointPolygonTest(with.wings[1], q, true) < -1.5)
            ++outside;
        }
      QVERIFY2(added > 20, qPrintable(QString("view %1: %2 pixels drawn").arg(c).arg(added)));
      QVERIFY2(outside == 0, qPrintable(QString("view %1: %2 of %3 outside the wings").arg(c).arg(outside).arg(added)));
    }
  }

  // Without truth: the body is moved onto the silhouettes; compared with the truth's hinge
  // midpoint (the body-mask centroid lies near the thorax: tolerance 0.15 mm ≈ R/4).
  void PlaceBodyNearTruth() {
    Session s;
    QString error;
    QVERIFY(s.Open(manifest_, &error));
    QVERIFY(s.PlaceBodyAtSilhouettes(70));
    const Eigen::Vector3d placed = s.KinematicsAt(70).world_from_body.translation;
    Eigen::Vector3d truth = Eigen::Vector3d::Constant(NAN);
    for (const auto& f : s.truth()->frames)
      if (f.frame == 70) truth = f.world_from_body.translation;
    const double err = (placed - truth).norm();
    qInfo("body placed %.3f mm from the truth's hinge midpoint", err);
    QVERIFY2(err < 0.15, qPrintable(QString("%1 mm").arg(err)));
  }

  void ControlsRoundTrip() {
    Session s;
    QString error;
    QVERIFY(s.Open(manifest_, &error));
    PoseControls c = s.ControlsAt(30);
    c.yaw_deg = 12.5;
    c.body_angle_deg = 40;
    c.roll_deg = -7;
    c.phi_deg = {33, -20};
    c.theta_deg = {5, -4};
    c.psi_deg = {70, 110};
    c.dm_over_r = {0.05, -0.02};
    c.gamma_deg = {60, 15};
    s.SetControls(30, c);
    const PoseControls r = s.ControlsAt(30);
    QVERIFY(std::abs(r.yaw_deg - 12.5) < 1e-9 && std::abs(r.body_angle_deg - 40) < 1e-9 &&
            std::abs(r.roll_deg + 7) < 1e-9);
    for (int w = 0; w < 2; ++w) {
      QVERIFY(std::abs(r.phi_deg[w] - c.phi_deg[w]) < 1e-9);
      QVERIFY(std::abs(r.theta_deg[w] - c.theta_deg[w]) < 1e-9);
      QVERIFY(std::abs(r.psi_deg[w] - c.psi_deg[w]) < 1e-9);
      QVERIFY(std::abs(r.dm_over_r[w] - c.dm_over_r[w]) < 1e-12);
      QVERIFY(std::abs(r.gamma_deg[w] - c.gamma_deg[w]) < 1e-9);
    }
    // The model's parameters reproduce the same angles (FromFrame/ToFrame, CONVENTIONS).
    FrameKinematics f;
    s.ParametersAt(30).ToFrame(s.series().beta_ref, s.Up(), &f);
    QVERIFY(std::abs(f.wings[1].psi * 180 / M_PI - 110) < 1e-6);
  }

  // Dragging a tip puts the projected tip on the pixel (when the ray reaches the sphere of
  // radius R about the base) and keeps the base where it was.
  void DragWingTipMovesTip() {
    Session s;
    QString error;
    QVERIFY(s.Open(manifest_, &error));
    s.SetCurrentFrame(40);
    QVERIFY(s.GuessFromTruth(40));
    const auto before = s.Project(40);
    for (int view = 0; view < 3; ++view) {
      const cv::Point2f tip = s.Project(40)[view].wing_tips[0];
      const Eigen::Vector2d target(tip.x + 6, tip.y - 4);
      QVERIFY(s.DragWingTip(view, 0, target));
      const auto after = s.Project(40);
      QVERIFY2(Dist(after[view].wing_tips[0], target) < 0.05,
               qPrintable(QString("tip misses by %1 px").arg(Dist(after[view].wing_tips[0], target))));
      QVERIFY(std::hypot(after[view].wing_bases[0].x - before[view].wing_bases[0].x,
                         after[view].wing_bases[0].y - before[view].wing_bases[0].y) < 1e-3);
    }
    // The other wing is untouched.
    QVERIFY(std::hypot(s.Project(40)[0].wing_tips[1].x - before[0].wing_tips[1].x,
                       s.Project(40)[0].wing_tips[1].y - before[0].wing_tips[1].y) < 1e-3);
  }

  // One redraw = project the model into three views + draw the three frames and overlays.
  void RedrawUnder50Ms() {
    Session s;
    QString error;
    QVERIFY(s.Open(manifest_, &error));
    s.SetCurrentFrame(60);
    QImage canvas(1400, 400, QImage::Format_RGB32);
    std::vector<QImage> images;
    for (int c = 0; c < 3; ++c) images.push_back(s.ViewImage(c, ViewMode::kRaw));
    std::vector<double> ms;
    for (int rep = 0; rep < 21; ++rep) {
      const auto t0 = std::chrono::steady_clock::now();
      PoseControls pc = s.ControlsAt(60);
      pc.phi_deg[0] += 1;
      s.SetControls(60, pc);
      const auto models = s.Project(60);
      QPainter p(&canvas);
      for (int c = 0; c < 3; ++c) {
        p.resetTransform();
        p.translate(c * 460, 0);
        p.drawImage(0, 0, images[c]);
        PaintOverlay(p, models[c], 1.0);
      }
      p.end();
      ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    // The first pass warms the paint engine up; the median is what a drag feels like.
    std::sort(ms.begin(), ms.end());
    qInfo("redraw of 3 views: median %.2f ms, worst %.2f ms", ms[ms.size() / 2], ms.back());
    QVERIFY2(ms[ms.size() / 2] < 50, qPrintable(QString("%1 ms").arg(ms[ms.size() / 2])));
  }

  void SaveWritesTheCliResultsFile() {
    QTemporaryDir d;
    const fs::path m = WriteTrueCameraManifest(d.path().toStdString());
    Session s;
    QString error;
    QVERIFY(s.Open(m, &error));
    QVERIFY(s.GuessFromTruth(10));
    QVERIFY(s.GuessFromTruth(11));
    QVERIFY(s.IsDirty());
    QVERIFY(s.WriteAutosave(&error));
    QVERIFY(s.HasNewerAutosave());  // no results file yet
    QVERIFY2(s.Save(&error), qPrintable(error));
    QVERIFY(!s.IsDirty());
    QVERIFY(!fs::exists(s.AutosavePath()));
    QVERIFY(fs::exists(d.path().toStdString() + "/fits.json"));
    QVERIFY(fs::exists(d.path().toStdString() + "/fits.csv"));
    // The file is the CLI's format: KinematicSeries reads it back, same poses.
    const KinematicSeries back = KinematicSeries::Load(s.ResultsPath());
    QCOMPARE(back.frames.size(), size_t(2));
    QCOMPARE(back.frames[0].frame, 10);
    QVERIFY(std::abs(back.frames[1].wings[0].phi - s.series().frames[1].wings[0].phi) < 1e-6);
    // Reopening loads it; an autosave newer than it is offered.
    Session t;
    QVERIFY(t.Open(m, &error));
    QCOMPARE(t.series().frames.size(), size_t(2));
    QVERIFY(!t.HasNewerAutosave());
    QVERIFY(t.GuessFromTruth(12));
    QVERIFY(t.WriteAutosave(&error));
    QVERIFY(t.HasNewerAutosave());
    Session u;
    QVERIFY(u.Open(m, &error));
    QVERIFY(u.RestoreAutosave(&error));
    QCOMPARE(u.series().frames.size(), size_t(3));
    QVERIFY(u.IsDirty());
  }

  void BrokenManifestGivesReason() {
    QTemporaryDir d;
    const fs::path bad = fs::path(d.path().toStdString()) / "recording.json";
    std::ofstream(bad) << "{ \"format\": \"wingbeat-recording\", \"cameras\": [ ";
    Session s;
    QString error;
    QVERIFY(!s.Open(bad, &error));
    QVERIFY(!s.IsOpen());
    QVERIFY2(error.contains(QString::fromStdString(bad.string())), qPrintable(error));
    QVERIFY2(error.contains("Cannot open"), qPrintable(error));
    // A missing file.
    QVERIFY(!s.Open(fs::path(d.path().toStdString()) / "nope.json", &error));
    QVERIFY2(error.contains("no such file"), qPrintable(error));
    // A folder without a manifest.
    QTemporaryDir empty;
    QVERIFY(!s.Open(empty.path().toStdString(), &error));
    QVERIFY2(error.contains("without a recording.json"), qPrintable(error));
  }

  void FolderWithoutFramesGivesReason() {
    QTemporaryDir d;
    const fs::path root = d.path().toStdString();
    fs::create_directories(root / "empty");
    std::ofstream(root / "empty" / "notes.txt") << "no images here";
    const std::vector<fs::path> sources = {kSample / "cam1", kSample / "cam2", root / "empty"};
    try {
      ManifestFromSources(sources, root / "recording.json", {}, {}, 10000);
      QFAIL("no error for a folder without frames");
    } catch (const std::exception& e) {
      const QString msg = e.what();
      QVERIFY2(msg.contains(QString::fromStdString((root / "empty").string())) && msg.contains("no frames"),
               qPrintable(msg));
    }
    // A manifest whose camera folder is empty: opening names the folder.
    nlohmann::json m = ReadJsonFile(manifest_);
    m["cameras"][2]["source"]["folder"] = (root / "empty").string();
    std::ofstream(root / "recording.json") << m.dump();
    Session s;
    QString error;
    QVERIFY(!s.Open(root / "recording.json", &error));
    QVERIFY2(error.contains("empty") && error.contains("frames"), qPrintable(error));
  }

  void ManifestFromFoldersOpens() {
    QTemporaryDir d;
    const fs::path root = d.path().toStdString();
    const RecordingManifest m = ManifestFromSources(
        {kSample / "cam1", kSample / "cam2", kSample / "cam3"}, root / "recording.json",
        kSample / "truth" / "cameras_true.json", kSample / "morphology.json", 10000);
    QCOMPARE(m.cameras.size(), size_t(3));
    QCOMPARE(QString::fromStdString(m.cameras[1].source.pattern), QString("frame_%06d.png"));
    QCOMPARE(m.cameras[1].source.first_number, 0);
    m.Save(root / "recording.json");
    Session s;
    QString error;
    QVERIFY2(s.Open(root / "recording.json", &error), qPrintable(error));
    QCOMPARE(s.FrameEnd() - s.FrameBegin(), CountFrames(kSample / "cam1"));
  }

  void CalibrationViewResiduals() {
    CalibrationViewData d;
    QString error;
    const fs::path images = FindCalibrationImages(kSample / "recording.json");
    QVERIFY(!images.empty());
    QVERIFY2(LoadCalibrationView(images, calibration_, 0, &d, &error), qPrintable(error));
    QCOMPARE(d.cameras.size(), size_t(3));
    for (const auto& c : d.cameras) {
      QCOMPARE(c.status, QString("detected"));
      QCOMPARE(c.detected.size(), size_t(35));  // 7 × 5 inner corners
      // Synthetic target, calibrated to ≈ 0.02 px: the projected corners must agree.
      QVERIFY2(c.rms_px < 0.2, qPrintable(QString("%1 rms %2 px").arg(c.name).arg(c.rms_px)));
    }
    QVERIFY(!LoadCalibrationView(images, calibration_, 999, &d, &error));
    QVERIFY(error.contains("out of range"));
  }

  // The export button writes what `wingbeat analyse` + `export --format cfd/dltdv` write; on
  // the truth's poses the analysis recovers the renderer's n and Φ (truth.json summary).
  void ExportRecoversTruth() {
    QTemporaryDir d;
    const fs::path m = WriteTrueCameraManifest(d.path().toStdString());
    Session s;
    QString error;
    QVERIFY(s.Open(m, &error));
    for (int k = s.FrameBegin(); k < s.FrameEnd(); ++k) QVERIFY(s.GuessFromTruth(k));
    const TimelineData t = s.Timeline();
    QVERIFY2(t.smoothed, qPrintable(t.note));
    QCOMPARE(t.curves[0][0].raw.size(), size_t(s.FrameEnd() - s.FrameBegin()));
    QVERIFY(!t.curves[0][0].smooth.empty());
    QVERIFY(s.Save(&error));
    QStringList written;
    const fs::path out = fs::path(d.path().toStdString()) / "analysis";
    QVERIFY2(s.ExportAnalysis(out, &written, &error), qPrintable(error));
    for (const char* f : {"kinematics.json", "kinematics.csv", "curves.csv", "plots/angles_right.png",
                          "export/kinematics_cfd.csv", "export/xyzpts.csv", "export/xypts.csv"})
      QVERIFY2(fs::exists(out / f), f);
    const AnalysisResult r = AnalysisResult::Load(out / "kinematics.json");
    const nlohmann::json truth = ReadJsonFile(kSample / "truth" / "truth.json");
    const SyntheticTruthSummary ts = SyntheticTruthSummaryFromJson(truth, "truth.json");
    // Φ in the stroke plane of conventions §4, as the analysis reports it.
    qInfo("n = %.2f Hz (truth %.2f), Phi = %.2f deg (truth %.2f)", r.frequency_hz.mean, ts.frequency_hz,
          r.wings[0].amplitude_deg.mean, ts.amplitude_right_rule_deg);
    QVERIFY(std::abs(r.frequency_hz.mean - ts.frequency_hz) < 0.02 * ts.frequency_hz);
    QVERIFY(std::abs(r.wings[0].amplitude_deg.mean - ts.amplitude_right_rule_deg) < 3);
  }

  // Fit one frame from the truth pose with the fitting library in the worker thread.
  // The GUI fits as `wingbeat fit` does: both ways and refined. 40 frames of the sample from
  // the truth's first pose, with the true cameras: issue 4's angle and bending targets.
  // Measured φ 0.32°, θ 0.35°, ψ 1.09°, d_m/R 0.0053 (forward only and unrefined, as the
  // worker ran before: ψ 2.1°, d_m/R 0.014).
  void WorkerFitsAsTheCliDoes() {
    Session s;
    QString error;
    QVERIFY(s.Open(manifest_, &error));
    QVERIFY(s.GuessFromTruth(0));
    QVERIFY(s.truth() != nullptr);
    FitWorker w(RequestFrom(s, manifest_, 0, 40));
    w.start();
    QVERIFY(w.wait(120000));
    QVERIFY2(w.error().isEmpty(), qPrintable(w.error()));
    QCOMPARE(w.result().frames.size(), size_t(40));
    const fitting::FitAccuracy a = fitting::CompareWithTruth(w.result(), *s.truth());
    qInfo("%s", a.Table().c_str());
    QVERIFY(a.frames_compared >= 36);
    QVERIFY(a.rms_phi_deg < 1.0);
    QVERIFY(a.rms_theta_deg < 1.0);
    QVERIFY(a.rms_psi_deg < 2.0);
    QVERIFY(a.rms_dm_over_r < 0.01);
  }

  void WorkerFitsAFrame() {
    Session s;
    QString error;
    QVERIFY(s.Open(manifest_, &error));
    QVERIFY(s.GuessFromTruth(50));
    FitRequest r;
    r.manifest = manifest_;
    r.rig = s.rig();
    r.morphology = s.morphology();
    r.initial = s.KinematicsAt(50);
    r.beta_ref = s.series().beta_ref;
    r.first = 50;
    r.end = 51;
    FitWorker w(r);
    QSignalSpy progress(&w, &FitWorker::ProgressChanged);
    const auto t0 = std::chrono::steady_clock::now();
    w.start();
    QVERIFY(w.wait(60000));
    qInfo("one frame fitted in %.2f s", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    QVERIFY2(w.error().isEmpty(), qPrintable(w.error()));
    QCOMPARE(w.result().frames.size(), size_t(1));
    QCOMPARE(w.result().frames[0].frame, 50);
    QCoreApplication::processEvents();
    QVERIFY(progress.count() >= 1);
    // Started at the truth: the fit stays near it (tolerance: a few degrees of φ).
    const double phi_fit = w.result().frames[0].wings[0].phi, phi_true = r.initial.wings[0].phi;
    QVERIFY2(std::abs(phi_fit - phi_true) * 180 / M_PI < 10,
             qPrintable(QString("phi fit %1 truth %2 deg").arg(phi_fit * 180 / M_PI).arg(phi_true * 180 / M_PI)));
    s.MergeFits(w.result());
    QVERIFY(s.HasFit(50));
  }

  // A recording with no fits and no truth: nothing to start from, so the worker starts from the
  // automatic first-frame search; the frame lands within a few degrees of the (hidden) truth.
  void WorkerStartsFromTheAutomaticSearch() {
    nlohmann::json m = ReadJsonFile(manifest_);
    m.erase("truth");
    const fs::path no_truth = fs::path(dir_.path().toStdString()) / "recording_no_truth.json";
    std::ofstream(no_truth) << m.dump(1);
    Session s;
    QString error;
    QVERIFY2(s.Open(no_truth, &error), qPrintable(error));
    QVERIFY(!s.HasPoseFor(50));
    FitRequest r;
    r.manifest = no_truth;
    r.rig = s.rig();
    r.morphology = s.morphology();
    r.initial = s.KinematicsAt(50);
    r.auto_start = !s.HasPoseFor(50);
    r.beta_ref = s.series().beta_ref;
    r.first = 50;
    r.end = 51;
    FitWorker w(r);
    w.start();
    QVERIFY(w.wait(60000));
    QVERIFY2(w.error().isEmpty(), qPrintable(w.error()));
    QCOMPARE(w.result().frames.size(), size_t(1));
    const KinematicSeries truth = LoadSyntheticTruth(kSample / "truth" / "truth.json");
    const FrameKinematics* t = nullptr;
    for (const auto& f : truth.frames)
      if (f.frame == 50) t = &f;
    QVERIFY(t);
    const Eigen::Vector3d up = -truth.gravity_W.normalized();
    const fitting::ModelParameters got =
        fitting::ModelParameters::FromFrame(w.result().frames[0], r.beta_ref, up);
    const fitting::ModelParameters want = fitting::ModelParameters::FromFrame(*t, truth.beta_ref, up);
    for (int k = 0; k < 2; ++k) {
      const Eigen::Matrix3d d = got.WorldFromWing(k).transpose() * want.WorldFromWing(k);
      const double angle = std::acos(std::clamp(0.5 * (d.trace() - 1), -1.0, 1.0)) * 180 / M_PI;
      QVERIFY2(angle < 5, qPrintable(QString("wing %1 is %2 deg from the truth").arg(k).arg(angle)));
    }
  }

  void WorkerCancels() {
    Session s;
    QString error;
    QVERIFY(s.Open(manifest_, &error));
    FitRequest r;
    r.manifest = manifest_;
    r.rig = s.rig();
    r.morphology = s.morphology();
    r.initial = s.KinematicsAt(0);
    r.first = 0;
    r.end = 100;
    FitWorker w(r);
    // Cancel as soon as the first frame is reported (direct connection: from the worker).
    connect(&w, &FitWorker::ProgressChanged, &w, [&w](long, long, QString) { w.Cancel(); },
            Qt::DirectConnection);
    w.start();
    QVERIFY(w.wait(60000));
    QVERIFY(w.Cancelled());
    QVERIFY2(w.error().isEmpty(), qPrintable(w.error()));
    QVERIFY2(w.result().frames.size() >= 1 && w.result().frames.size() <= 2,
             qPrintable(QString("%1 frames after cancel").arg(w.result().frames.size())));
  }
};

QTEST_MAIN(GuiTest)
#include "gui_test.moc"
