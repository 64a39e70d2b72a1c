// wingbeat-gui: open a recording (or create one from camera folders), step through the three
// synchronized views with the model overlay, adjust the pose by hand, fit with the fitting
// library, and export the analysis. `--screenshot PATH` renders the main window (and
// `--calibration-screenshot PATH` the calibration view) and exits: scripts/gui_screenshots.sh.

#include <chrono>
#include <cstdio>

#include <QApplication>
#include <QBuffer>
#include <QCommandLineParser>
#include <QComboBox>
#include <QTimer>

#include "app/gui/main_window.h"
#include "core/error.h"
#include "core/json_io.h"
#include "fitting/accuracy.h"

namespace {

// The widget's image as the smallest PNG, written atomically; false (with the reason printed)
// when it cannot be written.
bool SaveScreenshot(QWidget* widget, const QString& path) {
  QBuffer buffer;
  buffer.open(QIODevice::WriteOnly);
  if (!widget || !widget->grab().save(&buffer, "PNG", 0)) {
    std::fprintf(stderr, "error: %s: could not encode the screenshot\n", qPrintable(path));
    return false;
  }
  try {
    wingbeat::WriteTextFileAtomically(path.toStdString(), buffer.data().toStdString());
  } catch (const wingbeat::Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  QApplication app(argc, argv);
  QApplication::setApplicationName("wingbeat-gui");
  QCommandLineParser cli;
  cli.setApplicationDescription("wingbeat GUI: three-camera wing kinematics, by hand and by fit");
  cli.addHelpOption();
  cli.addPositionalArgument("recording", "recording.json (or its folder) to open");
  const QCommandLineOption results({"r", "results"}, "results file (default: fits.json beside the manifest)", "FITS");
  const QCommandLineOption frame({"f", "frame"}, "frame to show", "N");
  const QCommandLineOption mode("mode", "view mode: raw, contrast, background, residual", "MODE", "raw");
  const QCommandLineOption shot("screenshot", "save a screenshot of the main window and exit", "PATH");
  const QCommandLineOption calib_shot("calibration-screenshot", "save a screenshot of the calibration view and exit", "PATH");
  const QCommandLineOption size("size", "window size for screenshots, WxH", "WxH", "1600x950");
  // Scripted use of the same buttons (reproducible screenshots, an end-to-end check).
  const QCommandLineOption guess("guess-from-truth", "set frame N's pose from the truth (the button)", "N");
  const QCommandLineOption fit("fit-wingbeats", "fit forward from --guess-from-truth's frame (the button), then save", "W");
  const QCommandLineOption fit_end("fit-end", "fit the range [--guess-from-truth's frame, E) instead (the Fit range button), then save", "E");
  const QCommandLineOption export_opt("export", "after fitting: analyse and export (the button)");
  cli.addOptions({results, frame, mode, shot, calib_shot, size, guess, fit, fit_end, export_opt});
  cli.process(app);

  wingbeat::gui::MainWindow w;
  const QStringList size_parts = cli.value(size).split('x');
  if (size_parts.size() == 2) w.resize(size_parts[0].toInt(), size_parts[1].toInt());
  const bool scripted = cli.isSet(shot) || cli.isSet(calib_shot) || cli.isSet(fit) || cli.isSet(fit_end);
  w.SetScripted(scripted);
  if (!cli.positionalArguments().isEmpty()) {
    if (!w.OpenRecording(cli.positionalArguments().front(), cli.value(results), scripted) && scripted)
      return 1;
  }
  int rc = 0;
  if (cli.isSet(guess)) {
    const int k = cli.value(guess).toInt();
    if (!w.session().GuessFromTruth(k)) {
      std::fprintf(stderr, "--guess-from-truth: no truth for frame %d\n", k);
      return 1;
    }
    if (cli.isSet(fit) || cli.isSet(fit_end)) {
      const auto t0 = std::chrono::steady_clock::now();
      if (cli.isSet(fit_end)) w.StartFit(k, cli.value(fit_end).toInt(), 0);
      else w.StartFit(k, std::nullopt, cli.value(fit).toInt());
      while (w.FitRunning()) QApplication::processEvents(QEventLoop::WaitForMoreEvents, 100);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      int flagged = 0;
      for (const auto& f : w.session().series().frames) flagged += f.valid ? 0 : 1;
      std::printf("fitted: %zu frames in the results, %d flagged, %.1f s; %d frames shown while fitting\n",
                  w.session().series().frames.size(), flagged, s, w.FramesShownDuringFit());
      // Scored as `wingbeat fit` scores: the session's truth is in the calibration's world.
      if (const wingbeat::KinematicSeries* truth = w.session().truth())
        std::printf("%s", wingbeat::fitting::CompareWithTruth(w.session().series(), *truth).Table().c_str());
      QString error;
      if (!w.session().Save(&error)) {
        std::fprintf(stderr, "%s\n", qPrintable(error));
        return 1;
      }
      std::printf("saved %s\n", w.session().ResultsPath().c_str());
      if (cli.isSet(export_opt)) {
        QStringList written;
        if (!w.session().ExportAnalysis({}, &written, &error)) {
          std::fprintf(stderr, "%s\n", qPrintable(error));
          rc = 1;
        } else {
          std::printf("exported %lld files, e.g. %s\n", static_cast<long long>(written.size()),
                      qPrintable(written.front()));
        }
      }
    }
  }
  if (cli.isSet(frame)) w.session().SetCurrentFrame(cli.value(frame).toInt());
  const QStringList modes = {"raw", "contrast", "background", "residual"};
  if (auto* combo = w.findChild<QComboBox*>(); combo && modes.contains(cli.value(mode)))
    combo->setCurrentIndex(static_cast<int>(modes.indexOf(cli.value(mode))));
  w.show();
  if (!scripted) return app.exec();

  auto settle = [] {
    for (int i = 0; i < 10; ++i) QApplication::processEvents();
  };
  settle();
  if (cli.isSet(shot)) {
    if (!SaveScreenshot(&w, cli.value(shot))) rc = 1;
    else std::printf("wrote %s (redraw %.1f ms)\n", qPrintable(cli.value(shot)), w.LastRedrawMs());
  }
  if (cli.isSet(calib_shot)) {
    w.ShowCalibration(true);
    settle();
    QWidget* d = w.CalibrationWindow();
    if (!SaveScreenshot(d, cli.value(calib_shot))) rc = 1;
    else std::printf("wrote %s\n", qPrintable(cli.value(calib_shot)));
  }
  return rc;
}
