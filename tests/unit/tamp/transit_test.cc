#include "kaboum/tamp/transit.h"

#include <gtest/gtest.h>

#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "kaboum/common/error.h"
#include "kaboum/geometry/exact_baseline.h"
#include "kaboum/geometry/kinematics.h"
#include "kaboum/tamp/externs.h"
#include "kaboum/tamp/state_map.h"
#include "kaboum/tamp/world.h"
#include "kaboum/testing/data.h"

namespace kaboum::tamp {
namespace {

namespace g = kaboum::geometry;

std::filesystem::path ScenePath() {
  return testing::SourceDir() / "tests" / "data" / "tamp" / "transit_wall.scene.json";
}

nlohmann::json SceneJson() {
  std::ifstream in(ScenePath());
  return nlohmann::json::parse(in);
}

Eigen::VectorXd Q(std::initializer_list<double> values) {
  Eigen::VectorXd q(static_cast<int>(values.size()));
  int i = 0;
  for (double v : values) q[i++] = v;
  return q;
}

// The arm reaches low on its left (home) and must get to the mirror pose on its right.
const Eigen::VectorXd kStart = Q({1.3, 0.6, 1.4, 0.5, 0, 0});
const Eigen::VectorXd kGoal = Q({-1.3, 0.6, 1.4, 0.5, 0, 0});

TransitProblem Problem(const World& world, const Eigen::VectorXd& start,
                       const Eigen::VectorXd& goal) {
  return world.model().MakeTransitProblem(0, start, goal);
}

TransitOptions Options(unsigned seed = 3) {
  TransitOptions o;
  o.seed = seed;
  o.time_limit = 20;  // generous: the runs below end by finding a path or by max_states
  o.max_states = 20000;
  return o;
}

// A motion of robot 0 through the waypoints, holding nothing.
Motion Through(const std::vector<Eigen::VectorXd>& waypoints) {
  Motion m;
  m.robot = 0;
  m.waypoints = waypoints;
  m.held.assign(waypoints.size() - 1, std::nullopt);
  m.support.assign(waypoints.size() - 1, false);
  return m;
}

class TransitTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    world_ = std::make_unique<World>(LoadScene(ScenePath()));
    auto result = PlanTransit(Problem(*world_, kStart, kGoal), Options());
    ASSERT_TRUE(result.has_value()) << result.error().reason;
    path_ = std::make_unique<TransitPath>(std::move(result.value()));
  }
  static void TearDownTestSuite() {
    path_.reset();
    world_.reset();
  }
  static std::unique_ptr<World> world_;
  static std::unique_ptr<TransitPath> path_;
};
std::unique_ptr<World> TransitTest::world_;
std::unique_ptr<TransitPath> TransitTest::path_;

// In the cluttered scene the direct joint interpolation collides (bounded and exact), and
// PlanTransit finds a path with more than one edge from exactly the start to the goal.
TEST_F(TransitTest, FindsAPathWhereTheDirectMotionCollides) {
  const Motion direct = Through({kStart, kGoal});
  EXPECT_TRUE(MotionCollides(*world_, direct, MotionCheckRequest::Environment()));
  EXPECT_TRUE(MotionCollides(*world_, direct, MotionCheckRequest::Environment().Exact()));
  ASSERT_GE(path_->waypoints.size(), 3u);
  EXPECT_EQ(path_->waypoints.front(), kStart);
  EXPECT_EQ(path_->waypoints.back(), kGoal);
  EXPECT_GT(path_->stats.edge_checks, 0);
  EXPECT_GT(path_->stats.edge_collisions, 0);
}

// Every waypoint is inside the joint limits, and the bounding swept volume of every edge,
// rebuilt by the World's own sweep (not PlanTransit's checker), misses the statics.
TEST_F(TransitTest, EveryEdgeSweptVolumeIsFree) {
  const g::RobotModel& model = world_->robot(0);
  for (const auto& q : path_->waypoints)
    for (int d = 0; d < q.size(); ++d) {
      EXPECT_GE(q[d], model.lower_limits()[d]);
      EXPECT_LE(q[d], model.upper_limits()[d]);
    }
  for (std::size_t i = 0; i + 1 < path_->waypoints.size(); ++i) {
    const Motion edge = Through({path_->waypoints[i], path_->waypoints[i + 1]});
    EXPECT_FALSE(CheckSweep(*world_, edge, *Sweep(*world_, edge), MotionCheckRequest::Environment())
                     .collides)
        << "edge " << i;
  }
}

