// libFuzzer target for the daemon's handling of a PlanRequest sample as it arrives from DDS,
// without DDS: the input is split at NUL bytes into the sample's seven string fields
// (client_id, request_id, domain, problem, scene_hash, scene_inline, options_json), then
// it follows kaboumd's path (server/src/daemon.cc Accept + Process):
//   CheckPlanRequest -> SceneStore::Get (inline scene) -> KnowledgeBackend::Plan (tiny
//   limits) -> protocol::ValidatePlanTree + SplitIntoBranches of a found plan.
// Properties: a rejected request has a reason and a message; the scene store throws only
// InvalidArgument; the backend never throws for bad input (its contract) and a plan it
// returns is a valid protocol tree that splits into branches.

#include <stop_token>

#include "fuzz_support.h"
#include "kaboum/protocol/plan_tree.h"
#include "kaboum/server/knowledge_backend.h"
#include "kaboum/server/request_check.h"
#include "kaboum/server/scene_store.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace kaboum;
  const auto f = fuzz::SplitFields(data, size, 7);
  const protocol::PlanRequest request{f[0], f[1], f[2], f[3], f[4], f[5], f[6]};
  server::ServerLimits config;
  config.max_payload_bytes = 1u << 14;  // small, so the size check is reachable
  config.default_time_limit_s = 0.2;
  config.max_time_limit_s = 0.2;
  const server::RequestCheck check = server::CheckPlanRequest(request, config);
  if (!check) {
    fuzz::Require(!check.error().kind.empty() && !check.error().message.empty());
    return 0;
  }
  server::PlanJob job;
  job.domain = request.domain;
  job.problem = request.problem;
  job.options = check->options;
  job.options.time_limit_s = check->time_limit_s;
  if (job.options.max_expansions == 0 || job.options.max_expansions > 200) {
    job.options.max_expansions = 200;
  }
  if (!request.scene_inline.empty()) {
    server::SceneStore scenes;
    try {
      job.scene = scenes.Get(request.scene_inline).scene;
    } catch (const InvalidArgument&) {
      return 0;  // the daemon rejects it: bad_scene
    }
  }
  server::KnowledgeBackend backend;  // extern* caches in memory, fresh per input
  std::stop_source stop;
  const server::PlanOutcome out = backend.Plan(job, stop.get_token());
  if (out.status == server::PlanOutcome::Status::kSolved) {
    protocol::ValidatePlanTree(out.tree);  // throws (= a finding) on a malformed tree
    fuzz::Require(!protocol::SplitIntoBranches(out.tree).empty());
  } else if (out.status == server::PlanOutcome::Status::kBadInput) {
    fuzz::Require(!out.reason.empty() && !out.message.empty());  // the rejection says why
  }
  return 0;
}
