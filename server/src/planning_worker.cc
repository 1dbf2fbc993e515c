#include "kaboum/server/planning_worker.h"

#include <spdlog/spdlog.h>

#include "kaboum/common/error.h"
#include "kaboum/common/expected.h"
#include "kaboum/protocol/plan_tree.h"
#include "kaboum/server/sensing_check.h"
#include "kaboum/server/tamp_backend.h"

namespace kaboum::server {
namespace {

using nlohmann::json;
using protocol::RequestState;
namespace reason = protocol::reason;

void PrefixNodeIds(json& node, const std::string& prefix) {
  if (!node.is_object()) return;
  if (node.contains("id") && node["id"].is_string())
    node["id"] = prefix + node["id"].get<std::string>();
  if (node.contains("next")) PrefixNodeIds(node["next"], prefix);
  if (node.contains("branches") && node["branches"].is_object()) {
    for (auto& [outcome, child] : node["branches"].items()) PrefixNodeIds(child, prefix);
  }
}

// A request's scene and the statistics of its lookup (scene_source, preprocess_s,
// scenes_preprocessed_total).
struct ResolvedScene {
  std::shared_ptr<const Scene> scene;
  json stats = json::object();
};

// Step 1: the scene a request names, or why it is bad (for a "bad_scene" rejection).
Expected<ResolvedScene, std::string> ResolveScene(SceneStore& scenes,
                                                  const protocol::PlanRequest& request) {
  ResolvedScene r;
  try {
    if (!request.scene_inline.empty()) {
      const auto hit = scenes.Get(request.scene_inline);
      r.scene = hit.scene;
      r.stats["scene_source"] = ToString(hit.source);
      r.stats["preprocess_s"] = hit.seconds;
    } else if (!request.scene_hash.empty()) {
      const auto hit = scenes.GetByHash(request.scene_hash);
      if (!hit) {
        return MakeUnexpected("unknown scene hash '" + request.scene_hash +
                              "' (upload it with `kaboum scene put`)");
      }
      r.scene = hit->scene;
      r.stats["scene_source"] = ToString(hit->source);
      r.stats["preprocess_s"] = hit->seconds;
    } else {
      r.stats["scene_source"] = "none";
      r.stats["preprocess_s"] = 0.0;
    }
  } catch (const Error& ex) {
    return MakeUnexpected(std::string(ex.what()));
  }
  r.stats["scenes_preprocessed_total"] = scenes.stats().preprocessed;
  return r;
}

// Step 3: the request's state after the backend's outcome; true when it was solved and
// the plan is to be published. Precondition: the table's lock held.
bool MapOutcome(RequestTable& table, RequestEntry& e, PlanOutcome& out, double plan_s) {
  // Ended while planning without this worker (yielded to another daemon): nothing to publish.
  if (protocol::IsTerminal(e.state)) return false;
  if (table.queue().closed() && !e.cancel_requested && !e.timed_out &&
      out.status != PlanOutcome::Status::kSolved) {
    // Stopped by the daemon's shutdown: stays in the journal and resumes on restart.
    spdlog::info("request {}/{}: interrupted by shutdown", e.request.client_id,
                 e.request.request_id);
    return false;
  }
  e.stats["plan_s"] = plan_s;
  e.stats["planner"] = out.stats;
  if (e.timed_out || (out.status == PlanOutcome::Status::kLimit && out.reason.empty())) {
    out.status = PlanOutcome::Status::kLimit;
    out.reason = std::string(reason::kTimeLimit);
    out.message = "planning stopped after " + std::to_string(plan_s) + " s (time limit " +
                  std::to_string(e.time_limit_s) + " s)";
    e.stats["stopped_after_s"] = plan_s;
    e.stats["time_limit_s"] = e.time_limit_s;
  }
  switch (out.status) {
    case PlanOutcome::Status::kSolved:
      break;
    case PlanOutcome::Status::kCancelled:
      table.SetState(e, RequestState::kCancelled, "cancelled", std::string(reason::kCancelled),
                     "cancelled while planning (stopped after " + std::to_string(plan_s) + " s)");
      return false;
    case PlanOutcome::Status::kLimit:
      table.SetState(e, RequestState::kFailed, "failed", out.reason, out.message);
      return false;
    case PlanOutcome::Status::kNoPlan:
      if (!out.failures.empty()) e.stats["failures"] = out.failures;
      table.SetState(e, RequestState::kFailed, "failed",
                     out.reason.empty() ? std::string(reason::kNoPlan) : out.reason, out.message);
      return false;
    case PlanOutcome::Status::kBadInput:
      table.SetState(e, RequestState::kRejected, "rejected", out.reason, out.message);
      return false;
  }
  if (e.cancel_requested) {
    table.SetState(e, RequestState::kCancelled, "cancelled", std::string(reason::kCancelled),
                   "cancelled while planning");
    return false;
  }
  return true;
}

// Step 4: publishes a solved plan. Precondition: the table's lock held.
void PublishPlan(RequestTable& table, RequestSink& sink, RequestEntry& e, PlanOutcome& out,
                 bool replan) {
  if (replan) {
    // Node ids of a replanned tree restart at n0: prefix them with the epoch so step
    // statuses of the two plans stay apart.
    const std::string prefix = "e" + std::to_string(e.epoch + 1) + ".";
    PrefixNodeIds(out.tree, prefix);
    json motions = json::object();
    for (auto& [id, parts] : out.motions.items()) motions[prefix + id] = std::move(parts);
    out.motions = std::move(motions);
  }
  try {
    protocol::ValidatePlanTree(out.tree);
  } catch (const Error& ex) {
    table.SetState(e, RequestState::kFailed, "failed", std::string(reason::kInternal),
                   std::string("backend produced a malformed plan: ") + ex.what());
    return;
  }
  const auto tree_stats = protocol::ComputePlanTreeStats(out.tree);
  e.stats["plan_actions"] = tree_stats.actions;
  e.stats["plan_sensing"] = tree_stats.sensing;
  e.stats["plan_leaves"] = tree_stats.leaves;
  if (replan) {
    ++e.epoch;
    e.stats["epoch"] = e.epoch;
  }
  e.branches = protocol::SplitIntoBranches(out.tree);
  e.max_branches = std::max(e.max_branches, e.branches.size());
  AttachMotions(e.branches, out.motions);
  protocol::PlanResult result;
  result.client_id = e.request.client_id;
  result.request_id = e.request.request_id;
  result.found = true;
  result.plan_json = out.tree.dump();
  e.plan_json = result.plan_json;
  result.stats_json = e.stats.dump();
  result.slot = e.slot;
  sink.PublishResult(std::move(result));
  if (!e.options.execute) {
    table.SetState(e, RequestState::kSucceeded, "done", "", "plan found");
    return;
  }
  table.StartExecuting(e);
}

}  // namespace

PlanningWorker::PlanningWorker(RequestTable& table, RequestSink& sink, PlannerBackend& backend,
                               SceneStore& scenes)
    : table_(table), sink_(sink), backend_(backend), scenes_(scenes) {}

void PlanningWorker::Run() {
  while (true) {
    std::shared_ptr<RequestEntry> e;
    {
      auto lock = table_.Lock();
      e = table_.queue().Take(lock);
    }
    if (!e) return;
    try {
      Process(*e);
    } catch (const std::exception& ex) {
      auto lock = table_.Lock();
      table_.SetState(*e, RequestState::kFailed, "failed", std::string(reason::kInternal),
                      ex.what());
    }
  }
}

void PlanningWorker::Process(RequestEntry& e) {
  PlanJob job;
  job.domain = e.request.domain;
  job.problem = e.request.problem;
  job.options = e.options;
  bool replan = false;
  {
    auto lock = table_.Lock();
    replan = table_.BeginRun(e);
    job.scene = e.scene;
  }
  if (!replan) {
    auto resolved = ResolveScene(scenes_, e.request);
    auto lock = table_.Lock();
    if (!resolved) {
      table_.SetState(e, RequestState::kRejected, "rejected", std::string(reason::kBadScene),
                      resolved.error());
      return;
    }
    e.stats.update(resolved->stats);
    e.scene = resolved->scene;
    job.scene = e.scene;
  }
  std::stop_token token;
  RequestClock::time_point start;
  std::vector<ExecutedStep> history;
  std::string failed_action;
  {
    auto lock = table_.Lock();
    // The deadline and the reported planning time share one start, so a request stopped
    // by the deadline always reports stopped_after_s >= its time limit.
    start = RequestClock::now();
    const auto planning = table_.StartPlanning(e, replan, start);
    if (!planning) return;
    token = *planning;
    job.options.time_limit_s = e.time_limit_s;
    history = e.history;
    failed_action = e.failed_action;
  }
  PlanOutcome out =
      replan ? backend_.Replan(job, history, failed_action, token) : backend_.Plan(job, token);
  const double plan_s = SecondsSince(start);
  auto lock = table_.Lock();
  e.deadline = RequestClock::time_point::max();
  if (MapOutcome(table_, e, out, plan_s)) PublishPlan(table_, sink_, e, out, replan);
}

// "Succeeded" is decided here, by checking the task's goal in the world the executor
// reports after the branch it ran (PlannerBackend::VerifyGoal), never by the executor
// having reached the end of a branch.
void PlanningWorker::FinishExecution(const protocol::ExecutionStatus& s) {
  if (s.node_id != "__end__") return;
  auto lock = table_.Lock();
  const std::shared_ptr<RequestEntry> entry = table_.Find({s.client_id, s.request_id});
  if (!entry || entry->state != RequestState::kExecuting) return;
  RequestEntry& e = *entry;
  if (s.state != protocol::StepState::kSucceeded) {
    table_.SetState(e, RequestState::kFailed, "failed", std::string(reason::kExecutionFailed),
                    s.message);
    return;
  }
  PlanJob job;
  job.domain = e.request.domain;
  job.problem = e.request.problem;
  job.scene = e.scene;
  job.options = e.options;
  std::vector<ExecutedStep> executed = e.history;
  if (e.current_branch < e.branches.size()) {
    const auto steps = BranchSteps(e.branches[e.current_branch]);
    executed.insert(executed.end(), steps.begin(), steps.end());
  }
  const std::uint32_t epoch = e.epoch;
  e.phase = "verifying the goal";
  lock.unlock();
  json world = json::object();
  try {
    world = json::parse(s.world_json);
  } catch (const json::exception&) {
    world = json::object();
  }
  const GoalVerification v = backend_.VerifyGoal(job, executed, world);
  lock.lock();
  if (e.state != RequestState::kExecuting || e.epoch != epoch) return;
  if (v.verified) {
    table_.SetState(e, RequestState::kSucceeded, "done", "", "goal verified");
    spdlog::info("request {}/{}: goal verified ({})", s.client_id, s.request_id, v.message);
    return;
  }
  std::string message;
  if (!v.unmet.empty()) {
    message = "the goal does not hold in the executed world; unmet: ";
    for (std::size_t i = 0; i < v.unmet.size(); ++i) message += (i ? ", " : "") + v.unmet[i];
  } else {
    message = "the goal could not be verified: " + v.message;
  }
  table_.SetState(e, RequestState::kFailed, "failed", std::string(reason::kExecutionFailed),
                  message);
}

}  // namespace kaboum::server
