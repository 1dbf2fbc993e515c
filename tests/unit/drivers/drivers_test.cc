#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "kaboum/common/error.h"
#include "kaboum/drivers/executor_service.h"
#include "kaboum/drivers/plan_follower.h"
#include "kaboum/drivers/simulated_driver.h"
#include "kaboum/drivers/trajectory.h"
#include "kaboum/protocol/plan_tree.h"
#include "kaboum/testing/data.h"

namespace kaboum::drivers {
namespace {

using nlohmann::json;

json World() {
  return json::parse(R"J({
    "robots": {"left": {"joints": [0, 0], "max_velocity": [1, 1], "max_acceleration": [2, 2],
                        "configs": {"loc0": [0.5, 0.2], "dw": [1.0, -0.3]}}},
    "locations": {"loc0": [0.5, 0.0, 0.8], "dw": [0.0, 1.0, 0.8]},
    "objects": {"b0": "loc0"},
    "regions": {"dishwasher": {"min": [-0.2, 0.8, 0.0], "max": [0.2, 1.2, 1.5]}},
    "sensors": {"isHeavy": {"weight_above": 0.1}}})J");
}
json Hidden() {
  return json::parse(R"J({"facts": {"isEmpty(b0)": true}, "weights": {"b0": 0.3}})J");
}
json Templates() {
  return json::parse(R"J({
    "pickUp": {"robot": "$2", "move_to": "$3", "grip": "close", "object": "$1"},
    "putDown": {"robot": "$2", "move_to": "$3", "grip": "open", "object": "$1"},
    "senseIfEmpty": {"sense": "isEmpty($1)"}})J");
}

// Property: random quintic trajectories start and end at their waypoints and respect the
// velocity/acceleration limits (checked by finite differences of Position, an independent
// oracle for the analytic derivatives).
TEST(QuinticTrajectory, RespectsLimitsAndHitsWaypoints) {
  std::mt19937 rng(1234);
  std::uniform_real_distribution<double> q(-3.0, 3.0), lim(0.2, 3.0);
  for (int trial = 0; trial < 40; ++trial) {
    const std::size_t n = 1 + rng() % 6;
    JointLimits limits;
    for (std::size_t j = 0; j < n; ++j) {
      limits.max_velocity.push_back(lim(rng));
      limits.max_acceleration.push_back(lim(rng));
    }
    std::vector<std::vector<double>> wps(2 + rng() % 3, std::vector<double>(n));
    for (auto& w : wps)
      for (auto& v : w) v = q(rng);
    const auto traj = QuinticTrajectory::Plan(wps, limits);
    for (std::size_t j = 0; j < n; ++j) {
      EXPECT_NEAR(traj.Position(0.0)[j], wps.front()[j], 1e-12);
      EXPECT_NEAR(traj.Position(traj.duration())[j], wps.back()[j], 1e-9);
    }
    const double h = traj.duration() / 4000.0;
    for (double t = h; t < traj.duration() - h; t += 7 * h) {
      const auto p0 = traj.Position(t - h), p1 = traj.Position(t), p2 = traj.Position(t + h);
      const auto v = traj.Velocity(t);
      for (std::size_t j = 0; j < n; ++j) {
        const double fd_v = (p2[j] - p0[j]) / (2 * h);
        const double fd_a = (p2[j] - 2 * p1[j] + p0[j]) / (h * h);
        EXPECT_LE(std::abs(fd_v), limits.max_velocity[j] * 1.001 + 1e-9);
        EXPECT_LE(std::abs(fd_a), limits.max_acceleration[j] * 1.01 + 1e-6);
        EXPECT_NEAR(v[j], fd_v, 1e-3 * (1 + std::abs(fd_v)));
      }
    }
  }
}

// Bad trajectory input throws InvalidArgument naming the problem.
TEST(QuinticTrajectory, RejectsBadInput) {
  EXPECT_THROW(QuinticTrajectory::Plan({}, {}), InvalidArgument);
  EXPECT_THROW(QuinticTrajectory::Plan({{0.0}, {1.0, 2.0}}, {{1.0}, {1.0}}), InvalidArgument);
  EXPECT_THROW(QuinticTrajectory::Plan({{0.0}}, {{0.0}, {1.0}}), InvalidArgument);
  EXPECT_THROW(QuinticTrajectory::Plan({{NAN}}, {{1.0}, {1.0}}), InvalidArgument);
}

