// TAMP scenes in the scene store (kaboum-tamp-scene/1): preprocessing into a tamp::World,
// path confinement, memory/disk caching with the LRU limit, and the plan's motion parts.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <latch>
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

// A linear protocol tree of `actions` (name, args), ids n0, n1, ...
std::string NodeId(std::size_t i) {
  std::string id = "n";  // (not "n" + to_string: GCC 12's -Wrestrict false positive)
  id += std::to_string(i);
  return id;
}

json LinearTree(const std::vector<std::pair<std::string, std::vector<std::string>>>& actions) {
  json node = {{"id", NodeId(actions.size())}, {"kind", "goal"}};
  for (std::size_t i = actions.size(); i-- > 0;)
    node = {{"id", NodeId(i)}, {"kind", "action"}, {"action", actions[i].first},
            {"args", actions[i].second}, {"next", node}};
  return node;
}

// Every binding of BIMANUAL ASSEMBLY gets parts: pick, single-arm assembly, bimanual
// assembly, handover and return; each part starts where that robot's previous part ended
// (home first), a handover's taker grips the object the giver holds at the handover pose,
// and every robot is home after each step.
TEST(TampSceneStore, MotionPartsJoinForEveryBinding) {
  const json doc = {{"format", kTampSceneFormat}, {"dir", "bimanual_assembly"},
                    {"scene", Read(Scenarios() / "bimanual_assembly/scene.json")}};
  const TampScene scene = LoadTampScene(doc, {Scenarios()});
  const tamp::World& world = *scene.world;
  // The 6-action plan of the scenario, a handover, a return.
  const std::vector<std::vector<std::pair<std::string, std::vector<std::string>>>> plans = {
      {{"pickUp", {"robot1", "o2"}},
       {"pickUp", {"robot2", "o3"}},
       {"assembleBearingTree", {"robot1", "o2", "o4"}},
       {"pickUp", {"robot1", "o1"}},
       {"assemblePipeBearing", {"robot1", "o1", "robot2", "o3"}},
       {"assemblePipeTree", {"robot1", "o1", "o4"}}},
      {{"pickUp", {"robot1", "o2"}}, {"handoverBearing", {"robot1", "o2", "robot2"}}},
      {{"pickUp", {"robot1", "o2"}}, {"putDown", {"robot1", "o2"}}}};
  for (const auto& plan : plans) {
    const json motions = MotionsForPlan(world, LinearTree(plan));
    std::map<std::string, std::vector<double>> at;
    for (int r = 0; r < world.num_robots(); ++r) {
      const auto& q = world.home(r);
      at[world.scene().robots[static_cast<std::size_t>(r)].name] = std::vector<double>(q.data(), q.data() + q.size());
    }
    const std::map<std::string, std::vector<double>> home = at;
    for (std::size_t i = 0; i < plan.size(); ++i) {
      const std::string id = NodeId(i);
      ASSERT_TRUE(motions.contains(id)) << plan[i].first << " has no parts: " << motions.dump().substr(0, 300);
      std::size_t moves = 0;
      for (const auto& part : motions[id]) {
        if (!part.contains("path")) {
          EXPECT_EQ(part["grip"], "close") << plan[i].first;  // a handover's grip
          continue;
        }
        ++moves;
        const std::string robot = part["robot"];
        EXPECT_EQ(part["from"].get<std::vector<double>>(), at.at(robot)) << plan[i].first << " " << robot;
        at[robot] = part["path"].back().get<std::vector<double>>();
      }
      EXPECT_GT(moves, 0u) << plan[i].first;
      for (const auto& [robot, q] : at) {
        ASSERT_EQ(q.size(), home.at(robot).size());
        for (std::size_t j = 0; j < q.size(); ++j) EXPECT_NEAR(q[j], home.at(robot)[j], 1e-9) << plan[i].first << " " << robot;
      }
    }
    if (plan[1].first == "handoverBearing") {  // the giver's present, the taker's approach + grip, ...
      const json& h = motions["n1"];
      ASSERT_GE(h.size(), 4u);
      EXPECT_EQ(h[0]["robot"], "robot1");
      EXPECT_EQ(h[0]["move_to"], "o2@handover");
      EXPECT_TRUE(h[0].contains("at"));
      EXPECT_EQ(h[1]["robot"], "robot2");
      EXPECT_EQ(h[1]["move_to"], "o2@handover");
      EXPECT_EQ(h[2]["grip"], "close");
      EXPECT_EQ(h[2]["robot"], "robot2");
    }
    if (plan[1].first == "putDown") {  // the return lets go of o2 where it started
      bool released = false;
      for (const auto& part : motions["n1"]) released = released || (part.value("grip", "") == "open" && part["move_to"] == "o2@start");
      EXPECT_TRUE(released) << motions["n1"].dump().substr(0, 400);
    }
  }
}

