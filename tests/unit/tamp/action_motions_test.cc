#include "kaboum/tamp/action_motions.h"

#include <gtest/gtest.h>

#include "kaboum/testing/data.h"

namespace kaboum::tamp {
namespace {

std::filesystem::path Dir(const std::string& name) { return testing::SourceDir() / "scenarios" / name; }

// The core's meaning of BARTENDER's bindings: a pick makes the robot hold the bottle (its
// pose unchanged), the place puts it at the location; placing a bottle the robot does not
// hold is a failure naming the bottle (what a misspelled pick binding leads to), not a
// motion.
TEST(ActionMotions, PickThenPlaceAndPlacingWhatIsNotHeldFails) {
  const World world(LoadScene(Dir("bartender") / "scene.json"));
  const GeometricState s0 = InitialState(world);
  const ActionBindingSpec& pick = *world.scene().FindAction("pickUp");
  const ActionBindingSpec& put = *world.scene().FindAction("putDown");
  const std::vector<std::string> place_args = {"robotright", "bottle2", "dw0"};
  const auto bad = ActionMotions(world, s0, put, place_args);
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().what, "places bottle2 which the robot does not hold");
  EXPECT_EQ(bad.error().robot, "robotright");
  EXPECT_EQ(bad.error().object, "bottle2");

  const std::vector<std::string> pick_args = {"robotright", "bottle2", "loc2"};
  const auto picked = ActionMotions(world, s0, pick, pick_args);
  ASSERT_TRUE(picked.has_value()) << picked.error().what;
  const int right = world.FindRobot("robotright");
  EXPECT_EQ(picked->robot, right);
  ASSERT_EQ(picked->motions.size(), 1u);
  const int bottle = static_cast<int>(world.scene().FindObject("bottle2") - world.scene().objects.data());
  EXPECT_EQ(picked->after.HeldBy(right), bottle);
  EXPECT_TRUE(picked->after.X_WO[static_cast<std::size_t>(bottle)].isApprox(s0.X_WO[static_cast<std::size_t>(bottle)]));
  EXPECT_EQ(picked->waypoints, picked->motions[0].motion.waypoints.size());
  EXPECT_TRUE(ExactActionMotionHit(world, s0, picked->motions[0]).empty());

  const auto placed = ActionMotions(world, picked->after, put, place_args);
  ASSERT_TRUE(placed.has_value()) << placed.error().what;
  EXPECT_EQ(placed->after.HeldBy(right), -1);
  EXPECT_TRUE(placed->after.X_WO[static_cast<std::size_t>(bottle)].isApprox(world.scene().FindLocation("dw0")->X_WL));
  EXPECT_EQ(placed->motions[0].release.name, "dw0");
  EXPECT_EQ(placed->motions[0].end.name, "robotright@home");
}

// Every binding that can fail names its stage: an object argument that is not in the scene
// fails under the binding's own stage (never "unknown"), for each motion kind.
TEST(ActionMotions, EveryFailingBindingNamesItsStage) {
  using M = ActionBindingSpec::Motion;
  const World world(LoadScene(Dir("bartender") / "scene.json"));
  const GeometricState s0 = InitialState(world);
  const std::vector<std::string> args = {"robotleft", "nosuch", "loc0", "robotright"};
  for (const M motion : {M::kPick, M::kGrasp, M::kPlace, M::kTransfer, M::kTransferUpright,
                         M::kReturn, M::kAssemble, M::kAssembleBimanual, M::kHandover}) {
    ActionBindingSpec b;
    b.action = "act";
    b.motion = motion;
    b.robot_arg = 0;
    b.object_arg = 1;
    b.location_arg = 2;
    b.parent_arg = 1;
    b.robot2_arg = 3;
    const auto failed = ActionMotions(world, s0, b, args);
    ASSERT_FALSE(failed.has_value());
    EXPECT_NE(failed.error().stage, MotionStage::kUnknown) << failed.error().what;
    EXPECT_EQ(failed.error().stage, StageOf(motion)) << failed.error().what;
    EXPECT_EQ(failed.error().what, "'nosuch' is not an object of the scene");
  }
  EXPECT_EQ(StageOf(M::kPick), MotionStage::kGrasp);
  EXPECT_EQ(StageOf(M::kPlace), MotionStage::kPlace);
  EXPECT_EQ(StageOf(M::kTransferUpright), MotionStage::kTransfer);
  EXPECT_EQ(StageOf(M::kAssembleBimanual), MotionStage::kAssemble);
  EXPECT_EQ(StageOf(M::kHandover), MotionStage::kHandover);
}

}  // namespace
}  // namespace kaboum::tamp