// A grasped object moves with the hand and stays where it is released.
TEST(SimulatedDriver, GraspedObjectMovesWithTheHand) {
  SimulatedDriver sim(World(), Hidden(), {0.0, 100.0});
  ASSERT_TRUE(sim.Start().has_value());
  const auto limits = sim.Limits("left");
  auto go = [&](const std::string& loc) {
    const auto traj = QuinticTrajectory::Plan(
        {sim.ReadState().joints["left"], *sim.ConfigAt("left", loc)}, limits);
    return sim.ExecuteTrajectory("left", traj, loc, nullptr, nullptr);
  };
  EXPECT_FALSE(sim.Gripper("left", true, "b0").has_value());  // not at loc0 yet
  ASSERT_TRUE(go("loc0").has_value());
  EXPECT_EQ(sim.ReadState().joints["left"], (std::vector<double>{0.5, 0.2}));
  ASSERT_TRUE(sim.Gripper("left", true, "b0").has_value());
  ASSERT_TRUE(go("dw").has_value());
  EXPECT_NEAR(sim.ReadState().objects["b0"][1], 1.0, 1e-9);
  ASSERT_TRUE(sim.Gripper("left", false, "b0").has_value());
  const json world = sim.WorldJson();
  EXPECT_EQ(world["regions"]["dishwasher"], json::array({"b0"}));
  EXPECT_EQ(world["objects"]["b0"]["location"], "dw");
}

// A hidden world's "slip" object is lost by the gripper: closing on it and opening later
// both succeed, but it stays where it lay; an unknown name is refused.
TEST(SimulatedDriver, SlippingObjectStaysWhereItLay) {
  json hidden = Hidden();
  hidden["slip"] = {"b0"};
  SimulatedDriver sim(World(), hidden, {0.0, 100.0});
  ASSERT_TRUE(sim.Start().has_value());
  const auto limits = sim.Limits("left");
  auto go = [&](const std::string& loc) {
    const auto traj = QuinticTrajectory::Plan(
        {sim.ReadState().joints["left"], *sim.ConfigAt("left", loc)}, limits);
    return sim.ExecuteTrajectory("left", traj, loc, nullptr, nullptr);
  };
  ASSERT_TRUE(go("loc0").has_value());
  ASSERT_TRUE(sim.Gripper("left", true, "b0").has_value());
  ASSERT_TRUE(go("dw").has_value());
  ASSERT_TRUE(sim.Gripper("left", false, "b0").has_value());
  const json world = sim.WorldJson();
  EXPECT_EQ(world["objects"]["b0"]["location"], "loc0");
  EXPECT_EQ(world["regions"]["dishwasher"], json::array());
  hidden["slip"] = {"b9"};
  EXPECT_THROW(SimulatedDriver(World(), hidden, {0.0, 100.0}), InvalidArgument);
}

// Sensing answers come from the hidden world: direct facts and weight thresholds.
TEST(SimulatedDriver, SensesFromTheHiddenWorld) {
  SimulatedDriver sim(World(), Hidden(), {0.0, 100.0});
  EXPECT_TRUE(sim.Sense("isEmpty(b0)")->value);
  EXPECT_TRUE(sim.Sense("isHeavy(b0)")->value);
  EXPECT_FALSE(sim.Sense("isEmpty(b9)").has_value());
}

// A stop request aborts a running motion and the driver reports the failure.
TEST(SimulatedDriver, StopAbortsMotion) {
  SimulatedDriver sim(World(), Hidden(), {0.0, 100.0});
  sim.Start();
  const auto traj = QuinticTrajectory::Plan({{0, 0}, {0.5, 0.2}}, sim.Limits("left"));
  int ticks = 0;
  const auto res =
      sim.ExecuteTrajectory("left", traj, "loc0", nullptr, [&] { return ++ticks > 3; });
  EXPECT_FALSE(res.has_value());
  EXPECT_LT(sim.ReadState().joints["left"][0], 0.5);
}

// Malformed worlds are rejected with the offending key named.
TEST(SimulatedDriver, RejectsMalformedWorld) {
  json w = World();
  w["objects"]["b1"] = "nowhere";
  EXPECT_THROW(SimulatedDriver(w, Hidden()), InvalidArgument);
  json w2 = World();
  w2["locations"]["loc0"] = {1, 2};
  EXPECT_THROW(SimulatedDriver(w2, Hidden()), InvalidArgument);
}

