#include "kaboum/tamp/scene_check.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "kaboum/tamp/world.h"
#include "kaboum/testing/data.h"

namespace kaboum::tamp {
namespace {

using ::testing::HasSubstr;

std::filesystem::path ScenarioDir(const std::string& name) {
  return testing::SourceDir() / "scenarios" / name;
}

std::string Read(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// The 1-based line and column of the first occurrence of `needle` (the independent oracle:
// a plain text search instead of the structural scan).
std::pair<std::size_t, std::size_t> TextPosition(const std::string& text,
                                                 const std::string& needle) {
  const std::size_t at = text.find(needle);
  EXPECT_NE(at, std::string::npos) << needle;
  const std::size_t line_start = text.rfind('\n', at);
  const std::size_t line =
      1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + at, '\n'));
  return {line, line_start == std::string::npos ? at + 1 : at - line_start};
}

std::vector<SceneFinding> OfCheck(const std::vector<SceneFinding>& all, const std::string& check) {
  std::vector<SceneFinding> out;
  for (const auto& f : all)
    if (f.check == check) out.push_back(f);
  return out;
}

struct Bartender {
  std::string scene_text = Read(ScenarioDir("bartender") / "scene.json");
  std::string domain_text = Read(ScenarioDir("bartender") / "domain.kab");
  planner::Task task = planner::ParseTask(
      domain_text, "domain.kab", Read(ScenarioDir("bartender") / "problem.kab"), "problem.kab");
  std::vector<SceneFinding> Bindings(const std::string& text) const {
    return CheckActionBindings(ParseScene(text, ScenarioDir("bartender") / "scene.json"), text,
                               *task.domain);
  }
};

// Values, member names, array elements and escaped keys are located where a text search
// finds them; a pointer to nothing is nullopt.
TEST(SceneCheckTest, LocateJsonPointerFindsValuesAndNames) {
  const std::string text = "{\n  \"a\": [1, {\"b/c\": \"x\"}],\n  \"d\" : {\"e\": true}\n}";
  EXPECT_EQ(LocateJsonPointer(text, ""), (std::pair<std::size_t, std::size_t>(1, 1)));
  EXPECT_EQ(LocateJsonPointer(text, "/a"), TextPosition(text, "[1"));
  EXPECT_EQ(LocateJsonPointer(text, "/a/0"), TextPosition(text, "1,"));
  EXPECT_EQ(LocateJsonPointer(text, "/a/1/b~1c"), TextPosition(text, "\"x\""));
  EXPECT_EQ(LocateJsonPointer(text, "/a/1/b~1c", true), TextPosition(text, "\"b/c\""));
  EXPECT_EQ(LocateJsonPointer(text, "/d/e"), TextPosition(text, "true"));
  EXPECT_EQ(LocateJsonPointer(text, "/d", true), TextPosition(text, "\"d\""));
  EXPECT_FALSE(LocateJsonPointer(text, "/a/2"));
  EXPECT_FALSE(LocateJsonPointer(text, "/x"));
  EXPECT_FALSE(LocateJsonPointer("{\"a\": ", "/a"));
}

// Case-insensitive matches come first, then close names by edit distance; far names none.
TEST(SceneCheckTest, DidYouMeanRanksCaseThenEditDistance) {
  const std::vector<std::string> names = {"pickUp", "putDown", "senseIfEmpty"};
  EXPECT_EQ(DidYouMean("pickup", names), std::vector<std::string>{"pickUp"});
  EXPECT_EQ(DidYouMean("putDwn", names), std::vector<std::string>{"putDown"});
  EXPECT_TRUE(DidYouMean("assemble", names).empty());
}

// The scenario folders as shipped have no binding or extern finding.
TEST(SceneCheckTest, ShippedScenariosHaveNoSymbolicFinding) {
  for (const char* name :
       {"bartender", "bimanual_assembly", "bimanual_assembly_geo", "stacked_n"}) {
    const Scene scene =
        ParseScene(Read(ScenarioDir(name) / "scene.json"), ScenarioDir(name) / "scene.json");
    const std::string domain_text = Read(ScenarioDir(name) / "domain.kab");
    const planner::Task task = planner::ParseTask(
        domain_text, "domain.kab", Read(ScenarioDir(name) / "problem.kab"), "problem.kab");
    for (const auto& f :
         CheckActionBindings(scene, Read(ScenarioDir(name) / "scene.json"), *task.domain))
      ADD_FAILURE() << name << ": " << ToString(f);
    for (const auto& f : CheckExterns(*task.domain, domain_text, "domain.kab"))
      ADD_FAILURE() << name << ": " << ToString(f);
  }
}

// A misspelled binding ("pickup" for pickUp) is an unknown binding at the key's position,
// suggesting the domain's name.
TEST(SceneCheckTest, UnknownBindingNamesPointerPositionAndSuggestion) {
  const Bartender b;
  const std::string text = Replace(b.scene_text, "\"pickUp\"", "\"pickup\"");
  const auto unknown = OfCheck(b.Bindings(text), "unknown_binding");
  ASSERT_EQ(unknown.size(), 1u);
  EXPECT_EQ(unknown[0].pointer, "/actions/pickup");
  EXPECT_EQ(std::make_pair(unknown[0].where.line, unknown[0].where.column),
            TextPosition(text, "\"pickup\""));
  EXPECT_THAT(unknown[0].where.file, HasSubstr("scene.json"));
  EXPECT_THAT(unknown[0].suggestion,
              HasSubstr("did you mean \"pickUp\"? rename the key to \"pickUp\""));
  std::ostringstream prefix;
  prefix << ':' << unknown[0].where.line << ':' << unknown[0].where.column
         << ": error: /actions/pickup: ";
  EXPECT_THAT(ToString(unknown[0]), HasSubstr(prefix.str()));
}

// The same misspelling leaves pickUp, which calls isReachable, without a binding: the
// finding points at /actions and suggests renaming the misspelled key.
TEST(SceneCheckTest, MissingBindingSuggestsRenamingTheCloseKey) {
  const Bartender b;
  const std::string text = Replace(b.scene_text, "\"pickUp\"", "\"pickup\"");
  const auto missing = OfCheck(b.Bindings(text), "missing_binding");
  ASSERT_EQ(missing.size(), 1u);
  EXPECT_EQ(missing[0].pointer, "/actions");
  EXPECT_EQ(std::make_pair(missing[0].where.line, missing[0].where.column),
            TextPosition(text, "{\n    \"pickup\""));
  EXPECT_THAT(missing[0].message, HasSubstr("action pickUp calls the geometric extern "));
  EXPECT_EQ(missing[0].suggestion, "rename the binding \"pickup\" to \"pickUp\"");
  // Without any close key the suggestion is to add one.
  const std::string removed = Replace(text, "\"pickup\"", "\"senseIfEmpty\"");
  const auto added = OfCheck(b.Bindings(removed), "missing_binding");
  ASSERT_EQ(added.size(), 1u);
  EXPECT_THAT(added[0].suggestion, HasSubstr("add \"pickUp\": {\"motion\": ...} under /actions"));
}

// A binding argument beyond the action's parameters names the field and the parameters.
TEST(SceneCheckTest, BindingArgumentBeyondParameters) {
  const Bartender b;
  const std::string text = Replace(b.scene_text, "\"location\": 2", "\"location\": 5");
  const auto bad = OfCheck(b.Bindings(text), "binding_argument");
  ASSERT_EQ(bad.size(), 1u);
  EXPECT_EQ(bad[0].pointer, "/actions/putDown/location");
  auto [line, column] = TextPosition(text, "\"location\": 5");
  EXPECT_EQ(std::make_pair(bad[0].where.line, bad[0].where.column),
            std::make_pair(line, column + 12));
  EXPECT_THAT(bad[0].suggestion, HasSubstr("0 = r, 1 = o, 2 = l"));
}

// An extern typo in the domain is found at its declaration with the generic name suggested;
// a generic extern declared with a wrong arity says which arities it has.
TEST(SceneCheckTest, ExternTypoAndArity) {
  const Bartender b;
  std::string domain = b.domain_text;
  for (std::size_t at = domain.find("isReachable("); at != std::string::npos;
       at = domain.find("isReachable("))
    domain.replace(at, 11, "isReachble");
  const planner::Task task = planner::ParseTask(
      domain, "domain.kab", Read(ScenarioDir("bartender") / "problem.kab"), "problem.kab");
  const auto found = CheckExterns(*task.domain, domain, "domain.kab");
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].check, "unknown_extern");
  EXPECT_EQ(found[0].pointer, "");
  EXPECT_EQ(std::make_pair(found[0].where.line, found[0].where.column),
            TextPosition(domain, "isReachble(location"));
  EXPECT_EQ(found[0].suggestion, "did you mean \"isReachable\"?");

  const std::string arity =
      "domain d\n  types: object\n  externs: canTransfer(object) : bool\nend\n";
  const std::string problem = "problem p for d\n  objects: a : object\n  goal: true\nend\n";
  const planner::Task t2 = planner::ParseTask(arity, "d.kab", problem, "p.kab");
  const auto wrong = CheckExterns(*t2.domain, arity, "d.kab");
  ASSERT_EQ(wrong.size(), 1u);
  EXPECT_EQ(wrong[0].check, "extern_arity");
  EXPECT_EQ(wrong[0].where.line, 3u);
  EXPECT_EQ(wrong[0].where.column, 12u);
  EXPECT_EQ(wrong[0].suggestion, "declare it with 2 arguments");
}