// Dense exact replay: 2000 joint-interpolated sub-steps along the path (at least one per
// 2 mrad of joint motion), every link's original triangles against every static's, with
// FCL — no collision anywhere.
TEST_F(TransitTest, DenseExactReplayFindsNoCollision) {
  const g::RobotModel& model = world_->robot(0);
  const g::ExactRobot exact(model);
  std::vector<std::unique_ptr<g::ExactMesh>> statics;
  for (const auto& s : world_->scene().statics)
    statics.push_back(std::make_unique<g::ExactMesh>(ShapeMesh(s.shape)));
  const auto& w = path_->waypoints;
  const double length = JointPathLength(w);
  const int steps = std::max(2000, static_cast<int>(std::ceil(length / 0.002)));
  int replayed = 0;
  std::vector<Pose> poses;
  for (std::size_t i = 0; i + 1 < w.size(); ++i) {
    const int n =
        std::max(1, static_cast<int>(std::ceil(steps * (w[i + 1] - w[i]).norm() / length)));
    for (int k = 0; k <= n; ++k) {
      const Eigen::VectorXd q = w[i] + (w[i + 1] - w[i]) * (static_cast<double>(k) / n);
      g::ComputeLinkPoses(model, world_->model().robot_data(0).X_WB, q, &poses);
      ++replayed;
      for (std::size_t l = 0; l < poses.size(); ++l) {
        const g::ExactMesh* mesh = exact.link_mesh(static_cast<int>(l));
        if (!mesh || world_->model().robot_data(0).rigid_with_root[l]) continue;
        for (std::size_t s = 0; s < statics.size(); ++s)
          ASSERT_FALSE(
              g::ExactCollide(*mesh, poses[l], *statics[s], world_->scene().statics[s].X_WS))
              << model.links()[l].name << " hits " << world_->scene().statics[s].name << " at edge "
              << i << " step " << k;
      }
    }
  }
  EXPECT_GE(replayed, 1000);
  EXPECT_FALSE(MotionCollides(*world_, Through(w), MotionCheckRequest::Environment().Exact()));
}

// The same seed gives the same path (waypoint for waypoint), in a fresh World too.
TEST_F(TransitTest, SameSeedSamePath) {
  const World again(LoadScene(ScenePath()));
  const auto second = PlanTransit(Problem(again, kStart, kGoal), Options());
  ASSERT_TRUE(second.has_value()) << second.error().reason;
  ASSERT_EQ(second->waypoints.size(), path_->waypoints.size());
  for (std::size_t i = 0; i < path_->waypoints.size(); ++i)
    EXPECT_EQ(second->waypoints[i], path_->waypoints[i]) << i;
  EXPECT_EQ(second->stats.edge_checks, path_->stats.edge_checks);
}

// A goal configuration inside the wall fails before any planning, naming the obstacle.
TEST_F(TransitTest, GoalInsideAnObstacleFailsFastWithTheReason) {
  const Eigen::VectorXd in_wall = Q({0, 0.6, 1.4, 0.5, 0, 0});
  const auto result = PlanTransit(Problem(*world_, kStart, in_wall), Options());
  ASSERT_FALSE(result.has_value());
  EXPECT_EQ(result.error().kind, TransitFailure::Kind::kInvalidGoal);
  EXPECT_NE(result.error().reason.find("'wall'"), std::string::npos) << result.error().reason;
  EXPECT_EQ(result.error().stats.edge_checks, 0);
  EXPECT_EQ(result.error().stats.states_sampled, 0);
}

// A goal outside the joint limits is an invalid goal naming the joint.
TEST_F(TransitTest, GoalOutsideJointLimitsIsRejected) {
  const Eigen::VectorXd beyond = Q({-1.3, 0.6, 1.4, 0.5, 0, 4.0});
  const auto result = PlanTransit(Problem(*world_, kStart, beyond), Options());
  ASSERT_FALSE(result.has_value());
  EXPECT_EQ(result.error().kind, TransitFailure::Kind::kInvalidGoal);
  EXPECT_NE(result.error().reason.find("wrist_3"), std::string::npos) << result.error().reason;
}

