// The paper's domains (data/domains) parse, plan and validate.

#include <algorithm>
#include <set>

#include "planner_test_util.h"

namespace kaboum::planner {
namespace {

using testing::LoadDomainTask;
using testing::PlanAndValidate;

std::set<std::string> Observations(const PlanTree& plan) {
  std::set<std::string> out;
  for (const auto& n : plan.nodes)
    if (n.kind == PlanNode::Kind::kBranch) out.insert(n.observation);
  return out;
}

TEST(PlannerDomains, ForceSensingTwoObjectsBranchesAsFigure8) {
  // FORCE SENSING with two objects yields figure 8's plan: grasp, sense, branch on each
  // container's spillability (2 x 2 leaves), upright transfer only when spillable.
  const Task task = LoadDomainTask("force_sensing", "force_sensing_2");
  const ExternRegistry externs;
  for (auto algorithm : {SearchAlgorithm::kBreadthFirst, SearchAlgorithm::kGreedyBestFirst}) {
    SearchOptions options;
    options.algorithm = algorithm;
    const PlanResult r = PlanAndValidate(task, externs, options);
    ASSERT_EQ(r.status, PlanStatus::kSolved) << ToString(algorithm);
    EXPECT_EQ(r.plan.num_leaves(), 4u);
    EXPECT_EQ(r.plan.num_branches(), 3u);
    EXPECT_EQ(Observations(r.plan),
              (std::set<std::string>{"isSpillable(bottle0)", "isSpillable(bottle1)"}));
    // The first branch comes after grasp and senseWeight of the same object.
    const PlanNode& first = r.plan.nodes[r.plan.root];
    ASSERT_EQ(first.kind, PlanNode::Kind::kAction);
    EXPECT_EQ(first.action, "grasp");
    const PlanNode& second = r.plan.nodes[first.next];
    ASSERT_EQ(second.kind, PlanNode::Kind::kAction);
    EXPECT_EQ(second.action, "senseWeight");
    EXPECT_EQ(second.arguments, first.arguments);
    const PlanNode& branch = r.plan.nodes[second.next];
    ASSERT_EQ(branch.kind, PlanNode::Kind::kBranch);
    for (const auto& e : branch.branches) {
      const PlanNode& after = r.plan.nodes[e.node];
      ASSERT_EQ(after.kind, PlanNode::Kind::kAction);
      EXPECT_EQ(after.action, e.outcome == "true" ? "transferUpright" : "transfer");
    }
    if (algorithm == SearchAlgorithm::kBreadthFirst) {
      EXPECT_EQ(r.plan.depth(), 7u);  // grasp sense transfer ungrasp grasp sense transfer
    }
  }
}

TEST(PlannerDomains, BimanualAssemblyBreadthFirstFindsSixActions) {
  // BIMANUAL ASSEMBLY (tables 4-5, externs as a table lookup) with breadth-first search
  // gives the paper's 6-action plan, ending in the pipe becoming the gearbox.
  const Task task = LoadDomainTask("bimanual_assembly", "bimanual_assembly_problem");
  ExternRegistry externs;
  // robot1 grasps anything from the outside; robot2 only bearings, from the inside.
  externs.RegisterPredicate("canGrasp", [](std::span<const std::string> a) {
    return a[0] == "robot1" || a[1] == "o2" || a[1] == "o3";
  });
  SearchOptions options;
  options.algorithm = SearchAlgorithm::kBreadthFirst;
  const PlanResult r = PlanAndValidate(task, externs, options);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.num_actions(), 6u);
  EXPECT_EQ(r.plan.num_branches(), 0u);
  std::size_t i = r.plan.root;
  std::string last;
  while (r.plan.nodes[i].kind == PlanNode::Kind::kAction) {
    last = r.plan.nodes[i].ActionText();
    i = r.plan.nodes[i].next;
  }
  EXPECT_EQ(last, "assemblePipeTree(robot1, o1, o4)");
  // canGrasp is an extern*: each (robot, object) pair is computed at most once.
  for (const auto& [name, s] : r.statistics.externs) EXPECT_LE(s.calls, 8u) << name;
}

TEST(PlannerDomains, BimanualAssemblyGearboxDecision) {
  // The decided reading of assemblePipeTree's last effect: the pipe becomes a gearbox
  // (not "isHandEmpty(o)", which would not even type-check).
  const Task task = LoadDomainTask("bimanual_assembly", "bimanual_assembly_problem");
  const Domain& d = *task.domain;
  const ActionDecl& a = d.actions[static_cast<std::size_t>(d.FindAction("assemblePipeTree"))];
  const Effect& e = a.effects.back();
  EXPECT_EQ(e.kind, Effect::Kind::kAdd);
  EXPECT_EQ(d.predicates[static_cast<std::size_t>(e.atom.index)].name, "isAGearbox");
  EXPECT_EQ(e.atom.args[0].index, 1);  // ?o, the pipe
}

TEST(PlannerDomains, RemoveNCallsCachedExternOncePerPair) {
  // REMOVE n: obj1 is blocked by obj2, obj2 by obj3; extern* results are cached so every
  // (o, p) pair is computed at most once even though remove() is tried many times.
  const Task task = LoadDomainTask("remove_n", "remove_3");
  ExternRegistry externs;
  std::map<std::pair<std::string, std::string>, int> calls;
  externs.RegisterPredicate("graspMotionCollides", [&](std::span<const std::string> a) {
    ++calls[{a[0], a[1]}];
    return (a[0] == "obj1" && a[1] == "obj2") || (a[0] == "obj2" && a[1] == "obj3");
  });
  for (auto algorithm : {SearchAlgorithm::kBreadthFirst, SearchAlgorithm::kDepthFirst,
                         SearchAlgorithm::kIterativeDeepening, SearchAlgorithm::kGreedyBestFirst}) {
    SearchOptions options;
    options.algorithm = algorithm;
    const PlanResult r = PlanAndValidate(task, externs, options);
    ASSERT_EQ(r.status, PlanStatus::kSolved);
    std::vector<std::string> order;
    for (std::size_t i = r.plan.root; r.plan.nodes[i].kind == PlanNode::Kind::kAction; i = r.plan.nodes[i].next)
      order.push_back(r.plan.nodes[i].arguments[0]);
    EXPECT_EQ(order, (std::vector<std::string>{"obj3", "obj2", "obj1"})) << ToString(algorithm);
  }
  for (const auto& [pair, n] : calls) EXPECT_EQ(n, 1) << pair.first << "," << pair.second;
  EXPECT_LE(calls.size(), 9u);
  EXPECT_EQ(externs.stats("graspMotionCollides").calls, calls.size());
  EXPECT_GT(externs.stats("graspMotionCollides").cache_hits, 0u);
}

TEST(PlannerDomains, BartenderSensesAndHandsOver) {
  // BARTENDER: bottle0, reachable only by the left arm, is handed over at loc5 to the
  // right arm, which alone reaches the dishwasher (the paper's figure 10). Clearing every
  // bottle satisfies the goal without sensing, so the plan needs no branch.
  const Task task = LoadDomainTask("bartender", "bartender_2");
  ExternRegistry externs;
  externs.RegisterPredicate("isReachable", [](std::span<const std::string> a) {
    const std::string& l = a[0];
    const std::string& r = a[1];
    if (l == "loc5") return true;
    if (l == "loc0") return r == "robotleft";
    if (l == "loc2" || l == "dishwasher") return r == "robotright";
    return false;
  });
  externs.RegisterPredicate("graspMotionCollides", [](std::span<const std::string>) { return false; });
  externs.RegisterPredicate("includes", [](std::span<const std::string> a) { return a[0] == a[1]; });
  const PlanResult r = PlanAndValidate(task, externs);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  bool handover = false;
  for (const auto& n : r.plan.nodes)
    if (n.kind == PlanNode::Kind::kAction && n.ActionText() == "putDown(robotleft, bottle0, loc5)") handover = true;
  EXPECT_TRUE(handover) << PlanTreeToText(r.plan);
  EXPECT_GT(r.statistics.externs.at("isReachable").calls, 0u);
}

TEST(PlannerDomains, StackedFourPlans) {
  // STACKED 4 from its problem file: breadth-first finds the optimal 10-action plan.
  const Task task = LoadDomainTask("stacked", "stacked_4");
  const ExternRegistry externs;
  SearchOptions options;
  options.algorithm = SearchAlgorithm::kBreadthFirst;
  const PlanResult r = PlanAndValidate(task, externs, options);
  ASSERT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_EQ(r.plan.num_actions(), 10u);  // 5 moves: b3, b2 aside, b1, b2, b3 onto g
}

}  // namespace
}  // namespace kaboum::planner

