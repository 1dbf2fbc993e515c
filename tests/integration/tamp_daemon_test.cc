// Integration tests of TAMP scenes in the daemon: real kaboumd and kaboum-exec processes
// plan the scenarios' scene.json with real geometry (tamp::World, generic externs) over DDS,
// and the plan equals the offline tamp::RunScenario plan.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

#include "kaboum/client/client.h"
#include "kaboum/planner/planner.h"
#include "kaboum/protocol/dds.h"
#include "kaboum/protocol/plan_tree.h"
#include "kaboum/tamp/scenario.h"
#include "kaboum/tamp/scene.h"
#include "kaboum/tamp/externs.h"
#include "kaboum/tamp/state_map.h"
#include "kaboum/testing/data.h"
#include "kaboum/testing/tamp_instances.h"
#include "harness.h"

namespace kaboum::client {
namespace {

namespace fs = std::filesystem;
using namespace integration;
using nlohmann::json;
using namespace std::chrono_literals;
using protocol::RequestState;

fs::path ScenariosDir() { return fs::weakly_canonical(testing::SourceDir() / "scenarios"); }

// The daemon's scene roots: the source scenarios/ and, when present, the shared data
// (REMOVE n prefers the UR5 there, like the offline run).
std::vector<std::string> SceneRootArgs() {
  std::vector<std::string> args = {"--scene-root", ScenariosDir().string()};
  std::error_code ec;
  if (fs::exists(testing::SharedDataDir(), ec)) {
    args.insert(args.end(), {"--scene-root", fs::weakly_canonical(testing::SharedDataDir()).string()});
  }
  return args;
}

SystemSetup TampSetup(const std::string& hidden_world) {
  SystemSetup setup;
  setup.hidden_world = hidden_world;
  setup.daemon_args = SceneRootArgs();
  return setup;
}

Submission ScenarioSubmission(const std::string& dir, const json& options = json::object()) {
  const fs::path d = ScenariosDir() / dir;
  Submission s;
  s.domain = ReadFile((d / "domain.kab").string());
  s.problem = ReadFile((d / "problem.kab").string());
  s.scene_inline = TampSceneDocument(dir, ReadFile((d / "scene.json").string()));
  s.options_json = options.dump();
  return s;
}

std::string OfflinePlanText(const std::string& dir) {
  const tamp::ScenarioReport report = tamp::RunScenario(ScenariosDir() / dir);
  EXPECT_TRUE(report.solved()) << report.no_plan_reason;
  EXPECT_TRUE(report.validated) << report.replay.error << report.validation_error;
  return planner::PlanTreeToText(report.result.plan);
}

json PlanStats(const WatchResult& r) {
  return r.result && !r.result->stats_json.empty() ? json::parse(r.result->stats_json) : json::object();
}

// Submits `dir` twice to one daemon with an executor: both plans equal the offline plan and
// execute to the goal; the second hits the preprocessed scene and the extern* cache.
void PlanTwiceAndCompare(const std::string& dir, const std::string& hidden_world) {
  const std::string offline = OfflinePlanText(dir);
  System sys(TampSetup(hidden_world));
  Client client(sys.Options());
  ASSERT_TRUE(client.WaitForDaemon(20s)) << sys.Logs();
  json first_stats;
  for (int round = 0; round < 2; ++round) {
    const WatchResult r = client.Watch(client.Submit(ScenarioSubmission(dir)), {}, 120s);
    ASSERT_FALSE(r.timed_out) << sys.Logs();
    ASSERT_EQ(r.final_status.state, RequestState::kSucceeded)
        << r.final_status.reason << ": " << r.final_status.message << "\n" << sys.Logs();
    const json stats = PlanStats(r);
    EXPECT_EQ(stats["planner"]["plan_text"], offline) << "round " << round;
    ASSERT_TRUE(stats["planner"].contains("geometry")) << stats.dump(2);
    ASSERT_TRUE(r.steps.count("__end__"));
    EXPECT_EQ(r.steps.at("__end__").state, protocol::StepState::kSucceeded) << r.steps.at("__end__").message;
    if (round == 0) {
      first_stats = stats;
      EXPECT_EQ(stats["scene_source"], "preprocessed");
      EXPECT_GT(stats["preprocess_s"].get<double>(), 0.0);
      EXPECT_GT(stats["planner"]["extern_executions"].get<std::uint64_t>(), 0u);
      EXPECT_GT(stats["planner"]["geometry"]["collision_checks"].get<long>(), 0);
    } else {
      // The World is reused (no preprocessing) and every extern* answer comes from the
      // scene's cache: no extern procedure runs, so no geometry is computed while planning.
      EXPECT_EQ(stats["scene_source"], "memory");
      EXPECT_EQ(stats["preprocess_s"].get<double>(), 0.0);
      EXPECT_EQ(stats["planner"]["extern_executions"].get<std::uint64_t>(), 0u);
      EXPECT_GT(stats["planner"]["extern_cache_hits"].get<std::uint64_t>(), 0u);
      EXPECT_EQ(stats["planner"]["geometry"]["ik_calls"].get<long>(), 0);
      EXPECT_EQ(stats["planner"]["geometry"]["collision_checks"].get<long>(), 0);
      ::testing::Test::RecordProperty("first_plan_s", std::to_string(first_stats["plan_s"].get<double>()));
      ::testing::Test::RecordProperty("second_plan_s", std::to_string(stats["plan_s"].get<double>()));
      ::testing::Test::RecordProperty("preprocess_s", std::to_string(first_stats["preprocess_s"].get<double>()));
    }
  }
  const json daemon = json::parse(client.Command("stats", nullptr, 10s).body_json);
  EXPECT_EQ(daemon["scenes_preprocessed"], 1);
}

// BARTENDER with real geometry over DDS: the plan equals RunScenario's, it executes in the
// simulated executor with every empty bottle ending in the dishwasher, and a second request
// reuses the preprocessed World and the extern* cache.
TEST(TampDaemon, BartenderEqualsOfflinePlanExecutesAndHitsCaches) {
  const std::string hidden = (testing::SourceDir() / "data/demo/bartender_tamp.hidden.json").string();
  PlanTwiceAndCompare("bartender", hidden);
}

// REMOVE 5 with real geometry over DDS: same checks (no sensing; the UR5 when shared data
// is present, else the generated arm, exactly as offline).
TEST(TampDaemon, RemoveFiveEqualsOfflinePlanExecutesAndHitsCaches) {
  PlanTwiceAndCompare("remove_n", (testing::SourceDir() / "data/demo/remove_5.hidden.json").string());
}

// The executed BARTENDER world: the bottles the hidden world calls empty are in the
// dishwasher region (the executor moved them along the World's motions).
TEST(TampDaemon, BartenderFinalWorldMatchesHiddenWorld) {
  const auto s = FindTampDemoScenario("bartender", (testing::SourceDir() / "data").string());
  ASSERT_TRUE(s.has_value());
  System sys(TampSetup(s->hidden));
  Client client(sys.Options());
  ASSERT_TRUE(client.WaitForDaemon(20s)) << sys.Logs();
  const WatchResult r = client.Watch(client.Submit(DemoSubmission(*s, "{}")), {}, 120s);
  ASSERT_EQ(r.final_status.state, RequestState::kSucceeded) << r.final_status.message << sys.Logs();
  const json world = json::parse(r.steps.at("__end__").world_json);
  EXPECT_EQ(r.final_status.message, "goal verified") << world.dump(2);
  const json facts = json::parse(ReadFile(s->hidden))["facts"];
  for (const auto& [literal, empty] : facts.items()) {
    const std::string bottle = literal.substr(literal.find('(') + 1, literal.size() - literal.find('(') - 2);
    bool in_dishwasher = false;
    for (const auto& o : world["regions"]["dishwasher"]) in_dishwasher = in_dishwasher || o == bottle;
    if (empty == true) {
      EXPECT_TRUE(in_dishwasher) << bottle << " " << world.dump(2);
    }
  }
  // Every motion step moved the robot along its waypoints: each bottle left its start.
  EXPECT_NE(world["objects"]["bottle3"]["location"], "loc3") << world.dump(2);
}

// What CheckContinuousMotions saw: the executed steps' labels in execution order (those of
// a replanned epoch prefixed "e<epoch>:"), the final status stats and the executed world.
struct ExecutedMotions {
  std::vector<std::string> actions;
  json stats = json::object();
  json world = json::object();
};

// Runs `dir` (with `problem` instead of its problem.kab when given) in a daemon with an
// executor and checks the streamed branches of every epoch (a replan streams a new plan):
// every executed step that moves an arm (an action bound to a motion in scene.json, or
// every action of a stateful domain) carries parts; each part's "from" is where that
// robot's previous executed part ended (home first), so the executed motion is one
// continuous certified path per robot across replans; the request succeeds and every robot
// ends at its last waypoint. A step that failed (the hidden world's "fail_once": refused
// before it moves) and the steps after it in its branch did not run and are skipped.
ExecutedMotions CheckContinuousMotions(const std::string& dir, const std::string& problem = "",
                                       const std::string& hidden = "", const json& options = json::object()) {
  testing::TempDir tmp("kaboum-tamp-motions");
  const fs::path hidden_path = hidden.empty() ? tmp.path() / "hidden.json" : fs::path(hidden);
  if (hidden.empty()) std::ofstream(hidden_path) << "{}";
  System sys(TampSetup(hidden_path.string()));
  Client client(sys.Options());
  protocol::Participant observer(sys.Dds());
  protocol::Reader<protocol::PlanBranch> branch_reader(observer);  // what the executor receives
  EXPECT_TRUE(client.WaitForDaemon(20s)) << sys.Logs();
  Submission submission = ScenarioSubmission(dir, options);
  if (!problem.empty()) submission.problem = problem;
  const std::string id = client.Submit(submission);
  WatchOptions watch;
  watch.timeout = 180s;
  watch.grace_after_verdict = 30s;
  const WatchResult r = client.Watch(id, {}, watch);
  EXPECT_FALSE(r.timed_out) << sys.Logs();
  EXPECT_EQ(r.final_status.state, RequestState::kSucceeded)
      << r.final_status.reason << ": " << r.final_status.message << "\n" << sys.Logs();
  ExecutedMotions out;
  if (!r.final_status.stats_json.empty()) out.stats = json::parse(r.final_status.stats_json);
  if (!r.steps.count("__end__")) {
    ADD_FAILURE() << "no __end__ step\n" << sys.Logs();
    return out;
  }
  EXPECT_EQ(r.steps.at("__end__").state, protocol::StepState::kSucceeded) << r.steps.at("__end__").message;
  out.world = json::parse(r.steps.at("__end__").world_json);

  // Every executed step's branch (they were all streamed before the executor's __end__).
  std::vector<protocol::PlanBranch> branches;
  std::set<std::string> missing;
  for (const auto& [node, e] : r.steps)
    if (node != "__end__") missing.insert(node);
  const auto until = std::chrono::steady_clock::now() + 20s;
  while (!missing.empty() && std::chrono::steady_clock::now() < until) {
    for (auto& b : branch_reader.Take()) {
      if (b.request_id != id) continue;
      const json branch = json::parse(b.branch_json);
      for (const auto& step : branch["steps"]) missing.erase(step.value("node", ""));
      if (branch.contains("sense") && branch["sense"].is_object()) missing.erase(branch["sense"].value("node", ""));
      branches.push_back(std::move(b));
    }
    branch_reader.WaitForData(100ms);
  }
  EXPECT_TRUE(missing.empty()) << "steps without their branch: " << ::testing::PrintToString(missing);
  if (branches.empty()) return out;

  const json scene = json::parse(ReadFile((ScenariosDir() / dir / "scene.json").string()));
  const json bindings = scene.value("actions", json::object());
  const bool stateful = bindings.empty();
  std::map<std::string, std::vector<double>> at;  // per robot: where its last part ended
  std::sort(branches.begin(), branches.end(),
            [](const auto& x, const auto& y) { return std::tie(x.epoch, x.branch_id) < std::tie(y.epoch, y.branch_id); });
  const json context = json::parse(branches.front().context_json);
  EXPECT_EQ(branches.front().branch_id, 0u);
  EXPECT_EQ(branches.front().epoch, 0u);
  for (const auto& [robot, spec] : context["world"]["robots"].items()) at[robot] = spec["joints"].get<std::vector<double>>();
  EXPECT_FALSE(at.empty()) << branches.front().context_json.substr(0, 300);
  auto executed = [&](const json& step) {
    auto it = r.steps.find(step.value("node", ""));
    return it != r.steps.end() && it->second.state == protocol::StepState::kSucceeded;
  };
  auto check_step = [&](const json& step, std::uint32_t epoch) {
    const std::string action = step.value("action", "");
    const std::string label = protocol::StepLabel(step);
    out.actions.push_back(epoch ? "e" + std::to_string(epoch) + ":" + label : label);
    const bool moves = stateful ? action != "observe"
                                : bindings.contains(action) && bindings[action].value("motion", "none") != "none";
    if (!moves) return;
    ASSERT_TRUE(step.contains("parts")) << label << " (epoch " << epoch << ") moves an arm but carries no motion";
    ASSERT_FALSE(step["parts"].empty()) << label;
    for (const auto& part : step["parts"]) {
      if (!part.contains("path")) continue;  // a grip only
      const std::string robot = part["robot"];
      ASSERT_TRUE(at.count(robot)) << robot;
      const auto from = part["from"].get<std::vector<double>>();
      ASSERT_EQ(from.size(), at[robot].size()) << label;
      for (std::size_t j = 0; j < from.size(); ++j)
        EXPECT_NEAR(from[j], at[robot][j], 1e-12) << label << " (epoch " << epoch << "): " << robot << " joint " << j;
      ASSERT_FALSE(part["path"].empty()) << label;
      at[robot] = part["path"].back().get<std::vector<double>>();
    }
  };
  for (const auto& b : branches) {
    const json branch = json::parse(b.branch_json);
    for (const auto& step : branch["steps"])
      if (executed(step)) check_step(step, b.epoch);
    if (branch.contains("sense") && branch["sense"].is_object() && executed(branch["sense"]))
      check_step(branch["sense"], b.epoch);
  }
  // The executed trajectories reached every robot's last certified waypoint.
  for (const auto& [robot, q] : at) {
    const auto joints = out.world["robots"][robot]["joints"].get<std::vector<double>>();
    EXPECT_EQ(joints.size(), q.size()) << robot;
    for (std::size_t j = 0; j < q.size() && j < joints.size(); ++j)
      EXPECT_NEAR(joints[j], q[j], 1e-9) << robot << " joint " << j;
  }
  return out;
}

// BARTENDER over DDS: every pick and place carries its certified motion, consecutive
// motions of each arm join (the bottles handed from the left arm to the right go through a
// shared location), and the executed world is the hidden world's.
TEST(TampDaemon, BartenderEveryStepHasAContinuousCertifiedMotion) {
  const auto actions =
      CheckContinuousMotions("bartender", "", (testing::SourceDir() / "data/demo/bartender_tamp.hidden.json").string())
          .actions;
  EXPECT_GT(actions.size(), 4u);
}

// Every part the executed world has assembled into another sits at the scene's assembly
// offset from it (`assemblies[].X_PC`, world frame: the scenes' parts stay upright and
// their offsets are along z), and at least `expected` parts are assembled.
void ExpectAssembledAtTheirSceneOffsets(const std::string& dir, const json& world, std::size_t expected) {
  const json scene = json::parse(ReadFile((ScenariosDir() / dir / "scene.json").string()));
  std::map<std::string, std::string> type;
  for (const auto& o : scene["objects"]) type[o["name"]] = o["type"];
  std::size_t assembled = 0;
  for (const auto& item : world["objects"].items()) {
    const std::string& name = item.key();
    const std::string parent = item.value().value("assembled_into", "");
    if (parent.empty()) continue;
    ++assembled;
    const auto a = std::find_if(scene["assemblies"].begin(), scene["assemblies"].end(), [&](const json& x) {
      return x["parent_type"] == type[parent] && x["child_type"] == type[name];
    });
    ASSERT_NE(a, scene["assemblies"].end()) << name << " in " << parent;
    const auto p = item.value()["position"].get<std::vector<double>>();
    const auto q = world["objects"][parent]["position"].get<std::vector<double>>();
    const auto offset = (*a)["X_PC"]["xyz"].get<std::vector<double>>();
    for (std::size_t k = 0; k < 3; ++k) EXPECT_NEAR(p[k] - q[k], offset[k], 1e-6) << name << " in " << parent << " axis " << k;
  }
  EXPECT_GE(assembled, expected) << world.dump(2);
}

// BIMANUAL ASSEMBLY over DDS: picks, the single-arm and the bimanual assemblies carry
// their motions (the holder presents, the other arm inserts, the holder returns) and each
// arm's motions join; the bearing inserted into the pipe is carried with it onto the tree.
TEST(TampDaemon, BimanualAssemblyEveryStepHasAContinuousCertifiedMotion) {
  const ExecutedMotions run = CheckContinuousMotions("bimanual_assembly", "", "", {{"search", "bfs"}});
  const auto& actions = run.actions;
  ExpectAssembledAtTheirSceneOffsets("bimanual_assembly", run.world, 3);
  const auto has = [&](const std::string& prefix) {
    return std::any_of(actions.begin(), actions.end(), [&](const std::string& a) { return a.rfind(prefix, 0) == 0; });
  };
  EXPECT_TRUE(has("assemblePipeBearing")) << ::testing::PrintToString(actions);
  EXPECT_TRUE(has("assembleBearingTree") || has("assemblePipeTree")) << ::testing::PrintToString(actions);
}

// A handover over DDS (the goal only a handover reaches): the giver presents, the taker
// approaches and takes the bearing, the giver retreats, the taker lifts: every motion
// joins the previous one of its arm.
TEST(TampDaemon, HandoverHasContinuousCertifiedMotions) {
  const auto actions =
      CheckContinuousMotions("bimanual_assembly", testing::BimanualHandoverProblem(), "", {{"search", "bfs"}}).actions;
  EXPECT_NE(std::find(actions.begin(), actions.end(), "handoverBearing(robot1,o2,robot2)"), actions.end())
      << ::testing::PrintToString(actions);
}

// Checks the executed world of a stateful `dir` against the geometric state its executed
// actions reach offline (a World and state map of this process, the task progressed through
// the actions' labels, "e<k>:" prefixes dropped): every object at its certified position,
// parts assembled into a carried part included.
void ExpectFinalPosesOfTheStateMap(const std::string& dir, const ExecutedMotions& run) {
  const fs::path d = ScenariosDir() / dir;
  const auto world = std::make_shared<const tamp::World>(tamp::LoadScene(d / "scene.json"));
  planner::ExternRegistry registry;
  const auto states = tamp::RegisterGenericExterns(registry, world);
  const planner::Task task = planner::LoadTask((d / "domain.kab").string(), (d / "problem.kab").string());
  std::vector<planner::ExecutedStep> steps;
  for (std::string label : run.actions) {
    if (label[0] == 'e') label = label.substr(label.find(':') + 1);
    const auto open = label.find('(');
    std::vector<std::string> args;
    std::stringstream list(label.substr(open + 1, label.size() - open - 2));
    for (std::string a; std::getline(list, a, ',');) args.push_back(a);
    steps.push_back(planner::ExecutedStep::Action(label.substr(0, open), args));
  }
  const std::string symbol = tamp::InitialStateSymbol(planner::ProgressTask(task, steps, registry).task);
  ASSERT_TRUE(states->Contains(symbol)) << symbol;
  const tamp::GeometricState end = states->state(symbol);
  const auto& objects = world->scene().objects;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const auto p = run.world["objects"][objects[i].name]["position"].get<std::vector<double>>();
    ASSERT_EQ(p.size(), 3u);
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(p[static_cast<std::size_t>(k)], end.X_WO[i].translation()[k], 1e-9) << objects[i].name << " axis " << k;
    if (end.parent[i] >= 0) {
      EXPECT_EQ(run.world["objects"][objects[i].name]["assembled_into"], objects[static_cast<std::size_t>(end.parent[i])].name);
    }
  }
}

// The stateful BIMANUAL ASSEMBLY (state map) over DDS: every action's motions are the
// transitions the state map recorded, each starting where the state puts its arm; the
// executed world has every part where the state map put it — the bearing inserted into the
// pipe was carried with it onto the tree.
TEST(TampDaemon, StatefulPlanEveryStepHasAContinuousCertifiedMotion) {
  const ExecutedMotions run = CheckContinuousMotions("bimanual_assembly_geo", "", "", {{"search", "bfs"}});
  EXPECT_GE(run.actions.size(), 6u) << ::testing::PrintToString(run.actions);
  ExpectFinalPosesOfTheStateMap("bimanual_assembly_geo", run);
  ExpectAssembledAtTheirSceneOffsets("bimanual_assembly_geo", run.world, 3);
}

// A replan of the stateful BIMANUAL ASSEMBLY over DDS: the simulated driver refuses the
// last step (the pipe, holding a bearing, into the tree) once, while robot1 still holds the
// pipe at the assembly site; the daemon replans from the state the executed prefix reached
// and every step of the new plan carries the state map's motions, the first starting where
// robot1 really is (at the site, not home), and the request reaches the goal.
TEST(TampDaemon, StatefulReplanEveryStepHasAContinuousCertifiedMotion) {
  testing::TempDir dir("kaboum-tamp-stateful-replan");
  const std::string failing = "assemblePipeTree(robot1,o1,o4)";
  const fs::path hidden = dir.path() / "hidden.json";
  std::ofstream(hidden) << json{{"fail_once", {failing}}}.dump();
  const ExecutedMotions run = CheckContinuousMotions("bimanual_assembly_geo", "", hidden.string(), {{"search", "bfs"}});
  EXPECT_EQ(run.stats["epoch"], 1) << run.stats.dump(2);
  EXPECT_EQ(run.stats["planner"]["replanned_from_steps"], 5) << run.stats.dump(2);
  // The failed step did not run; the replanned epoch ran it (with its motion, checked above).
  EXPECT_EQ(std::count(run.actions.begin(), run.actions.end(), failing), 0) << ::testing::PrintToString(run.actions);
  EXPECT_EQ(std::count(run.actions.begin(), run.actions.end(), "e1:" + failing), 1)
      << ::testing::PrintToString(run.actions);
  ExpectFinalPosesOfTheStateMap("bimanual_assembly_geo", run);
}

// Bad TAMP scenes are rejected with the scene loader's own message (file:line:col and JSON
// pointer), a dir escaping the root and a URDF outside the roots with what is wrong.
TEST(TampDaemon, BadScenesRejectedWithLoaderMessage) {
  System sys(TampSetup(""));
  Client client(sys.Options());
  ASSERT_TRUE(client.WaitForDaemon(20s)) << sys.Logs();
  const fs::path scene_path = ScenariosDir() / "bartender" / "scene.json";
  const std::string good = ReadFile(scene_path.string());
  auto reject = [&](const std::string& scene_doc) {
    Submission s = ScenarioSubmission("bartender", {{"execute", false}});
    s.scene_inline = scene_doc;
    const WatchResult r = client.Watch(client.Submit(s), {}, 60s);
    EXPECT_EQ(r.final_status.state, RequestState::kRejected) << r.final_status.message;
    EXPECT_EQ(r.final_status.reason, protocol::reason::kBadScene);
    return r.final_status.message;
  };
  // A field the loader rejects: the daemon's message is the loader's.
  std::string bad = good;
  const auto at = bad.find("\"epsilon\": 0.01");
  ASSERT_NE(at, std::string::npos);
  bad.replace(at, 15, "\"epsilon\": -1.0");
  std::string loader_message;
  try {
    tamp::ParseScene(bad, scene_path);
  } catch (const Error& e) {
    loader_message = e.what();
  }
  ASSERT_FALSE(loader_message.empty());
  EXPECT_EQ(reject(TampSceneDocument("bartender", bad)), loader_message);
  // A folder outside the scene root.
  EXPECT_NE(reject(TampSceneDocument("../../etc", good)).find("escapes the scene root"), std::string::npos);
  // A URDF outside every scene root (a copy of the project's arm in a temp folder).
  testing::TempDir outside("kaboum-tamp-outside");
  fs::create_directories(outside.path() / "robots");
  fs::copy_file(ScenariosDir() / "robots/kaboum_arm6.urdf", outside.path() / "robots/arm.urdf");
  std::string foreign = good;
  for (std::size_t p; (p = foreign.find("../robots/kaboum_arm6.urdf")) != std::string::npos;) {
    foreign.replace(p, 26, (outside.path() / "robots/arm.urdf").string());
  }
  EXPECT_NE(reject(TampSceneDocument("bartender", foreign)).find("outside the scene roots"), std::string::npos);
  // The daemon keeps serving: the good scene still plans.
  const WatchResult ok = client.Watch(client.Submit(ScenarioSubmission("bartender", {{"execute", false}})), {}, 60s);
  EXPECT_EQ(ok.final_status.state, RequestState::kSucceeded) << ok.final_status.message;
}

// A TAMP scene uploaded in chunks (`kaboum scene put`) is preprocessed off the daemon's
// DDS loop and then planned by hash, like an inline one.
TEST(TampDaemon, UploadedSceneIsPlannedByHash) {
  System sys(TampSetup(""));
  Client client(sys.Options());
  ASSERT_TRUE(client.WaitForDaemon(20s)) << sys.Logs();
  Submission s = ScenarioSubmission("remove_n", {{"execute", false}});
  const std::string hash = client.PutScene(s.scene_inline, 60s);
  s.scene_hash = hash;
  s.scene_inline.clear();
  const WatchResult r = client.Watch(client.Submit(s), {}, 60s);
  ASSERT_EQ(r.final_status.state, RequestState::kSucceeded) << r.final_status.message << sys.Logs();
  const json stats = PlanStats(r);
  EXPECT_EQ(stats["scene_source"], "memory");
  EXPECT_EQ(stats["planner"]["plan_text"], OfflinePlanText("remove_n"));
}

// A domain with the stateful state-map externs (BIMANUAL ASSEMBLY, geometric symbols)
// plans in the daemon like offline, and its persisted extern* cache holds none of the
// stateful externs' answers (their symbols exist only in this daemon's StateMap).
TEST(TampDaemon, StatefulExternsPlanLikeOfflineAndAreNotPersisted) {
  const std::string offline = OfflinePlanText("bimanual_assembly_geo");
  System sys(TampSetup(""));
  Client client(sys.Options());
  ASSERT_TRUE(client.WaitForDaemon(20s)) << sys.Logs();
  const WatchResult r =
      client.Watch(client.Submit(ScenarioSubmission("bimanual_assembly_geo", {{"execute", false}})), {}, 120s);
  ASSERT_EQ(r.final_status.state, RequestState::kSucceeded) << r.final_status.message << sys.Logs();
  EXPECT_EQ(PlanStats(r)["planner"]["plan_text"], offline);
  const auto& stateful = tamp::StateExternNames();
  std::size_t files = 0, entries = 0;
  for (const auto& f : fs::directory_iterator(sys.dir() / "state" / "externs")) {
    ++files;
    for (const auto& e : json::parse(ReadFile(f.path().string()))) {
      ++entries;
      EXPECT_EQ(std::count(stateful.begin(), stateful.end(), e["proc"].get<std::string>()), 0) << e.dump();
    }
  }
  EXPECT_EQ(files, 1u);
  // Every extern of this domain is stateful: memoised in memory, none on disk.
  EXPECT_GT(PlanStats(r)["planner"]["extern_cache_size"].get<std::size_t>(), 0u);
  EXPECT_EQ(entries, 0u);
}

// Replanning: the simulated driver fails putDown once; the daemon progresses the task
// through the executed prefix, replans, streams the new plan (epoch 1) and the executor
// finishes it at the goal with the hidden world's expectations met.
TEST(TampDaemon, ReplansAfterAFailedActionAndReachesTheGoal) {
  testing::TempDir dir("kaboum-tamp-replan");
  json hidden = json::parse(ReadFile((testing::SourceDir() / "data/demo/bartender_tamp.hidden.json").string()));
  hidden["fail_once"] = {"putDown(robotright,bottle3,dw0)"};
  const fs::path hidden_path = dir.path() / "hidden.json";
  std::ofstream(hidden_path) << hidden.dump();
  System sys(TampSetup(hidden_path.string()));
  Client client(sys.Options());
  ASSERT_TRUE(client.WaitForDaemon(20s)) << sys.Logs();
  const WatchResult r = client.Watch(client.Submit(ScenarioSubmission("bartender")), {}, 120s);
  ASSERT_FALSE(r.timed_out) << sys.Logs();
  ASSERT_EQ(r.final_status.state, RequestState::kSucceeded)
      << r.final_status.reason << ": " << r.final_status.message << "\n" << sys.Logs();
  const json stats = json::parse(r.final_status.stats_json);
  EXPECT_EQ(stats["epoch"], 1) << stats.dump(2);
  EXPECT_GT(stats["planner"]["replanned_from_steps"].get<int>(), 0);
  bool failed_seen = false;
  for (const auto& step : r.step_history) {
    failed_seen = failed_seen || (step.state == protocol::StepState::kFailed &&
                                  step.action == "putDown(robotright,bottle3,dw0)");
  }
  EXPECT_TRUE(failed_seen);
  EXPECT_EQ(r.final_status.message, "goal verified") << r.steps.at("__end__").world_json;
  const json daemon = json::parse(client.Command("stats", nullptr, 10s).body_json);
  EXPECT_EQ(daemon["replans"], 1);
}

// A hidden world for BARTENDER: the scenario's, with `extra` merged in (test hooks of the
// simulated driver and executor, simulated_driver.h).
std::string BartenderHidden(const testing::TempDir& dir, const json& extra) {
  json hidden = json::parse(ReadFile((testing::SourceDir() / "data/demo/bartender_tamp.hidden.json").string()));
  hidden.update(extra);
  const fs::path path = dir.path() / "hidden.json";
  std::ofstream(path) << hidden.dump();
  return path.string();
}

// A scene whose action binding names no domain action ("pickup" for pickUp) is rejected at
// submission, naming the binding's JSON pointer, its line and column, and the action meant.
TEST(TampDaemon, MisspelledBindingIsRejectedAtSubmission) {
  System sys(TampSetup(""));
  Client client(sys.Options());
  ASSERT_TRUE(client.WaitForDaemon(20s)) << sys.Logs();
  Submission sub = ScenarioSubmission("bartender");
  std::string scene = ReadFile((ScenariosDir() / "bartender/scene.json").string());
  const std::size_t at = scene.find("\"pickUp\": {\"motion\"");
  ASSERT_NE(at, std::string::npos);
  scene.replace(at, 8, "\"pickup\"");
  sub.scene_inline = TampSceneDocument("bartender", scene);
  const WatchResult r = client.Watch(client.Submit(sub), {}, 60s);
  ASSERT_EQ(r.final_status.state, RequestState::kRejected) << r.final_status.message << sys.Logs();
  EXPECT_EQ(r.final_status.reason, protocol::reason::kBadScene);
  EXPECT_NE(r.final_status.message.find("/actions/pickup"), std::string::npos) << r.final_status.message;
  EXPECT_NE(r.final_status.message.find("did you mean \"pickUp\"?"), std::string::npos) << r.final_status.message;
  EXPECT_NE(r.final_status.message.find("scene.json:26:5: "), std::string::npos) << r.final_status.message;
}

// A branch whose moving step arrives without its motion (the executor's test hook strips
// putDown's parts) is refused before anything runs: execution_failed, never succeeded.
TEST(TampDaemon, StepWithoutItsMotionEndsExecutionFailed) {
  testing::TempDir dir("kaboum-tamp-lose");
  System sys(TampSetup(BartenderHidden(dir, {{"lose_motion", {"putDown"}}})));
  Client client(sys.Options());
  ASSERT_TRUE(client.WaitForDaemon(20s)) << sys.Logs();
  const WatchResult r = client.Watch(client.Submit(ScenarioSubmission("bartender")), {}, 120s);
  ASSERT_FALSE(r.timed_out) << sys.Logs();
  ASSERT_EQ(r.final_status.state, RequestState::kFailed) << r.final_status.message << sys.Logs();
  EXPECT_EQ(r.final_status.reason, protocol::reason::kExecutionFailed);
  EXPECT_NE(r.final_status.message.find("carries no motion"), std::string::npos) << r.final_status.message;
}

// The simulated gripper loses bottle2 (it slips out when gripped and stays at loc2): every
// step reports success, but the goal checked in the executed world is not met, and the
// status names the unmet goal literal.
TEST(TampDaemon, PartThatSlipsEndsExecutionFailedWithTheUnmetGoal) {
  testing::TempDir dir("kaboum-tamp-slip");
  System sys(TampSetup(BartenderHidden(dir, {{"slip", {"bottle2"}}})));
  Client client(sys.Options());
  ASSERT_TRUE(client.WaitForDaemon(20s)) << sys.Logs();
  const WatchResult r = client.Watch(client.Submit(ScenarioSubmission("bartender")), {}, 120s);
  ASSERT_FALSE(r.timed_out) << sys.Logs();
  ASSERT_EQ(r.final_status.state, RequestState::kFailed) << r.final_status.message << sys.Logs();
  EXPECT_EQ(r.final_status.reason, protocol::reason::kExecutionFailed);
  EXPECT_NE(r.final_status.message.find("unmet: "), std::string::npos) << r.final_status.message;
  EXPECT_NE(r.final_status.message.find("K(extern(includes(dishwasher, getObjectLocation(bottle2))))"), std::string::npos)
      << r.final_status.message;
  const json world = json::parse(r.steps.at("__end__").world_json);
  EXPECT_EQ(world["objects"]["bottle2"]["location"], "loc2") << world.dump(2);
}

// The trajectories of `watch --json` (the daemon's plan result) against the offline replay's
// export (`kaboum scenario run --json` "steps"): one entry per moving step and robot, with
// the same action, robot and joint names, and times and positions equal to 1e-9. The
// offline export has each plan node once; the daemon's tree numbers a node reached again
// "n<index>_<visit>", and its first visit "n<index>" is the offline one.
void ExpectSameTrajectories(const json& daemon, const json& offline) {
  ASSERT_TRUE(daemon.is_array()) << daemon.dump().substr(0, 300);
  ASSERT_FALSE(offline.empty());
  std::map<std::pair<std::string, std::string>, const json*> by_step;
  for (const json& d : daemon)
    if (d["node"].get<std::string>().find('_') == std::string::npos)
      by_step[{d["node"].get<std::string>(), d["robot"].get<std::string>()}] = &d;
  EXPECT_EQ(by_step.size(), offline.size());
  for (const json& o : offline) {
    const std::string node = "n" + std::to_string(o["node"].get<std::size_t>());
    SCOPED_TRACE(node + " " + o["action"].get<std::string>() + " " + o["robot"].get<std::string>());
    const auto it = by_step.find({node, o["robot"].get<std::string>()});
    ASSERT_NE(it, by_step.end());
    const json& d = *it->second;
    EXPECT_EQ(d["action"], o["action"]);
    EXPECT_EQ(d["joints"], o["joints"]);
    EXPECT_FALSE(o["joints"].empty());
    ASSERT_EQ(d["times"].size(), o["times"].size());
    ASSERT_EQ(d["positions"].size(), o["positions"].size());
    ASSERT_GE(o["times"].size(), 2u);
    for (std::size_t k = 0; k < o["times"].size(); ++k) {
      EXPECT_NEAR(d["times"][k].get<double>(), o["times"][k].get<double>(), 1e-9) << k;
      ASSERT_EQ(d["positions"][k].size(), o["joints"].size()) << k;
      for (std::size_t j = 0; j < o["joints"].size(); ++j)
        EXPECT_NEAR(d["positions"][k][j].get<double>(), o["positions"][k][j].get<double>(), 1e-9)
            << k << " " << j;
    }
    EXPECT_GT(o["times"].back().get<double>(), 0.0);
  }
}

// `watch --json` and `kaboum submit --watch --json` of a TAMP request (BARTENDER, planning
// only) carry each step's robot, joint names, times and positions, as the offline replay's
// export gives them (the same action-semantics core's motions, timed alike).
TEST(TampDaemon, WatchJsonCarriesEachStepsJointTrajectoryAsOffline) {
  const tamp::ScenarioReport report = tamp::RunScenario(ScenariosDir() / "bartender");
  ASSERT_TRUE(report.validated) << report.replay.error << report.validation_error;
  const json offline = json::parse(tamp::ScenarioReportToJson(report))["steps"];

  System sys(TampSetup(""));
  Client client(sys.Options());
  ASSERT_TRUE(client.WaitForDaemon(20s)) << sys.Logs();
  const WatchResult r =
      client.Watch(client.Submit(ScenarioSubmission("bartender", {{"execute", false}})), {}, 120s);
  ASSERT_EQ(r.final_status.state, RequestState::kSucceeded) << r.final_status.message << sys.Logs();
  const json watched = WatchResultToJson(r);
  ASSERT_TRUE(watched.contains("trajectories")) << watched.dump().substr(0, 500);
  ExpectSameTrajectories(watched["trajectories"], offline);
  EXPECT_FALSE(watched["plan"].dump().find("\"trajectories\"") != std::string::npos)
      << "the printed plan keeps its trajectories";

  // The CLI process: its JSON is the same document.
  testing::TempDir tmp("kaboum-tamp-json");
  const fs::path log = tmp.path() / "submit.log";
  const fs::path dir = ScenariosDir() / "bartender";
  ChildProcess submit({(testing::BinaryDir() / "client/kaboum").string(), "submit",
                       (dir / "domain.kab").string(), (dir / "problem.kab").string(),
                       (dir / "scene.json").string(), "--no-execute", "--watch", "--json",
                       "--timeout", "120"},
                      sys.Env(), log.string());
  ASSERT_TRUE(submit.Wait(150s).has_value()) << ReadFile(log.string()) << sys.Logs();
  const std::string text = ReadFile(log.string());
  const json cli = json::parse(text.substr(text.find('{'), text.rfind('}') - text.find('{') + 1));
  ExpectSameTrajectories(cli["trajectories"], offline);
}

}  // namespace
}  // namespace kaboum::client
