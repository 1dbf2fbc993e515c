#include "kaboum/server/request_table.h"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "kaboum/common/check.h"
#include "kaboum/server/scene_store.h"
#include "kaboum/server/sensing_check.h"

namespace kaboum::server {
namespace {

using nlohmann::json;
using protocol::RequestState;
namespace reason = protocol::reason;

// A journaled status's stats, or {} for text that is not a JSON object (an older record).
json ParseStats(const std::string& text) {
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  return j.is_object() ? j : json::object();
}

}  // namespace

std::uint32_t SlotPool::Take() {
  if (free_.empty()) return next_++;
  const std::uint32_t slot = *free_.begin();
  free_.erase(free_.begin());
  return slot;
}

void WorkQueue::PushBack(std::shared_ptr<RequestEntry> e) {
  entries_.push_back(std::move(e));
  cv_.notify_one();
}

void WorkQueue::PushFront(std::shared_ptr<RequestEntry> e) {
  entries_.push_front(std::move(e));
  cv_.notify_one();
}

void WorkQueue::Remove(const std::shared_ptr<RequestEntry>& e) { std::erase(entries_, e); }

std::shared_ptr<RequestEntry> WorkQueue::Take(std::unique_lock<std::mutex>& lock) {
  while (true) {
    cv_.wait(lock, [&] { return closed_ || !entries_.empty(); });
    if (closed_) return nullptr;
    auto e = std::move(entries_.front());
    entries_.pop_front();
    if (!protocol::IsTerminal(e->state)) return e;
  }
}

void WorkQueue::Close() {
  closed_ = true;
  cv_.notify_all();
}

RequestTable::RequestTable(Journal& journal, RequestSink& sink, ServerLimits limits,
                           std::string source)
    : journal_(journal), sink_(sink), limits_(std::move(limits)), source_(std::move(source)) {
  for (const FinishedRequest& f : journal_.finished()) {
    const RequestKey key{f.client_id, f.request_id};
    if (entries_.count(key)) continue;
    auto e = std::make_shared<RequestEntry>();
    e->slot = slots_.Take();
    e->request.client_id = f.client_id;
    e->request.request_id = f.request_id;
    e->request.scene_inline = f.scene_inline;
    e->state = f.state;
    e->phase = f.phase;
    e->plan_json = f.plan_json;
    e->stats = ParseStats(f.stats_json);
    e->stats["restored"] = true;
    entries_[key] = e;
    if (!f.plan_json.empty()) {
      protocol::PlanResult result;
      result.client_id = f.client_id;
      result.request_id = f.request_id;
      result.found = true;
      result.plan_json = f.plan_json;
      result.stats_json = e->stats.dump();
      result.slot = e->slot;
      sink_.PublishResult(std::move(result));
    }
    Publish(*e, f.reason, f.message, 1.0);
    finished_.push_back(key);
  }
  ForgetOld();
}

RequestTable::Admission RequestTable::Accept(const protocol::PlanRequest& r,
                                             const CheckedRequest& check, bool resumed,
                                             const Takeover* takeover) {
  const RequestKey key{r.client_id, r.request_id};
  if (entries_.count(key)) {
    Ignore(key, reason::kDuplicateRequest,
           "request id '" + r.request_id + "' of client '" + r.client_id +
               "' was already submitted; the request with that id goes on");
    return Admission::kDuplicate;
  }
  // Requests re-queued from the journal were accepted before the restart: never dropped,
  // so the capacity applies to new submissions only.
  if (!resumed && !takeover && queue_.size() >= limits_.queue_capacity) {
    Reject(r.client_id, r.request_id, reason::kQueueFull,
           "queue full: " + std::to_string(queue_.size()) + " requests waiting (queue_capacity " +
               std::to_string(limits_.queue_capacity) + ")");
    return Admission::kQueueFull;
  }
  auto e = std::make_shared<RequestEntry>();
  e->slot = slots_.Take();
  e->request = r;
  e->options = check.options;
  e->time_limit_s = check.time_limit_s;
  if (!resumed) journal_.Accepted(r);
  entries_[key] = e;
  if (resumed && journal_.was_executing(r.client_id, r.request_id)) {
    // Handed to the executor before the daemon stopped: the executor stopped the robot
    // when our liveliness was lost, so the plan cannot be resumed from its start.
    ++counters_.interrupted;
    SetState(*e, RequestState::kFailed, "failed", std::string(reason::kInterrupted),
             "kaboumd restarted while the request was executing; the executor "
             "stopped the robot (daemon liveliness lost); resubmit to run it again");
    return Admission::kInterrupted;
  }
  if (takeover) {
    e->stats["taken_over_from"] = takeover->from;
    if (takeover->was_executing) {
      ++counters_.interrupted;
      SetState(*e, RequestState::kFailed, "failed", std::string(reason::kInterrupted),
               "taken over from " + takeover->from +
                   " (its liveliness was lost) while it was executing the request; the "
                   "executor stopped the robot; resubmit to run it again");
      return Admission::kInterrupted;
    }
  }
  queue_.PushBack(e);
  ++counters_.accepted;
  if (resumed) ++counters_.resumed;
  e->stats["queue_position"] = queue_.size();
  if (takeover) {
    e->phase = "taken_over";
    Publish(*e, "", "taken over from " + takeover->from + " (its liveliness was lost)");
  } else {
    Publish(*e);
  }
  spdlog::info("request {}/{}: accepted{} (queue {})", r.client_id, r.request_id,
               resumed ? " from the journal" : "", queue_.size());
  return Admission::kQueued;
}

void RequestTable::Reject(const std::string& client_id, const std::string& request_id,
                          std::string_view why, const std::string& message) {
  protocol::PlanStatus s;
  s.client_id = client_id;
  s.request_id = request_id;
  s.state = RequestState::kRejected;
  s.phase = "rejected";
  s.progress = 1.0;
  s.reason = std::string(why);
  s.message = message;
  s.stamp_ns = protocol::SteadyNowNs();
  s.source = source_;
  s.slot = slots_.Take();
  sink_.PublishStatus(s);
  ++counters_.rejected;
  spdlog::warn("rejected {}/{}: {}: {}", client_id, request_id, why, message);
  rejected_slots_.push_back(s.slot);
  while (rejected_slots_.size() > limits_.finished_retention) {
    sink_.Vacate(rejected_slots_.front(), 0);
    slots_.Release(rejected_slots_.front());
    rejected_slots_.pop_front();
  }
}

void RequestTable::Ignore(const RequestKey& key, std::string_view why, const std::string& message) {
  ++counters_.rejected;
  ++counters_.ignored;
  spdlog::warn("ignored a message about {}/{}: {}: {}", key.first, key.second, why, message);
}

bool RequestTable::Yield(const RequestKey& key) {
  const auto it = entries_.find(key);
  if (it == entries_.end() || protocol::IsTerminal(it->second->state)) return false;
  const std::shared_ptr<RequestEntry> e = it->second;
  // Terminal without a status: the worker's later transitions are no-ops, and it publishes
  // no plan (MapOutcome).
  e->state = RequestState::kCancelled;
  e->phase = "yielded";
  e->stop.request_stop();
  queue_.Remove(e);
  journal_.Finished(key.first, key.second, RequestState::kCancelled);
  sink_.Vacate(e->slot, e->max_branches);
  slots_.Release(e->slot);
  entries_.erase(it);
  spdlog::info("request {}/{}: yielded to a better claim", key.first, key.second);
  return true;
}

std::shared_ptr<RequestEntry> RequestTable::Find(const RequestKey& key) const {
  const auto it = entries_.find(key);
  return it == entries_.end() ? nullptr : it->second;
}

void RequestTable::SetState(RequestEntry& e, RequestState state, const std::string& phase,
                            const std::string& why, const std::string& message) {
  if (protocol::IsTerminal(e.state)) return;
  e.state = state;
  e.phase = phase;
  const bool terminal = protocol::IsTerminal(state);
  if (terminal) {
    e.stats["total_s"] = SecondsSince(e.accepted_at);
    // The scene document is kept for the live page's 3D: TAMP documents only (a fact
    // scene has no geometry to show, and may be large).
    journal_.Finished(FinishedRequest{
        e.request.client_id, e.request.request_id, state, phase, why, message, e.plan_json,
        e.scene && e.scene->kind == "tamp" ? e.request.scene_inline : std::string(),
        e.stats.dump()});
    switch (state) {
      case RequestState::kSucceeded:
        ++counters_.succeeded;
        break;
      case RequestState::kFailed:
        ++counters_.failed;
        break;
      case RequestState::kCancelled:
        ++counters_.cancelled;
        break;
      default:
        ++counters_.rejected;
        break;
    }
    spdlog::info("request {}/{}: {} {} {}", e.request.client_id, e.request.request_id,
                 protocol::ToString(state), why, message);
  }
  Publish(e, why, message, terminal ? 1.0 : 0.0);
  if (terminal) {
    finished_.emplace_back(e.request.client_id, e.request.request_id);
    ForgetOld();
  }
}

void RequestTable::Publish(const RequestEntry& e, const std::string& why,
                           const std::string& message, double progress) {
  protocol::PlanStatus s;
  s.client_id = e.request.client_id;
  s.request_id = e.request.request_id;
  s.state = e.state;
  s.phase = e.phase;
  s.progress = progress;
  s.reason = why;
  s.message = message;
  s.stats_json = e.stats.dump();
  s.stamp_ns = protocol::SteadyNowNs();
  s.source = source_;
  s.slot = e.slot;
  sink_.PublishStatus(s);
}

bool RequestTable::Cancel(const protocol::Cancel& c) {
  const auto it = entries_.find({c.client_id, c.request_id});
  if (it == entries_.end()) {
    Reject(c.client_id, c.request_id, reason::kUnknownRequest,
           "cancel for unknown request '" + c.request_id + "'");
    return false;
  }
  RequestEntry& e = *it->second;
  if (protocol::IsTerminal(e.state)) return true;
  const std::string why = c.reason.empty() ? "cancelled by client" : c.reason;
  e.cancel_requested = true;
  e.stop.request_stop();
  if (e.state == RequestState::kAccepted || e.state == RequestState::kExecuting) {
    // Queued: the worker skips it. Executing: kaboum-exec sees the status and stops.
    queue_.Remove(it->second);
    SetState(e, RequestState::kCancelled, "cancelled", std::string(reason::kCancelled), why);
  }
  // Preprocessing / planning: the worker ends it once the backend returns.
  return true;
}

void RequestTable::Sense(const protocol::SensingUpdate& u) {
  ++counters_.sensing_updates;
  const auto it = entries_.find({u.client_id, u.request_id});
  if (it == entries_.end()) {
    Reject(u.client_id, u.request_id, reason::kUnknownRequest,
           "sensing update for unknown request '" + u.request_id + "' (node '" + u.node_id + "')");
    return;
  }
  RequestEntry& e = *it->second;
  if (e.state != RequestState::kExecuting || u.epoch != e.epoch) {
    spdlog::warn("request {}/{}: ignoring sensing update for node {} (state {}, epoch {} vs {})",
                 u.client_id, u.request_id, u.node_id, protocol::ToString(e.state), u.epoch,
                 e.epoch);
    return;
  }
  // Replans from the knowledge state after e.history (design card step 5).
  const SensingDecision d = CheckSensingUpdate(u, e.branches);
  switch (d.kind) {
    case SensingDecision::Kind::kNextBranch:
      e.history.insert(e.history.end(), d.executed.begin(), d.executed.end());
      SendBranch(e, d.next_branch);
      return;
    case SensingDecision::Kind::kReplan:
      e.history.insert(e.history.end(), d.executed.begin(), d.executed.end());
      e.failed_action = d.failed_action;
      e.replan = true;
      e.phase = "replanning";
      ++counters_.replans;
      queue_.PushFront(it->second);
      spdlog::info("request {}/{}: {}, replanning", u.client_id, u.request_id, d.message);
      return;
    case SensingDecision::Kind::kBadUpdate:
      Ignore(it->first, reason::kUnknownRequest, d.message);
      return;
  }
}

void RequestTable::SendBranch(RequestEntry& e, std::uint32_t id) {
  KABOUM_DEMAND(id < e.branches.size());
  protocol::PlanBranch b;
  b.client_id = e.request.client_id;
  b.request_id = e.request.request_id;
  b.branch_id = id;
  b.epoch = e.epoch;
  b.slot = e.slot;
  b.branch_json = e.branches[id].dump();
  e.current_branch = id;
  if (id == 0) b.context_json = e.scene ? e.scene->execution.dump() : json::object().dump();
  sink_.PublishBranch(std::move(b));
  ++counters_.branches_sent;
}

bool RequestTable::BeginRun(RequestEntry& e) {
  const bool replan = e.replan;
  e.replan = false;
  e.stats["queue_wait_s"] = SecondsSince(e.accepted_at);
  if (!replan) SetState(e, RequestState::kPreprocessing, "preprocessing");
  return replan;
}

std::optional<std::stop_token> RequestTable::StartPlanning(RequestEntry& e, bool replan,
                                                           RequestClock::time_point now) {
  if (e.cancel_requested) {
    SetState(e, RequestState::kCancelled, "cancelled", std::string(reason::kCancelled),
             "cancelled before planning");
    return std::nullopt;
  }
  e.deadline = now + std::chrono::duration_cast<RequestClock::duration>(
                         std::chrono::duration<double>(e.time_limit_s));
  SetState(e, RequestState::kPlanning, replan ? "replanning" : "planning");
  return e.stop.get_token();
}

void RequestTable::StartExecuting(RequestEntry& e) {
  e.state = RequestState::kExecuting;  // before the branch, so a fast sensing update finds it
  e.phase = "executing";
  e.stats["executed"] = true;  // tells watchers to expect the executor's "__end__" step
  journal_.Executing(e.request.client_id, e.request.request_id);
  SendBranch(e, 0);
  Publish(e);
}

void RequestTable::ExpireDeadlines(RequestClock::time_point now) {
  for (auto& [k, e] : entries_) {
    if (e->state == RequestState::kPlanning && now >= e->deadline && !e->timed_out) {
      e->timed_out = true;
      e->stop.request_stop();
    }
  }
}

void RequestTable::WatchExecutors(std::size_t alive, RequestClock::time_point now) {
  // Requests that waited for a lost executor longer than executor_lost_timeout_s fail:
  // without an executor they would stay "executing" forever.
  const auto timeout = std::chrono::duration<double>(limits_.executor_lost_timeout_s);
  for (auto& [k, e] : entries_) {
    if (e->state != RequestState::kExecuting || !e->executor_lost) continue;
    if (now - e->executor_lost_at < timeout) continue;
    SetState(*e, RequestState::kFailed, "failed", std::string(reason::kExecutorLost),
             "no kaboum-exec came back within " + std::to_string(limits_.executor_lost_timeout_s) +
                 " s (executor_lost_timeout_s) after the executor was lost; the "
                 "robot's state is unknown, resubmit to run the task again");
  }
  if (alive == counters_.executors_alive) return;
  const bool lost = alive == 0;
  counters_.executors_alive = alive;
  for (auto& [k, e] : entries_) {
    if (e->state != RequestState::kExecuting || e->executor_lost == lost) continue;
    e->executor_lost = lost;
    e->executor_lost_at = now;
    e->phase = lost ? "executor_lost" : "executing";
    if (lost) {
      ++counters_.executor_lost;
      spdlog::warn("request {}/{}: executor lost while executing", k.first, k.second);
      Publish(*e, "executor_lost",
              "kaboum-exec lost (liveliness) while executing; a restarted executor "
              "resumes the request if it had not started it, else aborts it from its journal");
    } else {
      Publish(*e);
    }
  }
}

void RequestTable::Stop() {
  queue_.Close();
  for (auto& [k, e] : entries_) e->stop.request_stop();
}

void RequestTable::SetLimits(const ServerLimits& limits) {
  limits_ = limits;
  ForgetOld();
}

json RequestTable::List() const {
  json body = json::array();
  for (const auto& [k, e] : entries_) {
    body.push_back({{"client_id", k.first},
                    {"request_id", k.second},
                    {"state", protocol::ToString(e->state)},
                    {"phase", e->phase}});
  }
  return body;
}

// Drops the oldest finished requests beyond finished_retention: their entries, and their
// durable DDS instances (status, result, branches) are vacated for the next request, so a
// long-running daemon's memory stays bounded.
void RequestTable::ForgetOld() {
  while (finished_.size() > limits_.finished_retention) {
    const RequestKey key = finished_.front();
    finished_.pop_front();
    auto it = entries_.find(key);
    if (it == entries_.end()) continue;
    const RequestEntry& e = *it->second;
    sink_.Vacate(e.slot, e.max_branches);
    slots_.Release(e.slot);
    entries_.erase(it);
    ++counters_.forgotten;
  }
}

}  // namespace kaboum::server
