#include "app/gui/fit_worker.h"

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
    fitting::FitBatch batch(&rec, request_.rig, request_.morphology, options);
    // FitBatch checkpoints to its output file; the run's own scratch file, merged into the
    // edited series by the session (the user's fits.json changes only on Save).
    QTemporaryDir scratch;
    if (!scratch.isValid()) throw std::runtime_error("cannot create a temporary folder");
    const std::filesystem::path out = scratch.filePath("fits.json").toStdString();
    const Progress progress(
        [this](long done, long total, const std::string& stage) {
          emit ProgressChanged(done, total, QString::fromStdString(stage));
        },
        &stop_);
    if (stop_) return;
    result_ = batch.Run(request_.initial, out, progress);
  } catch (const std::exception& e) {
    error_ = e.what();
  }
}

}  // namespace wingbeat::gui
