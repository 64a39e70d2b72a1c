#pragma once
// Progress reporting and cancellation for long jobs (batch fitting, rendering, CFD runs).
// The CLI draws a progress bar from the callback; the GUI forwards it to a progress dialog
// from its worker thread and sets the stop flag on cancel.

#include <atomic>
#include <functional>
#include <string>

namespace wingbeat {

class Progress {
 public:
  using Callback = std::function<void(long done, long total, const std::string& stage)>;

  Progress() = default;
  explicit Progress(Callback callback, const std::atomic<bool>* stop = nullptr)
      : callback_(std::move(callback)), stop_(stop) {}

  void Report(long done, long total, const std::string& stage) const {
    if (callback_) callback_(done, total, stage);
  }
  bool StopRequested() const { return stop_ != nullptr && stop_->load(); }

 private:
  Callback callback_;
  const std::atomic<bool>* stop_ = nullptr;
};

}  // namespace wingbeat
