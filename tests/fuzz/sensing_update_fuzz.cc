// libFuzzer target for the daemon's handling of a SensingUpdate sample from kaboum-exec,
// without DDS: the input is split at NUL bytes into a plan tree (JSON) and the sample's
// node_id, outcome and knowledge_json fields. A tree that is not valid JSON or fails
// protocol::ValidatePlanTree is replaced by a fixed valid one (the daemon only holds trees
// that passed), then it follows kaboumd's path (server/src/daemon.cc HandleSensing):
//   protocol::SplitIntoBranches -> CheckSensingUpdate.
// Properties: CheckSensingUpdate never throws; a next branch exists; a replan says why,
// names the failed step or reports the observation, and reports no more steps than a
// branch has (+ the sensing step); a bad update says why.

#include "fuzz_support.h"
#include "kaboum/protocol/plan_tree.h"
#include "kaboum/server/sensing_check.h"

namespace {
const char* kDefaultTree = R"J({"id":"a","kind":"action","action":"pick","args":["x"],"next":
  {"id":"s","kind":"sense","action":"look","args":["x"],"sensed":"isEmpty(x)","branches":
    {"true":{"id":"t","kind":"action","action":"drop","args":["x"],"next":{"id":"g1","kind":"goal"}},
     "false":{"id":"g2","kind":"goal"}}}})J";
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace kaboum;
  using nlohmann::json;
  const auto f = fuzz::SplitFields(data, size, 4);
  json tree;
  try {
    tree = json::parse(f[0]);
    protocol::ValidatePlanTree(tree);
  } catch (const json::exception&) {
    tree = json::parse(kDefaultTree);
  } catch (const Error&) {
    tree = json::parse(kDefaultTree);
  }
  const std::vector<json> branches = protocol::SplitIntoBranches(tree);
  const protocol::SensingUpdate update{"c", "r", f[1], "exec", f[2], 0, f[3]};
  const server::SensingDecision d = server::CheckSensingUpdate(update, branches);
  std::size_t longest = 0;
  for (const auto& b : branches) longest = std::max<std::size_t>(longest, b["steps"].size());
  switch (d.kind) {
    case server::SensingDecision::Kind::kNextBranch:
      fuzz::Require(d.next_branch < branches.size() && !d.executed.empty());
      break;
    case server::SensingDecision::Kind::kReplan:
      fuzz::Require(!d.message.empty() && d.executed.size() <= longest + 1 &&
                    (!d.failed_action.empty() || !d.executed.empty()));
      break;
    case server::SensingDecision::Kind::kBadUpdate:
      fuzz::Require(!d.message.empty());
      break;
  }
  return 0;
}