// The follower runs a two-branch plan: sensing selects the branch, the world ends right.
TEST(PlanFollower, FollowsSensingBranches) {
  const json tree =
      json::parse(R"J({"id":"n0","kind":"action","action":"pickUp","args":["b0","left","loc0"],
    "next":{"id":"n1","kind":"sense","action":"senseIfEmpty","args":["b0"],
      "branches":{"true":{"id":"n2","kind":"action","action":"putDown","args":["b0","left","dw"],
                          "next":{"id":"n3","kind":"goal"}},
                  "false":{"id":"n4","kind":"action","action":"putDown","args":["b0","left","loc0"],
                          "next":{"id":"n5","kind":"goal"}}}}})J");
  const auto branches = protocol::SplitIntoBranches(tree);
  SimulatedDriver sim(World(), Hidden(), {0.0, 100.0});
  sim.Start();
  PlanFollower follower(sim, Templates());
  std::vector<StepReport> reports;
  auto report = [&](const StepReport& r) { reports.push_back(r); };
  auto out = follower.RunBranch(branches[0], report, nullptr);
  ASSERT_EQ(out.kind, BranchOutcome::Kind::kSensed);
  EXPECT_EQ(out.node_id, "n1");
  EXPECT_TRUE(out.sensed);
  const std::uint32_t next = branches[0]["sense"]["outcomes"]["true"];
  out = follower.RunBranch(branches[next], report, nullptr);
  EXPECT_EQ(out.kind, BranchOutcome::Kind::kGoal);
  EXPECT_EQ(sim.WorldJson()["regions"]["dishwasher"], json::array({"b0"}));
  std::set<std::string> succeeded;
  for (const auto& r : reports)
    if (r.state == protocol::StepState::kSucceeded) succeeded.insert(r.node_id);
  EXPECT_EQ(succeeded, (std::set<std::string>{"n0", "n1", "n2"}));
}

// A step listed as failing in the hidden world fails and names itself.
TEST(PlanFollower, ReportsInjectedFailures) {
  json hidden = Hidden();
  hidden["fail"] = {"pickUp(b0,left,loc0)"};
  SimulatedDriver sim(World(), hidden, {0.0, 100.0});
  sim.Start();
  PlanFollower follower(sim, Templates());
  const json branch = {
      {"branch_id", 0},
      {"steps", {{{"node", "n0"}, {"action", "pickUp"}, {"args", {"b0", "left", "loc0"}}}}},
      {"sense", nullptr}};
  const auto out = follower.RunBranch(
      branch, [](const StepReport&) {}, nullptr);
  EXPECT_EQ(out.kind, BranchOutcome::Kind::kFailed);
  EXPECT_EQ(out.node_id, "n0");
  EXPECT_NE(out.message.find("fails"), std::string::npos);
}

// A step listed under fail_once fails the first time and succeeds when run again.
TEST(PlanFollower, FailOnceStepSucceedsTheSecondTime) {
  json hidden = Hidden();
  hidden["fail_once"] = {"pickUp(b0,left,loc0)"};
  SimulatedDriver sim(World(), hidden, {0.0, 100.0});
  sim.Start();
  PlanFollower follower(sim, Templates());
  const json branch = {
      {"branch_id", 0},
      {"steps", {{{"node", "n0"}, {"action", "pickUp"}, {"args", {"b0", "left", "loc0"}}}}},
      {"sense", nullptr}};
  EXPECT_EQ(follower
                .RunBranch(
                    branch, [](const StepReport&) {}, nullptr)
                .kind,
            BranchOutcome::Kind::kFailed);
  EXPECT_EQ(follower
                .RunBranch(
                    branch, [](const StepReport&) {}, nullptr)
                .kind,
            BranchOutcome::Kind::kGoal);
}

