#pragma once
// Runs the fitting library (fitting::FitBatch, the code `wingbeat fit` runs) off the GUI
// thread: one frame, forward from a frame for a number of wingbeats, or a frame range. The
// worker opens its own Recording (Recording is not thread-safe), reports progress through
// queued signals and stops at the next frame when cancelled (core/progress.h); the frames
// fitted so far are delivered either way. While it runs, FramesFitted() says that frames
// fitted since the last TakeFitted() are waiting (the session merges them, the views follow).
// It fits as `wingbeat fit` does by default (both ways, then the temporal refinement), so the
// forward pass's frames arrive as they are fitted and the result, revised, at the end.

#include <atomic>
#include <filesystem>
#include <mutex>
#include <optional>

#include <QMetaType>
#include <QThread>

#include "calib/camera.h"
#include "core/kinematic_series.h"
#include "core/morphology.h"

namespace wingbeat::gui {

struct FitRequest {
  std::filesystem::path manifest;
  CameraRig rig;
  Morphology morphology;
  FrameKinematics initial;       // pose of the first frame, angles at beta_ref
  bool auto_start = false;       // ignore `initial`: the automatic search on frame `first`
  double beta_ref = 0;           // rad: the edited series' stroke plane
  int first = 0;
  std::optional<int> end;        // exclusive; none: stop after `wingbeats` wingbeats
  int wingbeats = 6;
  int threads = 2;
};

class FitWorker : public QThread {
  Q_OBJECT

 public:
  explicit FitWorker(FitRequest request, QObject* parent = nullptr);
  ~FitWorker() override;
  void Cancel() { stop_ = true; }
  bool Cancelled() const { return stop_; }
  // Valid after finished(): the fitted frames (possibly fewer when cancelled) or the error.
  const KinematicSeries& result() const { return result_; }
  const QString& error() const { return error_; }
  // The frames fitted since the last call (any thread; empty series when none), with the
  // run's metadata (beta_ref, frame rate) for Session::MergeFits.
  KinematicSeries TakeFitted();

 signals:
  void ProgressChanged(long done, long total, QString stage);
  void FramesFitted();  // TakeFitted() has frames

 protected:
  void run() override;

 private:
  FitRequest request_;
  std::atomic<bool> stop_{false};
  // Queues the frames of `s` after the last one delivered, and emits FramesFitted.
  // `revised`: every frame of `s` again (the run's result, whose merge and refinement revise
  // frames the forward pass delivered).
  void Deliver(const KinematicSeries& s, bool revised = false);

  KinematicSeries result_;
  QString error_;
  std::mutex pending_mutex_;
  KinematicSeries pending_;
  int delivered_until_ = INT32_MIN;  // last frame queued (worker thread only)
};

}  // namespace wingbeat::gui
