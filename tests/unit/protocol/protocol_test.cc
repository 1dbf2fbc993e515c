#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <random>
#include <set>
#include <thread>

#include "kaboum/common/error.h"
#include "kaboum/protocol/dds.h"
#include "kaboum/protocol/plan_tree.h"

namespace kaboum::protocol {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

// A private loopback domain per test process so concurrent test runs never see each other.
DdsConfig PrivateDomain() {
  DdsConfig c;
  c.domain_id = static_cast<std::uint32_t>(100 + (::getpid() % 100));
  c.xml = LoopbackXml("unit-protocol-" + std::to_string(::getpid()), DdsRole::kService, 8);
  return c;
}

json SampleTree() {
  return json::parse(R"J({"id":"n0","kind":"action","action":"pickUp","args":["b0","left","l0"],
    "next":{"id":"n1","kind":"sense","action":"senseIfEmpty","args":["b0"],"sensed":"isEmpty(b0)",
      "branches":{"true":{"id":"n2","kind":"action","action":"putDown","args":["b0","left","dw"],
                          "next":{"id":"n3","kind":"goal"}},
                  "false":{"id":"n4","kind":"goal"}}}})J");
}

// A sample written by a Writer arrives intact at a Reader of the same participant's domain.
TEST(Dds, RoundTripsEveryFieldOfPlanRequest) {
  Participant p(PrivateDomain());
  Writer<PlanRequest> w(p);
  Reader<PlanRequest> r(p);
  ASSERT_TRUE(w.WaitForReaders(1, 5s));
  PlanRequest in{"c1", "r1", std::string(200000, 'd'), "problem", "abc", "{}", "{\"x\":1}"};
  w.Write(in);
  ASSERT_TRUE(r.WaitForData(5s));
  const auto out = r.Take();
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].client_id, "c1");
  EXPECT_EQ(out[0].request_id, "r1");
  EXPECT_EQ(out[0].domain, in.domain);
  EXPECT_EQ(out[0].problem, "problem");
  EXPECT_EQ(out[0].scene_hash, "abc");
  EXPECT_EQ(out[0].scene_inline, "{}");
  EXPECT_EQ(out[0].options_json, "{\"x\":1}");
}

// Status topics are durable: a reader created after the write still sees the last value.
TEST(Dds, StatusIsDurableForLateJoiners) {
  Participant p(PrivateDomain());
  Writer<PlanStatus> w(p);
  PlanStatus s;
  s.client_id = "c";
  s.request_id = "late";
  s.state = RequestState::kPlanning;
  s.progress = 0.5;
  w.Write(s);
  s.state = RequestState::kSucceeded;
  w.Write(s);
  Reader<PlanStatus> r(p);
  ASSERT_TRUE(r.WaitForData(5s));
  const auto out = r.Take();
  ASSERT_EQ(out.size(), 1u);  // keep-last-1 per request: only the current state
  EXPECT_EQ(out[0].state, RequestState::kSucceeded);
  EXPECT_DOUBLE_EQ(out[0].progress, 0.5);
}

// A reader with a keep_last history sees every state a step instance went through, written
// back to back before it takes, in order; a reader with the profile's history only the last.
TEST(Dds, KeepLastReaderSeesEveryValueOfAnInstance) {
  Participant p(PrivateDomain());
  Writer<ExecutionStatus> w(p);
  Reader<ExecutionStatus> every(p, 8);
  Reader<ExecutionStatus> last(p);
  ASSERT_TRUE(w.WaitForReaders(2, 5s));
  ExecutionStatus s;
  s.source = "exec#1";
  s.slot = 1;
  s.step = 3;
  s.client_id = "c";
  s.request_id = "r";
  s.node_id = "n3";
  for (const StepState state : {StepState::kRunning, StepState::kSucceeded}) {
    s.state = state;
    w.Write(s);
  }
  std::vector<ExecutionStatus> seen;
  for (int i = 0; i < 50 && seen.size() < 2; ++i) {
    every.WaitForData(100ms);
    for (auto& x : every.Take()) seen.push_back(std::move(x));
  }
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[0].state, StepState::kRunning);
  EXPECT_EQ(seen[1].state, StepState::kSucceeded);
  ASSERT_TRUE(last.WaitForData(5s));
  std::this_thread::sleep_for(50ms);  // both samples have arrived (the other reader has them)
  const auto latest = last.Take();
  ASSERT_EQ(latest.size(), 1u);
  EXPECT_EQ(latest[0].state, StepState::kSucceeded);
}

// WaitForReaders times out (returns false) when nobody listens, and a WaitSet wakes on Wake.
TEST(Dds, WaitsTimeOutAndWake) {
  Participant p(PrivateDomain());
  Writer<Cancel> w(p);
  EXPECT_FALSE(w.WaitForReaders(1, 50ms));
  WaitSet ws(p);
  std::thread t([&] { ws.Wake(); });
  EXPECT_TRUE(ws.Wait(5s));
  t.join();
  EXPECT_FALSE(ws.Wait(10ms));
}

