#include "app/cli/commands.h"
namespace wingbeat::cli {
void AddSynthCommand(CLI::App&) {}
}