// The geometric findings of BARTENDER's scene text edited into `text`.
std::vector<SceneFinding> Geometry(const std::string& text, const std::string& check) {
  const World world(ParseScene(text, ScenarioDir("bartender") / "scene.json"));
  return OfCheck(CheckSceneGeometry(world, text), check);
}

// The shipped BARTENDER scene has no geometric finding.
TEST(SceneCheckTest, ShippedBartenderHasNoGeometricFinding) {
  const std::string text = Read(ScenarioDir("bartender") / "scene.json");
  const World world(ParseScene(text, ScenarioDir("bartender") / "scene.json"));
  for (const auto& f : CheckSceneGeometry(world, text)) ADD_FAILURE() << ToString(f);
}

// A home configuration inside an obstacle (a post around the left arm's elbow) names the
// robot's home field, the link and the obstacle.
TEST(SceneCheckTest, HomePoseInCollision) {
  const Bartender b;
  const World plain(ParseScene(b.scene_text, ScenarioDir("bartender") / "scene.json"));
  const Eigen::Vector3d p =
      plain.LinkPoses(0, plain.home(0))[plain.robot(0).tool_link() - 3].translation();
  char post[200];
  std::snprintf(post, sizeof(post),
                "\"static\": [\n    {\"name\": \"post\", \"shape\": {\"box\": [0.08, 0.08, 0.08]}, "
                "\"pose\": {\"xyz\": [%.6f, %.6f, %.6f]}},",
                p.x(), p.y(), p.z());
  const std::string text = Replace(b.scene_text, "\"static\": [", post);
  const auto found = Geometry(text, "home_collision");
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].pointer, "/robots/0/home");
  EXPECT_EQ(std::make_pair(found[0].where.line, found[0].where.column),
            TextPosition(text, "[0.8, 0.2, 1.6"));
  EXPECT_THAT(found[0].message, HasSubstr("robot robotleft collides: link "));
  EXPECT_THAT(found[0].message, HasSubstr(" hits static post"));
  EXPECT_THAT(found[0].suggestion, HasSubstr("clear of static post"));
}