// Malformed problems and options throw InvalidArgument.
TEST_F(TransitTest, BadArgumentsThrow) {
  TransitProblem p = Problem(*world_, kStart, kGoal);
  p.q_goal = Q({0, 0});
  EXPECT_THROW(PlanTransit(p, Options()), InvalidArgument);
  p = Problem(*world_, kStart, kGoal);
  p.epsilon = 0;
  EXPECT_THROW(PlanTransit(p, Options()), InvalidArgument);
  TransitOptions o = Options();
  o.time_limit = 0;
  EXPECT_THROW(PlanTransit(Problem(*world_, kStart, kGoal), o), InvalidArgument);
  o = Options();
  o.max_states = 0;
  EXPECT_THROW(PlanTransit(Problem(*world_, kStart, kGoal), o), InvalidArgument);
  EXPECT_THROW(ParseTransitPlanner("PRM"), InvalidArgument);
}

// When the direct edge is free, PlanTransit returns it without sampling.
TEST_F(TransitTest, FreeDirectEdgeIsReturnedAsIs) {
  const Eigen::VectorXd near = Q({1.1, 0.6, 1.4, 0.5, 0, 0});
  const auto result = PlanTransit(Problem(*world_, kStart, near), Options());
  ASSERT_TRUE(result.has_value()) << result.error().reason;
  EXPECT_EQ(result->waypoints.size(), 2u);
  EXPECT_EQ(result->stats.states_sampled, 0);
}

// RRT (single tree with goal bias) also solves the cluttered case, and its path is free.
TEST_F(TransitTest, RrtAlsoFindsAFreePath) {
  TransitOptions o = Options();
  o.planner = TransitPlanner::kRrt;
  const auto result = PlanTransit(Problem(*world_, kStart, kGoal), o);
  ASSERT_TRUE(result.has_value()) << result.error().reason;
  EXPECT_FALSE(
      MotionCollides(*world_, Through(result->waypoints), MotionCheckRequest::Environment()));
}

// The wall made tall and long and the arm kept leaning forward (shoulder lift ≥ 0.5 rad)
// and in front (pan within ±1.5): no path exists.
World DisconnectedWorld() {
  nlohmann::json j = SceneJson();
  j["static"][1]["shape"]["box"] = {1.9, 0.04, 2.0};
  j["static"][1]["pose"]["xyz"] = {1.05, 0, 1.0};
  j["robots"][0]["limits"] = {{"shoulder_pan", {-1.5, 1.5}}, {"shoulder_lift", {0.5, 1.6}}};
  return World(ParseScene(j.dump(), ScenePath()));
}

Expected<TransitPath, TransitFailure> PlanDisconnected(double time_limit, int max_states) {
  const World world = DisconnectedWorld();
  TransitOptions o;
  o.time_limit = time_limit;
  o.max_states = max_states;
  return PlanTransit(Problem(world, kStart, kGoal), o);
}

// Without a path the planner stops at the time limit and says so: the run reports the
// time-limit reason, and its wall clock stays within the limit plus a loose allowance for
// the check in progress (a bound on termination, not a performance assert).
TEST(TransitLimitsTest, TimeLimitIsRespected) {
  const TransitOptions o{.time_limit = 0.3};
  const auto result = PlanDisconnected(o.time_limit, 1000000);
  ASSERT_FALSE(result.has_value());
  EXPECT_EQ(result.error().kind, TransitFailure::Kind::kTimeLimit) << result.error().reason;
  EXPECT_NE(result.error().reason.find("time limit"), std::string::npos);
  EXPECT_LT(result.error().stats.total_seconds, o.time_limit + 2.0);
  EXPECT_GT(result.error().stats.states_sampled, 0);
}

// Without a path and with a large time limit, the planner stops after max_states samples.
TEST(TransitLimitsTest, MaxStatesEndsAnImpossibleSearch) {
  const auto result = PlanDisconnected(60, 300);
  ASSERT_FALSE(result.has_value());
  EXPECT_EQ(result.error().kind, TransitFailure::Kind::kMaxStates) << result.error().reason;
  EXPECT_EQ(result.error().stats.states_sampled, 300);
}

// A World whose scene says sampling.transit `mode`.
World WorldWithTransit(const std::string& mode) {
  nlohmann::json j = SceneJson();
  j["sampling"]["transit"] = mode;
  return World(ParseScene(j.dump(), ScenePath()));
}

