#include "kaboum/tamp/state_map.h"

#include <set>

#include <gtest/gtest.h>

#include "kaboum/common/error.h"
#include "kaboum/tamp/externs.h"
#include "kaboum/testing/data.h"

namespace kaboum::tamp {
namespace {

std::filesystem::path GeoDir() { return testing::SourceDir() / "scenarios" / "bimanual_assembly_geo"; }

std::shared_ptr<const World> GeoWorld(WorldOptions options = {}) {
  return std::make_shared<const World>(LoadScene(GeoDir() / "scene.json"), options);
}

// g0 is the initial state; an equal state gets the same symbol, a different one a fresh
// symbol in first-seen order, and symbols map back to their states.
TEST(StateMapTest, SymbolsAreUniqueAndRoundTrip) {
  const auto world = GeoWorld();
  StateMap map(*world);
  const GeometricState g0 = InitialState(*world);
  EXPECT_EQ(map.Intern(g0), "g0");
  GeometricState moved = g0;
  moved.X_WO[1].translation().x() += 0.05;
  GeometricState moved_again = g0;
  moved_again.X_WO[1].translation().x() += 0.05 + 1e-11;  // below the key's quantum (1e-9)
  GeometricState held = g0;
  held.held[1] = Attachment{0, Pose::Identity()};
  GeometricState assembled = g0;
  assembled.parent[1] = 3;
  GeometricState turned = g0;
  turned.q[1][2] += 0.01;
  EXPECT_EQ(map.Intern(moved), "g1");
  EXPECT_EQ(map.Intern(moved_again), "g1");
  EXPECT_EQ(map.Intern(held), "g2");
  EXPECT_EQ(map.Intern(assembled), "g3");
  EXPECT_EQ(map.Intern(turned), "g4");
  EXPECT_EQ(map.Intern(g0), "g0");
  EXPECT_EQ(map.size(), 5u);
  EXPECT_EQ(map.state("g1").Key(), moved.Key());
  EXPECT_EQ(map.state("g4").Key(), turned.Key());
  EXPECT_EQ(map.Find(assembled).value_or(""), "g3");
  GeometricState unseen = g0;
  unseen.X_WO[0].translation().y() += 0.1;
  EXPECT_FALSE(map.Find(unseen).has_value());
  EXPECT_TRUE(map.Contains("g4"));
  EXPECT_FALSE(map.Contains("g5"));
  EXPECT_FALSE(map.Contains("none"));
  EXPECT_THROW(map.state("g5"), InvalidArgument);
  EXPECT_THROW(map.state("g01"), InvalidArgument);
  GeometricState bad = g0;
  bad.q.pop_back();
  EXPECT_THROW(map.Intern(bad), InvalidArgument);
  EXPECT_EQ(map.stats().states, 5u);
  EXPECT_EQ(map.stats().interned, 8u);  // the constructor's g0, then seven calls
}

// Calls extern `name` on `args`, returning the symbol.
std::string Call(const planner::ExternRegistry& r, const std::string& name, std::vector<std::string> args) {
  return r.Call(name, args, true).symbol;
}

// The geo scene's world with the generic externs bound (and their state map).
class StateExternsTest : public ::testing::Test {
 protected:
  std::shared_ptr<const World> world = GeoWorld();
  planner::ExternRegistry registry;
  std::shared_ptr<StateMap> states = RegisterGenericExterns(registry, world);
};

// The paper's 6-action plan, one stateful extern per action: every step exists, changes
// the geometry as the action says (attachments, assembly, poses), and calling it again
// gives the same symbol (deterministic, so extern* caching is valid).
TEST_F(StateExternsTest, StatefulExternsProgressTheGeometry) {
  const std::string g1 = Call(registry, "pick", {"g0", "robot1", "o2"});
  ASSERT_NE(g1, "none");
  EXPECT_EQ(states->state(g1).HeldBy(0), 1);
  const std::string g2 = Call(registry, "pick", {g1, "robot2", "o3"});
  ASSERT_NE(g2, "none");
  const std::string g3 = Call(registry, "assemble", {g2, "robot1", "o2", "o4"});
  ASSERT_NE(g3, "none");
  EXPECT_EQ(states->state(g3).parent[1], 3);
  EXPECT_EQ(states->state(g3).HeldBy(0), -1);
  const std::string g4 = Call(registry, "pick", {g3, "robot1", "o1"});
  ASSERT_NE(g4, "none");
  const std::string g5 = Call(registry, "assembleBimanual", {g4, "robot1", "o1", "robot2", "o3"});
  ASSERT_NE(g5, "none");
  EXPECT_EQ(states->state(g5).parent[2], 0);
  const std::string g6 = Call(registry, "assemble", {g5, "robot1", "o1", "o4"});
  ASSERT_NE(g6, "none");
  const GeometricState end = states->state(g6);
  EXPECT_EQ(end.parent[0], 3);
  // The bearing inside the pipe moved with it.
  const Pose pipe_bearing = end.X_WO[0].inverse() * end.X_WO[2];
  const Pose before = states->state(g5).X_WO[0].inverse() * states->state(g5).X_WO[2];
  EXPECT_TRUE(pipe_bearing.isApprox(before, 1e-9));
  // Deterministic: the same call again (uncached) gives the same symbol.
  EXPECT_EQ(registry.Call("pick", std::vector<std::string>{"g0", "robot1", "o2"}, false).symbol, g1);
  // Geometrically impossible: robot2 cannot grasp the pipe (no grasp for its type).
  EXPECT_EQ(Call(registry, "pick", {"g0", "robot2", "o1"}), "none");
  EXPECT_THROW(Call(registry, "pick", {"g99", "robot1", "o2"}), InvalidArgument);
  EXPECT_THROW(Call(registry, "pick", {"g0", "robot9", "o2"}), InvalidArgument);
}

// Registries on the same World (e.g. one per daemon request, sharing one extern* cache)
// share its state map, so a cached successor symbol means the same state in each.
TEST_F(StateExternsTest, RegistriesOnOneWorldShareTheStateMap) {
  planner::ExternRegistry second(registry.shared_cache());
  EXPECT_EQ(RegisterGenericExterns(second, world), states);
  const std::string g = Call(registry, "pick", {"g0", "robot1", "o2"});
  EXPECT_EQ(Call(second, "assemble", {g, "robot1", "o2", "o4"}), Call(registry, "assemble", {g, "robot1", "o2", "o4"}));
  planner::ExternRegistry other_world;
  EXPECT_NE(RegisterGenericExterns(other_world, GeoWorld()), states);
}

// A placement is the k-th seeded sample of the region (several differ, the same arguments
// give the same state); move samples a new arm configuration, holding what the arm holds.
TEST_F(StateExternsTest, PlaceAndMoveSampleNewStates) {
  const std::string g1 = Call(registry, "pick", {"g0", "robot2", "o3"});
  ASSERT_NE(g1, "none");
  std::set<std::string> placed;
  for (const char* k : {"k1", "k2", "k3", "k4", "k5", "k6"}) {
    const std::string g = Call(registry, "place", {g1, "robot2", "o3", k});
    if (g == "none") continue;
    placed.insert(g);
    const GeometricState s = states->state(g);
    EXPECT_FALSE(s.held[2].has_value());
    const RegionSpec& region = world->scene().regions.front();
    const Eigen::Vector3d p = region.X_WR.inverse() * s.X_WO[2].translation();
    EXPECT_LE(std::abs(p.x()), 0.5 * region.size.x()) << k;
    EXPECT_LE(std::abs(p.y()), 0.5 * region.size.y()) << k;
    EXPECT_EQ(registry.Call("place", std::vector<std::string>{g1, "robot2", "o3", k}, false).symbol, g);
  }
  EXPECT_GE(placed.size(), 2u);
  const std::string moved = Call(registry, "move", {g1, "robot2", "k1"});
  ASSERT_NE(moved, "none");
  const GeometricState s = states->state(moved);
  EXPECT_GT((s.q[1] - world->home(1)).norm(), 1e-3);
  ASSERT_TRUE(s.held[2].has_value());
  EXPECT_TRUE(s.X_WO[2].isApprox(world->ToolPose(1, s.q[1]) * s.held[2]->X_TO, 1e-9));
  // The transition keeps its motion, starting where g1 has the arm.
  const auto t = states->FindTransition(g1, moved);
  ASSERT_TRUE(t.has_value());
  ASSERT_EQ(t->steps.size(), 1u);
  EXPECT_TRUE(t->steps[0].motion.waypoints.front().isApprox(states->state(g1).q[1]));
  EXPECT_EQ(t->call, "move(" + g1 + ", robot2, k1)");
}

// BIMANUAL ASSEMBLY in the stateful encoding plans with breadth-first, depth-first and
// iterative deepening search; every plan replays densely against the exact meshes through
// the state map's recorded motions and validates symbolically; bfs and ids find the
// paper's 6-action plan.
TEST(StateMapTest, StatefulBimanualAssemblyPlansWithEverySearchAndReplays) {
  for (const auto algorithm : {planner::SearchAlgorithm::kBreadthFirst, planner::SearchAlgorithm::kDepthFirst,
                               planner::SearchAlgorithm::kIterativeDeepening}) {
    ScenarioOptions options;
    options.search.algorithm = algorithm;
    const ScenarioReport r = RunScenario(GeoDir(), options);
    ASSERT_TRUE(r.solved()) << r.no_plan_reason;
    EXPECT_TRUE(r.replay.valid) << r.replay.error;
    EXPECT_TRUE(r.validation_error.empty()) << r.validation_error;
    EXPECT_TRUE(r.validated);
    EXPECT_GT(r.geometric_states, 1u);
    EXPECT_GE(r.replay.motions, r.actions);
    if (algorithm != planner::SearchAlgorithm::kDepthFirst) {
      EXPECT_EQ(r.actions, 6u);
    }
  }
}

// The symbols an executed prefix went through (how a replan finds the transitions the
// executor already ran) are the stateful externs' own answers, step by step, and the last
// is the progressed task's; a prefix that does not progress the task and a domain without
// a state-symbol function are refused.
TEST_F(StateExternsTest, StateSymbolsAlongAPrefixAreTheExternsAnswers) {
  const std::string g1 = Call(registry, "pick", {"g0", "robot1", "o2"});
  const std::string g2 = Call(registry, "pick", {g1, "robot2", "o3"});
  const std::string g3 = Call(registry, "assemble", {g2, "robot1", "o2", "o4"});
  const auto dir = GeoDir();
  const planner::Task task = planner::LoadTask((dir / "domain.kab").string(), (dir / "problem.kab").string());
  EXPECT_EQ(InitialStateSymbol(task), "g0");
  const std::vector<planner::ExecutedStep> steps = {
      planner::ExecutedStep::Action("pickUp", {"robot1", "o2"}),
      planner::ExecutedStep::Action("pickUp", {"robot2", "o3"}),
      planner::ExecutedStep::Action("assembleBearingTree", {"robot1", "o2", "o4"})};
  EXPECT_EQ(StateSymbolsAlong(task, steps, registry), (std::vector<std::string>{"g0", g1, g2, g3}));
  EXPECT_EQ(StateSymbolsAlong(task, {}, registry), std::vector<std::string>{"g0"});
  EXPECT_EQ(InitialStateSymbol(planner::ProgressTask(task, steps, registry).task), g3);
  const std::vector<planner::ExecutedStep> inapplicable = {
      planner::ExecutedStep::Action("assemblePipeTree", {"robot1", "o1", "o4"})};
  EXPECT_THROW(StateSymbolsAlong(task, inapplicable, registry), InvalidArgument);
  const auto bartender = testing::SourceDir() / "scenarios" / "bartender";
  const planner::Task plain =
      planner::LoadTask((bartender / "domain.kab").string(), (bartender / "problem.kab").string());
  EXPECT_EQ(InitialStateSymbol(plain), "");
  EXPECT_THROW(StateSymbolsAlong(plain, {}, registry), InvalidArgument);
}

// The replay rejects a plan whose state symbols have no recorded motions (a plan from
// another state map) and a plan whose action is not applicable.
TEST(StateMapTest, ReplayRejectsPlansItCannotFollow) {
  const auto world = GeoWorld();
  const auto dir = GeoDir();
  const planner::Task task = planner::LoadTask((dir / "domain.kab").string(), (dir / "problem.kab").string());
  planner::ExternRegistry registry;
  const auto states = RegisterGenericExterns(registry, world);
  planner::PlanTree plan;
  plan.nodes.resize(2);
  plan.nodes[0].kind = planner::PlanNode::Kind::kAction;
  plan.nodes[0].action = "assemblePipeTree";
  plan.nodes[0].arguments = {"robot1", "o1", "o4"};
  plan.nodes[0].next = 1;
  const ReplayResult bad = ReplayStatePlan(*world, *states, task, plan, registry);
  EXPECT_FALSE(bad.valid);
  EXPECT_NE(bad.error.find("symbolic validation"), std::string::npos) << bad.error;
  planner::SearchOptions search;
  search.algorithm = planner::SearchAlgorithm::kBreadthFirst;
  const planner::PlanResult planned = planner::Plan(task, registry, search);
  ASSERT_EQ(planned.status, planner::PlanStatus::kSolved);
  EXPECT_TRUE(ReplayStatePlan(*world, *states, task, planned.plan, registry).valid);
  const StateMap other(*world);
  const ReplayResult foreign = ReplayStatePlan(*world, other, task, planned.plan, registry);
  EXPECT_FALSE(foreign.valid);
  EXPECT_NE(foreign.error.find("no recorded motions"), std::string::npos) << foreign.error;
}

}  // namespace
}  // namespace kaboum::tamp
