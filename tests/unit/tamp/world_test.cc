#include "kaboum/tamp/world.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>

#include "kaboum/testing/data.h"

namespace kaboum::tamp {
namespace {

// The scenario's scene with the project's generated robots (its "prefer" alternatives
// removed), so these tests see the same arm with or without ../shared/data.
Scene Scenario(const std::string& name) {
  const auto path = testing::SourceDir() / "scenarios" / name / "scene.json";
  std::ifstream in(path);
  nlohmann::json j = nlohmann::json::parse(in);
  for (auto& robot : j["robots"]) robot.erase("prefer");
  return ParseScene(j.dump(), path);
}

// Every can of the REMOVE scene has a reachable pick motion whose bounded sweep misses the
// table, and the exact dense replay agrees that it misses the table.
TEST(WorldTest, RemoveScenePicksAreReachableAndClearOfTable) {
  const World world((Scenario("remove_n")));
  for (const auto& o : world.scene().objects) {
    const auto m = PickMotion(world, 0, o.type, o.X_WO);
    ASSERT_TRUE(m.has_value()) << o.name;
    const auto sweep = Sweep(world, *m);
    EXPECT_FALSE(CheckSweep(world, *m, *sweep, MotionCheckRequest::Environment()).collides)
        << o.name;
    EXPECT_FALSE(MotionCollides(world, *m, MotionCheckRequest::Environment().Exact())) << o.name;
  }
}

// The exact checks (which skip FCL for meshes whose bounding balls are apart, except in a
// World with exact predicates) answer like FCL on every pair: random configurations of both
// BIMANUAL ASSEMBLY arms, each check against the statics, the other arm and an object near
// the tool equals the brute-force ExactCollide over all mesh pairs, with hits and misses of
// each kind, in both kinds of World.
class ExactChecksTest : public ::testing::TestWithParam<bool> {};

TEST_P(ExactChecksTest, EqualBruteForceFcl) {
  WorldOptions options;
  options.exact_predicates = GetParam();
  const World world(Scenario("bimanual_assembly"), options);
  const geometry::RobotModel& arm = world.robot(0);
  const geometry::ExactRobot exact0(arm), exact1(world.robot(1));
  std::vector<std::unique_ptr<geometry::ExactMesh>> statics;
  for (const auto& s : world.scene().statics)
    statics.push_back(std::make_unique<geometry::ExactMesh>(ShapeMesh(s.shape)));
  const std::string type = world.scene().objects.front().type;
  const geometry::ExactMesh object(ShapeMesh(world.type(type).shape));
  std::mt19937 rng(2024);
  auto random_q = [&](const geometry::RobotModel& model) {
    Eigen::VectorXd q(model.num_dofs());
    for (int d = 0; d < model.num_dofs(); ++d)
      q[d] = std::uniform_real_distribution<double>(model.lower_limits()[d],
                                                    model.upper_limits()[d])(rng);
    return q;
  };
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  int hits[3] = {0, 0, 0}, misses[3] = {0, 0, 0};
  for (int i = 0; i < 150; ++i) {
    const Eigen::VectorXd q0 = random_q(arm), q1 = random_q(world.robot(1));
    Motion still;
    still.robot = 0;
    still.waypoints = {q0, q0};
    still.held = {std::nullopt};
    still.support = {false};
    const std::vector<Pose> links0 = world.LinkPoses(0, q0), links1 = world.LinkPoses(1, q1);
    Pose X_WO = Pose::Identity();
    X_WO.translation() =
        world.ToolPose(0, q0).translation() + Eigen::Vector3d(u(rng), u(rng), u(rng));
    bool statics_hit = false, robot_hit = false, object_hit = false;
    for (std::size_t l = 0; l < links0.size(); ++l) {
      const geometry::ExactMesh* mesh = exact0.link_mesh(static_cast<int>(l));
      if (!mesh) continue;
      if (!arm.dofs_moving(static_cast<int>(l)).empty())
        for (std::size_t s = 0; s < statics.size(); ++s)
          statics_hit = statics_hit || geometry::ExactCollide(*mesh, links0[l], *statics[s],
                                                              world.scene().statics[s].X_WS);
      for (std::size_t k = 0; k < links1.size(); ++k)
        if (const geometry::ExactMesh* other = exact1.link_mesh(static_cast<int>(k)))
          robot_hit = robot_hit || geometry::ExactCollide(*mesh, links0[l], *other, links1[k]);
      object_hit = object_hit || geometry::ExactCollide(*mesh, links0[l], object, X_WO);
    }
    EXPECT_EQ(MotionCollides(world, still, MotionCheckRequest::Statics().Exact()), statics_hit)
        << i;
    EXPECT_EQ(
        MotionCollides(world, still, MotionCheckRequest::RobotAt(1, q1, std::nullopt).Exact()),
        robot_hit)
        << i;
    EXPECT_EQ(MotionCollides(world, still, MotionCheckRequest::Object(type, X_WO).Exact()),
              object_hit)
        << i;
    const bool answers[3] = {statics_hit, robot_hit, object_hit};
    for (int k = 0; k < 3; ++k) ++(answers[k] ? hits : misses)[k];
  }
  for (int k = 0; k < 3; ++k) {
    EXPECT_GT(hits[k], 3) << k;
    EXPECT_GT(misses[k], 3) << k;
  }
}

INSTANTIATE_TEST_SUITE_P(WorldTest, ExactChecksTest, ::testing::Bool());

// MotionHitsStatics checks only the static obstacles: clear picks are clear (bounded and
// exact, and never hit statics where MotionHitsEnvironment does not); the same pick with
// its support segment unmarked (the can pressed into the table) hits them.
TEST(WorldTest, MotionHitsStaticsSeesOnlyStatics) {
  const World world((Scenario("remove_n")));
  WorldOptions exact_options;
  exact_options.exact_predicates = true;
  const World exact(Scenario("remove_n"), exact_options);
  for (const auto& o : world.scene().objects) {
    const auto m = PickMotion(world, 0, o.type, o.X_WO);
    ASSERT_TRUE(m.has_value()) << o.name;
    EXPECT_FALSE(MotionCollides(world, *m, MotionCheckRequest::Statics())) << o.name;
    EXPECT_FALSE(MotionCollides(exact, *m, MotionCheckRequest::Statics())) << o.name;
    Motion pressed = *m;
    pressed.support.assign(pressed.support.size(), false);
    EXPECT_TRUE(MotionCollides(world, pressed, MotionCheckRequest::Statics())) << o.name;
    EXPECT_TRUE(MotionCollides(world, pressed, MotionCheckRequest::Environment())) << o.name;
  }
}

}  // namespace
}  // namespace kaboum::tamp

