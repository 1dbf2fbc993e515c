#include "kaboum/client/cli.h"

namespace kaboum::client {

// Placeholder: the plan command family registers its subcommands here.
void AddPlanCommands(CLI::App& /*app*/, int* /*exit_code*/) {}

}  // namespace kaboum::client