namespace kaboum::planner {
namespace {

TEST(PlannerDomains, StackedGreedyMatchesBreadthFirstLength) {
  // STACKED n: greedy best-first (enforced hill-climbing on the relaxed-plan heuristic)
  // finds plans as short as breadth-first's optimum for n <= 5, and validated plans of
  // length 4n - 6 up to n = 20.
  const ExternRegistry externs;
  for (int n = 3; n <= 20; ++n) {
    const Task task = testing::StackedTask(n);
    SearchOptions gbfs;
    gbfs.algorithm = SearchAlgorithm::kGreedyBestFirst;
    const PlanResult g = PlanAndValidate(task, externs, gbfs);
    ASSERT_EQ(g.status, PlanStatus::kSolved) << n;
    EXPECT_EQ(g.plan.num_actions(), static_cast<std::size_t>(4 * n - 6)) << n;
    if (n <= 5) {
      SearchOptions bfs;
      bfs.algorithm = SearchAlgorithm::kBreadthFirst;
      const PlanResult b = PlanAndValidate(task, externs, bfs);
      ASSERT_EQ(b.status, PlanStatus::kSolved) << n;
      EXPECT_EQ(b.plan.num_actions(), g.plan.num_actions()) << n;
    }
  }
}

}  // namespace
}  // namespace kaboum::planner

