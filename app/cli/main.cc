// wingbeat: synchronized high-speed video of a flying insect -> wing kinematics -> forces.
// Every error ends the program with one clear line on stderr and a non-zero exit code.

#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>

#include <CLI/CLI.hpp>

#include "app/cli/commands.h"
#include "core/error.h"

int main(int argc, char** argv) {
  CLI::App app{
      "wingbeat: measure insect wing kinematics from three synchronized high-speed cameras\n"
      "and compute aerodynamic forces and power. Run 'wingbeat <command> --help' for details.",
      "wingbeat"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "wingbeat 0.1.0");
  wingbeat::cli::AddInfoCommand(app);
  wingbeat::cli::AddMorphologyCommand(app);
  wingbeat::cli::AddSynthCommand(app);
  wingbeat::cli::AddFitCommand(app);
  wingbeat::cli::AddCfdCommand(app);
  wingbeat::cli::AddCalibrateCommand(app);
  wingbeat::cli::AddTriangulateCommand(app);
  wingbeat::cli::AddAnalyseCommand(app);
  wingbeat::cli::AddExportCommand(app);
  wingbeat::cli::AddAeroCommand(app);
  wingbeat::cli::AddBenchmarkCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const wingbeat::Error& e) {
    std::fprintf(stderr, "wingbeat: error: %s\n", e.what());
    return 1;
  } catch (const std::filesystem::filesystem_error& e) {
    // A file system call that failed outside the checks: name the path and the problem.
    std::string what = e.path1().string();
    if (!e.path2().empty()) what += " -> " + e.path2().string();
    std::fprintf(stderr, "wingbeat: error: %s: %s\n", what.c_str(), e.code().message().c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "wingbeat: internal error: %s\n", e.what());
    return 3;
  }
  return 0;
}