// Two bottles 2 cm apart (radius 3 cm) interpenetrate by about 4 cm; the finding is on
// the one placed by pose and says how far to move it.
TEST(SceneCheckTest, InterpenetratingObjects) {
  const Bartender b;
  const std::string text =
      Replace(b.scene_text, "\"location\": \"loc1\"}", "\"pose\": {\"xyz\": [0.55, 0.80, 0.1]}}");
  const auto found = Geometry(text, "interpenetration");
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].pointer, "/objects/1/pose");
  EXPECT_EQ(std::make_pair(found[0].where.line, found[0].where.column),
            TextPosition(text, "{\"xyz\": [0.55, 0.80"));
  EXPECT_THAT(found[0].message,
              HasSubstr("object bottle1 and object bottle0 interpenetrate by about 0.04"));
  EXPECT_THAT(found[0].suggestion, HasSubstr("move bottle1 at least 0.04"));
}

// An object placed by pose out of every robot's reach names its pose and how far to move
// it (the pick's distance beyond the workspace).
TEST(SceneCheckTest, UnreachableObjectByPose) {
  const Bartender b;
  const std::string text =
      Replace(b.scene_text, "\"location\": \"loc3\"}", "\"pose\": {\"xyz\": [1.6, 0.5, 0.1]}}");
  const auto found = Geometry(text, "unreachable_object");
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].pointer, "/objects/3/pose");
  EXPECT_EQ(std::make_pair(found[0].where.line, found[0].where.column),
            TextPosition(text, "{\"xyz\": [1.6, 0.5"));
  EXPECT_THAT(found[0].message, HasSubstr("no robot can pick object bottle3: grasp: "));
  const World world(ParseScene(text, ScenarioDir("bartender") / "scene.json"));
  const auto pick = PickMotion(world, 0, "bottle", world.scene().objects[3].X_WO);
  ASSERT_FALSE(pick.has_value());
  char expected[64];
  std::snprintf(expected, sizeof(expected), "move bottle3 at least %.3f m towards robot robotleft",
                *pick.error().distance_m);
  EXPECT_EQ(found[0].suggestion, expected);
}

