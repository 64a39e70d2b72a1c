#include "app/cli/commands.h"
namespace wingbeat::cli {
void AddInfoCommand(CLI::App&) {}
}
