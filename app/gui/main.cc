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

// The command line: what to open and the scripted use of the same buttons (reproducible
// screenshots, an end-to-end check).
struct GuiCommandLine {
  QCommandLineOption results{{"r", "results"}, "results file (default: fits.json beside the manifest)", "FITS"};
  QCommandLineOption frame{{"f", "frame"}, "frame to show", "N"};
  QCommandLineOption mode{"mode", "view mode: raw, contrast, background, residual", "MODE", "raw"};
  QCommandLineOption shot{"screenshot", "save a screenshot of the main window and exit", "PATH"};
  QCommandLineOption calib_shot{"calibration-screenshot", "save a screenshot of the calibration view and exit", "PATH"};
  QCommandLineOption size{"size", "window size for screenshots, WxH", "WxH", "1600x950"};
  QCommandLineOption guess{"guess-from-truth", "set frame N's pose from the truth (the button)", "N"};
  QCommandLineOption fit{"fit-wingbeats", "fit forward from --guess-from-truth's frame (the button), then save", "W"};
  QCommandLineOption fit_end{"fit-end", "fit the range [--guess-from-truth's frame, E) instead (the Fit range button), then save", "E"};
  QCommandLineOption export_opt{"export", "after fitting: analyse and export (the button)"};
  QCommandLineParser parser;

  void Parse(const QApplication& app) {
    parser.setApplicationDescription("wingbeat GUI: three-camera wing kinematics, by hand and by fit");
    parser.addHelpOption();
    parser.addPositionalArgument("recording", "recording.json (or its folder) to open");
    parser.addOptions({results, frame, mode, shot, calib_shot, size, guess, fit, fit_end, export_opt});
    parser.process(app);
  }
  bool Fits() const { return parser.isSet(fit) || parser.isSet(fit_end); }
  bool Scripted() const { return parser.isSet(shot) || parser.isSet(calib_shot) || Fits(); }
};

// The Fit buttons from frame k, waited for; then the truth's score and the save. False (with
// the reason printed) when the results cannot be saved.
bool ScriptedFit(wingbeat::gui::MainWindow& w, const GuiCommandLine& cli, int k) {
  const auto t0 = std::chrono::steady_clock::now();
  if (cli.parser.isSet(cli.fit_end)) w.StartFit(k, cli.parser.value(cli.fit_end).toInt(), 0);
  else w.StartFit(k, std::nullopt, cli.parser.value(cli.fit).toInt());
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
    return false;
  }
  std::printf("saved %s\n", w.session().ResultsPath().c_str());
  return true;
}

// The "Analyse & export" button; false (with the reason printed) when it fails.
bool ScriptedExport(wingbeat::gui::MainWindow& w) {
  QString error;
  QStringList written;
  if (!w.session().ExportAnalysis({}, &written, &error)) {
    std::fprintf(stderr, "%s\n", qPrintable(error));
    return false;
  }
  std::printf("exported %lld files, e.g. %s\n", static_cast<long long>(written.size()),
              qPrintable(written.front()));
  return true;
}

// --screenshot and --calibration-screenshot, after the window has settled.
int SaveScreenshots(wingbeat::gui::MainWindow& w, const GuiCommandLine& cli) {
  auto settle = [] {
    for (int i = 0; i < 10; ++i) QApplication::processEvents();
  };
  settle();
  int rc = 0;
  if (cli.parser.isSet(cli.shot)) {
    if (!SaveScreenshot(&w, cli.parser.value(cli.shot))) rc = 1;
    else std::printf("wrote %s (redraw %.1f ms)\n", qPrintable(cli.parser.value(cli.shot)), w.LastRedrawMs());
  }
  if (cli.parser.isSet(cli.calib_shot)) {
    w.ShowCalibration(true);
    settle();
    if (!SaveScreenshot(w.CalibrationWindow(), cli.parser.value(cli.calib_shot))) rc = 1;
    else std::printf("wrote %s\n", qPrintable(cli.parser.value(cli.calib_shot)));
  }
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  QApplication app(argc, argv);
  QApplication::setApplicationName("wingbeat-gui");
  GuiCommandLine cli;
  cli.Parse(app);
  const QCommandLineParser& p = cli.parser;

  wingbeat::gui::MainWindow w;
  const QStringList size_parts = p.value(cli.size).split('x');
  if (size_parts.size() == 2) w.resize(size_parts[0].toInt(), size_parts[1].toInt());
  const bool scripted = cli.Scripted();
  w.SetScripted(scripted);
  if (!p.positionalArguments().isEmpty() &&
      !w.OpenRecording(p.positionalArguments().front(), p.value(cli.results), scripted) && scripted)
    return 1;
  int rc = 0;
  if (p.isSet(cli.guess)) {
    const int k = p.value(cli.guess).toInt();
    if (!w.session().GuessFromTruth(k)) {
      std::fprintf(stderr, "--guess-from-truth: no truth for frame %d\n", k);
      return 1;
    }
    if (cli.Fits()) {
      if (!ScriptedFit(w, cli, k)) return 1;
      if (p.isSet(cli.export_opt) && !ScriptedExport(w)) rc = 1;
    }
  }
  if (p.isSet(cli.frame)) w.session().SetCurrentFrame(p.value(cli.frame).toInt());
  const QStringList modes = {"raw", "contrast", "background", "residual"};
  if (auto* combo = w.findChild<QComboBox*>(); combo && modes.contains(p.value(cli.mode)))
    combo->setCurrentIndex(static_cast<int>(modes.indexOf(p.value(cli.mode))));
  w.show();
  if (!scripted) return app.exec();
  return SaveScreenshots(w, cli) != 0 ? 1 : rc;
}
