#pragma once
/// @file
/// The `kaboum` command line. Each command family registers its CLI11 subcommands here;
/// a subcommand's callback stores its process exit code in `*exit_code`
/// (0 = success, 1 = failure of the task, 2 = bad input / usage; see docs/cli.md).

#include <CLI/CLI.hpp>

namespace kaboum::client {

/// `kaboum geometry simplify|decompose|check ...` (client/src/geometry_cli.cc).
void AddGeometryCommands(CLI::App& app, int* exit_code);
/// `kaboum plan ...`: offline planning (client/src/plan_cli.cc).
void AddPlanCommands(CLI::App& app, int* exit_code);
/// `kaboum submit|watch|cancel|list|scene|demo ...`: talks to kaboumd over DDS
/// (client/src/system_cli.cc).
void AddSystemCommands(CLI::App& app, int* exit_code);

/// `kaboum scenario run|check|svg DIR ...`: TAMP scenarios offline (client/src/scenario_cli.cc).
void AddScenarioCommands(CLI::App& app, int* exit_code);

/// Runs the CLI on argv; returns the process exit code. Never throws.
int RunCli(int argc, char** argv);

}  // namespace kaboum::client
