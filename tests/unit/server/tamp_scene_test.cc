// TAMP scenes in the scene store (kaboum-tamp-scene/1): preprocessing into a tamp::World,
// path confinement, memory/disk caching with the LRU limit, and the plan's motion parts.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <thread>

#include "kaboum/common/error.h"
#include "kaboum/common/hash.h"
#include "kaboum/planner/planner.h"
#include "kaboum/server/knowledge_backend.h"
#include "kaboum/server/scene_store.h"
#include "kaboum/server/tamp_backend.h"
#include "kaboum/tamp/world.h"
#include "kaboum/testing/data.h"

namespace kaboum::server {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path Scenarios() { return fs::weakly_canonical(testing::SourceDir() / "scenarios"); }

std::string Read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The BARTENDER scene with the project's own arms only (no shared data needed).
std::string BartenderDoc() {
  return json{{"format", kTampSceneFormat}, {"dir", "bartender"},
              {"scene", Read(Scenarios() / "bartender/scene.json")}}
      .dump();
}

SceneStoreOptions Roots(std::size_t max_scenes = 16) { return {{Scenarios()}, max_scenes}; }

// A TAMP document becomes a World once; a second lookup is a memory hit, a new store on the
// same cache folder rebuilds the World from the disk entry.
TEST(TampSceneStore, PreprocessesOnceThenMemoryThenDisk) {
  testing::TempDir dir("kaboum-tamp-store");
  const std::string doc = BartenderDoc();
  {
    SceneStore store(dir.path(), {}, Roots());
    const auto first = store.Get(doc);
    EXPECT_EQ(first.source, SceneSource::kPreprocessed);
    ASSERT_NE(first.scene->world, nullptr);
    EXPECT_EQ(first.scene->kind, "tamp");
    EXPECT_EQ(first.scene->world->num_robots(), 2);
    EXPECT_GT(first.seconds, 0.0);
    EXPECT_NE(first.scene->extern_cache_key, first.scene->hash);
    const json& world = first.scene->execution["world"];
    EXPECT_TRUE(world["robots"].contains("robotleft"));
    EXPECT_EQ(world["objects"]["bottle0"], "loc0");
    EXPECT_TRUE(world["locations"].contains("robotleft@home"));
    EXPECT_TRUE(world["regions"].contains("dishwasher"));
    const auto second = store.Get(doc);
    EXPECT_EQ(second.source, SceneSource::kMemory);
    EXPECT_EQ(second.scene, first.scene);
    EXPECT_EQ(store.stats().preprocessed, 1u);
  }
  SceneStore restarted(dir.path(), {}, Roots());
  const auto again = restarted.GetByHash(ContentHasher().Add(doc).hex());
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->source, SceneSource::kDisk);
  ASSERT_NE(again->scene->world, nullptr);
  EXPECT_EQ(restarted.stats().preprocessed, 0u);
}

// Concurrent first lookups of one TAMP scene preprocess it once; both get the same World.
TEST(TampSceneStore, ConcurrentFirstLookupsPreprocessOnce) {
  SceneStore store({}, {}, Roots());
  const std::string doc = BartenderDoc();
  std::shared_ptr<const Scene> a, b;
  std::thread t1([&] { a = store.Get(doc).scene; });
  std::thread t2([&] { b = store.Get(doc).scene; });
  t1.join();
  t2.join();
  EXPECT_EQ(a, b);
  EXPECT_EQ(store.stats().preprocessed, 1u);
}

// Beyond max_memory_scenes the least recently used scene leaves memory (not disk).
TEST(TampSceneStore, LruEvictsLeastRecentlyUsed) {
  testing::TempDir dir("kaboum-lru");
  SceneStore store(dir.path(), {}, Roots(2));
  auto fact = [](int i) { return json{{"name", "s" + std::to_string(i)}, {"externs", json::object()}}.dump(); };
  store.Get(fact(0));
  store.Get(fact(1));
  store.Get(fact(0));  // 0 is now more recent than 1
  store.Get(fact(2));  // evicts 1
  EXPECT_EQ(store.stats().evictions, 1u);
  EXPECT_EQ(store.Get(fact(0)).source, SceneSource::kMemory);
  EXPECT_EQ(store.Get(fact(1)).source, SceneSource::kDisk);
}