namespace kaboum::tamp {
namespace {

// Whenever the exact dense replay of a pick motion in `world` finds a collision with a
// randomly placed can (seeded), the bounded swept-volume predicate reports one too.
void ExpectBoundedNeverMissesExact(const World& world) {
  const auto& target = world.scene().objects[2];
  const auto m = PickMotion(world, 0, target.type, target.X_WO);
  ASSERT_TRUE(m.has_value());
  const auto sweep = Sweep(world, *m);
  std::mt19937 rng(1234);
  std::uniform_real_distribution<double> ux(0.3, 0.9), uy(-0.4, 0.4), uz(0.05, 0.6);
  int exact_hits = 0;
  for (int i = 0; i < 80; ++i) {
    Pose X = Pose::Identity();
    X.translation() = Eigen::Vector3d(ux(rng), uy(rng), uz(rng));
    const bool exact = MotionCollides(world, *m, MotionCheckRequest::Object("can", X).Exact());
    const bool bounded =
        CheckSweep(world, *m, *sweep, MotionCheckRequest::Object("can", X)).collides;
    if (exact) {
      ++exact_hits;
      EXPECT_TRUE(bounded) << X.translation().transpose();
    }
  }
  EXPECT_GT(exact_hits, 3);
}

// One-sidedness (property test) on the generated arm: the bounded predicate never misses
// an exact collision.
TEST(WorldTest, BoundedSweepNeverMissesAnExactCollision) {
  ExpectBoundedNeverMissesExact(World(Scenario("remove_n")));
}

// The same property on the shared-data UR5 (STL links; bounded = geometry's convex model,
// exact = FCL on the original triangles).
TEST(WorldTest, BoundedSweepNeverMissesAnExactCollisionOnUr5Meshes) {
  KABOUM_REQUIRE_SHARED_DATA("robots/ur5");
  const World world(LoadScene(testing::SourceDir() / "scenarios" / "remove_n" / "scene.json"));
  ASSERT_EQ(world.robot(0).name(), "ur5");
  ExpectBoundedNeverMissesExact(world);
}

// A stationary sweep (a motion that does not move) is the robot's bounding bodies with no
// GJK margin (the scene's ε goes to the link models and path discretisation): it hits a
// can overlapping the gripper by ε/2 and misses one ε/2 clear of it.
TEST(WorldTest, StationarySweepIsTheBoundedShape) {
  const World world((Scenario("remove_n")));
  Motion m;
  m.robot = 0;
  m.waypoints = {world.home(0), world.home(0)};
  m.held = {std::nullopt};
  m.support = {false};
  const auto sweep = Sweep(world, *&m);
  const Pose X_WT = world.ToolPose(0, world.home(0));
  // The hand box reaches 0.1 m behind the tool along -z_T and 0.065 m along ±y_T.
  Pose near = X_WT;
  near.translation() +=
      X_WT.linear() * Eigen::Vector3d(0, 0.065 + 0.03 - 0.5 * world.scene().epsilon, -0.08);
  Pose far = X_WT;
  far.translation() +=
      X_WT.linear() * Eigen::Vector3d(0, 0.065 + 0.0306 + 0.5 * world.scene().epsilon, -0.08);
  EXPECT_TRUE(CheckSweep(world, m, *sweep, MotionCheckRequest::Object("can", near)).collides);
  EXPECT_FALSE(CheckSweep(world, m, *sweep, MotionCheckRequest::Object("can", far)).collides);
  EXPECT_EQ(world.model().predicate_margin(), 0.0);
  EXPECT_DOUBLE_EQ(world.model().link_epsilon(), 0.5 * world.scene().epsilon);
}

}  // namespace
}  // namespace kaboum::tamp

