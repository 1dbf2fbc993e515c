#include "kaboum/tamp/scenario.h"

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "kaboum/testing/data.h"

namespace kaboum::tamp {
namespace {

std::filesystem::path Dir(const std::string& name) { return testing::SourceDir() / "scenarios" / name; }

// REMOVE n: the plan removes every can, the exact replay finds no collision and the
// symbolic validation holds.
TEST(ScenarioTest, RemoveNPlansAndValidates) {
  const ScenarioReport r = RunScenario(Dir("remove_n"));
  ASSERT_TRUE(r.solved()) << r.no_plan_reason;
  EXPECT_EQ(r.actions, 5u);
  EXPECT_TRUE(r.replay.valid) << r.replay.error;
  EXPECT_TRUE(r.validation_error.empty()) << r.validation_error;
  EXPECT_TRUE(r.validated);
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
  ASSERT_TRUE(r.solved()) << r.no_plan_reason;
  EXPECT_TRUE(r.replay.valid) << r.replay.error;
}

// REMOVE n with the project's generated arm (what a fresh clone runs) plans and validates.
TEST(ScenarioTest, RemoveNWithGeneratedRobotPlansAndValidates) {
  ScenarioOptions options;
  options.scene_text = WithoutPreferredRobots("remove_n");
  const ScenarioReport r = RunScenario(Dir("remove_n"), options);
  ASSERT_TRUE(r.solved()) << r.no_plan_reason;
  EXPECT_EQ(r.actions, 5u);
  EXPECT_TRUE(r.replay.valid) << r.replay.error;
  EXPECT_TRUE(r.validation_error.empty()) << r.validation_error;
}

}  // namespace
}  // namespace kaboum::tamp

namespace kaboum::tamp {
namespace {

// FORCE SENSING: the plan weighs each container after grasping it and branches on the
// outcome (4 leaves for 2 containers); spillable ones are carried upright. Every branch
// replays without collision and validates symbolically.
TEST(ScenarioTest, ForceSensingPlansContingentTreeAndValidates) {
  const ScenarioReport r = RunScenario(Dir("force_sensing"));
  ASSERT_TRUE(r.solved()) << r.no_plan_reason;
  EXPECT_EQ(r.branches, 4u);
  EXPECT_TRUE(r.replay.valid) << r.replay.error;
  EXPECT_TRUE(r.validation_error.empty()) << r.validation_error;
  const std::string text = planner::PlanTreeToText(r.result.plan);
  EXPECT_NE(text.find("transferUpright"), std::string::npos) << text;
  EXPECT_NE(text.find("senseWeight"), std::string::npos) << text;
}

}  // namespace
}  // namespace kaboum::tamp

namespace kaboum::tamp {
namespace {

// BARTENDER: four sensing actions give 16 branches; in every branch each empty bottle ends
// in the dishwasher, which needs a hand-over for bottles on the left (left arm puts a
// bottle at loc4/loc5, right arm takes it on); every branch replays without collision.
TEST(ScenarioTest, BartenderPlansHandoverAndValidates) {
  const ScenarioReport r = RunScenario(Dir("bartender"));
  ASSERT_TRUE(r.solved()) << r.no_plan_reason;
  EXPECT_EQ(r.branches, 16u);
  EXPECT_TRUE(r.replay.valid) << r.replay.error;
  EXPECT_TRUE(r.validation_error.empty()) << r.validation_error;
  const std::string text = planner::PlanTreeToText(r.result.plan);
  const bool handover = text.find("putDown(robotleft, bottle0, loc4)") != std::string::npos ||
                        text.find("putDown(robotleft, bottle0, loc5)") != std::string::npos;
  EXPECT_TRUE(handover) << text;
}

}  // namespace
}  // namespace kaboum::tamp

namespace kaboum::tamp {
namespace {

// STACKED n (n = 4): the mobile manipulator restacks g, b1, b2, b3 on the right in 12
// actions (the shortest plan); every pick and place is reachable and collision-free.
TEST(ScenarioTest, StackedPlansAndValidates) {
  ScenarioOptions options;
  options.search.algorithm = planner::SearchAlgorithm::kBreadthFirst;
  const ScenarioReport r = RunScenario(Dir("stacked_n"), options);
  ASSERT_TRUE(r.solved()) << r.no_plan_reason;
  EXPECT_EQ(r.actions, 12u);
  EXPECT_TRUE(r.replay.valid) << r.replay.error;
  EXPECT_TRUE(r.validation_error.empty()) << r.validation_error;
}

}  // namespace
}  // namespace kaboum::tamp