// With sampling.transit "sampling" the World's pick motion of the can behind the wall goes
// around it (bounded and exact replay clear of the statics, its transits planned, and
// cached: building it again plans nothing); with "direct" the same motion hits the wall.
TEST(TransitWorldTest, PickMotionPlansItsTransitsAroundTheWall) {
  const World sampling = WorldWithTransit("sampling");
  const ObjectSpec& can = sampling.scene().objects[0];
  const auto planned = PickMotion(sampling, 0, can.type, can.X_WO);
  ASSERT_TRUE(planned.has_value());
  EXPECT_FALSE(MotionCollides(sampling, *planned, MotionCheckRequest::Environment()));
  EXPECT_FALSE(MotionCollides(sampling, *planned, MotionCheckRequest::Environment().Exact()));
  EXPECT_EQ(sampling.stats().transit_plans, 2);  // home → pre-grasp, lifted → home (holding)
  ASSERT_TRUE(PickMotion(sampling, 0, can.type, can.X_WO).has_value());
  EXPECT_EQ(sampling.stats().transit_plans, 2);
  EXPECT_EQ(sampling.stats().transit_cache_hits, 2);

  const World direct = WorldWithTransit("direct");
  const auto straight = PickMotion(direct, 0, can.type, can.X_WO);
  ASSERT_TRUE(straight.has_value());
  EXPECT_TRUE(MotionCollides(direct, *straight, MotionCheckRequest::Environment()));
  EXPECT_GT(planned->waypoints.size(), straight->waypoints.size());
  EXPECT_EQ(direct.stats().transit_plans, 0);
}

// PlanTransitMotion (the state map's move) avoids an object listed in the query: a can
// standing where the object-free path's tool passes is missed by the new motion.
TEST_F(TransitTest, PlanTransitMotionAvoidsListedObjects) {
  TransitQuery query{.robot = 0, .q_start = kStart, .q_goal = kGoal};
  const auto free = PlanTransitMotion(*world_, query);
  ASSERT_TRUE(free.has_value()) << free.error().reason;
  const Eigen::VectorXd& mid = free->waypoints[free->waypoints.size() / 2];
  const PlacedObject in_the_way{"can", world_->ToolPose(0, mid)};
  ASSERT_TRUE(
      MotionCollides(*world_, *free, MotionCheckRequest::Object(in_the_way.type, in_the_way.X_WO)));
  query.objects = {in_the_way};
  const auto around = PlanTransitMotion(*world_, query);
  ASSERT_TRUE(around.has_value()) << around.error().reason;
  EXPECT_FALSE(MotionCollides(*world_, *around,
                              MotionCheckRequest::Object(in_the_way.type, in_the_way.X_WO)));
  EXPECT_FALSE(MotionCollides(*world_, *around, MotionCheckRequest::Environment()));
  EXPECT_FALSE(MotionCollides(
      *world_, *around, MotionCheckRequest::Object(in_the_way.type, in_the_way.X_WO).Exact()));
  query.others = {RobotAt{.robot = 1, .q = kStart}};
  EXPECT_THROW(PlanTransitMotion(*world_, query), InvalidArgument);
}

// Holding a can, the transit still finds a path whose swept volume (links and can) is free.
TEST_F(TransitTest, HeldObjectIsPartOfTheCheckedSweep) {
  const Held can{"can", Pose(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()))};
  const auto held =
      PlanTransitMotion(*world_, {.robot = 0, .q_start = kStart, .q_goal = kGoal, .held = can});
  ASSERT_TRUE(held.has_value()) << held.error().reason;
  EXPECT_TRUE(held->held.front().has_value());
  EXPECT_FALSE(MotionCollides(*world_, *held, MotionCheckRequest::Environment()));
  EXPECT_FALSE(MotionCollides(*world_, *held, MotionCheckRequest::Environment().Exact()));
}

