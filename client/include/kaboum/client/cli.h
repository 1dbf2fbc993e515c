#pragma once
/// @file
/// The `kaboum` command line. Each command family registers its CLI11 subcommands here;
/// a subcommand's callback stores its process exit code in `*exit_code` (kaboum::ExitCode,
/// common/exit_code.h; the table is in docs/cli.md).

#include <CLI/CLI.hpp>
#include <string>

#include "kaboum/common/exit_code.h"
#include "kaboum/planner/search.h"

namespace kaboum::client {

struct WatchResult;

/// What a watch that timed out (result.timed_out) waited for, for stderr: "request C/R: no
/// status from any kaboumd within T s", or its last state and phase, how many statuses came
/// and whether the plan did.
std::string TimeoutMessage(const WatchResult& result, const std::string& client_id,
                           const std::string& request_id, double timeout_s);

/// The exit code of an offline planning outcome: solved → kSuccess, unsolvable →
/// kUnsolvable, limit reached → kLimitReached, cancelled → kCancelled.
int ExitCodeFor(planner::PlanStatus status);

/// `kaboum geometry simplify|decompose|check ...` (client/src/geometry_cli.cc).
void AddGeometryCommands(CLI::App& app, int* exit_code);
/// `kaboum plan ...`: offline planning (client/src/plan_cli.cc).
void AddPlanCommands(CLI::App& app, int* exit_code);
/// `kaboum submit|watch|cancel|list|scene|demo ...`: talks to kaboumd over DDS
/// (client/src/system_cli.cc).
void AddSystemCommands(CLI::App& app, int* exit_code);

/// `kaboum robot check URDF ...`: a robot's model and the bounded-vs-exact property test
/// on it (client/src/robot_cli.cc).
void AddRobotCommands(CLI::App& app, int* exit_code);

/// `kaboum scenario run|check|svg DIR ...`: TAMP scenarios offline (client/src/scenario_cli.cc).
void AddScenarioCommands(CLI::App& app, int* exit_code);

/// `kaboum view DIR|scene.json [--port P]`: the 3D page of a scene and its plan on a local
/// HTTP server (client/src/view_cli.cc; the server: kaboum::view).
void AddViewCommands(CLI::App& app, int* exit_code);

/// Plans, validates and reports one scenario folder (domain.kab, problem.kab, scene.json)
/// offline; shared by `kaboum scenario run DIR` and `kaboum plan --scenario DIR`.
/// Returns the exit code (kSuccess solved and validated, kFailed invalid plan, kUnsolvable,
/// kLimitReached, kBadInput). Never throws.
/// Where RunScenarioFolder also writes its plan: the replayed steps' timed joint
/// trajectories as JSON (tamp::StepTrajectoriesToJson) and the plan tree as Graphviz DOT
/// with each step's robot and motion summary; empty: not written.
struct ScenarioOutputs {
  std::string trajectories;
  std::string dot;
  std::string gltf;  ///< the scene and plan as one .glb, an animation per branch (gltf_export.h)
};
int RunScenarioFolder(const std::string& dir, const std::string& search, bool json,
                      double time_limit, bool exact = false, bool validate = true,
                      const ScenarioOutputs& outputs = {});

/// Runs the CLI on argv; returns the process exit code. Never throws.
int RunCli(int argc, char** argv);

}  // namespace kaboum::client