// The loopback XML names 127.0.0.1, disables multicast and rejects bad tags; a service
// takes a participant index among max_services, a client none and probes those
// max_services ports.
TEST(Topics, LoopbackXmlIsLoopbackOnly) {
  for (const DdsRole role : {DdsRole::kService, DdsRole::kClient}) {
    const std::string xml = LoopbackXml("t-1", role, 4);
    EXPECT_NE(xml.find("127.0.0.1"), std::string::npos);
    EXPECT_NE(xml.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos);
    EXPECT_NE(xml.find("<Tag>t-1</Tag>"), std::string::npos);
  }
  const std::string service = LoopbackXml("t-1", DdsRole::kService, 4);
  EXPECT_NE(service.find("<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>4<"),
            std::string::npos);
  const std::string client = LoopbackXml("t-1", DdsRole::kClient, 4);
  EXPECT_NE(client.find("<ParticipantIndex>none</ParticipantIndex><MaxAutoParticipantIndex>4<"),
            std::string::npos);
  EXPECT_NE(ClientDiscoveryXml().find("<ParticipantIndex>none</ParticipantIndex>"),
            std::string::npos);
  EXPECT_THROW(LoopbackXml("bad tag<"), InvalidArgument);
  EXPECT_THROW(LoopbackXml("", DdsRole::kService, 0), InvalidArgument);
  EXPECT_THROW(LoopbackXml("", DdsRole::kClient, 120), InvalidArgument);
}

// Cyclone's logged causes map to the resource, its limit (from the configuration) and the
// setting that raises it; other failures are not shortages.
TEST(Topics, DiagnoseDdsFailureNamesTheResource) {
  const auto index = DiagnoseDdsFailure(DDS_RETCODE_ERROR,
                                        {"Failed to find a free participant index for domain 91"},
                                        LoopbackXml("t", DdsRole::kService, 4));
  ASSERT_TRUE(index.has_value());
  EXPECT_EQ(index->resource, "DDS participant indices");
  EXPECT_NE(index->limit.find("4 per host and domain"), std::string::npos) << index->limit;
  EXPECT_NE(index->setting.find("Discovery/MaxAutoParticipantIndex"), std::string::npos);
  const auto fds =
      DiagnoseDdsFailure(DDS_RETCODE_ERROR, {"rtps_init: can't allocate sock waitset"}, "");
  ASSERT_TRUE(fds.has_value());
  EXPECT_EQ(fds->resource, "file descriptors");
  EXPECT_NE(fds->setting.find("ulimit -n"), std::string::npos);
  EXPECT_EQ(DiagnoseDdsFailure(DDS_RETCODE_OUT_OF_RESOURCES, {}, "")->resource, "DDS resources");
  EXPECT_FALSE(DiagnoseDdsFailure(DDS_RETCODE_ERROR, {"invalid configuration"}, "").has_value());
  const DdsResourceError e(*index, "dds_create_domain(91) failed");
  EXPECT_NE(std::string(e.what()).find("out of DDS participant indices"), std::string::npos);
}

// Splitting a tree gives one branch per linear segment, and sensing outcomes point at them.
TEST(PlanTree, SplitsAtSensingNodes) {
  const json tree = SampleTree();
  ValidatePlanTree(tree);
  const auto branches = SplitIntoBranches(tree);
  ASSERT_EQ(branches.size(), 3u);
  EXPECT_EQ(branches[0]["steps"].size(), 1u);
  EXPECT_EQ(branches[0]["sense"]["node"], "n1");
  const std::uint32_t t = branches[0]["sense"]["outcomes"]["true"];
  const std::uint32_t f = branches[0]["sense"]["outcomes"]["false"];
  EXPECT_EQ(branches[t]["steps"][0]["action"], "putDown");
  EXPECT_TRUE(branches[f]["steps"].empty());
  EXPECT_TRUE(branches[f]["sense"].is_null());
  const auto stats = ComputePlanTreeStats(tree);
  EXPECT_EQ(stats.actions, 2u);
  EXPECT_EQ(stats.sensing, 1u);
  EXPECT_EQ(stats.leaves, 2u);
  EXPECT_NE(RenderPlanTree(tree).find("? senseIfEmpty(b0)"), std::string::npos);
}

// Property: for random trees, every node appears in exactly one branch (independent count).
TEST(PlanTree, RandomTreesSplitIntoDisjointCover) {
  std::mt19937 rng(1234);
  for (int trial = 0; trial < 50; ++trial) {
    int next_id = 0;
    std::function<json(int)> make = [&](int depth) -> json {
      const std::string id = "n" + std::to_string(next_id++);
      const int pick = depth > 6 ? 0 : static_cast<int>(rng() % 3);
      if (pick == 0) return {{"id", id}, {"kind", "goal"}};
      if (pick == 1)
        return {{"id", id}, {"kind", "action"}, {"action", "a"}, {"next", make(depth + 1)}};
      return {{"id", id},
              {"kind", "sense"},
              {"action", "s"},
              {"branches", {{"true", make(depth + 1)}, {"false", make(depth + 1)}}}};
    };
    const json tree = make(0);
    ValidatePlanTree(tree);
    const auto stats = ComputePlanTreeStats(tree);
    std::set<std::string> seen;
    std::size_t ends = 0;
    for (const auto& b : SplitIntoBranches(tree)) {
      for (const auto& s : b["steps"]) EXPECT_TRUE(seen.insert(s["node"]).second);
      if (!b["sense"].is_null()) {
        EXPECT_TRUE(seen.insert(b["sense"]["node"]).second);
      } else {
        ++ends;
      }
    }
    EXPECT_EQ(seen.size(), stats.actions + stats.sensing);
    EXPECT_EQ(ends, stats.leaves);
  }
}

// Malformed trees are rejected with the offending node named.
TEST(PlanTree, RejectsMalformedTrees) {
  json t = SampleTree();
  t["next"]["branches"] = json::object();
  EXPECT_THROW(ValidatePlanTree(t), InvalidArgument);
  json dup = SampleTree();
  dup["next"]["id"] = "n0";
  EXPECT_THROW(ValidatePlanTree(dup), InvalidArgument);
  EXPECT_THROW(ValidatePlanTree(json::parse(R"({"id":"x","kind":"jump"})")), InvalidArgument);
}

}  // namespace
}  // namespace kaboum::protocol
