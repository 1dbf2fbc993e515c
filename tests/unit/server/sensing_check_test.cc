#include <gtest/gtest.h>

#include <functional>

#include "kaboum/protocol/plan_tree.h"
#include "kaboum/server/sensing_check.h"

namespace kaboum::server {
namespace {

using nlohmann::json;
using Kind = SensingDecision::Kind;

// pick(x); look(x)? [true] drop(x); goal  [false] goal
json Tree() {
  return json::parse(R"J({"id":"a","kind":"action","action":"pick","args":["x"],"next":
    {"id":"s","kind":"sense","action":"look","args":["x"],"sensed":"isEmpty(x)","branches":
      {"true":{"id":"t","kind":"action","action":"drop","args":["x"],"next":{"id":"g1","kind":"goal"}},
       "false":{"id":"g2","kind":"goal"}}}})J");
}

protocol::SensingUpdate Update(const std::string& node, const std::string& outcome) {
  return {"c", "r", node, "exec", outcome, 0, ""};
}

// A sensing outcome selects the branch of that outcome and reports the steps executed up
// to and including the sensing step (with its outcome) as history.
TEST(CheckSensingUpdate, OutcomeSelectsItsBranch) {
  const auto branches = protocol::SplitIntoBranches(Tree());
  for (const char* outcome : {"true", "false"}) {
    const SensingDecision d = CheckSensingUpdate(Update("s", outcome), branches);
    ASSERT_EQ(d.kind, Kind::kNextBranch) << d.message;
    EXPECT_EQ(d.next_branch, branches[0]["sense"]["outcomes"][outcome].get<std::uint32_t>());
    ASSERT_EQ(d.executed.size(), 2u);
    EXPECT_EQ(d.executed[0].action, "pick");
    EXPECT_EQ(d.executed[0].args, std::vector<std::string>{"x"});
    EXPECT_EQ(d.executed[1].observation, "isEmpty(x)");
    EXPECT_EQ(d.executed[1].outcome, outcome);
  }
  const SensingDecision t = CheckSensingUpdate(Update("s", "true"), branches);
  EXPECT_EQ(branches[t.next_branch]["steps"][0]["action"], "drop");
}

// Property: "failed" at any action or sensing node of the tree asks for a replan naming
// that node's step, with exactly the steps of its branch before it as history (oracle: a
// walk of the tree itself, independent of the branch split).
TEST(CheckSensingUpdate, FailureAtEveryNodeReplansFromTheStepsBeforeIt) {
  const json tree = Tree();
  const auto branches = protocol::SplitIntoBranches(tree);
  std::size_t checked = 0;
  // Walks the tree, tracking the actions since the last sensing step (a branch's steps).
  std::function<void(const json&, std::vector<std::string>)> walk = [&](const json& n,
                                                                          std::vector<std::string> before) {
    if (n["kind"] == "goal") return;
    const SensingDecision d = CheckSensingUpdate(Update(n["id"], "failed"), branches);
    ASSERT_EQ(d.kind, Kind::kReplan) << n["id"];
    EXPECT_EQ(d.failed_action, protocol::StepLabel(n));
    ASSERT_EQ(d.executed.size(), before.size()) << n["id"];
    for (std::size_t i = 0; i < before.size(); ++i) EXPECT_EQ(d.executed[i].action, before[i]);
    ++checked;
    if (n["kind"] == "sense") {
      for (const auto& [o, child] : n["branches"].items()) walk(child, {});
    } else {
      before.push_back(n["action"]);
      walk(n["next"], before);
    }
  };
  walk(tree, {});
  EXPECT_EQ(checked, 3u);
}

// An observation the sensing step has no branch for asks for a replan from the knowledge
// after it (the steps and the observation are history), with no failed step.
TEST(CheckSensingUpdate, UnexpectedObservationReplans) {
  json tree = Tree();
  tree["next"]["branches"].erase("false");
  const auto branches = protocol::SplitIntoBranches(tree);
  const SensingDecision d = CheckSensingUpdate(Update("s", "false"), branches);
  ASSERT_EQ(d.kind, Kind::kReplan) << d.message;
  EXPECT_TRUE(d.failed_action.empty());
  ASSERT_EQ(d.executed.size(), 2u);
  EXPECT_EQ(d.executed[1].outcome, "false");
  EXPECT_NE(d.message.find("unexpected observation isEmpty(x) = false"), std::string::npos) << d.message;
}

// Bad updates (unknown node, unknown outcome, a sensing outcome for a plain step) are
// kBadUpdate with a message naming node and outcome.
TEST(CheckSensingUpdate, RejectsUpdatesThePlanDoesNotHave) {
  const auto branches = protocol::SplitIntoBranches(Tree());
  for (const auto& u : {Update("ghost", "true"), Update("s", "maybe"), Update("a", "true"),
                        Update("s", "kinda"), Update("g1", "failed"), Update("", "")}) {
    const SensingDecision d = CheckSensingUpdate(u, branches);
    EXPECT_EQ(d.kind, Kind::kBadUpdate) << u.node_id << " " << u.outcome;
    EXPECT_NE(d.message.find("'" + u.outcome + "'"), std::string::npos) << d.message;
  }
  EXPECT_EQ(CheckSensingUpdate(Update("s", "true"), {}).kind, Kind::kBadUpdate);
}

}  // namespace
}  // namespace kaboum::server
