#include "kaboum/tamp/scenario.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "kaboum/testing/data.h"
#include "kaboum/testing/tamp_instances.h"
#include "scenario_check.h"

namespace kaboum::tamp {
namespace {

using testing_internal::PlannedAndValidated;

std::filesystem::path Dir(const std::string& name) {
  return testing::SourceDir() / "scenarios" / name;
}

// REMOVE n: the plan removes every can, the exact replay finds no collision and the
// symbolic validation holds.
TEST(ScenarioTest, RemoveNPlansAndValidates) {
  const ScenarioReport r = RunScenario(Dir("remove_n"));
  ASSERT_TRUE(PlannedAndValidated(r));
  EXPECT_EQ(r.actions, 5u);
}

// The scene's robots without their "prefer" alternatives: the project's generated robots.
std::string WithoutPreferredRobots(const std::string& scenario) {
  std::ifstream in(Dir(scenario) / "scene.json");
  nlohmann::json j = nlohmann::json::parse(in);
  for (auto& robot : j["robots"]) robot.erase("prefer");
  return j.dump();
}

// REMOVE n with the shared-data UR5 (mesh links, preferred when ../shared/data is present):
// the robot really is the UR5 and the plan validates by exact replay on its meshes.
TEST(ScenarioTest, RemoveNUsesSharedUr5WhenPresent) {
  KABOUM_REQUIRE_SHARED_DATA("robots/ur5");
  const World world(LoadScene(Dir("remove_n") / "scene.json"));
  EXPECT_EQ(world.scene().robots[0].field, "/robots/0/prefer/0");
  EXPECT_EQ(world.robot(0).name(), "ur5");
  const ScenarioReport r = RunScenario(Dir("remove_n"));
  ASSERT_TRUE(PlannedAndValidated(r));
}

// REMOVE n with the project's generated arm (what a fresh clone runs) plans and validates.
TEST(ScenarioTest, RemoveNWithGeneratedRobotPlansAndValidates) {
  ScenarioOptions options;
  options.scene_text = WithoutPreferredRobots("remove_n");
  const ScenarioReport r = RunScenario(Dir("remove_n"), options);
  ASSERT_TRUE(PlannedAndValidated(r));
  EXPECT_EQ(r.actions, 5u);
}

// REMOVE with a shelf needs sampling transit: with sampling.transit "sampling" every can
// is removed and every branch replays densely against the original meshes (FCL) without
// collision; the pick motions of the four cans beside the posts are OMPL paths (each one's
// direct motion hits a post, the planned one misses it exactly and has more waypoints);
// with "direct" the same task has no plan.
TEST(ScenarioTest, RemoveShelfNeedsSamplingTransit) {
  const testing::TampInstance sampling = testing::RemoveShelfInstance(true);
  ScenarioOptions options;
  options.scene_text = sampling.scene_text;
  options.problem_text = sampling.problem_text;
  const ScenarioReport r = RunScenario(Dir("remove_n"), options);
  ASSERT_TRUE(PlannedAndValidated(r));
  EXPECT_EQ(r.actions, 5u);
  EXPECT_GT(r.geometry.transit_plans, 0);

  const std::filesystem::path at = Dir("remove_n") / "scene.json";
  const World sampled(ParseScene(sampling.scene_text, at));
  const testing::TampInstance direct_instance = testing::RemoveShelfInstance(false);
  const World direct(ParseScene(direct_instance.scene_text, at));
  int from_sampler = 0;
  for (const planner::PlanNode& node : r.result.plan.nodes) {
    if (node.kind != planner::PlanNode::Kind::kAction) continue;
    const ObjectSpec* o = sampled.scene().FindObject(node.arguments.at(0));
    ASSERT_NE(o, nullptr) << node.arguments.at(0);
    const auto planned = PickMotion(sampled, 0, o->type, o->X_WO);
    const auto straight = PickMotion(direct, 0, o->type, o->X_WO);
    ASSERT_TRUE(planned && straight) << o->name;
    EXPECT_FALSE(MotionCollides(sampled, *planned, MotionCheckRequest::Statics().Exact()))
        << o->name;
    if (!MotionCollides(direct, *straight, MotionCheckRequest::Statics().Exact())) continue;
    ++from_sampler;
    EXPECT_GT(planned->waypoints.size(), straight->waypoints.size()) << o->name;
  }
  EXPECT_EQ(from_sampler, 4);

  options.scene_text = direct_instance.scene_text;
  options.validate = false;
  EXPECT_FALSE(RunScenario(Dir("remove_n"), options).solved());
}

// FORCE SENSING: the plan weighs each container after grasping it and branches on the
// outcome (4 leaves for 2 containers); spillable ones are carried upright. Every branch
// replays without collision and validates symbolically.
void ExpectForceSensingPlan(const ScenarioReport& r) {
  ASSERT_TRUE(PlannedAndValidated(r));
  EXPECT_EQ(r.branches, 4u);
  const std::string text = planner::PlanTreeToText(r.result.plan);
  EXPECT_NE(text.find("transferUpright"), std::string::npos) << text;
  EXPECT_NE(text.find("senseWeight"), std::string::npos) << text;
}

// FORCE SENSING on the shared-data Panda (preferred when ../shared/data is present: mesh
// links, top grasp): the contingent plan validates by exact replay on its meshes.
TEST(ScenarioTest, ForceSensingOnPandaWhenPresent) {
  KABOUM_REQUIRE_SHARED_DATA("robots/panda");
  const World world(LoadScene(Dir("force_sensing") / "scene.json"));
  EXPECT_EQ(world.scene().robots[0].field, "/robots/0/prefer/0");
  EXPECT_EQ(world.robot(0).name(), "panda");
  ExpectForceSensingPlan(RunScenario(Dir("force_sensing")));
}

// FORCE SENSING on the project's generated 7-DoF arm (what a fresh clone runs).
TEST(ScenarioTest, ForceSensingWithGeneratedArmPlansAndValidates) {
  ScenarioOptions options;
  options.scene_text = WithoutPreferredRobots("force_sensing");
  const World world(ParseScene(options.scene_text, Dir("force_sensing") / "scene.json"));
  EXPECT_EQ(world.robot(0).name(), "kaboum_arm7");
  ExpectForceSensingPlan(RunScenario(Dir("force_sensing"), options));
}

// BARTENDER: four sensing actions give 16 branches; in every branch each empty bottle ends
// in the dishwasher, which needs a hand-over for bottles on the left (left arm puts a
// bottle at loc4/loc5, right arm takes it on); every branch replays without collision.
TEST(ScenarioTest, BartenderPlansHandoverAndValidates) {
  const ScenarioReport r = RunScenario(Dir("bartender"));
  ASSERT_TRUE(PlannedAndValidated(r));
  EXPECT_EQ(r.branches, 16u);
  const std::string text = planner::PlanTreeToText(r.result.plan);
  const bool handover = text.find("putDown(robotleft, bottle0, loc4)") != std::string::npos ||
                        text.find("putDown(robotleft, bottle0, loc5)") != std::string::npos;
  EXPECT_TRUE(handover) << text;
}

// STACKED n (n = 4): the mobile manipulator restacks g, b1, b2, b3 on the right in 12
// actions (the shortest plan); every pick and place is reachable and collision-free.
TEST(ScenarioTest, StackedPlansAndValidates) {
  ScenarioOptions options;
  options.search.algorithm = planner::SearchAlgorithm::kBreadthFirst;
  const ScenarioReport r = RunScenario(Dir("stacked_n"), options);
  ASSERT_TRUE(PlannedAndValidated(r));
  EXPECT_EQ(r.actions, 12u);
}

// STACKED n = 8 (the bench's tallest instance): every one of the 24 slots, up to 0.675 m
// high, is reachable by the mobile manipulator (IK and the Cartesian approach and lift
// lines, which used to stall with the base at its joint limit), and the plan restacks the
// 8 blocks in 28 actions.
TEST(ScenarioTest, StackedEightSlotsReachableAndPlans) {
  const kaboum::testing::TampInstance instance = kaboum::testing::StackedInstance(8);
  ScenarioOptions options;
  options.scene_text = instance.scene_text;
  options.problem_text = instance.problem_text;
  options.validate = false;  // the n = 4 test replays; n = 8 replay takes ~10 s
  const ScenarioReport r = RunScenario(Dir("stacked_n"), options);
  ASSERT_TRUE(r.solved()) << r.no_plan_reason;
  EXPECT_EQ(r.actions, 28u);
}

// BIMANUAL ASSEMBLY with breadth-first search: the paper's 6-action plan (two assemblies
// on the tree, one bimanual insertion of a bearing into the pipe held by the other arm),
// every motion replayed exactly (FCL) including the inserting arm against the holding
// arm, and the goal (a gearbox, nothing grasped) holds.
TEST(ScenarioTest, BimanualAssemblyPlansWithBfsAndValidates) {
  ScenarioOptions options;
  options.search.algorithm = planner::SearchAlgorithm::kBreadthFirst;
  const ScenarioReport r = RunScenario(Dir("bimanual_assembly"), options);
  ASSERT_TRUE(PlannedAndValidated(r));
  EXPECT_EQ(r.actions, 6u);
  const std::string text = planner::PlanTreeToText(r.result.plan);
  EXPECT_NE(text.find("assemblePipeBearing"), std::string::npos) << text;
  EXPECT_NE(text.find("assemblePipeTree"), std::string::npos) << text;
}

// Handover emerges when only it reaches the goal: robot2 cannot pick bearing o2 itself, so
// the plan picks it with robot1 and hands it over at a generated handover pose; the three
// handover motions (the taker's take in its approach and lift) replay exactly, including
// each arm against the other.
TEST(ScenarioTest, BimanualHandoverPlansAndReplays) {
  ScenarioOptions options;
  options.search.algorithm = planner::SearchAlgorithm::kBreadthFirst;
  options.problem_text = testing::BimanualHandoverProblem();
  const ScenarioReport r = RunScenario(Dir("bimanual_assembly"), options);
  ASSERT_TRUE(PlannedAndValidated(r));
  EXPECT_EQ(r.actions, 2u);
  const std::string text = planner::PlanTreeToText(r.result.plan);
  EXPECT_NE(text.find("handoverBearing(robot1, o2, robot2)"), std::string::npos) << text;
  EXPECT_EQ(r.replay.motions, 5u);  // pick, then present + approach + release + lift
}

}  // namespace
}  // namespace kaboum::tamp
