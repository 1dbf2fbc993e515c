// `kaboum plan DOMAIN PROBLEM [--search ...] [--format text|json|cff|dot] [--dot out.dot]
// [--json] [--hidden FILE]` or `kaboum plan --scenario DIR`: offline planning with the
// knowledge-level planner. Prints the plan tree with statistics in the chosen form (text by
// default; --json is --format json); exit codes: kaboum::ExitCode (docs/cli.md).

#include <chrono>
#include <fstream>
#include <iostream>
#include <sstream>

#include "exit_guard.h"
#include "kaboum/client/cli.h"
#include "kaboum/common/error.h"
#include "kaboum/common/file.h"
#include "kaboum/planner/planner.h"

namespace kaboum::client {

namespace {

struct PlanCommandOptions {
  std::string domain, problem, hidden, search = "gbfs", heuristic = "auto", dot, scenario, format;
  bool json = false;
  double time_limit = 60.0;
  std::uint64_t max_expansions = 0;
};

using planner::PlanResult;
using planner::PlanStatus;

// "status: ..." and, when solved, "plan: N actions, ..." (each line after `prefix`).
std::string ResultLines(const PlanResult& r, const std::string& prefix) {
  std::ostringstream out;
  out << prefix << "status: " << planner::ToString(r.status);
  if (!r.limit.empty()) out << " (" << r.limit << ")";
  out << "\n";
  if (r.status == PlanStatus::kSolved)
    out << prefix << "plan: " << r.plan.num_actions() << " actions, " << r.plan.num_branches()
        << " branches, " << r.plan.num_leaves() << " leaves, depth " << r.plan.depth() << "\n";
  return out.str();
}

// The search's effort: expansions, generated states, time, extern calls.
std::string EffortLines(const PlanResult& r, const std::string& prefix) {
  std::ostringstream out;
  const auto& s = r.statistics;
  out << prefix << "expansions: " << s.expansions << "\n"
      << prefix << "generated states: " << s.generated << "\n"
      << prefix << "time: " << s.seconds << " s\n"
      << prefix << "extern calls: " << s.extern_calls() << "\n";
  for (const auto& [name, st] : s.externs)
    out << prefix << "  " << name << ": " << st.calls << " calls, " << st.cache_hits
        << " cache hits, " << st.seconds << " s\n";
  return out.str();
}

int RunPlanCommand(const PlanCommandOptions& o) {
  using namespace kaboum::planner;
  std::string format = o.format.empty() ? (o.json ? "json" : "text") : o.format;
  if (o.json && format != "json") {
    std::cerr << "kaboum plan: --json and --format " << format << " ask for two forms\n";
    return ToInt(ExitCode::kBadInput);
  }
  if (!o.scenario.empty()) {
    if (format != "text" && format != "json") {
      std::cerr << "kaboum plan --scenario: --format " << format
                << " is not available (text or json)\n";
      return ToInt(ExitCode::kBadInput);
    }
    ScenarioOutputs outputs;
    outputs.dot = o.dot;
    return RunScenarioFolder(o.scenario, o.search, format == "json", o.time_limit, false, true,
                             outputs);
  }
  if (o.domain.empty() || o.problem.empty()) {
    std::cerr << "kaboum plan: needs DOMAIN PROBLEM, or --scenario DIR\n";
    return ToInt(ExitCode::kBadInput);
  }
  return internal::RunGuarded("kaboum plan", [&] {
    const SearchAlgorithm algorithm = ParseSearchAlgorithm(o.search);
    Task task;
    const std::string d = ReadFile(o.domain);
    const std::string p = ReadFile(o.problem);
    if (d.find("(define") != std::string::npos) {
      const std::string h = o.hidden.empty() ? std::string() : ReadFile(o.hidden);
      task = ParseContingentPddl(d, o.domain, p, o.problem, h, o.hidden);
    } else {
      task = ParseTask(d, o.domain, p, o.problem);
    }
    for (const auto& w : task.problem.warnings) std::cerr << w << "\n";
    // Offline, externs have no geometric backend: a domain that uses externs needs the
    // daemon (kaboumd) or the TAMP binding. Plan() names the missing extern.
    const ExternRegistry externs;
    SearchOptions options;
    options.algorithm = algorithm;
    options.heuristic = ParseHeuristicKind(o.heuristic);
    options.time_limit = o.time_limit;
    options.max_expansions = o.max_expansions;
    const PlanResult r = Plan(task, externs, options);
    const auto& s = r.statistics;
    const bool solved = r.status == PlanStatus::kSolved;
    if (format == "json") {
      std::cout << "{\"status\":\"" << ToString(r.status) << "\",\"expansions\":" << s.expansions
                << ",\"generated\":" << s.generated << ",\"seconds\":" << s.seconds
                << ",\"extern_calls\":" << s.extern_calls();
      if (solved)
        std::cout << ",\"actions\":" << r.plan.num_actions()
                  << ",\"branches\":" << r.plan.num_branches()
                  << ",\"leaves\":" << r.plan.num_leaves() << ",\"depth\":" << r.plan.depth();
      std::cout << ",\"plan\":" << (solved ? PlanTreeToJson(r.plan) : "null") << "}\n";
    } else if (format == "cff") {
      // Contingent-FF's layout: the tree, a blank line (where its readers stop reading),
      // then the statistics.
      std::cout << (solved ? PlanTreeToContingentFf(r.plan, &task) : "ff: no plan found\n") << "\n"
                << ResultLines(r, "") << EffortLines(r, "");
    } else if (format == "dot") {
      std::cout << ResultLines(r, "// ") << EffortLines(r, "// ");
      if (solved) std::cout << PlanTreeToDot(r.plan);
    } else {
      const std::string result = ResultLines(r, "");
      const std::size_t status_end = result.find('\n') + 1;
      std::cout << result.substr(0, status_end) << "search: " << ToString(algorithm) << "\n"
                << result.substr(status_end);
      if (solved) std::cout << PlanTreeToText(r.plan);
      std::cout << EffortLines(r, "");
    }
    if (!o.dot.empty() && r.status == PlanStatus::kSolved) {
      std::ofstream out(o.dot);
      if (!out) throw IoError("cannot write '" + o.dot + "'");
      out << PlanTreeToDot(r.plan);
    }
    return ExitCodeFor(r.status);
  });
}

}  // namespace

void AddPlanCommands(CLI::App& app, int* exit_code) {
  auto options = std::make_shared<PlanCommandOptions>();
  CLI::App* plan = app.add_subcommand("plan", "plan offline with the knowledge-level planner");
  plan->add_option("domain", options->domain, "domain file (.kab or contingent PDDL)");
  plan->add_option("problem", options->problem, "problem file");
  plan->add_option("--scenario", options->scenario,
                   "plan a TAMP scenario folder end to end instead (as `kaboum scenario run`)");
  plan->add_option("--search", options->search, "bfs|dfs|ids|gbfs|astar (default gbfs)")
      ->check(CLI::IsMember({"bfs", "dfs", "ids", "gbfs", "astar"}));
  plan->add_option("--heuristic", options->heuristic,
                   "auto|relaxed|worlds: the estimate of gbfs and astar (default auto: worlds for "
                   "tasks with "
                   "oneof/or/when, docs/language.md)")
      ->check(CLI::IsMember({"auto", "relaxed", "worlds"}));
  plan->add_option("--dot", options->dot, "write the plan tree as Graphviz DOT");
  plan->add_option(
          "--format", options->format,
          "text (default): readable tree and statistics; json: result and tree; cff: "
          "Contingent-FF plan text, then statistics; dot: Graphviz (statistics as comments)")
      ->check(CLI::IsMember({"text", "json", "cff", "dot"}));
  plan->add_flag("--json", options->json,
                 "print the result and plan tree as JSON (= --format json)");
  plan->add_option("--hidden", options->hidden,
                   "contingent PDDL hidden-state file (validation worlds)");
  plan->add_option("--time-limit", options->time_limit, "seconds (default 60)");
  plan->add_option("--max-expansions", options->max_expansions, "0 = no limit");
  plan->callback([options, exit_code]() { *exit_code = RunPlanCommand(*options); });
}

}  // namespace kaboum::client
