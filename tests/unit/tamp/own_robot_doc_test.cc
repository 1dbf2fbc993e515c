// docs/own_robot.md is a working tutorial: its fenced blocks marked `file=NAME` are the
// scenario's files, written next to a copy of the generated robots and planned here.
#include <filesystem>

#include <unistd.h>

#include <gtest/gtest.h>

#include "kaboum/testing/data.h"
#include "kaboum/testing/doc_scenario.h"
#include "kaboum/tamp/scene_check.h"
#include "scenario_check.h"

namespace kaboum::tamp {
namespace {

// The tutorial's scenario passes every scene check and plans, with every branch replayed
// exactly and validated.
TEST(OwnRobotDocTest, TutorialScenarioChecksAndPlans) {
  const auto blocks = testing::FileBlocks(testing::SourceDir() / "docs" / "own_robot.md");
  ASSERT_EQ(blocks.size(), 3u);
  const std::filesystem::path root = std::filesystem::temp_directory_path() /
                                     ("kaboum_own_robot_" + std::to_string(::getpid()));
  std::filesystem::remove_all(root);
  for (const auto& [name, text] : blocks)
    ASSERT_TRUE(name == "scene.json" || name == "domain.kab" || name == "problem.kab") << name;
  testing::WriteOwnRobotScenario(root);
  for (const auto& f : CheckScenario(root / "my_cell")) ADD_FAILURE() << ToString(f);
  const ScenarioReport report = RunScenario(root / "my_cell");
  EXPECT_TRUE(testing_internal::PlannedAndValidated(report));
  EXPECT_EQ(report.actions, 4u);
  std::filesystem::remove_all(root);
}

}  // namespace
}  // namespace kaboum::tamp
