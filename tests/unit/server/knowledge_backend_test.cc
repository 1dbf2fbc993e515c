#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "kaboum/protocol/plan_tree.h"
#include "kaboum/server/knowledge_backend.h"
#include "kaboum/testing/data.h"

namespace kaboum::server {
namespace {

using nlohmann::json;

std::string Read(const std::string& relative) {
  std::ifstream in(testing::SourceDir() / relative);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

PlanOutcome PlanDemo(KnowledgeBackend& backend, SceneStore& store, const std::string& domain,
                     const std::string& problem, const std::string& scene) {
  PlanJob job;
  job.domain = Read(domain);
  job.problem = Read(problem);
  job.scene = store.Get(Read(scene)).scene;
  job.options.time_limit_s = 30;
  return backend.Plan(job, {});
}

// Collects the sensed literals of a protocol tree.
void Sensed(const json& node, std::set<std::string>& out) {
  if (node["kind"] == "sense") {
    out.insert(node["sensed"].get<std::string>());
    for (const auto& [o, child] : node["branches"].items()) Sensed(child, out);
  } else if (node["kind"] == "action") {
    Sensed(node["next"], out);
  }
}

// BARTENDER with the demo fact scene is solved, validated, and senses both bottles.
TEST(KnowledgeBackend, SolvesBartenderDemo) {
  KnowledgeBackend backend;
  SceneStore store;
  const auto out = PlanDemo(backend, store, "data/demo/bartender.kab", "data/domains/bartender_2.kab",
                            "data/demo/bartender.scene.json");
  ASSERT_EQ(out.status, PlanOutcome::Status::kSolved) << out.reason << ": " << out.message;
  EXPECT_TRUE(out.stats["validated"].get<bool>());
  protocol::ValidatePlanTree(out.tree);
  std::set<std::string> sensed;
  Sensed(out.tree, sensed);
  EXPECT_EQ(sensed, (std::set<std::string>{"isEmptyBottle(bottle0)", "isEmptyBottle(bottle2)"}))
      << out.stats["plan_text"].get<std::string>();
}

// FORCE SENSING and REMOVE 5 are solved and validated; REMOVE has no sensing.
TEST(KnowledgeBackend, SolvesForceSensingAndRemoveFive) {
  KnowledgeBackend backend;
  SceneStore store;
  auto fs = PlanDemo(backend, store, "data/domains/force_sensing.kab",
                     "data/domains/force_sensing_2.kab", "data/demo/force_sensing.scene.json");
  ASSERT_EQ(fs.status, PlanOutcome::Status::kSolved) << fs.message;
  EXPECT_EQ(protocol::ComputePlanTreeStats(fs.tree).leaves, 4u);
  auto rm = PlanDemo(backend, store, "data/domains/remove_n.kab", "data/demo/remove_5.kab",
                     "data/demo/remove_5.scene.json");
  ASSERT_EQ(rm.status, PlanOutcome::Status::kSolved) << rm.message;
  const auto stats = protocol::ComputePlanTreeStats(rm.tree);
  EXPECT_EQ(stats.actions, 5u);
  EXPECT_EQ(stats.sensing, 0u);
  // Dependencies of the scene: obj5 before obj4 before obj2 before obj1.
  std::vector<std::string> order;
  for (const json* n = &rm.tree; (*n)["kind"] == "action"; n = &(*n)["next"]) {
    order.push_back((*n)["args"][0]);
  }
  auto pos = [&](const std::string& o) { return std::find(order.begin(), order.end(), o) - order.begin(); };
  EXPECT_LT(pos("obj5"), pos("obj4"));
  EXPECT_LT(pos("obj4"), pos("obj2"));
  EXPECT_LT(pos("obj2"), pos("obj1"));
  EXPECT_LT(pos("obj3"), pos("obj1"));
}

// The extern* cache is shared across requests on one scene: the second plan hits it.
TEST(KnowledgeBackend, SharesExternCacheAcrossRequests) {
  KnowledgeBackend backend;
  SceneStore store;
  auto first = PlanDemo(backend, store, "data/domains/remove_n.kab", "data/demo/remove_5.kab",
                        "data/demo/remove_5.scene.json");
  auto second = PlanDemo(backend, store, "data/domains/remove_n.kab", "data/demo/remove_5.kab",
                         "data/demo/remove_5.scene.json");
  ASSERT_EQ(second.status, PlanOutcome::Status::kSolved);
  EXPECT_GT(second.stats["extern_cache_hits"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(second.stats["extern_cache_size"], first.stats["extern_cache_size"]);
}

// Bad input is an outcome, not an exception: malformed domain/problem, missing fact table.
TEST(KnowledgeBackend, ReportsBadInput) {
  KnowledgeBackend backend;
  SceneStore store;
  PlanJob job;
  job.domain = "domain oops (";
  job.problem = "";
  auto out = backend.Plan(job, {});
  EXPECT_EQ(out.status, PlanOutcome::Status::kBadInput);
  EXPECT_EQ(out.reason, protocol::reason::kMalformedDomain);
  job.domain = Read("data/domains/remove_n.kab");
  job.problem = "problem nope for removeN objects: x : undeclaredType end";
  out = backend.Plan(job, {});
  EXPECT_EQ(out.reason, protocol::reason::kMalformedProblem);
  job.problem = Read("data/demo/remove_5.kab");
  job.scene = store.Get(R"({"externs": {}})").scene;
  out = backend.Plan(job, {});
  EXPECT_EQ(out.reason, protocol::reason::kBadScene);
  EXPECT_NE(out.message.find("graspMotionCollides"), std::string::npos);
}

}  // namespace
}  // namespace kaboum::server
