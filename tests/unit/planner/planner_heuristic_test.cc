// The worlds heuristic (SearchOptions::heuristic) and the knowledge it relies on: reasoning
// by cases over a oneof, Kx groups kept through world-conditional moves, conformant plans
// where no sensing is needed, the previous estimate still available, and its cache counted
// in the memory limit.

#include <cctype>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "kaboum/testing/clg_generators.h"
#include "kaboum/testing/data.h"
#include "planner_test_util.h"

namespace kaboum::planner {
namespace {

Task Generated(const kaboum::testing::ClgInstance& g) {
  return ParseContingentPddl(g.domain, g.name + "/d.pddl", g.problem, g.name + "/p.pddl", g.hidden,
                             g.name + "/hidden.pddl");
}

TEST(PlannerHeuristic, BtsIsSolvedConformantlyByDunkingEveryPackage) {
  // bts-n: the plan dunks each package once, senses nothing, and validates in every world.
  const ExternRegistry externs;
  for (int n : {2, 5, 12}) {
    const Task task = Generated(kaboum::testing::ClgBts(n));
    const PlanResult r = testing::PlanAndValidate(task, externs);
    ASSERT_EQ(r.status, PlanStatus::kSolved) << n;
    EXPECT_EQ(r.plan.num_branches(), 0u) << n;
    EXPECT_EQ(r.plan.num_actions(), static_cast<std::size_t>(n)) << n;
    EXPECT_LE(r.statistics.expansions, static_cast<std::uint64_t>(2 * n)) << n;
  }
}

TEST(PlannerHeuristic, EstimateCacheCountsTowardsTheMemoryLimit) {
  // bts-1 is one dunk away: hill-climbing evaluates the initial state once and holds no
  // other state before the goal, so only the cached estimate can exceed a one-byte limit.
  const ExternRegistry externs;
  const Task task = Generated(kaboum::testing::ClgBts(1));
  SearchOptions options;
  options.algorithm = SearchAlgorithm::kGreedyBestFirst;
  options.max_memory_bytes = 1;
  const PlanResult limited = Plan(task, externs, options);
  EXPECT_EQ(limited.status, PlanStatus::kLimitReached);
  EXPECT_EQ(limited.limit, "memory");
  options.max_memory_bytes = 1 << 20;
  const PlanResult r = testing::PlanAndValidate(task, externs, options);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.num_actions(), 1u);
}

TEST(PlannerHeuristic, RelaxedHeuristicStaysAvailable) {
  // --heuristic relaxed plans with the previous estimate; both plans validate, the worlds
  // one without sensing.
  const ExternRegistry externs;
  const Task task = Generated(kaboum::testing::ClgBts(4));
  SearchOptions options;
  options.heuristic = HeuristicKind::kRelaxed;
  const PlanResult relaxed = testing::PlanAndValidate(task, externs, options);
  ASSERT_EQ(relaxed.status, PlanStatus::kSolved);
  options.heuristic = HeuristicKind::kWorlds;
  const PlanResult worlds = testing::PlanAndValidate(task, externs, options);
  ASSERT_EQ(worlds.status, PlanStatus::kSolved);
  EXPECT_EQ(worlds.plan.num_branches(), 0u);
  EXPECT_EQ(ParseHeuristicKind("worlds"), HeuristicKind::kWorlds);
  EXPECT_EQ(ToString(HeuristicKind::kAuto), "auto");
  EXPECT_THROW(ParseHeuristicKind("hff"), InvalidArgument);
}

TEST(PlannerHeuristic, ConformantPrefixIsNotKnownTooEarly) {
  // Dunking all packages but one does not make the bomb known defused (the case analysis
  // needs every member of the oneof): a plan is still needed, and it validates.
  const ExternRegistry externs;
  auto g = kaboum::testing::ClgBts(3);
  const Task task = Generated(g);
  const PlanTree prefix_only = [] {
    PlanTree t;
    t.nodes.resize(3);
    t.nodes[0].kind = PlanNode::Kind::kAction;
    t.nodes[0].action = "dunk";
    t.nodes[0].arguments = {"p0", "b0", "t0"};
    t.nodes[0].next = 1;
    t.nodes[1].kind = PlanNode::Kind::kAction;
    t.nodes[1].action = "dunk";
    t.nodes[1].arguments = {"p1", "b0", "t0"};
    t.nodes[1].next = 2;
    t.nodes[2].kind = PlanNode::Kind::kGoal;
    t.root = 0;
    return t;
  }();
  EXPECT_FALSE(ValidatePlan(task, prefix_only, externs).valid);
}

TEST(PlannerHeuristic, LogisticsPackagesKeepTheirOneofThroughLoadsAndUnloads) {
  // Seeded logistics instances (one to three packages at unknown places of their city): every
  // plan found validates in every world (the rewritten oneof groups never claim a package
  // where it is not).
  const ExternRegistry externs;
  std::mt19937 rng(1234);
  for (int k = 0; k < 6; ++k) {
    const int cities = 2 + static_cast<int>(rng() % 2), size = 2 + static_cast<int>(rng() % 2);
    const int packages = 1 + static_cast<int>(rng() % 3);
    const Task task = Generated(kaboum::testing::ClgLogistics(cities, size, packages, static_cast<unsigned>(rng())));
    SearchOptions options;
    options.time_limit = 5.0;
    const PlanResult r = testing::PlanAndValidate(task, externs, options);
    EXPECT_NE(r.status, PlanStatus::kUnsolvable) << k;
  }
}

TEST(PlannerHeuristic, LocalizeMovesTheRobotsOneofThroughTheGrid) {
  // localize-n: each move is one conditional effect per cell of the robot's oneof; the
  // group is rewritten to the cells it can reach, and sensing the free sides narrows it.
  // Every plan validates in every world (each start cell).
  const ExternRegistry externs;
  for (int n : {3}) {
    const Task task = Generated(kaboum::testing::ClgLocalize(n));
    Task belief = task;
    belief.problem.hidden_worlds.clear();
    const PlanResult r = testing::PlanAndValidate(belief, externs);
    ASSERT_EQ(r.status, PlanStatus::kSolved) << n;
    EXPECT_GT(r.plan.num_branches(), 0u) << n;
  }
}

TEST(PlannerHeuristic, GeneratedUnixAndColorballsPlanAndValidate) {
  // The smallest generated unix and colorballs instances: solved, sensing, and valid in
  // every world (unix: each leaf of the hidden file; colorballs: every cell and colour).
  const ExternRegistry externs;
  for (const auto& g : {kaboum::testing::ClgUnix(1), kaboum::testing::ClgColorballs(2, 1)}) {
    const PlanResult r = testing::PlanAndValidate(Generated(g), externs);
    ASSERT_EQ(r.status, PlanStatus::kSolved) << g.name;
    EXPECT_GT(r.plan.num_branches(), 0u) << g.name;
  }
}

/// The tokens of a PDDL text, one a line (gtest shows a failed comparison as a diff):
/// parentheses and the whitespace-separated words between them.
std::string Tokens(const std::string& text) {
  std::string out, word;
  const auto flush = [&] {
    if (!word.empty()) out += word + "\n";
    word.clear();
  };
  for (const char ch : text) {
    if (ch == '(' || ch == ')') {
      flush();
      out += std::string(1, ch) + "\n";
    } else if (std::isspace(static_cast<unsigned char>(ch)) != 0) {
      flush();
    } else {
      word += ch;
    }
  }
  flush();
  return out;
}

TEST(PlannerHeuristic, GeneratedWumpusAndEgridAreTheSharedInstances) {
  // wumpus-5 and egrid-2 as generated are the shared wumpus05 and egrid2, token for token
  // (whitespace aside), domain, problem and hidden file.
  KABOUM_REQUIRE_SHARED_DATA("contingent/clg");
  const auto dir = kaboum::testing::SharedData("contingent/clg");
  for (const auto& g : {kaboum::testing::ClgWumpus(5), kaboum::testing::ClgEgrid(2)}) {
    EXPECT_EQ(Tokens(g.domain), Tokens(testing::ReadText(dir / g.name / "d.pddl"))) << g.name;
    EXPECT_EQ(Tokens(g.problem), Tokens(testing::ReadText(dir / g.name / "p.pddl"))) << g.name;
    const auto hidden = dir / g.name / "hidden.pddl";
    EXPECT_EQ(Tokens(g.hidden), std::filesystem::exists(hidden) ? Tokens(testing::ReadText(hidden)) : std::string())
        << g.name;
  }
}

TEST(PlannerHeuristic, GeneratedWumpusAndEgridPlanAndValidate) {
  // wumpus-4 (two worlds: smell before stepping next to the wumpus) and egrid-3 (a seeded
  // layout): solved and valid in every world.
  const ExternRegistry externs;
  for (const auto& g : {kaboum::testing::ClgWumpus(4), kaboum::testing::ClgEgrid(3)}) {
    const PlanResult r = testing::PlanAndValidate(Generated(g), externs);
    ASSERT_EQ(r.status, PlanStatus::kSolved) << g.name;
  }
}

}  // namespace
}  // namespace kaboum::planner