// Parts assembled into the held object are swept too: a part that rides with the can and
// stands in the table at the goal makes the query fail naming the held object (the can
// alone has a path), and a part nested in the can gives a path on which the part, swept
// in place of the can, is free (bounded and exact). A part without a held can is refused.
TEST_F(TransitTest, CarriedPartsAreSweptWithTheHeldObject) {
  const Held can{"can", Pose(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()))};
  TransitQuery query{.robot = 0, .q_start = kStart, .q_goal = kGoal, .held = can};
  ASSERT_TRUE(PlanTransitMotion(*world_, query).has_value());
  const Pose X_WT = world_->ToolPose(0, kGoal);
  Pose X_WP = Pose::Identity();
  X_WP.translation() << X_WT.translation().x(), X_WT.translation().y(), 0.0;  // in the table
  query.carried = {Held{"can", X_WT.inverse() * X_WP}};
  const auto blocked = PlanTransitMotion(*world_, query);
  ASSERT_FALSE(blocked.has_value());
  EXPECT_TRUE(blocked.error().kind == TransitFailure::Kind::kInvalidGoal ||
              blocked.error().kind == TransitFailure::Kind::kInvalidStart);
  EXPECT_NE(blocked.error().reason.find("held object"), std::string::npos)
      << blocked.error().reason;

  const Held nested{"can", can.X_TO * Pose(Eigen::Translation3d(0, 0, 0.01))};
  query.carried = {nested};
  const auto planned = PlanTransitMotion(*world_, query);
  ASSERT_TRUE(planned.has_value()) << planned.error().reason;
  Motion part = *planned;
  for (auto& h : part.held) h = nested;
  EXPECT_FALSE(MotionCollides(*world_, part, MotionCheckRequest::Environment()));
  EXPECT_FALSE(MotionCollides(*world_, part, MotionCheckRequest::Environment().Exact()));

  query.held.reset();
  EXPECT_THROW(PlanTransitMotion(*world_, query), InvalidArgument);
}

// The state map's move plans around the wall when sampling.transit is "sampling": from a
// state with the arm on its right (the mirror pose) to samples near home on its left, the
// recorded motions are free (bounded and exact replay); with "direct" every such move is
// geometrically impossible ("none": the joint interpolation sweeps through the wall).
TEST(TransitStateMapTest, MovePlansAroundTheWallOnlyWhenSamplingIsOn) {
  for (const std::string mode : {"sampling", "direct"}) {
    nlohmann::json j = SceneJson();
    j["sampling"]["transit"] = mode;
    const auto world = std::make_shared<const World>(ParseScene(j.dump(), ScenePath()));
    planner::ExternRegistry registry;
    const auto states = RegisterGenericExterns(registry, world);
    GeometricState right = InitialState(*world);
    right.q[0] = kGoal;
    const std::string g = states->Intern(right);
    int moved = 0;
    for (const std::string k : {"k1", "k2", "k3", "k4"}) {
      const std::string to =
          registry.Call("move", std::vector<std::string>{g, "arm", k}, true).symbol;
      if (mode == "direct") {
        EXPECT_EQ(to, "none") << k;
        continue;
      }
      if (to == "none") continue;
      ++moved;
      const auto t = states->FindTransition(g, to);
      ASSERT_TRUE(t.has_value());
      ASSERT_EQ(t->steps.size(), 1u);
      const Motion& m = t->steps[0].motion;
      EXPECT_GT(m.waypoints.size(), 2u) << k;
      EXPECT_EQ(m.waypoints.front(), kGoal);
      EXPECT_FALSE(MotionCollides(*world, m, MotionCheckRequest::Environment())) << k;
      EXPECT_FALSE(MotionCollides(*world, m, MotionCheckRequest::Environment().Exact())) << k;
      EXPECT_FALSE(MotionCollides(
          *world, m, MotionCheckRequest::Object("can", world->scene().objects[0].X_WO).Exact()))
          << k;
    }
    if (mode == "sampling") {
      EXPECT_GE(moved, 1);
    }
  }
}

// Scene option sampling.transit: parsed with its companions; a bad value names the field.
TEST(TransitSceneTest, SamplingTransitOptionsParseAndBadValuesNameTheField) {
  const Scene scene = LoadScene(ScenePath());
  EXPECT_EQ(scene.sampling.transit, SamplingSpec::Transit::kSampling);
  EXPECT_EQ(scene.sampling.transit_time_limit, 5);
  EXPECT_EQ(scene.sampling.transit_max_states, 20000);
  EXPECT_EQ(ParseTransitPlanner(scene.sampling.transit_planner), TransitPlanner::kRrtConnect);
  for (const auto& [field, value] :
       std::vector<std::pair<std::string, nlohmann::json>>{{"transit", "teleport"},
                                                           {"transit_planner", "PRM"},
                                                           {"transit_time_limit", 0},
                                                           {"transit_max_states", 0},
                                                           {"transit_simplify", "yes"}}) {
    nlohmann::json j = SceneJson();
    j["sampling"][field] = value;
    try {
      ParseScene(j.dump(), ScenePath());
      ADD_FAILURE() << field << " accepted";
    } catch (const ParseError& e) {
      EXPECT_NE(std::string(e.what()).find("/sampling/" + field), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace kaboum::tamp
