// One action-semantics core for the three users of an action's meaning: the generic externs
// (robot choice), the offline replay (tamp::ReplayPlan, or the state map's transitions for a
// stateful domain) and the daemon's driver parts (tamp::MotionsForPlan /
// StateMotionsForPlan on the protocol tree the daemon sends). On every scenario folder's
// plan they give the same robot and the same motions (every joint to 1e-12).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "kaboum/planner/planner.h"
#include "kaboum/server/knowledge_backend.h"
#include "kaboum/tamp/driver_parts.h"
#include "kaboum/tamp/externs.h"
#include "kaboum/tamp/scenario.h"
#include "kaboum/testing/data.h"

namespace kaboum::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Segment = std::pair<std::vector<double>, std::vector<double>>;
using Segments = std::map<std::string, std::vector<Segment>>;  // per robot, in order

fs::path Scenarios() { return fs::weakly_canonical(testing::SourceDir() / "scenarios"); }

std::string Read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<double> Joints(const Eigen::VectorXd& q) { return {q.data(), q.data() + q.size()}; }

void AddMotion(const tamp::World& world, const tamp::Motion& m, Segments* out) {
  auto& segments = (*out)[world.scene().robots[static_cast<std::size_t>(m.robot)].name];
  for (std::size_t i = 0; i + 1 < m.waypoints.size(); ++i)
    segments.emplace_back(Joints(m.waypoints[i]), Joints(m.waypoints[i + 1]));
}

Segments PartSegments(const json& parts) {
  Segments out;
  for (const auto& part : parts) {
    if (!part.contains("path")) continue;
    auto& segments = out[part["robot"].get<std::string>()];
    std::vector<double> at = part["from"].get<std::vector<double>>();
    for (const auto& q : part["path"]) {
      segments.emplace_back(at, q.get<std::vector<double>>());
      at = q.get<std::vector<double>>();
    }
  }
  return out;
}

// The parts of plan node `index`: id "n<index>", or its first visit "n<index>_<k>".
const json* PartsOf(const json& motions, std::size_t index) {
  std::string id = "n";  // (not "n" + to_string: GCC 12's -Wrestrict false positive)
  id += std::to_string(index);
  if (motions.contains(id)) return &motions[id];
  id += '_';
  for (const auto& [key, parts] : motions.items())
    if (key.rfind(id, 0) == 0) return &parts;
  return nullptr;
}

::testing::AssertionResult Same(const Segments& a, const Segments& b) {
  if (a.size() != b.size()) return ::testing::AssertionFailure() << a.size() << " vs " << b.size() << " robots";
  for (const auto& [robot, sa] : a) {
    const auto it = b.find(robot);
    if (it == b.end()) return ::testing::AssertionFailure() << "robot " << robot << " moves in one only";
    const auto& sb = it->second;
    if (sa.size() != sb.size())
      return ::testing::AssertionFailure() << robot << ": " << sa.size() << " vs " << sb.size() << " segments";
    for (std::size_t i = 0; i < sa.size(); ++i)
      for (int end = 0; end < 2; ++end) {
        const auto& qa = end ? sa[i].second : sa[i].first;
        const auto& qb = end ? sb[i].second : sb[i].first;
        if (qa.size() != qb.size()) return ::testing::AssertionFailure() << robot << " segment " << i << ": joint count";
        for (std::size_t j = 0; j < qa.size(); ++j)
          if (std::abs(qa[j] - qb[j]) > 1e-12)
            return ::testing::AssertionFailure() << robot << " segment " << i << " joint " << j << ": " << qa[j]
                                                 << " vs " << qb[j];
      }
  }
  return ::testing::AssertionSuccess();
}