// Paths are confined: no root configured, a dir escaping the root, a URDF outside the
// roots; a scene the loader rejects keeps the loader's message.
TEST(TampSceneStore, RejectsEscapingPathsAndKeepsLoaderMessages) {
  const json good = json::parse(BartenderDoc());
  EXPECT_THROW(LoadTampScene(good, {}), InvalidArgument);
  json escape = good;
  escape["dir"] = "../..";
  try {
    LoadTampScene(escape, {Scenarios()});
    ADD_FAILURE() << "escaping dir accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("escapes the scene root"), std::string::npos) << e.what();
  }
  json outside = good;
  std::string text = outside["scene"];
  for (std::size_t p; (p = text.find("../robots/kaboum_arm6.urdf")) != std::string::npos;) {
    text.replace(p, 26, (Scenarios() / "robots/kaboum_arm6.urdf").string());
  }
  outside["scene"] = text;
  // Inside scenarios/ it loads; with only bartender/ as the root the robots are outside.
  EXPECT_NO_THROW(LoadTampScene(outside, {Scenarios()}));
  outside["dir"] = "";
  try {
    LoadTampScene(outside, {Scenarios() / "bartender"});
    ADD_FAILURE() << "URDF outside the roots accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("outside the scene roots"), std::string::npos) << e.what();
  }
  json unknown = good;
  unknown["extra"] = 1;
  EXPECT_THROW(LoadTampScene(unknown, {Scenarios()}), InvalidArgument);
  json bad = good;
  bad["scene"] = "{\"robots\": 3}";
  std::string loader;
  try {
    tamp::ParseScene(bad["scene"], Scenarios() / "bartender/scene.json");
  } catch (const Error& e) {
    loader = e.what();
  }
  ASSERT_FALSE(loader.empty());
  try {
    LoadTampScene(bad, {Scenarios()});
    ADD_FAILURE() << "bad scene accepted";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), loader);
  }
}

// The knowledge backend plans BARTENDER on the World's generic externs, reports geometry
// counters, and gives every pick/place step driver parts that close and open the gripper.
TEST(TampSceneStore, BackendPlansWithGeometryAndGivesMotionParts) {
  SceneStore store({}, {}, Roots());
  KnowledgeBackend backend;
  PlanJob job;
  job.domain = Read(Scenarios() / "bartender/domain.kab");
  job.problem = Read(Scenarios() / "bartender/problem.kab");
  job.scene = store.Get(BartenderDoc()).scene;
  const PlanOutcome out = backend.Plan(job, {});
  ASSERT_EQ(out.status, PlanOutcome::Status::kSolved) << out.message;
  EXPECT_GT(out.stats["geometry"]["collision_checks"].get<long>(), 0);
  EXPECT_EQ(out.stats["validated"], true);
  ASSERT_FALSE(out.motions.empty());
  std::size_t picks = 0, places = 0;
  std::function<void(const json&)> walk = [&](const json& n) {
    if (n["kind"] == "goal") return;
    const std::string action = n.value("action", "");
    if (action == "pickUp" || action == "putDown") {
      ASSERT_TRUE(out.motions.contains(n["id"].get<std::string>())) << n.dump();
      const json& parts = out.motions[n["id"].get<std::string>()];
      ASSERT_EQ(parts.size(), 2u);
      EXPECT_EQ(parts[0]["grip"], action == "pickUp" ? "close" : "open");
      EXPECT_EQ(parts[0]["robot"], n["args"][0]);
      EXPECT_EQ(parts[1]["move_to"], n["args"][0].get<std::string>() + "@home");
      EXPECT_FALSE(parts[0]["path"].empty());
      (action == "pickUp" ? picks : places)++;
    }
    if (n.contains("next")) walk(n["next"]);
    if (n.contains("branches"))
      for (const auto& [o, c] : n["branches"].items()) walk(c);
  };
  walk(out.tree);
  EXPECT_GT(picks, 0u);
  EXPECT_GT(places, 0u);
}

}  // namespace
}  // namespace kaboum::server
