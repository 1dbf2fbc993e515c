#include "kaboum/client/cli.h"

namespace kaboum::client {

// Placeholder: the geometry command family registers its subcommands here.
void AddGeometryCommands(CLI::App& /*app*/, int* /*exit_code*/) {}

}  // namespace kaboum::client
