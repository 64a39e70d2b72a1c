#include "tests/test_support.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <chrono>
#include <random>
#include <thread>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

namespace wingbeat::test {

ScratchDir::ScratchDir(const std::string& tag) {
  std::random_device rd;
  path_ = std::filesystem::temp_directory_path() /
          ("wingbeat_test_" + tag + "_" + std::to_string(rd()));
  std::filesystem::remove_all(path_);
  std::filesystem::create_directories(path_);
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

CommandResult RunCli(const std::string& args) {
  return RunCommand(std::string(WINGBEAT_CLI) + " " + args);
}

CommandResult RunCommand(const std::string& command) {
  const std::string cmd = command + " 2>&1";
  CommandResult r;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return {-1, "popen failed"};
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) r.output.append(buf.data(), n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

bool RunAndKillAfter(const std::string& command, double seconds) {
  const std::string line = "exec " + command + " >/dev/null 2>&1";
  const pid_t pid = fork();
  if (pid < 0) return false;
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", line.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  int status = 0;
  const bool running = waitpid(pid, &status, WNOHANG) == 0;
  if (running) {
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
  }
  return running;
}

std::filesystem::path SourceDir() { return WINGBEAT_SOURCE_DIR; }

double MaxKinematicsDifference(const KinematicSeries& a, const KinematicSeries& b) {
  EXPECT_EQ(a.frames.size(), b.frames.size());
  double worst = 0;
  for (size_t i = 0; i < std::min(a.frames.size(), b.frames.size()); ++i) {
    const FrameKinematics &f = a.frames[i], &g = b.frames[i];
    EXPECT_EQ(f.frame, g.frame);
    EXPECT_EQ(f.valid, g.valid);
    worst = std::max(worst, (f.world_from_body.translation - g.world_from_body.translation).norm());
    worst = std::max(worst, f.world_from_body.rotation.angularDistance(g.world_from_body.rotation));
    for (int w = 0; w < 2; ++w)
      for (double d : {f.wings[w].phi - g.wings[w].phi, f.wings[w].theta - g.wings[w].theta,
                       f.wings[w].psi - g.wings[w].psi, f.wings[w].d_max_mm - g.wings[w].d_max_mm})
        worst = std::max(worst, std::abs(d));
  }
  return worst;
}

}  // namespace wingbeat::test