TEST(ActionMotionsCore, ExternsReplayAndDaemonPartsAgreeOnEveryScenario) {
  std::size_t scenarios = 0;
  for (const auto& entry : fs::directory_iterator(Scenarios())) {
    const fs::path& dir = entry.path();
    if (!fs::exists(dir / "scene.json") || !fs::exists(dir / "domain.kab")) continue;
    SCOPED_TRACE(dir.filename().string());
    ++scenarios;
    auto world = std::make_shared<const tamp::World>(tamp::LoadScene(dir / "scene.json"));
    planner::Task task = planner::ParseTask(Read(dir / "domain.kab"), (dir / "domain.kab").string(),
                                            Read(dir / "problem.kab"), (dir / "problem.kab").string());
    planner::ExternRegistry registry;
    const auto states = tamp::RegisterGenericExterns(registry, world);
    const planner::PlanResult planned = planner::Plan(task, registry);
    ASSERT_EQ(planned.status, planner::PlanStatus::kSolved);
    const json tree = PlanTreeToProtocol(planned.plan);
    std::size_t compared = 0;
    if (tamp::UsesStateExterns(task)) {
      // The state map's transitions are what the replay checks and the parts run.
      planner::ValidateOptions options;
      options.trace_terms = {tamp::StateSymbolFunction(task)};
      const auto trace = planner::ValidatePlan(task, planned.plan, registry, options).trace;
      ASSERT_TRUE(tamp::ReplayStatePlan(*world, *states, task, planned.plan, registry).valid);
      const json motions = tamp::StateMotionsForPlan(*world, *states, tree, trace);
      EXPECT_TRUE(tamp::MissingMotions(*world, tree, motions, &trace).empty());
      for (std::size_t i = 0; i < trace.size(); ++i) {
        if (!trace[i].visited || trace[i].before.front() == trace[i].after.front()) continue;
        const auto transition = states->FindTransition(trace[i].before.front(), trace[i].after.front());
        ASSERT_TRUE(transition.has_value()) << i;
        Segments replayed;
        for (const auto& step : transition->steps) AddMotion(*world, step.motion, &replayed);
        const json* parts = PartsOf(motions, i);
        ASSERT_NE(parts, nullptr) << "node " << i << " has no parts";
        EXPECT_TRUE(Same(replayed, PartSegments(*parts))) << "node " << i << " " << transition->call;
        ++compared;
      }
    } else {
      std::vector<tamp::ReplayedAction> record;
      const tamp::ReplayResult replay = tamp::ReplayPlan(*world, task, planned.plan, &record);
      ASSERT_TRUE(replay.valid) << replay.error;
      const json motions = tamp::MotionsForPlan(*world, tree);
      EXPECT_TRUE(tamp::MissingMotions(*world, tree, motions).empty());
      for (const auto& r : record) {
        const planner::PlanNode& node = planned.plan.nodes[r.node];
        Segments replayed;
        for (const auto& m : r.motions) AddMotion(*world, m, &replayed);
        const json* parts = PartsOf(motions, r.node);
        ASSERT_NE(parts, nullptr) << node.ActionText() << " has no parts";
        EXPECT_TRUE(Same(replayed, PartSegments(*parts))) << node.ActionText();
        // The externs' robot choice: the chosen robot can pick the object where the scene
        // puts it (isReachable), no robot before it can, when the binding leaves the choice.
        const tamp::ActionBindingSpec* b = world->scene().FindAction(node.action);
        ASSERT_NE(b, nullptr);
        const std::string& object = node.arguments[static_cast<std::size_t>(b->object_arg)];
        if (b->robot_arg < 0 && b->motion == tamp::ActionBindingSpec::Motion::kPick && r.robot >= 0 &&
            world->scene().FindObject(object)) {
          for (int robot = 0; robot <= r.robot; ++robot) {
            const std::vector<std::string> args = {world->scene().robots[static_cast<std::size_t>(robot)].name, object};
            EXPECT_EQ(registry.Call("isReachable", args, false).truth, robot == r.robot) << node.ActionText() << " robot " << robot;
          }
        }
        ++compared;
      }
    }
    EXPECT_GT(compared, 0u);
  }
  EXPECT_GE(scenarios, 5u);
}

}  // namespace
}  // namespace kaboum::server
