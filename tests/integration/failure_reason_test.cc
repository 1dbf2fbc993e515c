// Integration tests of structured failure reasons through the daemon: a TAMP task that no
// robot can do geometrically fails with the stage, link, body and distance the World's
// motion primitives give (tamp/failure.h), unchanged in the status's stats "failures", in
// `watch --json` and in the watch summary, never only "no contingent plan exists".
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

fs::path RemoveDir() {
  return fs::weakly_canonical(testing::SourceDir() / "scenarios" / "remove_n");
}

// REMOVE 5's scene with the generated arm only (no "prefer": the same robot with or without
// the shared data), edited by `edit`.
json RemoveScene(const std::function<void(json&)>& edit = {}) {
  json scene = json::parse(ReadFile((RemoveDir() / "scene.json").string()));
  scene["robots"][0].erase("prefer");
  if (edit) edit(scene);
  return scene;
}

// One stage's case: the scene edit, the object that must be named and the problem's extra
// object (placed out of reach), if any.
struct StageCase {
  tamp::MotionStage stage;
  json scene;
  std::string extra_object;  // added to the problem as an object still to remove
};

Submission RemoveSubmission(const StageCase& c) {
  Submission s;
  s.domain = ReadFile((RemoveDir() / "domain.kab").string());
  s.problem = ReadFile((RemoveDir() / "problem.kab").string());
  if (!c.extra_object.empty()) {
    const std::string from = "objects: can0,";
    s.problem.replace(s.problem.find(from), from.size(), "objects: " + c.extra_object + ", can0,");
    const std::string init = "init: ";
    s.problem.replace(s.problem.find(init), init.size(),
                      "init: add(Kf, !isRemoved(" + c.extra_object + ")), ");
  }
  s.scene_inline = TampSceneDocument("remove_n", c.scene.dump());
  s.options_json = json{{"execute", false}}.dump();
  return s;
}

std::vector<StageCase> Cases() {
  std::vector<StageCase> cases;
  // Grasp: an extra can out of reach; the reason carries the distance beyond the workspace.
  cases.push_back({tamp::MotionStage::kGrasp, RemoveScene([](json& j) {
                     j["objects"].push_back(
                         {{"name", "far"}, {"type", "can"}, {"pose", {{"xyz", {2.5, 0.0, 0.07}}}}});
                   }),
                   "far"});
  // Lift: every grasp is reachable, the pose lift_height above it is not.
  cases.push_back({tamp::MotionStage::kLift,
                   RemoveScene([](json& j) { j["sampling"]["lift_height"] = 1.5; }), ""});
  // Pre-grasp: an approach line longer than the arm can follow.
  cases.push_back({tamp::MotionStage::kPreGrasp, RemoveScene([](json& j) {
                     j["robots"][0]["grasps"][0]["approach"] = {0, 0, -1.5};
                   }),
                   ""});
  // Transit: a post around the elbow at home; the reason names the link, the post and waypoint 0.
  {
    json scene = RemoveScene();
    const tamp::World plain(tamp::ParseScene(scene.dump(), RemoveDir() / "scene.json"));
    const auto links = plain.LinkPoses(0, plain.home(0));
    const Eigen::Vector3d p =
        links[static_cast<std::size_t>(plain.robot(0).tool_link() - 3)].translation();
    scene["static"].push_back({{"name", "post"},
                               {"shape", {{"box", {0.08, 0.08, 0.08}}}},
                               {"pose", {{"xyz", {p.x(), p.y(), p.z()}}}}});
    cases.push_back({tamp::MotionStage::kTransit, scene, ""});
  }
  return cases;
}

// Each failure stage a TAMP request can end in without a plan (grasp, lift, pre-grasp,
// transit collision) reaches the daemon's status as the offline explanation gives it
// (tamp::ExplainNoPlan, field for field), with its stage and, per stage, the distance or
// the link, body and waypoint; `watch --json` carries the same objects and the watch
// summary prints them. One daemon answers every case.
TEST(TampDaemonFailureReasons, EveryStageReachesTheStatusUnchanged) {
  SystemSetup setup;
  setup.daemon_args = {"--scene-root",
                       fs::weakly_canonical(testing::SourceDir() / "scenarios").string()};
  System sys(setup);
  Client client(sys.Options());
  ASSERT_TRUE(client.WaitForDaemon(20s)) << sys.Logs();
  for (const StageCase& c : Cases()) {
    SCOPED_TRACE(std::string(tamp::ToString(c.stage)));
    const tamp::World world(tamp::ParseScene(c.scene.dump(), RemoveDir() / "scene.json"));
    const tamp::NoPlanExplanation offline = tamp::ExplainNoPlan(world);
    ASSERT_FALSE(offline.failures.empty());

    const WatchResult r = client.Watch(client.Submit(RemoveSubmission(c)), {}, 60s);
    ASSERT_FALSE(r.timed_out) << sys.Logs();
    ASSERT_EQ(r.final_status.state, RequestState::kFailed) << r.final_status.message << sys.Logs();
    EXPECT_EQ(r.final_status.reason, protocol::reason::kNoPlan);
    EXPECT_NE(r.final_status.message.find(offline.summary), std::string::npos)
        << r.final_status.message;
    EXPECT_EQ(r.final_status.message.find("proved"), std::string::npos) << r.final_status.message;

    const json stats = json::parse(r.final_status.stats_json);
    ASSERT_TRUE(stats.contains("failures")) << stats.dump(2);
    ASSERT_EQ(stats["failures"].size(), offline.failures.size());
    for (std::size_t i = 0; i < offline.failures.size(); ++i)
      EXPECT_EQ(tamp::MotionFailureFromJson(stats["failures"][i].dump()), offline.failures[i]) << i;
    const tamp::MotionFailure first = tamp::MotionFailureFromJson(stats["failures"][0].dump());
    EXPECT_EQ(first.stage, c.stage) << tamp::Describe(first);
    EXPECT_EQ(first.robot, "arm");
    if (c.stage == tamp::MotionStage::kTransit) {
      EXPECT_EQ(first.kind, tamp::MotionFailure::Kind::kCollision);
      EXPECT_EQ(first.body, "static post");
      EXPECT_FALSE(first.link.empty());
      EXPECT_EQ(first.waypoint, 0);
    } else if (c.stage == tamp::MotionStage::kGrasp) {
      EXPECT_EQ(first.object, "far");
      ASSERT_TRUE(first.distance_m);
      EXPECT_GT(*first.distance_m, 1.0);
    } else if (c.stage == tamp::MotionStage::kLift) {
      ASSERT_TRUE(first.distance_m);
      EXPECT_GT(*first.distance_m, 0.0);
      EXPECT_LE(*first.distance_m, 1.5);
    }

    // watch --json and the watch summary carry the same reason.
    const json watched = WatchResultToJson(r);
    ASSERT_TRUE(watched.contains("failures")) << watched.dump(2);
    EXPECT_EQ(watched["failures"], stats["failures"]);
    std::ostringstream text;
    ProgressPrinter(text, false).Summary(r);
    EXPECT_NE(text.str().find(tamp::Describe(first)), std::string::npos) << text.str();
  }
}

}  // namespace
}  // namespace kaboum::client