namespace kaboum::planner {
namespace {

TEST(PlannerDomains, GreedyContingentTreeAsSmallAsBreadthFirstOnBartender) {
  // The four-bottle BARTENDER of scenarios/bartender with table externs (no slot blocks
  // another): greedy best-first's tree (16 branches) is as small as breadth-first's. It
  // puts a held bottle down before sensing the next one (an action before a branch is one
  // node, after it one per outcome) even where the relaxed plan's helpful put-down targets
  // an occupied slot, and senses the left bottles (four actions each: hand-over) first.
  const auto dir = kaboum::testing::SourceDir() / "scenarios" / "bartender";
  const Task task = LoadTask((dir / "domain.kab").string(), (dir / "problem.kab").string());
  ExternRegistry externs;
  const auto dishwasher = [](const std::string& l) { return l.rfind("dw", 0) == 0; };
  externs.RegisterPredicate("isReachable", [&](std::span<const std::string> a) {
    const std::string& l = a[0];
    if (l == "loc4" || l == "loc5") return true;
    if (l == "loc0" || l == "loc1") return a[1] == "robotleft";
    return a[1] == "robotright";
  });
  externs.RegisterPredicate("graspMotionCollides", [](std::span<const std::string>) { return false; });
  externs.RegisterPredicate("placeMotionCollides", [](std::span<const std::string>) { return false; });
  externs.RegisterPredicate("includes",
                            [&](std::span<const std::string> a) { return a[0] == "dishwasher" && dishwasher(a[1]); });
  SearchOptions bfs;
  bfs.algorithm = SearchAlgorithm::kBreadthFirst;
  const PlanResult b = PlanAndValidate(task, externs, bfs);
  const PlanResult g = PlanAndValidate(task, externs);
  ASSERT_EQ(b.status, PlanStatus::kSolved);
  ASSERT_EQ(g.status, PlanStatus::kSolved);
  EXPECT_EQ(g.plan.num_leaves(), 16u);
  EXPECT_EQ(g.plan.num_actions(), b.plan.num_actions()) << PlanTreeToText(g.plan);
}

}  // namespace
}  // namespace kaboum::planner