namespace kaboum::tamp {
namespace {

// ε-precision of the link model derived from the scene's ε (property test, UR5 meshes
// decomposed within ε/2): the bounded predicate of the robot standing at home never
// misses an exact collision with a seeded random can, and every false alarm is within ε
// of the robot's original triangles (FCL distance, an independent oracle).
TEST(WorldTest, Ur5LinkModelFromSceneEpsilonIsEpsilonPrecise) {
  KABOUM_REQUIRE_SHARED_DATA("robots/ur5");
  const World world(LoadScene(testing::SourceDir() / "scenarios" / "remove_n" / "scene.json"));
  ASSERT_EQ(world.robot(0).name(), "ur5");
  const double eps = world.scene().epsilon;
  for (const auto& link : world.robot(0).links())
    if (!link.convex.empty() && std::isfinite(link.convex_error)) {
      EXPECT_LE(link.convex_error, world.model().link_epsilon());
    }
  Motion still;
  still.robot = 0;
  still.waypoints = {world.home(0), world.home(0)};
  still.held = {std::nullopt};
  still.support = {false};
  const auto sweep = Sweep(world, still);
  const geometry::ExactRobot exact_robot(world.robot(0));
  const geometry::ExactMesh can(ShapeMesh(world.type("can").shape));
  const std::vector<Pose> links = world.LinkPoses(0, world.home(0));
  const Eigen::Vector3d tool = world.ToolPose(0, world.home(0)).translation();
  // A lower bound on the exact distance from the balls around each link's vertices and the
  // can's: where it exceeds ε and the bounded check is free, the sample is neither a hit
  // nor a near miss and needs no exact distance (the costly part of this test).
  std::vector<std::pair<Eigen::Vector3d, double>> balls;  // world centre, radius
  for (std::size_t l = 0; l < links.size(); ++l) {
    const auto& v = world.robot(0).links()[l].mesh.vertices;
    if (v.empty()) continue;
    double r = 0;
    for (const auto& p : v) r = std::max(r, p.norm());
    balls.emplace_back(links[l].translation(), r);
  }
  double can_radius = 0;
  for (const auto& p : ShapeMesh(world.type("can").shape).vertices)
    can_radius = std::max(can_radius, p.norm());
  auto distance_lower_bound = [&](const Pose& X) {
    double lower = std::numeric_limits<double>::infinity();
    for (const auto& [c, r] : balls)
      lower = std::min(lower, (X.translation() - c).norm() - r - can_radius);
    return lower;
  };
  std::mt19937 rng(4321);
  std::uniform_real_distribution<double> u(-0.25, 0.25);
  int hits = 0, false_alarms = 0, near_misses = 0;
  for (int i = 0; i < 600; ++i) {
    Pose X = Pose::Identity();
    X.translation() = tool + Eigen::Vector3d(u(rng), u(rng), u(rng));
    const bool bounded =
        CheckSweep(world, still, *sweep, MotionCheckRequest::Object("can", X)).collides;
    if (!bounded && distance_lower_bound(X) > 2 * eps) continue;
    const double d = geometry::ExactRobotDistance(exact_robot, links, {{&can, X}});
    if (d <= 0) {
      ++hits;
      EXPECT_TRUE(bounded) << X.translation().transpose();
    } else if (bounded) {
      ++false_alarms;
      EXPECT_LE(d, eps) << X.translation().transpose();
    }
    if (d > 0 && d <= eps) ++near_misses;
  }
  EXPECT_GT(hits, 10);
  EXPECT_GT(near_misses, 5);  // cans within ε of the robot: where false alarms may occur
  ::testing::Test::RecordProperty("false_alarms", false_alarms);
}

}  // namespace
}  // namespace kaboum::tamp
