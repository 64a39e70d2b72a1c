#pragma once
// Progress of a long job from wingbeat::Progress callbacks, on stderr: a one-line bar on a
// terminal; otherwise (a log, a pipe) one plain line per 10 % of each stage.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>

#include <unistd.h>

#include "core/progress.h"

namespace wingbeat::cli {

class ProgressBar {
 public:
  explicit ProgressBar(bool enabled = true)
      : enabled_(enabled), terminal_(isatty(fileno(stderr)) != 0) {}
  ~ProgressBar() { Finish(); }

  Progress MakeProgress() {
    return Progress([this](long done, long total, const std::string& stage) {
      Draw(done, total, stage);
    });
  }

  void Draw(long done, long total, const std::string& stage) {
    if (!enabled_) return;
    if (!terminal_) return Line(done, total, stage);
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
  // A plain line each time the stage passes another 10 % (and at its start).
  void Line(long done, long total, const std::string& stage) {
    const int tenth = total > 0 ? static_cast<int>(std::clamp(10.0 * done / total, 0.0, 10.0)) : 0;
    if (stage == line_stage_ && tenth <= line_tenth_) return;
    line_stage_ = stage;
    line_tenth_ = tenth;
    std::fprintf(stderr, "%s: %d%% (%ld/%ld)\n", stage.c_str(), 10 * tenth, done, total);
    std::fflush(stderr);
  }

  bool enabled_;
  bool terminal_;
  std::string line_stage_;
  int line_tenth_ = -1;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point last_{};
};

}  // namespace wingbeat::cli