// A location out of every robot's reach: CheckScenario reports what World refuses as a
// finding with the location's pointer, the position of its pose, the nearest grasp's
// distance beyond the workspace and how far to move it.
TEST(SceneCheckTest, UnreachableLocation) {
  const Bartender b;
  // In a folder of its own: the robots' URDFs by absolute path.
  std::string text =
      Replace(b.scene_text, "{\"xyz\": [0.78, -0.3, 0.1]}", "{\"xyz\": [3.0, -0.3, 0.1]}");
  const std::string robots = ScenarioDir("robots").string() + "/";
  for (std::size_t at; (at = text.find("\"../robots/")) != std::string::npos;)
    text.replace(at + 1, 10, robots);
  const testing::TempDir dir;
  std::ofstream(dir.path() / "scene.json") << text;
  std::ofstream(dir.path() / "domain.kab") << b.domain_text;
  std::ofstream(dir.path() / "problem.kab") << Read(ScenarioDir("bartender") / "problem.kab");
  const auto found = OfCheck(CheckScenario(dir.path()), "unreachable_location");
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].pointer, "/locations/3/pose");
  EXPECT_EQ(found[0].where.file, (dir.path() / "scene.json").string());
  EXPECT_EQ(std::make_pair(found[0].where.line, found[0].where.column),
            TextPosition(text, "{\"xyz\": [3.0, -0.3"));
  EXPECT_THAT(found[0].message, HasSubstr("location \"loc3\" is unreachable by every robot"));
  ASSERT_TRUE(found[0].failure.has_value());
  ASSERT_TRUE(found[0].failure->distance_m.has_value());
  EXPECT_GT(*found[0].failure->distance_m, 1.0);
  char expected[96];
  std::snprintf(expected, sizeof(expected), "move loc3 at least %.3f m towards robot %s",
                *found[0].failure->distance_m, found[0].failure->robot.c_str());
  EXPECT_EQ(found[0].suggestion, expected);
}

// A region flush with the bar top: every dishwasher location's bottle sticks out of the
// ε-trimmed region by ε at the bottom, and the finding says to grow the -z face by 0.010 m.
TEST(SceneCheckTest, RegionTooSmallAfterTrimming) {
  const Bartender b;
  const std::string text = Replace(b.scene_text, "[0.55, -0.82, 0.16]", "[0.55, -0.82, 0.18]");
  const auto found = Geometry(text, "region_too_small");
  ASSERT_EQ(found.size(), 4u);
  for (const auto& f : found) {
    EXPECT_EQ(f.pointer, "/regions/0/size");
    EXPECT_EQ(std::make_pair(f.where.line, f.where.column),
              TextPosition(text, "[0.32, 0.26, 0.36]"));
    EXPECT_THAT(f.message, HasSubstr("trimmed by epsilon = 0.010 m"));
    EXPECT_EQ(f.suggestion, "grow the region's faces (region frame): -z by 0.010 m");
  }
}

}  // namespace
}  // namespace kaboum::tamp
