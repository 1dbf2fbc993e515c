// `kaboum scenario run|check|svg DIR`: offline task and motion planning of a scenario folder
// (domain.kab, problem.kab, scene.json) through the generic externs, printing the paper's
// table columns. Exit codes: kaboum::ExitCode (docs/cli.md); `check` with findings is kFailed.

#include <CLI/CLI.hpp>
#include <fstream>
#include <iostream>

#include "exit_guard.h"
#include "kaboum/client/cli.h"
#include "kaboum/common/error.h"
#include "kaboum/tamp/gltf_export.h"
#include "kaboum/tamp/picture.h"
#include "kaboum/tamp/scenario.h"
#include "kaboum/tamp/scene_check.h"

namespace kaboum::client {

namespace {

struct ScenarioArgs {
  std::string dir;
  bool json = false;
  std::string search = "gbfs";
  bool exact = false;
  bool no_validate = false;
  double time_limit = 0;
  std::string output;
  ScenarioOutputs outputs;
};

// Runs `body` and maps an exception to its exit code (exit_guard.h).
template <typename F>
void Guard(int* exit_code, F&& body) {
  *exit_code = internal::RunGuarded("kaboum scenario", body);
}

}  // namespace

int RunScenarioFolder(const std::string& dir, const std::string& search, bool json,
                      double time_limit, bool exact, bool validate,
                      const ScenarioOutputs& outputs) {
  int exit_code = 0;
  Guard(&exit_code, [&] {
    tamp::ScenarioOptions options;
    options.search.algorithm = planner::ParseSearchAlgorithm(search);
    if (time_limit > 0) options.search.time_limit = time_limit;
    options.world.exact_predicates = exact;
    options.validate = validate;
    const tamp::ScenarioReport report = tamp::RunScenario(dir, options);
    std::cout << (json ? tamp::ScenarioReportToJson(report) + "\n"
                       : tamp::ScenarioReportToText(report));
    if (!report.solved()) return ExitCodeFor(report.result.status);
    const auto write = [](const std::string& path, const std::string& text) {
      if (path.empty()) return;
      std::ofstream out(path);
      if (!out) throw IoError("cannot write '" + path + "'");
      out << text;
    };
    write(outputs.trajectories, tamp::StepTrajectoriesToJson(report.trajectories).dump(1) + "\n");
    write(outputs.dot, tamp::PlanTreeToDotWithMotions(report.result.plan, report.trajectories));
    if (!outputs.gltf.empty()) {
      if (report.replayed.empty() && report.result.plan.num_actions() > 0) {
        throw InvalidArgument("--gltf needs the replayed motions: drop --no-validate");
      }
      // The report keeps no World: the scene is loaded again.
      const tamp::World world(tamp::LoadScene(std::filesystem::path(dir) / "scene.json"),
                              options.world);
      std::ofstream out(outputs.gltf, std::ios::binary);
      if (!out) throw IoError("cannot write '" + outputs.gltf + "'");
      out << tamp::PlanToGlb(world, report.result.plan, report.replayed);
      if (!out.flush()) throw IoError("cannot write '" + outputs.gltf + "'");
    }
    return ToInt((!options.validate || report.validated) ? ExitCode::kSuccess : ExitCode::kFailed);
  });
  return exit_code;
}

void AddScenarioCommands(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<ScenarioArgs>();
  CLI::App* scenario = app.add_subcommand(
      "scenario", "Plan the paper's scenarios (and any scenario folder) offline");
  scenario->require_subcommand(1);

  CLI::App* run = scenario->add_subcommand(
      "run", "Plan DIR end to end, validate every branch, print the table columns");
  run->add_option("dir", args->dir, "Scenario folder with domain.kab, problem.kab, scene.json")
      ->required();
  run->add_flag("--json", args->json, "Print the report (columns, validation, plan tree) as JSON");
  run->add_option("--search", args->search, "Search algorithm: bfs, dfs, ids, gbfs, astar")
      ->capture_default_str();
  run->add_flag("--exact", args->exact,
                "Exact-geometry predicates (dense FCL replay) instead of bounding volumes");
  run->add_flag("--no-validate", args->no_validate,
                "Skip the geometric replay and symbolic validation");
  run->add_option("--time-limit", args->time_limit, "Planning time limit in seconds (0 = none)");
  run->add_option(
      "--trajectories", args->outputs.trajectories,
      "Write each replayed step's joint trajectory (robot, joint names, times, positions) as JSON");
  run->add_option("--dot", args->outputs.dot,
                  "Write the plan tree as Graphviz DOT with each step's robot and motion");
  run->add_option("--gltf", args->outputs.gltf,
                  "Write the scene and plan as one glTF binary (.glb), one animation per branch");
  run->callback([args, exit_code] {
    *exit_code = RunScenarioFolder(args->dir, args->search, args->json, args->time_limit,
                                   args->exact, !args->no_validate, args->outputs);
  });

  CLI::App* check = scenario->add_subcommand("check",
                                             "Cross-check DIR before planning: scene schema, "
                                             "action bindings, externs, robots, reachability");
  check->add_option("dir", args->dir, "Scenario folder")->required();
  check->callback([args, exit_code] {
    Guard(exit_code, [&] {
      const std::vector<tamp::SceneFinding> findings = tamp::CheckScenario(args->dir);
      for (const auto& f : findings) std::cerr << tamp::ToString(f) << "\n";
      if (!findings.empty()) {
        std::cerr << "kaboum scenario check: " << findings.size() << " finding(s)\n";
        return ToInt(ExitCode::kFailed);
      }
      const tamp::World world(tamp::LoadScene(std::filesystem::path(args->dir) / "scene.json"));
      std::cout << "scene ok: " << world.num_robots() << " robots, " << world.scene().objects.size()
                << " objects, " << world.scene().locations.size() << " locations, "
                << world.scene().regions.size() << " regions\n";
      return ToInt(ExitCode::kSuccess);
    });
  });

  CLI::App* svg = scenario->add_subcommand("svg", "Write a top-view SVG picture of DIR/scene.json");
  svg->add_option("dir", args->dir, "Scenario folder")->required();
  svg->add_option("-o,--output", args->output, "Output file (default: stdout)");
  svg->callback([args, exit_code] {
    Guard(exit_code, [&] {
      const tamp::World world(tamp::LoadScene(std::filesystem::path(args->dir) / "scene.json"));
      const std::string text = tamp::RenderSceneSvg(world);
      if (args->output.empty()) {
        std::cout << text;
      } else {
        std::ofstream out(args->output);
        if (!out) throw IoError("cannot write " + args->output);
        out << text;
      }
      return ToInt(ExitCode::kSuccess);
    });
  });
}

}  // namespace kaboum::client
