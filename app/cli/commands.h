#pragma once
// Each subcommand lives in its own file and registers itself on the top-level app here.

#include <CLI/CLI.hpp>

namespace wingbeat::cli {

void AddInfoCommand(CLI::App& app);
void AddMorphologyCommand(CLI::App& app);
void AddSynthCommand(CLI::App& app);
void AddFitCommand(CLI::App& app);
void AddCfdCommand(CLI::App& app);
void AddCalibrateCommand(CLI::App& app);
void AddTriangulateCommand(CLI::App& app);
void AddAnalyseCommand(CLI::App& app);
void AddExportCommand(CLI::App& app);
void AddAeroCommand(CLI::App& app);
void AddBenchmarkCommand(CLI::App& app);

}  // namespace wingbeat::cli
