// State symbols (paper §6): a 0-ary function holds a symbol an extern issues (not an object
// of the task); externs take it as an argument, return the successor's symbol or `none`,
// and the planner searches, prints, validates and progresses plans over such values.

#include <gmock/gmock.h>

#include <set>

#include "planner_test_util.h"

namespace kaboum::planner {
namespace {

// Each robot must do its step once; step(g, r) issues the successor symbol "g.r" (a
// string the task does not declare), except that r2 cannot act before r1 (none).
const char* const kDomain = R"(domain geo
  types: robot, geostate
  predicates: done(robot)
  functions: geo : geostate
  externs: step(geostate, robot) : geostate
  constants: g0, none : geostate
  action act(?r : robot)
    preconds: K(!done(?r)) & K(extern*(step(geo(), ?r)) != none)
    effects: add(Kf, done(?r)), add(Kf, geo() = extern*(step(geo(), ?r)))
end
)";

const char* const kProblem = R"(problem two for geo
  objects: r1, r2 : robot
  init: add(Kf, geo() = g0), add(Kf, !done(r1)), add(Kf, !done(r2))
  goal: K(done(r1)) & K(done(r2))
end
)";

void RegisterStep(ExternRegistry& externs, std::vector<std::string>* calls) {
  externs.RegisterFunction("step", [calls](std::span<const std::string> a) {
    calls->push_back(a[0] + "," + a[1]);
    if (a[1] == "r2" && a[0].find("r1") == std::string::npos) return std::string("none");
    return a[0] + "." + a[1];
  });
}

TEST(PlannerStateSymbols, ExternIssuedSymbolsThreadThroughSearchAndValidation) {
  // Every engine finds act(r1), act(r2); step() is called with the issued symbol g0.r1.
  const Task task = ParseTask(kDomain, "geo.kab", kProblem, "two.kab");
  for (const auto algorithm : {SearchAlgorithm::kBreadthFirst, SearchAlgorithm::kDepthFirst,
                               SearchAlgorithm::kIterativeDeepening}) {
    std::vector<std::string> calls;
    ExternRegistry externs;
    RegisterStep(externs, &calls);
    SearchOptions options;
    options.algorithm = algorithm;
    const PlanResult r = testing::PlanAndValidate(task, externs, options);
    ASSERT_EQ(r.status, PlanStatus::kSolved);
    EXPECT_EQ(PlanTreeToText(r.plan), "act(r1)\nact(r2)\n(goal)\n");
    EXPECT_THAT(calls, ::testing::Contains("g0.r1,r2"));
  }
}

TEST(PlannerStateSymbols, ValidationTracesStateSymbolsPerActionNode) {
  // trace_terms records geo() before and after every action node of the plan.
  const Task task = ParseTask(kDomain, "geo.kab", kProblem, "two.kab");
  std::vector<std::string> calls;
  ExternRegistry externs;
  RegisterStep(externs, &calls);
  SearchOptions search;
  search.algorithm = SearchAlgorithm::kBreadthFirst;
  const PlanResult r = Plan(task, externs, search);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  ValidateOptions options;
  options.trace_terms = {"geo"};
  const ValidationResult v = ValidatePlan(task, r.plan, externs, options);
  ASSERT_TRUE(v.valid) << v.error;
  ASSERT_EQ(v.trace.size(), r.plan.nodes.size());
  std::vector<std::pair<std::string, std::string>> steps;
  for (std::size_t i = r.plan.root; r.plan.nodes[i].kind == PlanNode::Kind::kAction; i = r.plan.nodes[i].next) {
    ASSERT_TRUE(v.trace[i].visited);
    steps.emplace_back(v.trace[i].before.at(0), v.trace[i].after.at(0));
  }
  const std::vector<std::pair<std::string, std::string>> expected = {{"g0", "g0.r1"}, {"g0.r1", "g0.r1.r2"}};
  EXPECT_EQ(steps, expected);
  EXPECT_THROW(
      {
        ValidateOptions bad;
        bad.trace_terms = {"nope"};
        ValidatePlan(task, r.plan, externs, bad);
      },
      InvalidArgument);
}

TEST(PlannerStateSymbols, ProgressKeepsIssuedSymbols) {
  // Replanning after act(r1): the progressed task knows geo() = g0.r1 (declared as a new
  // object of type geostate), plans act(r2) from there and validates.
  const Task task = ParseTask(kDomain, "geo.kab", kProblem, "two.kab");
  std::vector<std::string> calls;
  ExternRegistry externs;
  RegisterStep(externs, &calls);
  const std::vector<ExecutedStep> steps = {ExecutedStep::Action("act", {"r1"})};
  const ProgressResult progressed = ProgressTask(task, steps, externs);
  EXPECT_TRUE(progressed.forgotten.empty());
  const PlanResult r = testing::PlanAndValidate(progressed.task, externs);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(PlanTreeToText(r.plan), "act(r2)\n(goal)\n");
}

}  // namespace
}  // namespace kaboum::planner
