#pragma once
// A one-line terminal progress bar driven by wingbeat::Progress callbacks.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>

#include "core/progress.h"

namespace wingbeat::cli {

class ProgressBar {
 public:
  explicit ProgressBar(bool enabled = true) : enabled_(enabled) {}
  ~ProgressBar() { Finish(); }

  Progress MakeProgress() {
    return Progress([this](long done, long total, const std::string& stage) {
      Draw(done, total, stage);
    });
  }

  void Draw(long done, long total, const std::string& stage) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    if (done < total && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    const int width = 30;
    const double f = total > 0 ? std::clamp(static_cast<double>(done) / total, 0.0, 1.0) : 0.0;
    const int filled = static_cast<int>(f * width);
    std::fprintf(stderr, "\r%-18s [%s%s] %3d%% (%ld/%ld)", stage.c_str(),
                 std::string(filled, '#').c_str(), std::string(width - filled, '.').c_str(),
                 static_cast<int>(100 * f), done, total);
    std::fflush(stderr);
    drawn_ = true;
  }
  void Finish() {
    if (drawn_) std::fprintf(stderr, "\n");
    drawn_ = false;
  }

 private:
  bool enabled_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point last_{};
};

}  // namespace wingbeat::cli