// A step's own parts (the daemon's motion) replace the template's: the robot moves along
// each part's joint path, grips at its location, and ends at the last waypoint.
TEST(PlanFollower, RunsTheStepsOwnMotionParts) {
  SimulatedDriver sim(World(), Hidden(), {0.0, 100.0});
  sim.Start();
  PlanFollower follower(sim, Templates());
  const json parts = json::parse(R"J([
    {"robot": "left", "path": [[0.2, 0.1], [0.5, 0.2]], "move_to": "loc0", "grip": "close", "object": "b0"},
    {"robot": "left", "path": [[0.7, 0.0], [1.0, -0.3]], "move_to": "dw", "grip": "open", "object": "b0"}])J");
  json branch = {{"branch_id", 0},
                 {"steps", {{{"node", "n0"}, {"action", "moveIt"}, {"args", {"b0"}}}}},
                 {"sense", nullptr}};
  branch["steps"][0]["parts"] = parts;
  const auto out = follower.RunBranch(
      branch, [](const StepReport&) {}, nullptr);
  ASSERT_EQ(out.kind, BranchOutcome::Kind::kGoal) << out.message;
  const json world = sim.WorldJson();
  EXPECT_EQ(world["robots"]["left"]["joints"], json::array({1.0, -0.3}));
  EXPECT_EQ(world["objects"]["b0"]["location"], "dw");
  EXPECT_EQ(world["regions"]["dishwasher"], json::array({"b0"}));
}

// A step marked as moving that arrives without its parts refuses the whole branch before
// anything runs (the robot stays home, the step is reported failed).
TEST(PlanFollower, RefusesAMovingStepWithoutItsMotion) {
  SimulatedDriver sim(World(), Hidden(), {0.0, 100.0});
  sim.Start();
  PlanFollower follower(sim, Templates());
  json branch = {
      {"branch_id", 0},
      {"steps",
       {{{"node", "n0"}, {"action", "pickUp"}, {"args", {"b0", "left", "loc0"}}},
        {{"node", "n1"}, {"action", "putDown"}, {"args", {"b0", "left", "dw"}}, {"moves", true}}}},
      {"sense", nullptr}};
  std::vector<StepReport> reports;
  const auto out = follower.RunBranch(
      branch, [&](const StepReport& r) { reports.push_back(r); }, nullptr);
  ASSERT_EQ(out.kind, BranchOutcome::Kind::kRefused) << out.message;
  EXPECT_EQ(out.node_id, "n1");
  EXPECT_NE(out.message.find("carries no motion"), std::string::npos) << out.message;
  ASSERT_EQ(reports.size(), 1u);
  EXPECT_EQ(reports[0].state, protocol::StepState::kFailed);
  EXPECT_EQ(sim.WorldJson()["robots"]["left"]["joints"], json::array({0, 0}));
}

// Parts with "from" run only from where they were certified to start; "at" defines a new
// location (a handover pose) before moving there; a robot gripping an object another robot
// holds at the same location takes it over (a handover), the giver's hand is then empty.
TEST(PlanFollower, CertifiedPartsCheckTheirStartDefineLocationsAndHandOver) {
  json world = World();
  world["robots"]["right"] = {
      {"joints", {0, 0}}, {"max_velocity", {1, 1}}, {"max_acceleration", {2, 2}}};
  SimulatedDriver sim(world, Hidden(), {0.0, 100.0});
  sim.Start();
  PlanFollower follower(sim, Templates());
  auto run = [&](const json& parts) {
    json branch = {{"branch_id", 0},
                   {"steps", {{{"node", "n0"}, {"action", "moveIt"}, {"args", {"b0"}}}}},
                   {"sense", nullptr}};
    branch["steps"][0]["parts"] = parts;
    return follower.RunBranch(
        branch, [](const StepReport&) {}, nullptr);
  };
  // Starts 0.1 rad away from the robot: refused, nothing moved.
  auto out = run(json::parse(
      R"J([{"robot": "left", "from": [0.1, 0], "path": [[0.5, 0.2]], "move_to": "loc0"}])J"));
  EXPECT_EQ(out.kind, BranchOutcome::Kind::kFailed);
  EXPECT_NE(out.message.find("does not start here"), std::string::npos) << out.message;
  EXPECT_EQ(sim.WorldJson()["robots"]["left"]["joints"], json::array({0.0, 0.0}));
  // left picks b0 and presents it at a new location; right comes there and takes it over.
  out = run(json::parse(R"J([
    {"robot": "left", "from": [0, 0], "path": [[0.5, 0.2]], "move_to": "loc0", "grip": "close", "object": "b0"},
    {"robot": "left", "from": [0.5, 0.2], "path": [[0.3, 0.3]], "move_to": "b0@handover", "at": [0.2, 0.5, 1.0]},
    {"robot": "right", "from": [0, 0], "path": [[-0.3, 0.3]], "move_to": "b0@handover"},
    {"robot": "right", "grip": "close", "object": "b0"},
    {"robot": "left", "from": [0.3, 0.3], "path": [[0, 0]]},
    {"robot": "right", "from": [-0.3, 0.3], "path": [[-0.1, 0.1]], "move_to": "dw", "grip": "open", "object": "b0"}])J"));
  ASSERT_EQ(out.kind, BranchOutcome::Kind::kGoal) << out.message;
  const json w = sim.WorldJson();
  EXPECT_EQ(w["objects"]["b0"]["location"], "dw");
  EXPECT_EQ(w["robots"]["left"]["holding"], "");
  EXPECT_EQ(w["robots"]["right"]["joints"], json::array({-0.1, 0.1}));
  // Taking over from a robot at another location is refused.
  out = run(json::parse(R"J([
    {"robot": "left", "path": [[1.0, -0.3]], "move_to": "dw", "grip": "close", "object": "b0"},
    {"robot": "right", "path": [[0, 0]], "move_to": "loc0"},
    {"robot": "right", "grip": "close", "object": "b0"}])J"));
  EXPECT_EQ(out.kind, BranchOutcome::Kind::kFailed);
  EXPECT_NE(out.message.find("held by left"), std::string::npos) << out.message;
}

