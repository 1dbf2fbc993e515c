// The `kaboum` command line as a user meets it: documented exit codes (0 success, 1 task
// failure, 2 bad input/usage), readable output, --json and --dot exports.
#include "kaboum/client/cli.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_test_util.h"
#include "kaboum/client/client.h"
#include "kaboum/common/error.h"
#include "kaboum/tamp/scene.h"
#include "kaboum/tamp/world.h"
#include "kaboum/testing/data.h"

namespace kaboum::client {
namespace {

using testing::RunKaboum;

std::string Domain(const std::string& name) {
  return (kaboum::testing::SourceDir() / "data/domains" / name).string();
}

// No subcommand or an unknown option is a usage error: exit code 2, never a crash.
TEST(CliTest, UsageErrorsExitTwo) {
  EXPECT_EQ(RunKaboum({}), 2);
  EXPECT_EQ(RunKaboum({"plan", "--no-such-flag"}), 2);
  EXPECT_EQ(RunKaboum({"--help"}), 0);
}

// `kaboum plan` solves FORCE SENSING offline, prints the branching tree and exits 0.
TEST(CliTest, PlanPrintsContingentTree) {
  std::string out;
  ASSERT_EQ(RunKaboum({"plan", Domain("force_sensing.kab"), Domain("force_sensing_2.kab")}, &out),
            0)
      << out;
  EXPECT_NE(out.find("senseWeight"), std::string::npos) << out;
  EXPECT_NE(out.find("isSpillable"), std::string::npos) << out;
}

// --json writes a plan tree document and --dot a Graphviz file.
TEST(CliTest, PlanExportsJsonAndDot) {
  kaboum::testing::TempDir dir;
  const std::string dot = (dir.path() / "plan.dot").string();
  std::string out;
  ASSERT_EQ(RunKaboum({"plan", Domain("force_sensing.kab"), Domain("force_sensing_2.kab"), "--json",
                       "--dot", dot},
                      &out),
            0);
  EXPECT_NE(out.find('{'), std::string::npos);
  std::ifstream in(dot);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_NE(text.str().find("digraph"), std::string::npos);
}

// --format picks the form: text (the default), json (= --json, with the plan's size),
// cff (the Contingent-FF tree, then the statistics), dot (statistics as comments); two
// forms at once or an unknown one are usage errors.
TEST(CliTest, PlanFormats) {
  const std::string d = Domain("force_sensing.kab"), p = Domain("force_sensing_2.kab");
  std::string text, plain, json, cff, dot;
  ASSERT_EQ(RunKaboum({"plan", d, p, "--format", "text"}, &text), 0);
  ASSERT_EQ(RunKaboum({"plan", d, p}, &plain), 0);
  EXPECT_EQ(text.substr(0, text.find("expansions:")), plain.substr(0, plain.find("expansions:")));
  ASSERT_EQ(RunKaboum({"plan", d, p, "--format", "json"}, &json), 0);
  EXPECT_NE(json.find("\"depth\":"), std::string::npos) << json;
  EXPECT_NE(json.find("\"branches\":3"), std::string::npos) << json;
  ASSERT_EQ(RunKaboum({"plan", d, p, "--format", "cff"}, &cff), 0);
  EXPECT_EQ(cff.rfind("ff: found plan as follows\n", 0), 0u) << cff;
  EXPECT_NE(cff.find(" --- TRUESON: "), std::string::npos) << cff;
  EXPECT_NE(cff.find("-\n\nstatus: solved\nplan: "), std::string::npos) << cff;
  EXPECT_NE(cff.find("\nexpansions: "), std::string::npos) << cff;
  ASSERT_EQ(RunKaboum({"plan", d, p, "--format", "dot"}, &dot), 0);
  EXPECT_EQ(dot.rfind("// status: solved\n// plan: ", 0), 0u) << dot;
  EXPECT_NE(dot.find("// expansions: "), std::string::npos) << dot;
  EXPECT_NE(dot.find("digraph plan {"), std::string::npos) << dot;
  EXPECT_EQ(RunKaboum({"plan", d, p, "--json", "--format", "cff"}), 2);
  EXPECT_EQ(RunKaboum({"plan", d, p, "--format", "xml"}), 2);
}

// A missing input file is bad input (exit 2), not a task failure.
TEST(CliTest, MissingFileExitsTwo) {
  EXPECT_EQ(RunKaboum({"plan", "/nonexistent/domain.kab", "/nonexistent/problem.kab"}), 2);
}

// `kaboum geometry simplify` on a bad epsilon is rejected with exit code 2.
TEST(CliTest, GeometryRejectsNonPositiveEpsilon) {
  kaboum::testing::TempDir dir;
  const auto mesh = dir.path() / "tri.obj";
  std::ofstream(mesh) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  EXPECT_EQ(RunKaboum({"geometry", "simplify", mesh.string(), "-e", "0", "-o",
                       (dir.path() / "out.obj").string()}),
            2);
}

}  // namespace
}  // namespace kaboum::client

