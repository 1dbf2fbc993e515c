#include "kaboum/tamp/world.h"

#include <gtest/gtest.h>

#include "kaboum/testing/data.h"

namespace kaboum::tamp {
namespace {

std::filesystem::path Scenario(const std::string& name) {
  return testing::SourceDir() / "scenarios" / name / "scene.json";
}

// Every can of the REMOVE scene has a reachable pick motion whose bounded sweep misses the
// table, and the exact dense replay agrees that it misses the table.
TEST(WorldTest, RemoveScenePicksAreReachableAndClearOfTable) {
  const World world(LoadScene(Scenario("remove_n")));
  for (const auto& o : world.scene().objects) {
    const auto m = world.PickMotion(0, o.type, o.X_WO);
    ASSERT_TRUE(m.has_value()) << o.name;
    const auto sweep = world.Sweep(*m);
    EXPECT_FALSE(world.SweepHitsEnvironment(*m, *sweep)) << o.name;
    EXPECT_FALSE(world.ExactMotionHitsEnvironment(*m)) << o.name;
  }
}

}  // namespace
}  // namespace kaboum::tamp
