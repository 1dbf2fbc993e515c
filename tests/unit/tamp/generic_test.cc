#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "kaboum/tamp/externs.h"
#include "kaboum/tamp/picture.h"
#include "kaboum/tamp/scenario.h"
#include "kaboum/testing/data.h"

namespace kaboum::tamp {
namespace {

using ::testing::HasSubstr;

std::filesystem::path Dir(const std::string& name) { return testing::SourceDir() / "scenarios" / name; }

std::string Read(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every scenario folder loads (domain, problem, scene) and each extern its domain declares
// is bound by the generic registry alone: there is no scenario-specific C++.
TEST(GenericTest, EveryScenarioLoadsWithOnlyTheGenericRegistry) {
  int scenarios = 0;
  for (const auto& entry : std::filesystem::directory_iterator(testing::SourceDir() / "scenarios")) {
    if (!std::filesystem::exists(entry.path() / "domain.kab")) continue;
    ++scenarios;
    SCOPED_TRACE(entry.path().string());
    const planner::Task task =
        planner::ParseTask(Read(entry.path() / "domain.kab"), "domain.kab",
                           Read(entry.path() / "problem.kab"), "problem.kab");
    auto world = std::make_shared<const World>(LoadScene(entry.path() / "scene.json"));
    planner::ExternRegistry registry;
    RegisterGenericExterns(registry, world);
    EXPECT_EQ(registry.names().size(), GenericExternNames().size());
    for (const auto& e : task.domain->externs) EXPECT_TRUE(registry.Contains(e.name)) << e.name;
    // Every symbolic object of the problem that the scene knows is a robot, object,
    // location or region of the scene (typos would silently make externs throw).
    // State symbols and sample indices of the stateful externs are not scene names.
    std::set<int> symbolic_types;
    for (const auto& e : task.domain->externs) {
      const auto& p = e.parameter_types;
      if (std::find(StateExternNames().begin(), StateExternNames().end(), e.name) == StateExternNames().end()) continue;
      symbolic_types.insert(p.front());
      if (e.name == "place" && p.size() == 4) symbolic_types.insert(p[3]);
      if (e.name == "move" && p.size() == 3) symbolic_types.insert(p[2]);
    }
    for (const auto& o : task.problem.objects) {
      if (symbolic_types.count(o.type)) continue;
      const Scene& s = world->scene();
      const bool known = s.FindRobot(o.name) || s.FindObject(o.name) || s.FindLocation(o.name) || s.FindRegion(o.name);
      EXPECT_TRUE(known) << o.name;
    }
    EXPECT_THAT(RenderSceneSvg(*world), HasSubstr("<svg"));
  }
  EXPECT_EQ(scenarios, 6);  // the five of the paper, BIMANUAL ASSEMBLY twice (stateful encoding)
}

// An object no robot can reach makes REMOVE unsolvable: the run ends (no hang) with
// "no plan" and names the object.
TEST(GenericTest, UnreachableObjectGivesNoPlanWithReason) {
  std::ifstream in(Dir("remove_n") / "scene.json");
  nlohmann::json scene = nlohmann::json::parse(in);
  scene["objects"].push_back({{"name", "far"}, {"type", "can"}, {"pose", {{"xyz", {2.5, 0.0, 0.07}}}}});
  ScenarioOptions options;
  options.scene_text = scene.dump();
  options.problem_text = Read(Dir("remove_n") / "problem.kab");
  const std::string from = "objects: can0,";
  options.problem_text.replace(options.problem_text.find(from), from.size(), "objects: far, can0,");
  const std::string init = "init: ";
  options.problem_text.replace(options.problem_text.find(init), init.size(), "init: add(Kf, !isRemoved(far)), ");
  const ScenarioReport r = RunScenario(Dir("remove_n"), options);
  EXPECT_FALSE(r.solved());
  EXPECT_EQ(r.result.status, planner::PlanStatus::kUnsolvable);
  EXPECT_THAT(r.no_plan_reason, HasSubstr("no robot can pick: far"));
}

// An extern called with a name the scene does not know throws, naming the procedure and
// the argument.
TEST(GenericTest, UnknownExternArgumentThrowsNamingIt) {
  auto world = std::make_shared<const World>(LoadScene(Dir("remove_n") / "scene.json"));
  planner::ExternRegistry registry;
  RegisterGenericExterns(registry, world);
  const std::vector<std::string> args = {"can0", "teapot"};
  try {
    registry.Call("graspMotionCollides", args, false);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("graspMotionCollides(can0, teapot): argument 2 'teapot' is not an object"));
  }
}

// The assembly and handover externs answer from the scene's data only: an assembly the
// scene does not define is false, a handover needs two different robots, and the bimanual
// insertion needs the robot holding the parent to differ from the inserting one.
TEST(GenericTest, AssemblyAndHandoverExternsFollowTheSceneData) {
  auto world = std::make_shared<const World>(LoadScene(Dir("bimanual_assembly") / "scene.json"));
  planner::ExternRegistry registry;
  RegisterGenericExterns(registry, world);
  auto call = [&](const char* name, std::vector<std::string> args) { return registry.Call(name, args, false).truth; };
  EXPECT_TRUE(call("canAssemble", {"robot1", "o2", "o4"}));   // bearing onto the tree
  EXPECT_TRUE(call("canAssemble", {"robot1", "o1", "o4"}));   // pipe over the tree
  EXPECT_FALSE(call("canAssemble", {"robot1", "o4", "o2"}));  // no tree-into-bearing assembly
  EXPECT_FALSE(call("canAssemble", {"robot2", "o1", "o4"}));  // robot2 has no pipe grasp
  EXPECT_TRUE(call("canAssembleBimanual", {"robot1", "o1", "robot2", "o3"}));
  EXPECT_FALSE(call("canAssembleBimanual", {"robot1", "o1", "robot1", "o3"}));
  EXPECT_TRUE(call("canHandover", {"robot1", "o2", "robot2"}));
  EXPECT_FALSE(call("canHandover", {"robot1", "o2", "robot1"}));
  EXPECT_FALSE(call("canHandover", {"robot2", "o1", "robot1"}));  // robot2 cannot hold a pipe
  // A bimanual assembly site must be a location of the scene.
  std::ifstream in(Dir("bimanual_assembly") / "scene.json");
  nlohmann::json scene = nlohmann::json::parse(in);
  scene["assemblies"][1]["site"] = "nowhere";
  try {
    ParseScene(scene.dump(), Dir("bimanual_assembly") / "scene.json");
    FAIL();
  } catch (const ParseError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/assemblies/1/site: unknown location \"nowhere\""));
  }
}

}  // namespace
}  // namespace kaboum::tamp
