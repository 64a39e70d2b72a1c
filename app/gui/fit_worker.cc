#include "app/gui/fit_worker.h"

#include <limits>

#include <QTemporaryDir>

#include "core/conventions.h"
#include "core/progress.h"
#include "core/recording.h"
#include "fitting/fit_batch.h"

namespace wingbeat::gui {

FitWorker::FitWorker(FitRequest request, QObject* parent)
    : QThread(parent), request_(std::move(request)) {}

FitWorker::~FitWorker() {
  stop_ = true;
  wait();
}

void FitWorker::run() {
  try {
    Recording rec = Recording::Open(request_.manifest);
    fitting::FitBatchOptions options;
    options.first_frame = request_.first;
    options.end_frame = request_.end;
    options.wingbeats = request_.end ? 0 : request_.wingbeats;
    options.beta_ref_deg = RadToDeg(request_.beta_ref);
    options.threads = request_.threads;
    // As `wingbeat fit` runs by default: both ways, then the converged temporal refinement
    // (forward only and unrefined, the sample's ψ is 2–3° RMS instead of 1°). The frames come
    // to the views as the forward pass fits them; the merge and the refinement then revise
    // them all at the end.
    options.tracking.bidirectional = true;
    options.refinement.sweeps = 30;
    // FitBatch reports progress but not the frames; its checkpoint file has them. Written after
    // every frame, it holds frames up to the one before the reported one when the callback runs
    // (FitBatch reports, then checkpoints): the views trail the fit by one frame, and the last
    // frame comes with the result.
    options.checkpoint_every = 1;
    fitting::FitBatch batch(&rec, request_.rig, request_.morphology, options);
    // The run's own scratch file, merged into the edited series by the session (the user's
    // fits.json changes only on Save).
    QTemporaryDir scratch;
    if (!scratch.isValid()) throw std::runtime_error("cannot create a temporary folder");
    const std::filesystem::path out = scratch.filePath("fits.json").toStdString();
    const Progress progress(
        [this, &out](long done, long total, const std::string& stage) {
          emit ProgressChanged(done, total, QString::fromStdString(stage));
          std::error_code ec;
          if (!std::filesystem::exists(out, ec)) return;
          try {
            Deliver(KinematicSeries::Load(out));
          } catch (const std::exception&) {
            // A checkpoint that cannot be read: the frames still come with the result.
          }
        },
        &stop_);
    if (stop_) return;
    if (request_.auto_start) {
      emit ProgressChanged(0, 0, "searching the first frame");
      request_.initial = batch.AutoInitialFrame(request_.first);
    }
    result_ = batch.Run(request_.initial, out, progress);
    Deliver(result_, /*revised=*/true);
  } catch (const std::exception& e) {
    error_ = e.what();
  }
}

void FitWorker::Deliver(const KinematicSeries& s, bool revised) {
  bool any = false;
  {
    const std::lock_guard<std::mutex> lock(pending_mutex_);
    if (revised) {  // the merge and the refinement revise frames delivered before: all again
      pending_ = KinematicSeries();
      delivered_until_ = std::numeric_limits<int>::min();
    }
    for (const FrameKinematics& f : s.frames) {
      if (f.frame <= delivered_until_) continue;
      if (pending_.frames.empty()) {  // the run's metadata (beta_ref, rate, ...)
        pending_ = s;
        pending_.frames.clear();
      }
      pending_.frames.push_back(f);
      delivered_until_ = f.frame;
      any = true;
    }
  }
  if (any) emit FramesFitted();
}

KinematicSeries FitWorker::TakeFitted() {
  const std::lock_guard<std::mutex> lock(pending_mutex_);
  KinematicSeries out = std::move(pending_);
  pending_ = KinematicSeries();
  return out;
}

}  // namespace wingbeat::gui
