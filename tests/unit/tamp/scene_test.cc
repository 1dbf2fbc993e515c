#include "kaboum/tamp/scene.h"
#include "kaboum/tamp/scene_check.h"

#include <algorithm>
#include <fstream>
#include <limits>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "kaboum/common/error.h"
#include "kaboum/testing/data.h"
#include "kaboum/tamp/world.h"

namespace kaboum::tamp {
namespace {

using ::testing::HasSubstr;
using nlohmann::json;

std::filesystem::path RemoveScene() {
  return testing::SourceDir() / "scenarios" / "remove_n" / "scene.json";
}

json Base() {
  std::ifstream in(RemoveScene());
  return json::parse(in);
}

// Parses `j` as if it were the REMOVE scene file and returns the ParseError message.
std::string ErrorOf(const json& j) {
  try {
    ParseScene(j.dump(), RemoveScene());
  } catch (const ParseError& e) {
    return e.what();
  }
  return "no error";
}

// The committed REMOVE scene parses with its robot, type, objects and default sampling.
TEST(SceneTest, ParsesRemoveScene) {
  const Scene s = LoadScene(RemoveScene());
  ASSERT_EQ(s.robots.size(), 1u);
  EXPECT_EQ(s.robots[0].name, "arm");
  EXPECT_TRUE(std::filesystem::exists(s.robots[0].urdf));
  EXPECT_EQ(s.objects.size(), 5u);
  EXPECT_DOUBLE_EQ(s.epsilon, 0.01);
  EXPECT_NEAR(s.objects[1].X_WO.translation().x(), 0.55, 1e-12);
  EXPECT_EQ(s.robots[0].grasps.size(), 1u);
}

// A scene without robots is rejected naming /robots.
TEST(SceneTest, MissingRobotNamesField) {
  json j = Base();
  j.erase("robots");
  EXPECT_THAT(ErrorOf(j), HasSubstr("/robots: expected a non-empty array"));
}

// An object of an undefined type is rejected naming the object's type field.
TEST(SceneTest, UnknownObjectTypeNamesField) {
  json j = Base();
  j["objects"][2]["type"] = "teapot";
  EXPECT_THAT(ErrorOf(j), HasSubstr("/objects/2/type: unknown object type \"teapot\""));
}

// A bad field's error names its line and column (a text search for the value is the
// oracle); a missing field's names the object that lacks it.
TEST(SceneTest, FieldErrorsNameLineAndColumn) {
  json j = Base();
  j["objects"][2]["type"] = "teapot";
  const std::string text = j.dump(1);
  const std::size_t at = text.find("\"teapot\"");
  const std::size_t line = 1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + at, '\n'));
  const std::size_t column = at - text.rfind('\n', at);
  try {
    ParseScene(text, RemoveScene());
    FAIL() << "accepted an unknown type";
  } catch (const ParseError& e) {
    EXPECT_EQ(e.where().line, line);
    EXPECT_EQ(e.where().column, column);
  }
  json k = Base();
  k["objects"][2].erase("type");
  try {
    ParseScene(k.dump(1), RemoveScene());
    FAIL() << "accepted a missing type";
  } catch (const ParseError& e) {
    EXPECT_GT(e.where().line, 1u);
    EXPECT_THAT(e.what(), HasSubstr("/objects/2/type: missing required field"));
  }
}

// Non-finite numbers cannot pass: a literal NaN is a JSON syntax error reported with line
// and column, an overflowing number (1e999) is rejected as not finite.
TEST(SceneTest, NonFinitePoseRejected) {
  const std::string text = Base().dump(1);
  std::string nan_text = text;
  const std::string from = "0.55";
  ASSERT_NE(nan_text.find(from), std::string::npos);
  nan_text.replace(nan_text.find(from), from.size(), "NaN");
  try {
    ParseScene(nan_text, RemoveScene());
    FAIL() << "accepted NaN";
  } catch (const ParseError& e) {
    EXPECT_GT(e.where().line, 1u);
    EXPECT_GT(e.where().column, 1u);
    EXPECT_THAT(e.what(), HasSubstr("invalid JSON"));
  }
  std::string inf_text = text;
  inf_text.replace(inf_text.find(from), from.size(), "1e999");
  try {
    ParseScene(inf_text, RemoveScene());
    FAIL() << "accepted infinity";
  } catch (const ParseError& e) {
    EXPECT_THAT(e.what(), HasSubstr("expected finite numbers"));
  }
}

// A NaN written into a pose by a JSON library becomes null (JSON has no NaN): it is
// rejected naming the exact component.
TEST(SceneTest, NanPoseComponentNamesField) {
  json j = Base();
  j["objects"][1]["pose"]["xyz"][2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(ErrorOf(j), HasSubstr("/objects/1/pose/xyz/2: expected a number, got null"));
}

// A region with a zero extent is rejected naming the extent.
TEST(SceneTest, ZeroVolumeRegionNamesExtent) {
  json j = Base();
  j["regions"] = json::array({{{"name", "bin"}, {"pose", {{"xyz", {1, 0, 0}}}}, {"size", {0.3, 0.0, 0.2}}}});
  EXPECT_THAT(ErrorOf(j), HasSubstr("/regions/0/size/1: region has zero volume"));
}

// ε must be positive.
TEST(SceneTest, NonPositiveEpsilonRejected) {
  json j = Base();
  j["epsilon"] = 0.0;
  EXPECT_THAT(ErrorOf(j), HasSubstr("/epsilon: expected a number > 0"));
  j["epsilon"] = -0.01;
  EXPECT_THAT(ErrorOf(j), HasSubstr("/epsilon: expected a number > 0"));
}

// An ε too small for the link models it implies (ε/2 below the decomposition's 1e-4 m)
// fails preprocessing naming /epsilon.
TEST(SceneTest, EpsilonTooSmallForLinkModelNamesField) {
  json j = Base();
  j["epsilon"] = 1e-5;
  try {
    World w(ParseScene(j.dump(), RemoveScene()));
    FAIL() << "accepted epsilon = 1e-5";
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("/epsilon: "));
    EXPECT_THAT(e.what(), HasSubstr("outside [2e-4, 2] m"));
  }
}

