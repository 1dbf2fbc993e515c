#include "kaboum/client/cli.h"

#include <exception>
#include <iostream>

namespace kaboum::client {

int RunCli(int argc, char** argv) {
  CLI::App app{"kaboum: knowledge-level task and motion planning with bounding geometry"};
  app.require_subcommand(1);
  int exit_code = 0;
  AddGeometryCommands(app, &exit_code);
  AddRobotCommands(app, &exit_code);
  AddPlanCommands(app, &exit_code);
  AddSystemCommands(app, &exit_code);
  AddScenarioCommands(app, &exit_code);
  AddViewCommands(app, &exit_code);
  try {
    ThrowIfInternalErrorTestHook();
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return ToInt(ExitCodeForUsage(app.exit(e)));
  } catch (const std::exception& e) {
    std::cerr << "kaboum: error: " << e.what() << "\n";
    return ToInt(ExitCodeForException(e));
  }
  return exit_code;
}

int ExitCodeFor(planner::PlanStatus status) {
  switch (status) {
    case planner::PlanStatus::kSolved:
      return ToInt(ExitCode::kSuccess);
    case planner::PlanStatus::kUnsolvable:
      return ToInt(ExitCode::kUnsolvable);
    case planner::PlanStatus::kLimitReached:
      return ToInt(ExitCode::kLimitReached);
    case planner::PlanStatus::kCancelled:
      return ToInt(ExitCode::kCancelled);
  }
  return ToInt(ExitCode::kInternalError);
}

}  // namespace kaboum::client