// A part released with "assemble_into" moves with its parent from then on: a bearing put
// into a pipe, the pipe put onto a tree part, then the tree carried to the dishwasher — the
// final world has each part at its parent's position plus its assembly offset (nested), in
// the region; an assembled part cannot be gripped, and bad assemblies (unknown parent, a
// cycle, no gripper opening, a malformed offset) fail the step without changing the world.
TEST(PlanFollower, AssembledPartsMoveWithTheirParent) {
  json world = World();
  world["locations"]["t0"] = {0.3, -0.4, 0.7};
  world["locations"]["p0"] = {0.6, -0.2, 0.7};
  world["locations"]["s0"] = {0.1, 0.3, 0.9};
  world["objects"] = {{"tree", "t0"}, {"pipe", "p0"}, {"bearing", "s0"}};
  SimulatedDriver sim(world, Hidden(), {0.0, 100.0});
  sim.Start();
  PlanFollower follower(sim, Templates());
  auto run = [&](const json& parts) {
    json branch = {{"branch_id", 0},
                   {"steps", {{{"node", "n0"}, {"action", "moveIt"}, {"args", json::array()}}}},
                   {"sense", nullptr}};
    branch["steps"][0]["parts"] = parts;
    return follower.RunBranch(
        branch, [](const StepReport&) {}, nullptr);
  };
  // The bearing into the pipe (0.04 above its origin), the pipe onto the tree (0.1 above).
  auto out = run(json::parse(R"J([
    {"robot": "left", "path": [[0.1, 0.1]], "move_to": "s0", "grip": "close", "object": "bearing"},
    {"robot": "left", "path": [[0.2, 0.1]], "move_to": "bearing@pipe", "at": [0.6, -0.2, 0.74], "grip": "open",
     "object": "bearing", "assemble_into": "pipe", "assembled_offset": [0, 0, 0.04]},
    {"robot": "left", "path": [[0.3, 0.1]], "move_to": "p0", "grip": "close", "object": "pipe"},
    {"robot": "left", "path": [[0.4, 0.1]], "move_to": "pipe@tree", "at": [0.3, -0.4, 0.8], "grip": "open",
     "object": "pipe", "assemble_into": "tree", "assembled_offset": [0, 0, 0.1]}])J"));
  ASSERT_EQ(out.kind, BranchOutcome::Kind::kGoal) << out.message;
  auto position = [&](const std::string& o) {
    return sim.WorldJson()["objects"][o]["position"].get<std::vector<double>>();
  };
  auto expect_at = [&](const std::string& o, std::vector<double> p) {
    const auto q = position(o);
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(q[static_cast<std::size_t>(k)], p[static_cast<std::size_t>(k)], 1e-12)
          << o << " " << k;
  };
  expect_at("pipe", {0.3, -0.4, 0.8});
  expect_at("bearing", {0.3, -0.4, 0.84});  // carried with the pipe
  EXPECT_EQ(sim.WorldJson()["objects"]["bearing"]["assembled_into"], "pipe");
  // Parts cannot be gripped; a cycle, an unknown parent, a malformed offset and
  // assemble_into without opening the gripper are refused.
  out = run(json::parse(
      R"J([{"robot": "left", "path": [[0.5, 0.1]], "move_to": "pipe@tree", "grip": "close", "object": "pipe"}])J"));
  EXPECT_EQ(out.kind, BranchOutcome::Kind::kFailed);
  EXPECT_NE(out.message.find("pipe is assembled into tree"), std::string::npos) << out.message;
  EXPECT_FALSE(sim.Assemble("tree", "bearing", {0, 0, 0}).has_value());  // the tree's own part
  EXPECT_FALSE(sim.Assemble("tree", "nothing", {0, 0, 0}).has_value());
  EXPECT_FALSE(sim.Assemble("bearing", "tree", {0, 0, 0}).has_value());  // already assembled
  EXPECT_FALSE(sim.Assemble("tree", "pipe", {0, std::nan(""), 0}).has_value());
  out = run(json::parse(
      R"J([{"robot": "left", "path": [[0.5, 0.2]], "move_to": "t0", "assemble_into": "pipe", "assembled_offset": [0, 0, 0]}])J"));
  EXPECT_EQ(out.kind, BranchOutcome::Kind::kFailed);
  EXPECT_NE(out.message.find("does not open the gripper"), std::string::npos) << out.message;
  // The tree, carrying the pipe and the bearing, to the dishwasher.
  out = run(json::parse(R"J([
    {"robot": "left", "path": [[0.6, 0.1]], "move_to": "t0", "grip": "close", "object": "tree"},
    {"robot": "left", "path": [[1.0, -0.3]], "move_to": "dw", "grip": "open", "object": "tree"}])J"));
  ASSERT_EQ(out.kind, BranchOutcome::Kind::kGoal) << out.message;
  expect_at("tree", {0.0, 1.0, 0.8});
  expect_at("pipe", {0.0, 1.0, 0.9});
  expect_at("bearing", {0.0, 1.0, 0.94});
  const json w = sim.WorldJson();
  EXPECT_EQ(w["regions"]["dishwasher"], json::parse(R"(["bearing", "pipe", "tree"])")) << w.dump();
  EXPECT_EQ(w["objects"]["pipe"]["assembled_into"], "tree");
  EXPECT_EQ(w["objects"]["tree"]["assembled_into"], "");
  out = run(json::parse(
      R"J([{"robot": "left", "path": [[1.0, -0.2]], "move_to": "dw", "grip": "close", "object": "tree"},
    {"robot": "left", "path": [[1.0, -0.1]], "move_to": "dw", "grip": "open", "object": "tree", "assemble_into": "pipe",
     "assembled_offset": [0, 0]}])J"));
  EXPECT_EQ(out.kind, BranchOutcome::Kind::kFailed);
  EXPECT_NE(out.message.find("assembled_offset"), std::string::npos) << out.message;
}