// Unknown fields, non-unit quaternions and duplicate names are rejected naming the field.
TEST(SceneTest, UnknownFieldBadQuaternionDuplicateName) {
  json j = Base();
  j["objects"][0]["colour"] = "red";
  EXPECT_THAT(ErrorOf(j), HasSubstr("/objects/0/colour: unknown field"));
  j = Base();
  j["objects"][0]["pose"]["quat"] = {1, 1, 0, 0};
  EXPECT_THAT(ErrorOf(j), HasSubstr("/objects/0/pose/quat: expected a unit quaternion"));
  j = Base();
  j["objects"][3]["name"] = "can0";
  EXPECT_THAT(ErrorOf(j), HasSubstr("/objects/3/name: duplicate symbolic name \"can0\""));
}

// A missing URDF is an IoError naming the robot's urdf field and the path.
TEST(SceneTest, MissingUrdfIsIoError) {
  json j = Base();
  j["robots"][0].erase("prefer");
  j["robots"][0]["urdf"] = "no_such_robot.urdf";
  try {
    ParseScene(j.dump(), RemoveScene());
    FAIL();
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/robots/0/urdf: file not found"));
  }
}

// A location no robot can reach fails preprocessing with a structured finding: the
// location's JSON pointer, the file:line:column of its pose, the nearest grasp's distance
// beyond the workspace and how far to move it.
TEST(SceneTest, UnreachableLocationIsAFindingWithPositionAndDistance) {
  json j = Base();
  j["locations"] = json::array({{{"name", "near"}, {"pose", {{"xyz", {0.5, 0.1, 0.07}}}}},
                                {{"name", "moon"}, {"pose", {{"xyz", {5.0, 0, 0.07}}}}}});
  const std::string text = j.dump(2);
  Scene s = ParseScene(text, RemoveScene());
  try {
    World w(std::move(s));
    FAIL() << "accepted an unreachable location";
  } catch (const UnreachableLocation& e) {
    const SceneFinding& f = e.finding();
    EXPECT_EQ(f.check, "unreachable_location");
    EXPECT_EQ(f.pointer, "/locations/1/pose");
    const auto at = LocateJsonPointer(text, "/locations/1/pose");
    ASSERT_TRUE(at.has_value());
    EXPECT_EQ(f.where.file, RemoveScene().string());
    EXPECT_EQ(f.where.line, at->first);
    EXPECT_EQ(f.where.column, at->second);
    EXPECT_GT(f.where.line, 1u);
    ASSERT_TRUE(f.failure.has_value());
    ASSERT_TRUE(f.failure->distance_m.has_value()) << Describe(*f.failure);
    EXPECT_GT(*f.failure->distance_m, 3.0);
    EXPECT_LT(*f.failure->distance_m, 5.0);
    EXPECT_FALSE(f.failure->robot.empty());
    EXPECT_THAT(f.message, HasSubstr("location \"moon\" is unreachable by every robot"));
    EXPECT_THAT(f.suggestion, HasSubstr("move moon at least "));
    EXPECT_FALSE(e.failures().empty());
    EXPECT_EQ(std::string(e.what()), ToString(f));
  }
}

// A home configuration of the wrong length names the robot's home field.
TEST(SceneTest, BadHomeNamesField) {
  json j = Base();
  j["robots"][0].erase("prefer");
  j["robots"][0]["home"] = {0, 0, 0};
  try {
    World w(ParseScene(j.dump(), RemoveScene()));
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("/robots/0/home: expected 6 joint values, got 3"));
  }
}

// "prefer" alternatives: the first whose URDF exists is used (its fields, the entry's
// base), a missing one is skipped, and errors in the chosen one name its own field.
TEST(SceneTest, PreferredRobotIsFirstExistingAlternative) {
  json j = Base();
  json arm7 = {{"urdf", "../robots/kaboum_arm7.urdf"}, {"home", {0, 0, 0}}};
  j["robots"][0]["prefer"] = json::array({{{"urdf", "../robots/not_there.urdf"}}, arm7});
  const Scene s = ParseScene(j.dump(), RemoveScene());
  EXPECT_EQ(s.robots[0].field, "/robots/0/prefer/1");
  EXPECT_EQ(s.robots[0].urdf.filename(), "kaboum_arm7.urdf");
  EXPECT_TRUE(s.robots[0].grasps.empty());
  try {
    World w(s);
    FAIL() << "accepted a 3-value home for a 7-DoF arm";
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("/robots/0/prefer/1/home: expected 7 joint values, got 3"));
  }
  j["robots"][0]["prefer"] = json::array({{{"urdf", "../robots/not_there.urdf"}}});
  const Scene fallback = ParseScene(j.dump(), RemoveScene());
  EXPECT_EQ(fallback.robots[0].field, "/robots/0");
  EXPECT_EQ(fallback.robots[0].urdf.filename(), "kaboum_arm6.urdf");
  j["robots"][0]["prefer"] = json::array({{{"urdf", "../robots/kaboum_arm7.urdf"}, {"wheels", 4}}});
  EXPECT_THAT(ErrorOf(j), HasSubstr("/robots/0/prefer/0"));
}

}  // namespace
}  // namespace kaboum::tamp