// Two requests of one scene planned at the same time each report their own geometry
// counters, not the shared World's: each issues as many collision predicates (checks +
// cache hits) as when it runs alone on a fresh World, and its checks never include the
// other's. (Separate backends, so that the extern* cache does not answer one request with
// the other's results and both really ask the World.)
TEST(TampSceneStore, ConcurrentRequestsCountTheirOwnGeometry) {
  PlanJob job;
  job.domain = Read(Scenarios() / "bartender/domain.kab");
  job.problem = Read(Scenarios() / "bartender/problem.kab");
  auto queries = [](const json& g) { return g["collision_checks"].get<long>() + g["predicate_cache_hits"].get<long>(); };
  json solo;
  {
    SceneStore store({}, {}, Roots());
    job.scene = store.Get(BartenderDoc()).scene;
    KnowledgeBackend backend;
    const PlanOutcome out = backend.Plan(job, {});
    ASSERT_EQ(out.status, PlanOutcome::Status::kSolved) << out.message;
    solo = out.stats["geometry"];
  }
  ASSERT_GT(queries(solo), 0);
  SceneStore store({}, {}, Roots());
  job.scene = store.Get(BartenderDoc()).scene;
  const tamp::GeometryStats before = job.scene->world->stats();
  KnowledgeBackend first, second;
  PlanOutcome a, b;
  std::latch start(2);
  std::thread ta([&] {
    start.arrive_and_wait();
    a = first.Plan(job, {});
  });
  std::thread tb([&] {
    start.arrive_and_wait();
    b = second.Plan(job, {});
  });
  ta.join();
  tb.join();
  ASSERT_EQ(a.status, PlanOutcome::Status::kSolved) << a.message;
  ASSERT_EQ(b.status, PlanOutcome::Status::kSolved) << b.message;
  const json ga = a.stats["geometry"], gb = b.stats["geometry"];
  EXPECT_EQ(queries(ga), queries(solo)) << ga.dump() << " vs solo " << solo.dump();
  EXPECT_EQ(queries(gb), queries(solo)) << gb.dump() << " vs solo " << solo.dump();
  const tamp::GeometryStats after = job.scene->world->stats();
  EXPECT_LE(ga["collision_checks"].get<long>() + gb["collision_checks"].get<long>(),
            after.collision_checks - before.collision_checks);
  EXPECT_LE(ga["ik_calls"].get<long>() + gb["ik_calls"].get<long>(), after.ik_calls - before.ik_calls);
}

// The execution context times each joint with its URDF velocity limit (generated URDF:
// the project's arm with a different limit per joint, one of them 0 = unspecified, which
// falls back to the simulated 2 rad/s).
TEST(TampSceneStore, ExecutionContextUsesUrdfVelocityLimits) {
  testing::TempDir root("kaboum-tamp-velocity");
  fs::create_directories(root.path() / "robots");
  fs::create_directories(root.path() / "bartender");
  std::string urdf = Read(Scenarios() / "robots/kaboum_arm6.urdf");
  const std::vector<std::string> velocity = {"0.5", "0.75", "1.25", "1.5", "0", "2.5"};
  std::size_t at = 0;
  for (const auto& v : velocity) {
    at = urdf.find("velocity=\"1\"", at);
    ASSERT_NE(at, std::string::npos);
    urdf.replace(at, 12, "velocity=\"" + v + "\"");
    ++at;
  }
  std::ofstream(root.path() / "robots/arm.urdf") << urdf;
  std::string scene = Read(Scenarios() / "bartender/scene.json");
  for (std::size_t p; (p = scene.find("../robots/kaboum_arm6.urdf")) != std::string::npos;) scene.replace(p, 26, "../robots/arm.urdf");
  const json doc = {{"format", kTampSceneFormat}, {"dir", "bartender"}, {"scene", scene}};
  const TampScene loaded = LoadTampScene(doc, {root.path()});
  for (const std::string robot : {"robotleft", "robotright"}) {
    const auto v = loaded.execution["world"]["robots"][robot]["max_velocity"].get<std::vector<double>>();
    EXPECT_EQ(v, (std::vector<double>{0.5, 0.75, 1.25, 1.5, 2.0, 2.5})) << robot;
  }
}

// With ../shared/data, REMOVE n runs the UR5, and its context has the UR5's URDF limits.
TEST(TampSceneStore, ExecutionContextUsesUr5VelocityLimits) {
  KABOUM_REQUIRE_SHARED_DATA("robots/ur5");
  const json doc = {{"format", kTampSceneFormat}, {"dir", "remove_n"}, {"scene", Read(Scenarios() / "remove_n/scene.json")}};
  const TampScene loaded = LoadTampScene(doc, {Scenarios(), fs::weakly_canonical(testing::SharedDataDir())});
  EXPECT_EQ(loaded.execution["world"]["robots"]["arm"]["max_velocity"].get<std::vector<double>>(),
            (std::vector<double>{3.15, 3.15, 3.15, 3.2, 3.2, 3.2}));
}

}  // namespace
}  // namespace kaboum::server
