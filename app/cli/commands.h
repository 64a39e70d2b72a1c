#pragma once
// Each subcommand lives in its own file and registers itself on the top-level app here.

#include <CLI/CLI.hpp>

namespace wingbeat::cli {

void AddInfoCommand(CLI::App& app);
void AddMorphologyCommand(CLI::App& app);
void AddSynthCommand(CLI::App& app);

}  // namespace wingbeat::cli
