#pragma once
// Shared helpers for the test suite: scratch folders and running the CLI.

#include <filesystem>
#include <string>

#include "core/error.h"
#include "core/kinematic_series.h"

namespace wingbeat::test {

// A fresh, empty folder under the build's temporary area, removed when the object dies.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& tag);
  ~ScratchDir();
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

struct CommandResult {
  int exit_code = 0;
  std::string output;  // stdout and stderr together
};
// Runs the built `wingbeat` binary with the given arguments (a shell-quoted string).
CommandResult RunCli(const std::string& args);
// Any shell command line (stderr merged into the output).
CommandResult RunCommand(const std::string& command);
// Starts a shell command line (its output discarded) and sends it SIGKILL after `seconds`;
// true when it was still running then.
bool RunAndKillAfter(const std::string& command, double seconds);

std::filesystem::path SourceDir();

// The message of the wingbeat::Error that f() throws, or "(no error)".
template <typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

// The largest difference between two fits' numbers, frame by frame (body position in mm and
// rotation in rad, each wing's angles in rad and d_max in mm); a failed expectation where
// their frames, frame numbers or validity differ.
double MaxKinematicsDifference(const KinematicSeries& a, const KinematicSeries& b);

}  // namespace wingbeat::test
