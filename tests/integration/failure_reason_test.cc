// Integration tests of structured failure reasons, one per stage of an action that can fail:
// a TAMP task that no robot can do geometrically fails offline (`kaboum scenario run`,
// tamp::RunScenario's no_plan_failures) with the stage, robot, link, body and distance the
// World's motion primitives give (tamp/failure.h), recorded by the externs in the request's
// QueryContext, and through a real kaboumd the status's stats "failures", `watch --json`
// and the watch summary carry the same failures unchanged, never only "no contingent plan
// exists".
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <sstream>

#include "harness.h"
#include "kaboum/client/client.h"
#include "kaboum/tamp/failure.h"
#include "kaboum/tamp/scenario.h"
#include "kaboum/tamp/scene.h"
#include "kaboum/tamp/world.h"
#include "kaboum/testing/data.h"

namespace kaboum::client {
namespace {

namespace fs = std::filesystem;
using namespace integration;
using nlohmann::json;
using namespace std::chrono_literals;
using protocol::RequestState;
using tamp::MotionFailure;
using tamp::MotionStage;

fs::path ScenarioDir(const std::string& name) {
  return fs::weakly_canonical(testing::SourceDir() / "scenarios" / name);
}

// A scenario's scene with the generated arms only (no "prefer": the same robots with or
// without the shared data), edited by `edit`.
json Scene(const std::string& dir, const std::function<void(json&)>& edit = {}) {
  json scene = json::parse(ReadFile((ScenarioDir(dir) / "scene.json").string()));
  for (auto& r : scene["robots"]) r.erase("prefer");
  if (edit) edit(scene);
  return scene;
}

// One stage's case: the scenario folder, its edited scene and problem text.
struct StageCase {
  std::string dir;
  json scene;
  std::string problem;
};

std::string Problem(const std::string& dir) {
  return ReadFile((ScenarioDir(dir) / "problem.kab").string());
}

// REMOVE 5's problem with `extra` (an object of the scene) still to remove.
std::string RemoveProblemWith(const std::string& extra) {
  std::string p = Problem("remove_n");
  const std::string from = "objects: can0,";
  p.replace(p.find(from), from.size(), "objects: " + extra + ", can0,");
  const std::string init = "init: ";
  p.replace(p.find(init), init.size(), "init: add(Kf, !isRemoved(" + extra + ")), ");
  return p;
}

// The offline run's failures (kaboum scenario run), after checking it found no plan.
std::vector<MotionFailure> Offline(const StageCase& c) {
  tamp::ScenarioOptions options;
  options.scene_text = c.scene.dump();
  options.problem_text = c.problem;
  const tamp::ScenarioReport report = tamp::RunScenario(ScenarioDir(c.dir), options);
  EXPECT_FALSE(report.solved());
  EXPECT_NE(report.no_plan_reason.find("; "), std::string::npos) << report.no_plan_reason;
  // `kaboum scenario run` prints each failure.
  const std::string text = tamp::ScenarioReportToText(report);
  for (const auto& f : report.no_plan_failures)
    EXPECT_NE(text.find(tamp::Describe(f)), std::string::npos) << text;
  return report.no_plan_failures;
}

// The first failure of `stage` among `failures` (fails the test when there is none).
MotionFailure FirstOf(const std::vector<MotionFailure>& failures, MotionStage stage) {
  for (const auto& f : failures)
    if (f.stage == stage) return f;
  std::string all;
  for (const auto& f : failures) all += "\n  " + tamp::Describe(f);
  ADD_FAILURE() << "no " << tamp::ToString(stage) << " failure among:" << all;
  return {};
}

// Plans `c` offline and through a real daemon (`rounds` times: a request after the first
// takes the externs' answers from the scene's extern* cache, and its failure record asks
// the externs again): every run fails with the same failures, field for field and in
// order; returns the first failure of `stage` for the stage's own checks.
MotionFailure ExpectEverywhere(const StageCase& c, MotionStage stage, int rounds = 1) {
  const std::vector<MotionFailure> offline = Offline(c);
  if (offline.empty()) {
    ADD_FAILURE() << "no failure offline";
    return {};
  }
  SystemSetup setup;
  setup.daemon_args = {"--scene-root", ScenarioDir("").string()};
  System sys(setup);
  Client client(sys.Options());
  EXPECT_TRUE(client.WaitForDaemon(20s)) << sys.Logs();
  Submission s;
  s.domain = ReadFile((ScenarioDir(c.dir) / "domain.kab").string());
  s.problem = c.problem;
  s.scene_inline = TampSceneDocument(c.dir, c.scene.dump());
  s.options_json = json{{"execute", false}}.dump();
  for (int round = 1; round < rounds; ++round) {
    const WatchResult first = client.Watch(client.Submit(s), {}, 60s);
    EXPECT_EQ(first.final_status.state, RequestState::kFailed) << sys.Logs();
    EXPECT_EQ(json::parse(first.final_status.stats_json)["planner"]["extern_executions"] > 0,
              round == 1);
  }
  const WatchResult r = client.Watch(client.Submit(s), {}, 60s);
  EXPECT_FALSE(r.timed_out) << sys.Logs();
  EXPECT_EQ(r.final_status.state, RequestState::kFailed) << r.final_status.message << sys.Logs();
  EXPECT_EQ(r.final_status.reason, protocol::reason::kNoPlan);
  EXPECT_EQ(r.final_status.message.find("proved"), std::string::npos) << r.final_status.message;
  EXPECT_NE(r.final_status.message.find(tamp::Describe(offline.front())), std::string::npos)
      << r.final_status.message;

  const json stats = json::parse(r.final_status.stats_json);
  EXPECT_TRUE(stats.contains("failures")) << stats.dump(2);
  // After the first round every answer came from the cache: the record asked again.
  if (rounds > 1) {
    EXPECT_EQ(stats["planner"]["extern_executions"], 0) << stats.dump(2);
  }
  std::vector<MotionFailure> daemon;
  for (const auto& f : stats.value("failures", json::array()))
    daemon.push_back(tamp::MotionFailureFromJson(f.dump()));
  EXPECT_EQ(daemon.size(), offline.size());
  for (std::size_t i = 0; i < std::min(daemon.size(), offline.size()); ++i)
    EXPECT_EQ(daemon[i], offline[i])
        << i << ": " << tamp::Describe(daemon[i]) << " vs " << tamp::Describe(offline[i]);

  // watch --json and the watch summary carry the same reasons.
  const json watched = WatchResultToJson(r);
  EXPECT_EQ(watched.value("failures", json()), stats.value("failures", json()));
  std::ostringstream text;
  ProgressPrinter(text, false).Summary(r);
  EXPECT_NE(text.str().find(tamp::Describe(offline.front())), std::string::npos) << text.str();
  return FirstOf(offline, stage);
}

// A reach failure: the distance beyond the workspace (the kind may be a joint jump of the
// line that stops short).
void ExpectReach(const MotionFailure& f, double at_least, double at_most) {
  EXPECT_NE(f.kind, MotionFailure::Kind::kCollision) << tamp::Describe(f);
  ASSERT_TRUE(f.distance_m) << tamp::Describe(f);
  EXPECT_GT(*f.distance_m, at_least) << tamp::Describe(f);
  EXPECT_LE(*f.distance_m, at_most) << tamp::Describe(f);
}

void ExpectCollision(const MotionFailure& f, const std::string& body) {
  EXPECT_EQ(f.kind, MotionFailure::Kind::kCollision) << tamp::Describe(f);
  EXPECT_EQ(f.body, body) << tamp::Describe(f);
  EXPECT_FALSE(f.link.empty()) << tamp::Describe(f);
  EXPECT_GE(f.waypoint, 0) << tamp::Describe(f);
}

// Grasp: an extra can out of reach; the reason carries the distance beyond the workspace.
TEST(FailureReasons, GraspOutOfReachSaysHowFar) {
  const StageCase c{
      "remove_n",
      Scene("remove_n",
            [](json& j) {
              j["objects"].push_back(
                  {{"name", "far"}, {"type", "can"}, {"pose", {{"xyz", {2.5, 0.0, 0.07}}}}});
            }),
      RemoveProblemWith("far")};
  const MotionFailure f = ExpectEverywhere(c, MotionStage::kGrasp);
  EXPECT_EQ(f.robot, "arm");
  EXPECT_EQ(f.object, "far");
  ExpectReach(f, 1.0, 2.5);
}

// Lift: every grasp is reachable, the pose lift_height above it is not.
TEST(FailureReasons, LiftBeyondReachSaysHowFar) {
  const StageCase c{"remove_n",
                    Scene("remove_n", [](json& j) { j["sampling"]["lift_height"] = 1.5; }),
                    Problem("remove_n")};
  const MotionFailure f = ExpectEverywhere(c, MotionStage::kLift);
  EXPECT_EQ(f.robot, "arm");
  ExpectReach(f, 0.0, 1.5);
}

// Pre-grasp: an approach line longer than the arm can follow.
TEST(FailureReasons, PreGraspLineBeyondReach) {
  const StageCase c{"remove_n",
                    Scene("remove_n",
                          [](json& j) {
                            j["robots"][0]["grasps"][0]["approach"] = {0, 0, -1.5};
                          }),
                    Problem("remove_n")};
  const MotionFailure f = ExpectEverywhere(c, MotionStage::kPreGrasp);
  EXPECT_EQ(f.robot, "arm");
  EXPECT_FALSE(f.object.empty());
}

// Transit: a post around the elbow at home; the reason names the link, the post and
// waypoint 0.
TEST(FailureReasons, TransitCollisionNamesLinkBodyAndWaypoint) {
  json scene = Scene("remove_n");
  const tamp::World plain(tamp::ParseScene(scene.dump(), ScenarioDir("remove_n") / "scene.json"));
  const auto links = plain.LinkPoses(0, plain.home(0));
  const Eigen::Vector3d p =
      links[static_cast<std::size_t>(plain.robot(0).tool_link() - 3)].translation();
  scene["static"].push_back({{"name", "post"},
                             {"shape", {{"box", {0.08, 0.08, 0.08}}}},
                             {"pose", {{"xyz", {p.x(), p.y(), p.z()}}}}});
  const MotionFailure f =
      ExpectEverywhere({"remove_n", scene, Problem("remove_n")}, MotionStage::kTransit);
  EXPECT_EQ(f.robot, "arm");
  ExpectCollision(f, "static post");
  EXPECT_EQ(f.waypoint, 0);
}

// Transfer: a wall between the containers and the bins; every transfer's carry across
// names the hand link, the wall and the waypoint where it hits it.
TEST(FailureReasons, TransferCollisionNamesLinkBodyAndWaypoint) {
  const StageCase c{"force_sensing",
                    Scene("force_sensing",
                          [](json& j) {
                            j["static"].push_back({{"name", "wall"},
                                                   {"shape", {{"box", {0.5, 0.03, 0.5}}}},
                                                   {"pose", {{"xyz", {0.55, -0.2, 0.25}}}}});
                          }),
                    Problem("force_sensing")};
  const MotionFailure f = ExpectEverywhere(c, MotionStage::kTransfer, /*rounds=*/2);
  EXPECT_EQ(f.robot, "arm");
  EXPECT_EQ(f.object.rfind("bottle", 0), 0u) << f.object;
  ExpectCollision(f, "static wall");
}

// Place: a lid above each bin; the descent onto it names the held container, the lid and
// the waypoint.
TEST(FailureReasons, PlaceCollisionNamesHeldObjectBodyAndWaypoint) {
  const StageCase c{
      "force_sensing",
      Scene("force_sensing",
            [](json& j) {
              for (const auto& l : j["locations"]) {
                const std::vector<double> p = l["pose"]["xyz"];
                j["static"].push_back({{"name", "lid" + l["name"].get<std::string>()},
                                       {"shape", {{"box", {0.1, 0.1, 0.02}}}},
                                       {"pose", {{"xyz", {p[0], p[1], p[2] + 0.13}}}}});
              }
            }),
      Problem("force_sensing")};
  const MotionFailure f = ExpectEverywhere(c, MotionStage::kPlace);
  EXPECT_EQ(f.robot, "arm");
  EXPECT_EQ(f.link, "held container");
  EXPECT_EQ(f.kind, MotionFailure::Kind::kCollision) << tamp::Describe(f);
  EXPECT_EQ(f.body.rfind("static lid", 0), 0u) << tamp::Describe(f);
  EXPECT_GE(f.waypoint, 0);
}

// BIMANUAL ASSEMBLY with the pipe's place on the tree raised out of reach: the insertion
// says which robot and how far beyond its workspace.
json FarAssembly(json j) {
  for (auto& a : j["assemblies"])
    if (a["parent_type"] == "tree" && a["child_type"] == "pipe") a["X_PC"] = {{"xyz", {0, 0, 0.9}}};
  return j;
}

// Assemble: the gearbox cannot be closed; the reason is the insertion's reach.
TEST(FailureReasons, AssembleOutOfReachSaysHowFar) {
  const StageCase c{"bimanual_assembly", FarAssembly(Scene("bimanual_assembly")),
                    Problem("bimanual_assembly")};
  const MotionFailure f = ExpectEverywhere(c, MotionStage::kAssemble);
  EXPECT_EQ(f.robot, "robot1");
  EXPECT_EQ(f.object, "o1");
  ExpectReach(f, 0.0, 0.9);
}

// Handover: with the handover pose raised 2 m above the bases no candidate works; the
// reason says which robot and how far the last one was beyond its workspace.
TEST(FailureReasons, HandoverWithoutAPoseSaysHowFar) {
  json scene = FarAssembly(Scene("bimanual_assembly"));
  scene["sampling"]["handover_height"] = 2.0;
  const MotionFailure f = ExpectEverywhere(
      {"bimanual_assembly", scene, Problem("bimanual_assembly")}, MotionStage::kHandover);
  EXPECT_FALSE(f.robot.empty());
  EXPECT_NE(f.message.find("no handover pose of bearing"), std::string::npos) << f.message;
  ExpectReach(f, 0.5, 2.0);
}

}  // namespace
}  // namespace kaboum::client
