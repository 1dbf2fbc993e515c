#include "kaboum/client/cli.h"

namespace kaboum::client {

// Placeholder: the system command family registers its subcommands here.
void AddSystemCommands(CLI::App& /*app*/, int* /*exit_code*/) {}

}  // namespace kaboum::client
