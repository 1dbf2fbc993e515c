// Several daemons on one machine sharing one scene cache folder (docs/deploy.md, Several
// daemons): a scene one daemon preprocessed is loaded from the folder by another, which does
// not preprocess it again; its stats count a shared hit. Each daemon here has its own state
// folder and its own discovery tag, so each request reaches exactly one of them.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "harness.h"
#include "kaboum/client/client.h"
#include "kaboum/testing/data.h"

namespace kaboum::client {
namespace {

namespace fs = std::filesystem;
using namespace integration;
using nlohmann::json;
using protocol::RequestState;

constexpr auto kTimeout = 180s;  // BARTENDER's first preprocessing on a loaded CI machine

fs::path ScenariosDir() { return fs::weakly_canonical(testing::SourceDir() / "scenarios"); }

// `domain_offset` 1 puts the system on the next domain id: this process then has a client of
// each system at the same time (Cyclone takes one configuration, so one discovery tag, per
// domain and process).
SystemSetup SharingSetup(const fs::path& cache, std::uint32_t domain_offset = 0) {
  SystemSetup setup;
  setup.isolation.domain_id = 120 + (setup.isolation.domain_id - 120 + domain_offset) % 100;
  setup.daemon_args = {"--cache-dir", cache.string(), "--scene-root", ScenariosDir().string()};
  return setup;
}

Submission Bartender() {
  const fs::path d = ScenariosDir() / "bartender";
  Submission s;
  s.domain = ReadFile((d / "domain.kab").string());
  s.problem = ReadFile((d / "problem.kab").string());
  s.scene_inline = TampSceneDocument("bartender", ReadFile((d / "scene.json").string()));
  return s;
}

// Plans `sub` (planning only) on `sys`; returns the request's stats.
json PlanOn(System& sys, Submission sub) {
  Client client(sys.Options());
  EXPECT_TRUE(client.WaitForDaemon(60s)) << sys.Logs();
  sub.options_json = json{{"execute", false}}.dump();
  const WatchResult r = client.Watch(client.Submit(sub), {}, kTimeout);
  EXPECT_FALSE(r.timed_out) << sys.Logs();
  EXPECT_EQ(r.final_status.state, RequestState::kSucceeded) << r.final_status.message << sys.Logs();
  return r.final_status.stats_json.empty() ? json::object()
                                           : json::parse(r.final_status.stats_json);
}

json DaemonStats(System& sys) {
  Client client(sys.Options());
  const protocol::Reply reply = client.Command("stats", nullptr, 30s);
  EXPECT_TRUE(reply.ok) << reply.message;
  return json::parse(reply.body_json);
}

// Daemon A preprocesses a fact-table scene and BARTENDER's TAMP scene; daemon B, on the
// same cache folder, plans the same tasks from A's entries: it preprocesses nothing and
// counts two shared hits.
TEST(SceneShare, SceneOfOneDaemonIsLoadedByAnother) {
  testing::TempDir cache("kaboum-shared-cache");
  System a(SharingSetup(cache.path())), b(SharingSetup(cache.path()));
  const Submission facts = SubmissionFor(Scenario("remove_5"));
  EXPECT_EQ(PlanOn(a, facts)["scene_source"], "preprocessed");
  EXPECT_EQ(PlanOn(a, Bartender())["scene_source"], "preprocessed");
  EXPECT_EQ(PlanOn(b, facts)["scene_source"], "disk");
  EXPECT_EQ(PlanOn(b, Bartender())["scene_source"], "disk");
  const json stats_a = DaemonStats(a), stats_b = DaemonStats(b);
  EXPECT_EQ(stats_a["scenes_preprocessed"], 2) << stats_a.dump();
  EXPECT_EQ(stats_b["scenes_preprocessed"], 0) << stats_b.dump();
  EXPECT_EQ(stats_b["scene_disk_hits"], 2) << stats_b.dump();
  EXPECT_EQ(stats_b["scene_shared_hits"], 2) << stats_b.dump();
}

// A new scene asked of both daemons at the same moment is preprocessed by one of them; the
// other waits for it on the folder's lock and loads its entry.
TEST(SceneShare, SimultaneousFirstRequestsPreprocessOnce) {
  testing::TempDir cache("kaboum-shared-cache");
  System a(SharingSetup(cache.path())), b(SharingSetup(cache.path(), 1));
  {  // both daemons discovered before the race starts
    Client ca(a.Options()), cb(b.Options());
    ASSERT_TRUE(ca.WaitForDaemon(60s)) << a.Logs();
    ASSERT_TRUE(cb.WaitForDaemon(60s)) << b.Logs();
  }
  const Submission sub = Bartender();
  json from_a, from_b;
  std::thread ta([&] { from_a = PlanOn(a, sub); });
  std::thread tb([&] { from_b = PlanOn(b, sub); });
  ta.join();
  tb.join();
  const json stats_a = DaemonStats(a), stats_b = DaemonStats(b);
  EXPECT_EQ(stats_a["scenes_preprocessed"].get<int>() + stats_b["scenes_preprocessed"].get<int>(),
            1)
      << stats_a.dump() << "\n"
      << stats_b.dump();
  EXPECT_EQ(stats_a["scene_shared_hits"].get<int>() + stats_b["scene_shared_hits"].get<int>(), 1)
      << stats_a.dump() << "\n"
      << stats_b.dump();
  EXPECT_NE(from_a["scene_source"], from_b["scene_source"]) << from_a.dump() << from_b.dump();
}

}  // namespace
}  // namespace kaboum::client