// The execution journal: started-but-unfinished requests are reported interrupted, finished
// ones in order; a damaged line (not JSON, or JSON of the wrong shape, e.g. a number as
// request id) is skipped with file:line and the expected record; a torn last line silently.
TEST(ExecutionJournal, ReportsDamagedLinesAndSkipsTornLastLine) {
  testing::TempDir dir("kaboum-exec-journal");
  const std::string path = (dir.path() / "executions.jsonl").string();
  std::ofstream(path) << R"({"op": "started", "client_id": "c", "request_id": "r1"})"
                      << "\n"
                      << R"({"client_id": "c", "request_id": "r1", "ok": true, "world": {}})"
                      << "\n"
                      << R"({"op": "started", "client_id": "c", "request_id": 7})"
                      << "\n"
                      << "garbage\n"
                      << R"({"op": "started", "client_id": "c", "request_id": "r2"})"
                      << "\n"
                      << R"({"client_id": "c", "requ)";
  const ExecutionJournal j = ReadExecutionJournal(path);
  ASSERT_EQ(j.finished.size(), 1u);
  EXPECT_EQ(j.finished[0].second, "r1");
  ASSERT_EQ(j.interrupted.size(), 1u);
  EXPECT_EQ(j.interrupted[0].second, "r2");
  ASSERT_EQ(j.problems.size(), 2u);
  EXPECT_NE(j.problems[0].find(path + ":3: expected {\"op\": \"started\""), std::string::npos)
      << j.problems[0];
  EXPECT_NE(j.problems[1].find(path + ":4: not JSON"), std::string::npos) << j.problems[1];
  EXPECT_TRUE(ReadExecutionJournal((dir.path() / "missing.jsonl").string()).finished.empty());
}

}  // namespace
}  // namespace kaboum::drivers