namespace kaboum::client {
namespace {

// `kaboum plan --scenario DIR` plans a TAMP scenario end to end (bounded geometry, exact
// replay validation) and prints the paper's table columns; without inputs it is a usage error.
TEST(CliTest, PlanScenarioRunsEndToEnd) {
  std::string out;
  const std::string dir = (kaboum::testing::SourceDir() / "scenarios/remove_n").string();
  ASSERT_EQ(RunKaboum({"plan", "--scenario", dir}, &out), 0) << out;
  EXPECT_NE(out.find("remove("), std::string::npos) << out;
  EXPECT_EQ(RunKaboum({"plan"}), 2);
}

std::string Scenario(const std::string& name) {
  return (kaboum::testing::SourceDir() / "scenarios" / name).string();
}

// `kaboum plan --scenario DIR --dot FILE` writes the TAMP plan tree with each moving step's
// robot and motion summary (waypoints, duration).
TEST(CliTest, PlanScenarioWritesDotWithMotions) {
  kaboum::testing::TempDir dir;
  const std::string dot = (dir.path() / "plan.dot").string();
  std::string out;
  ASSERT_EQ(RunKaboum({"plan", "--scenario", Scenario("bartender"), "--dot", dot}, &out), 0) << out;
  const std::string text = ReadFile(dot);
  EXPECT_EQ(text.rfind("digraph plan {", 0), 0u) << text;
  EXPECT_NE(text.find("pickUp("), std::string::npos) << text;
  EXPECT_NE(text.find("\\nrobotright: "), std::string::npos) << text;
  EXPECT_NE(text.find(" waypoints, "), std::string::npos) << text;
  EXPECT_NE(text.find("doublecircle"), std::string::npos) << text;
}

// `kaboum scenario run DIR --trajectories FILE` writes one entry per replayed step (robot,
// joint names, times, positions) and `--json` carries the same steps; every segment keeps
// within the robot's velocity limits for the quintic rest-to-rest profile (peak speed
// 1.875 Δ/T), the first position is the robot's home, and times never decrease.
TEST(CliTest, ScenarioRunExportsTimedTrajectories) {
  kaboum::testing::TempDir dir;
  const std::string file = (dir.path() / "trajectories.json").string();
  std::string out;
  ASSERT_EQ(
      RunKaboum({"scenario", "run", Scenario("bartender"), "--json", "--trajectories", file}, &out),
      0)
      << out;
  const nlohmann::json steps = nlohmann::json::parse(ReadFile(file));
  const nlohmann::json report = nlohmann::json::parse(out);
  ASSERT_TRUE(steps.is_array());
  ASSERT_FALSE(steps.empty());
  EXPECT_EQ(report["steps"], steps);
  const tamp::World world(tamp::LoadScene(Scenario("bartender") + "/scene.json"));
  for (const auto& s : steps) {
    const int r = world.FindRobot(s["robot"].get<std::string>());
    ASSERT_GE(r, 0) << s["robot"];
    const auto& times = s["times"];
    const auto& q = s["positions"];
    ASSERT_EQ(times.size(), q.size());
    ASSERT_EQ(s["joints"].size(), static_cast<std::size_t>(world.robot(r).num_dofs()));
    EXPECT_NE(s["action"].get<std::string>().find('('), std::string::npos);
    const Eigen::VectorXd& v = world.robot(r).velocity_limits();
    for (std::size_t i = 1; i < q.size(); ++i) {
      const double T = times[i].get<double>() - times[i - 1].get<double>();
      ASSERT_GE(T, 0.0);
      for (std::size_t j = 0; j < q[i].size(); ++j) {
        const double delta = std::abs(q[i][j].get<double>() - q[i - 1][j].get<double>());
        const double limit =
            std::isfinite(v[static_cast<Eigen::Index>(j)]) ? v[static_cast<Eigen::Index>(j)] : 2.0;
        if (delta > 1e-12) {
          EXPECT_LE(1.875 * delta / T, limit * (1 + 1e-9)) << s["action"] << " segment " << i;
        }
      }
    }
  }
  const auto& home = world.home(world.FindRobot(steps[0]["robot"].get<std::string>()));
  for (Eigen::Index j = 0; j < home.size(); ++j)
    EXPECT_NEAR(steps[0]["positions"][0][static_cast<std::size_t>(j)].get<double>(), home[j], 1e-9);
}

// `kaboum scene put` / `submit` take a TAMP scenario folder or its scene.json as it is: the
// document sent wraps the scene text verbatim with the folder's name; a fact-table scene
// is sent unchanged.
TEST(CliTest, SceneDocumentForWrapsTampScenesOnly) {
  const std::string text = ReadFile(Scenario("bartender") + "/scene.json");
  for (const std::string& path : {Scenario("bartender"), Scenario("bartender") + "/scene.json"}) {
    const nlohmann::json doc = nlohmann::json::parse(SceneDocumentFor(path));
    EXPECT_EQ(doc["format"], "kaboum-tamp-scene/1") << path;
    EXPECT_EQ(doc["dir"], "bartender") << path;
    EXPECT_EQ(doc["scene"], text) << path;
  }
  EXPECT_EQ(nlohmann::json::parse(SceneDocumentFor(Scenario("bartender"), "cells/bar"))["dir"],
            "cells/bar");
  const std::string facts =
      (kaboum::testing::SourceDir() / "data/demo/bartender.scene.json").string();
  EXPECT_EQ(SceneDocumentFor(facts), ReadFile(facts));
  EXPECT_THROW(SceneDocumentFor("/nonexistent/scene.json"), IoError);
}

// `kaboum robot check` on the committed UR-like arm: a readable report, --json with the
// verdict, exit 0 when both guarantees hold; bad options and files exit 2.
TEST(CliTest, RobotCheckReportsAndExits) {
  const std::string urdf =
      (kaboum::testing::SourceDir() / "data/robots/ur_like_mesh/ur_like_mesh.urdf").string();
  const std::string cache = (kaboum::testing::BinaryDir() / "test-cache").string();
  std::string out;
  ASSERT_EQ(RunKaboum({"robot", "check", urdf, "--samples", "100", "--sweeps", "3",
                       "--hausdorff-samples", "200", "--cache-dir", cache},
                      &out),
            0)
      << out;
  EXPECT_NE(out.find("shoulder_pan_joint  revolute"), std::string::npos) << out;
  EXPECT_NE(out.find("tool0  [tool]"), std::string::npos) << out;
  EXPECT_NE(out.find("false negatives 0"), std::string::npos) << out;
  EXPECT_NE(out.find("PASSED"), std::string::npos) << out;
  ASSERT_EQ(RunKaboum({"robot", "check", urdf, "--samples", "50", "--sweeps", "2",
                       "--hausdorff-samples", "0", "--cache-dir", cache, "--json"},
                      &out),
            0);
  EXPECT_NE(out.find("\"passed\": true"), std::string::npos) << out;
  EXPECT_NE(out.find("\"false_negatives\": 0"), std::string::npos) << out;
  EXPECT_EQ(RunKaboum({"robot", "check", urdf, "-e", "0"}), 2);
  EXPECT_EQ(RunKaboum({"robot", "check", "/nonexistent/robot.urdf"}), 2);
  EXPECT_EQ(RunKaboum({"robot", "check"}), 2);
}

}  // namespace
}  // namespace kaboum::client
