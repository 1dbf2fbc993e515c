#include "kaboum/tamp/failure.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "kaboum/common/error.h"
#include "kaboum/geometry/exact_baseline.h"
#include "kaboum/tamp/world.h"
#include "kaboum/testing/data.h"

namespace kaboum::tamp {
namespace {

using ::testing::HasSubstr;

// Every stage and kind name parses back to itself; anything else is a failure naming the
// text and the names there are.
TEST(MotionFailureTest, StageAndKindNamesRoundTrip) {
  for (int s = 0; s <= static_cast<int>(MotionStage::kHome); ++s) {
    const auto stage = static_cast<MotionStage>(s);
    ASSERT_TRUE(ParseMotionStage(ToString(stage))) << ToString(stage);
    EXPECT_EQ(*ParseMotionStage(ToString(stage)), stage) << ToString(stage);
  }
  for (int k = 0; k <= static_cast<int>(MotionFailure::Kind::kNotDefined); ++k) {
    const auto kind = static_cast<MotionFailure::Kind>(k);
    ASSERT_TRUE(ParseMotionFailureKind(ToString(kind))) << ToString(kind);
    EXPECT_EQ(*ParseMotionFailureKind(ToString(kind)), kind) << ToString(kind);
  }
  const auto lift = ParseMotionStage("Lift");
  ASSERT_FALSE(lift);
  EXPECT_EQ(lift.error().kind, "unknown_stage");
  EXPECT_THAT(lift.error().message,
              HasSubstr("unknown stage 'Lift' (expected one of unknown, grasp"));
  const auto empty = ParseMotionFailureKind("");
  ASSERT_FALSE(empty);
  EXPECT_EQ(empty.error().kind, "unknown_kind");
  EXPECT_THAT(empty.error().message, HasSubstr("unknown kind '' (expected one of unreachable,"));
}

// A failure with every field set survives JSON unchanged; one with none set keeps its defaults.
TEST(MotionFailureTest, JsonRoundTripKeepsEveryField) {
  MotionFailure f;
  f.stage = MotionStage::kTransit;
  f.kind = MotionFailure::Kind::kCollision;
  f.robot = "ur5";
  f.object = "part1";
  f.link = "wrist_3_link";
  f.body = "static table";
  f.waypoint = 7;
  f.distance_m = 0.0421;
  f.joint = "elbow_joint";
  f.message = "the transit hits the table";
  EXPECT_EQ(MotionFailureFromJson(MotionFailureToJson(f)), f);
  const MotionFailure empty;
  const MotionFailure back = MotionFailureFromJson(MotionFailureToJson(empty));
  EXPECT_EQ(back, empty);
  EXPECT_FALSE(back.distance_m);
  EXPECT_EQ(back.waypoint, -1);
}

// Describe names the stage first and adds the fields the message does not already say.
TEST(MotionFailureTest, DescribeNamesStageAndFields) {
  MotionFailure f;
  f.stage = MotionStage::kLift;
  f.robot = "ur5";
  f.distance_m = 0.042;
  f.message = "cannot lift part1 by 0.15 m";
  EXPECT_EQ(Describe(f),
            "lift: cannot lift part1 by 0.15 m (robot ur5, 0.042 m beyond the workspace)");
}

// Malformed text is a ParseError naming the bad field.
TEST(MotionFailureTest, BadJsonIsParseError) {
  EXPECT_THROW(MotionFailureFromJson("[1]"), ParseError);
  try {
    MotionFailureFromJson(R"({"stage":"lifting","kind":"collision"})");
    FAIL();
  } catch (const ParseError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/stage: unknown stage 'lifting'"));
  }
  EXPECT_THROW(MotionFailureFromJson(R"({"stage":"lift","kind":"collision","waypoint":"x"})"),
               ParseError);
}

// BARTENDER's two generated 6-DoF arms and its bar, without locations and objects (the
// tests ask the World for motions at poses of their own), edited by `edit`.
Scene Bartender(const std::function<void(nlohmann::json&)>& edit = {}) {
  const auto path = testing::SourceDir() / "scenarios" / "bartender" / "scene.json";
  std::ifstream in(path);
  nlohmann::json j = nlohmann::json::parse(in);
  j.erase("locations");
  j.erase("objects");
  j.erase("regions");
  if (edit) edit(j);
  return ParseScene(j.dump(), path);
}

Pose At(double x, double y, double z) {
  Pose X = Pose::Identity();
  X.translation() = Eigen::Vector3d(x, y, z);
  return X;
}

// A grasp out of reach fails at stage grasp with the distance beyond the workspace; moving
// the object 0.1 m further out along the same line adds 0.1 m to it.
TEST(MotionFailureStageTest, GraspOutOfReachGivesDistance) {
  const World world(Bartender());
  const auto near = PickMotion(world, 0, "bottle", At(1.6, 0.5, 0.1));
  const auto far = PickMotion(world, 0, "bottle", At(1.7, 0.5, 0.1));
  ASSERT_FALSE(near.has_value());
  ASSERT_FALSE(far.has_value());
  const MotionFailure& f = near.error();
  EXPECT_EQ(f.stage, MotionStage::kGrasp);
  EXPECT_EQ(f.robot, "robotleft");
  EXPECT_EQ(f.object, "bottle");
  ASSERT_TRUE(f.distance_m && far.error().distance_m);
  EXPECT_GT(*f.distance_m, 0.1);
  EXPECT_NEAR(*far.error().distance_m - *f.distance_m, 0.1, 0.02);
  EXPECT_THAT(f.message, HasSubstr("m beyond the workspace"));
}

// A reachable grasp whose lift (sampling.lift_height) is not reachable names the lift
// stage and a distance no larger than the lift height.
TEST(MotionFailureStageTest, LiftTooHighNamesLiftAndDistance) {
  const World world(Bartender([](nlohmann::json& j) { j["sampling"]["lift_height"] = 1.2; }));
  const World low(Bartender());
  ASSERT_TRUE(PickMotion(low, 0, "bottle", At(0.75, 0.5, 0.1)).has_value());
  const auto m = PickMotion(world, 0, "bottle", At(0.75, 0.5, 0.1));
  ASSERT_FALSE(m.has_value());
  const MotionFailure& f = m.error();
  EXPECT_EQ(f.stage, MotionStage::kLift);
  EXPECT_THAT(f.message, HasSubstr("lift by 1.200 m (sampling.lift_height)"));
  ASSERT_TRUE(f.distance_m);
  EXPECT_GT(*f.distance_m, 0.0);
  EXPECT_LE(*f.distance_m, 1.2);
  EXPECT_THAT(Describe(f), HasSubstr("lift: robot robotleft cannot lift"));
}

// A long approach offset fails at stage pre-grasp, saying where the line stops and why.
TEST(MotionFailureStageTest, LongApproachFailsAtPreGrasp) {
  const World world(Bartender([](nlohmann::json& j) {
    for (auto& r : j["robots"]) r["grasps"][0]["approach"] = {0, 0, -1.5};
  }));
  const auto m = PickMotion(world, 0, "bottle", At(0.75, 0.5, 0.1));
  ASSERT_FALSE(m.has_value());
  EXPECT_EQ(m.error().stage, MotionStage::kPreGrasp);
  EXPECT_EQ(m.error().kind, MotionFailure::Kind::kJointJump) << Describe(m.error());
  EXPECT_THAT(m.error().message, HasSubstr("the line stops: joint jump"));
  EXPECT_THAT(m.error().message, HasSubstr(" of 1.500 m done"));
}

// A placement out of reach fails at stage place; a transfer to it at stage transfer.
TEST(MotionFailureStageTest, PlaceAndTransferOutOfReach) {
  const World world(Bartender());
  const auto place = PlaceMotion(world, 0, "bottle", At(1.6, 0.5, 0.1));
  ASSERT_FALSE(place.has_value());
  EXPECT_EQ(place.error().stage, MotionStage::kPlace);
  ASSERT_TRUE(place.error().distance_m);
  EXPECT_GT(*place.error().distance_m, 0.1);
  const auto transfer = TransferMotion(world, 0, "bottle", At(0.75, 0.5, 0.1), At(1.6, 0.5, 0.1),
                                       TransferMode::kJoint);
  ASSERT_FALSE(transfer.has_value());
  EXPECT_EQ(transfer.error().stage, MotionStage::kTransfer);
  ASSERT_TRUE(transfer.error().distance_m);
  EXPECT_GT(*transfer.error().distance_m, 0.1);
}

// A handover pose out of reach of both arms fails at stage handover (no candidate), an
// assembly the scene does not define at stage assemble (not defined).
TEST(MotionFailureStageTest, HandoverAndAssembleReasons) {
  const World world(Bartender([](nlohmann::json& j) { j["sampling"]["handover_height"] = 3.0; }));
  const auto h = PlanHandover(world, 0, "bottle", 1);
  ASSERT_FALSE(h.has_value());
  EXPECT_EQ(h.error().stage, MotionStage::kHandover);
  EXPECT_EQ(h.error().kind, MotionFailure::Kind::kNoCandidate);
  EXPECT_THAT(h.error().message, HasSubstr("m beyond the workspace"));
  // The last candidate's reach, as data.
  ASSERT_TRUE(h.error().distance_m.has_value());
  EXPECT_GT(*h.error().distance_m, 0.0);
  EXPECT_FALSE(h.error().robot.empty());
  const auto a = AssembleMotion(world, 0, "bottle", "bottle", At(0.75, 0.5, 0.1));
  ASSERT_FALSE(a.has_value());
  EXPECT_EQ(a.error().stage, MotionStage::kAssemble);
  EXPECT_EQ(a.error().kind, MotionFailure::Kind::kNotDefined);
}

// A robot whose home pose is inside an obstacle: the pick's transit collides at waypoint 0,
// and the link named is one that FCL finds inside the obstacle at home.
TEST(MotionFailureStageTest, HomeInsideObstacleNamesLinkAndBody) {
  const World plain(Bartender());
  const std::vector<Pose> links = plain.LinkPoses(0, plain.home(0));
  const int elbow = plain.robot(0).tool_link() - 3;
  const Eigen::Vector3d p = links[static_cast<std::size_t>(elbow)].translation();
  const World world(Bartender([&](nlohmann::json& j) {
    j["static"].push_back({{"name", "post"},
                           {"shape", {{"box", {0.08, 0.08, 0.08}}}},
                           {"pose", {{"xyz", {p.x(), p.y(), p.z()}}}}});
  }));
  const auto m = PickMotion(world, 0, "bottle", At(0.75, 0.5, 0.1));
  ASSERT_TRUE(m.has_value());
  ASSERT_TRUE(MotionCollides(world, *m, MotionCheckRequest::Environment()));
  const auto f = ExplainCollision(world, *m);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->stage, MotionStage::kTransit);
  EXPECT_EQ(f->kind, MotionFailure::Kind::kCollision);
  EXPECT_EQ(f->body, "static post");
  EXPECT_EQ(f->waypoint, 0);
  // The oracle: the links whose exact mesh FCL finds inside the post at home.
  const geometry::ExactRobot exact(world.robot(0));
  const geometry::ExactMesh post(ShapeMesh(world.scene().statics.back().shape));
  std::vector<std::string> inside;
  for (std::size_t l = 0; l < links.size(); ++l)
    if (const auto* mesh = exact.link_mesh(static_cast<int>(l)))
      if (geometry::ExactCollide(*mesh, links[l], post, world.scene().statics.back().X_WS))
        inside.push_back(world.robot(0).links()[l].name);
  EXPECT_THAT(inside, ::testing::Contains(f->link));
  EXPECT_THAT(Describe(*f), HasSubstr(f->link + " hits static post after waypoint 0"));
}

}  // namespace
}  // namespace kaboum::tamp
