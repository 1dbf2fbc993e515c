#include "kaboum/server/daemon.h"

#include <malloc.h>

#include <condition_variable>
#include <deque>
#include <map>
#include <set>
#include <thread>

#include <spdlog/spdlog.h>

#include "kaboum/common/check.h"
#include "kaboum/common/error.h"
#include "kaboum/common/hash.h"
#include "kaboum/protocol/dds.h"
#include "kaboum/protocol/plan_tree.h"
#include "kaboum/server/journal.h"
#include "kaboum/server/request_check.h"
#include "kaboum/server/sensing_check.h"
#include "kaboum/server/tamp_backend.h"

namespace kaboum::server {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using protocol::RequestState;
namespace reason = protocol::reason;
using Clock = std::chrono::steady_clock;
using Key = std::pair<std::string, std::string>;

std::filesystem::path CacheRoot(const ServerConfig& c) {
  return c.cache_dir.empty() ? c.state_dir : c.cache_dir;
}

double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

void PrefixNodeIds(json& node, const std::string& prefix) {
  if (!node.is_object()) return;
  if (node.contains("id") && node["id"].is_string()) node["id"] = prefix + node["id"].get<std::string>();
  if (node.contains("next")) PrefixNodeIds(node["next"], prefix);
  if (node.contains("branches") && node["branches"].is_object()) {
    for (auto& [outcome, child] : node["branches"].items()) PrefixNodeIds(child, prefix);
  }
}

}  // namespace

json DaemonStats::ToJson() const {
  return {{"accepted", accepted},
          {"rejected", rejected},
          {"succeeded", succeeded},
          {"failed", failed},
          {"cancelled", cancelled},
          {"branches_sent", branches_sent},
          {"sensing_updates", sensing_updates},
          {"replans", replans},
          {"resumed", resumed},
          {"interrupted", interrupted},
          {"executor_lost", executor_lost},
          {"forgotten", forgotten},
          {"ignored", ignored},
          {"config_reloads", config_reloads},
          {"config_reload_failures", config_reload_failures},
          {"last_reload", last_reload},
          {"executors_alive", executors_alive},
          {"scenes_preprocessed", scenes.preprocessed},
          {"scene_memory_hits", scenes.memory_hits},
          {"scene_disk_hits", scenes.disk_hits},
          {"scene_evictions", scenes.evictions},
          {"journal_bytes", journal_bytes},
          {"journal_compactions", journal_compactions}};
}

struct Daemon::Impl {
  struct Entry {
    protocol::PlanRequest request;
    RequestOptions options;
    RequestState state = RequestState::kAccepted;
    std::string phase = "queued";
    std::stop_source stop;
    bool cancel_requested = false;
    bool timed_out = false;
    Clock::time_point accepted_at = Clock::now();
    Clock::time_point deadline = Clock::time_point::max();  // while planning
    double time_limit_s = 0.0;
    std::shared_ptr<const Scene> scene;
    std::vector<json> branches;
    std::uint32_t epoch = 0;
    std::vector<ExecutedStep> history;
    std::uint32_t current_branch = 0;  // the branch last sent to the executor
    std::string failed_action;
    bool replan = false;  // the next worker run is a replan
    bool executor_lost = false;  // marked while the executor's liveliness is lost
    Clock::time_point executor_lost_at;  // when it was marked
    json stats = json::object();
    std::uint32_t slot = 0;          // DDS key of its status, result and branches
    std::size_t max_branches = 0;    // most branches of any epoch (instances to vacate)
  };

  // DDS key slots of the daemon's messages: the lowest free one is taken, released ones are
  // reused, so the instances the daemon creates are bounded by the retained requests
  // (replies) at any time — Cyclone DDS 0.10.2 never frees an unregistered instance
  // (docs/deploy.md, Soak). Precondition for both: mu held.
  class SlotPool {
   public:
    std::uint32_t Take() {
      if (free_.empty()) return next_++;
      const std::uint32_t slot = *free_.begin();
      free_.erase(free_.begin());
      return slot;
    }
    void Release(std::uint32_t slot) { free_.insert(slot); }

   private:
    std::uint32_t next_ = 0;
    std::set<std::uint32_t> free_;
  };

  ServerConfig config;
  std::unique_ptr<PlannerBackend> backend;
  SceneStore scenes;
  Journal journal;
  ChunkAssembler chunks;
  protocol::Participant participant;
  protocol::Reader<protocol::PlanRequest> requests{participant};
  protocol::Reader<protocol::Cancel> cancels{participant};
  protocol::Reader<protocol::SensingUpdate> sensing{participant};
  protocol::Reader<protocol::SceneChunk> chunk_reader{participant};
  protocol::Reader<protocol::Command> commands{participant};
  protocol::Reader<protocol::ExecutionStatus> exec_status{participant};
  protocol::Writer<protocol::PlanStatus> status_writer{participant};
  protocol::Writer<protocol::PlanResult> result_writer{participant};
  protocol::Writer<protocol::PlanBranch> branch_writer{participant};
  protocol::Writer<protocol::Reply> reply_writer{participant};
  protocol::WaitSet waitset{participant};
  const std::string source = protocol::ProcessSource("kaboumd");

  mutable std::mutex mu;
  std::condition_variable cv;
  std::map<Key, std::shared_ptr<Entry>> entries;
  std::deque<std::shared_ptr<Entry>> queue;
  std::deque<Key> finished;  // terminal entries, oldest first (finished_retention)
  SlotPool request_slots;  // status / result / branch instances (entries and rejections)
  SlotPool reply_slots;
  std::deque<std::uint32_t> rejected_slots;  // rejections without an entry, oldest first (same bound)
  std::deque<std::uint32_t> replies;  // command reply slots, oldest first (same bound)
  std::size_t executors_alive = 0;
  bool stopping = false;
  std::atomic<bool> ready{false};
  DaemonStats counters;
  // scene.put commands waiting for their chunks: (command, deadline).
  std::vector<std::pair<protocol::Command, Clock::time_point>> pending_puts;
  // Uploaded scenes are preprocessed off the DDS loop (a TAMP World takes seconds): the
  // preparer thread takes them from prep_queue. prep_mu guards the four members below.
  std::mutex prep_mu;
  std::condition_variable prep_cv;
  std::deque<std::string> prep_queue;
  std::set<std::string> preparing;                // hashes queued or being preprocessed
  std::map<std::string, std::string> bad_scenes;  // hash -> why its chunks were rejected
  bool prep_stop = false;

  Impl(ServerConfig c, std::unique_ptr<PlannerBackend> b)
      : config((ValidateServerConfig(c), std::move(c))),
        backend(std::move(b)),
        scenes(CacheRoot(config).empty() ? std::filesystem::path{} : CacheRoot(config) / "scenes", {},
               SceneStoreOptions{config.scene_roots, config.max_memory_scenes}),
        journal(config.state_dir.empty() ? std::filesystem::path{}
                                         : config.state_dir / "journal.jsonl",
                JournalOptions{config.journal_compact_bytes, {}}),
        participant(config.dds) {
    KABOUM_DEMAND(backend != nullptr);
    spdlog::set_level(spdlog::level::from_str(config.limits.log_level));
    for (const auto& problem : journal.problems()) spdlog::warn("kaboumd: {}", problem);
    waitset.Attach(requests);
    waitset.Attach(cancels);
    waitset.Attach(sensing);
    waitset.Attach(chunk_reader);
    waitset.Attach(commands);
    waitset.Attach(exec_status);
  }

  // ---- status ------------------------------------------------------------------------

  // Publishes the entry's status. Precondition: mu held.
  void PublishLocked(Entry& e, const std::string& why = "", const std::string& message = "",
                     double progress = 0.0) {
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
    s.source = source;
    s.slot = e.slot;
    status_writer.Write(s);
  }

  // Overwrites the status, result and `branches` branch instances of `slot` with samples
  // without a request (readers match by request id, so the old request is gone for late
  // joiners) and frees the slot. Precondition: mu held.
  void VacateLocked(std::uint32_t slot, std::size_t branches) {
    protocol::PlanBranch b;
    b.source = source;
    b.slot = slot;
    for (std::uint32_t id = 0; id < branches; ++id) {
      b.branch_id = id;
      branch_writer.Write(b);
    }
    protocol::PlanResult r;
    r.source = source;
    r.slot = slot;
    result_writer.Write(r);
    protocol::PlanStatus s;
    s.source = source;
    s.slot = slot;
    s.stamp_ns = protocol::SteadyNowNs();
    status_writer.Write(s);
    request_slots.Release(slot);
  }

  // Moves an entry to `state`; terminal states are final (later transitions are ignored).
  // Precondition: mu held.
  void SetStateLocked(Entry& e, RequestState state, const std::string& phase,
                      const std::string& why = "", const std::string& message = "") {
    if (protocol::IsTerminal(e.state)) return;
    e.state = state;
    e.phase = phase;
    if (protocol::IsTerminal(state)) {
      e.stats["total_s"] = Since(e.accepted_at);
      journal.Finished(e.request.client_id, e.request.request_id, state);
      switch (state) {
        case RequestState::kSucceeded: ++counters.succeeded; break;
        case RequestState::kFailed: ++counters.failed; break;
        case RequestState::kCancelled: ++counters.cancelled; break;
        default: ++counters.rejected; break;
      }
      spdlog::info("request {}/{}: {} {} {}", e.request.client_id, e.request.request_id,
                   protocol::ToString(state), why, message);
    }
    PublishLocked(e, why, message, protocol::IsTerminal(state) ? 1.0 : 0.0);
    if (protocol::IsTerminal(state)) {
      finished.emplace_back(e.request.client_id, e.request.request_id);
      ForgetOldLocked();
    }
  }

  // Drops the oldest finished requests beyond finished_retention: their entries, and their
  // durable DDS instances (status, result, branches) are vacated for the next request, so
  // a long-running daemon's memory stays bounded. Precondition: mu held.
  void ForgetOldLocked() {
    while (finished.size() > config.limits.finished_retention) {
      const Key key = finished.front();
      finished.pop_front();
      auto it = entries.find(key);
      if (it == entries.end()) continue;
      const Entry& e = *it->second;
      VacateLocked(e.slot, e.max_branches);
      entries.erase(it);
      ++counters.forgotten;
    }
  }

  // A rejection for a message whose key has no entry: only a status is published, on a
  // slot of its own. Those are kept (and their slots vacated) like finished requests, so a
  // peer that sends bad messages cannot grow the daemon's durable history.
  void RejectKey(const std::string& client_id, const std::string& request_id,
                 std::string_view why, const std::string& message) {
    std::lock_guard lock(mu);
    protocol::PlanStatus s;
    s.client_id = client_id;
    s.request_id = request_id;
    s.state = RequestState::kRejected;
    s.phase = "rejected";
    s.progress = 1.0;
    s.reason = std::string(why);
    s.message = message;
    s.stamp_ns = protocol::SteadyNowNs();
    s.source = source;
    s.slot = request_slots.Take();
    status_writer.Write(s);
    ++counters.rejected;
    spdlog::warn("rejected {}/{}: {}: {}", client_id, request_id, why, message);
    rejected_slots.push_back(s.slot);
    while (rejected_slots.size() > config.limits.finished_retention) {
      VacateLocked(rejected_slots.front(), 0);
      rejected_slots.pop_front();
    }
  }

  // A bad message about a request that exists (a duplicate id, a sensing update naming a
  // node its plan does not have): counted and logged, but no status is published, because
  // the key's status belongs to the request and a "rejected" there would end it for every
  // watcher. Precondition: mu held.
  void IgnoreLocked(const Key& key, std::string_view why, const std::string& message) {
    ++counters.rejected;
    ++counters.ignored;
    spdlog::warn("ignored a message about {}/{}: {}: {}", key.first, key.second, why, message);
  }

  // ---- DDS handlers ------------------------------------------------------------------

  // The limits of the live configuration (Reload may change them).
  ServerLimits LiveLimits() const {
    std::lock_guard lock(mu);
    return config.limits;
  }

  void Accept(const protocol::PlanRequest& r, bool resumed) {
    const Key key{r.client_id, r.request_id};
    const RequestCheck check = CheckPlanRequest(r, LiveLimits());
    if (!check.ok) {
      RejectKey(r.client_id, r.request_id, check.reason, check.message);
      return;
    }
    std::unique_lock lock(mu);
    if (entries.count(key)) {
      IgnoreLocked(key, reason::kDuplicateRequest,
                   "request id '" + r.request_id + "' of client '" + r.client_id +
                       "' was already submitted; the request with that id goes on");
      return;
    }
    // Requests re-queued from the journal were accepted before the restart: never dropped,
    // so the capacity applies to new submissions only.
    if (!resumed && queue.size() >= config.limits.queue_capacity) {
      const std::string message = "queue full: " + std::to_string(queue.size()) +
                                  " requests waiting (queue_capacity " +
                                  std::to_string(config.limits.queue_capacity) + ")";
      lock.unlock();
      RejectKey(r.client_id, r.request_id, reason::kQueueFull, message);
      return;
    }
    auto e = std::make_shared<Entry>();
    e->slot = request_slots.Take();
    e->request = r;
    e->options = check.options;
    e->time_limit_s = check.time_limit_s;
    if (!resumed) journal.Accepted(r);
    entries[key] = e;
    if (resumed && journal.was_executing(r.client_id, r.request_id)) {
      // Handed to the executor before the daemon stopped: the executor stopped the robot
      // when our liveliness was lost, so the plan cannot be resumed from its start.
      ++counters.interrupted;
      SetStateLocked(*e, RequestState::kFailed, "failed", std::string(reason::kInterrupted),
                     "kaboumd restarted while the request was executing; the executor "
                     "stopped the robot (daemon liveliness lost); resubmit to run it again");
      return;
    }
    queue.push_back(e);
    ++counters.accepted;
    if (resumed) ++counters.resumed;
    e->stats["queue_position"] = queue.size();
    PublishLocked(*e);
    cv.notify_one();
    spdlog::info("request {}/{}: accepted{} (queue {})", r.client_id, r.request_id,
                 resumed ? " from the journal" : "", queue.size());
  }

  void HandleCancel(const protocol::Cancel& c) {
    std::unique_lock lock(mu);
    auto it = entries.find({c.client_id, c.request_id});
    if (it == entries.end()) {
      lock.unlock();
      RejectKey(c.client_id, c.request_id, reason::kUnknownRequest,
                "cancel for unknown request '" + c.request_id + "'");
      return;
    }
    Entry& e = *it->second;
    if (protocol::IsTerminal(e.state)) return;
    const std::string why = c.reason.empty() ? "cancelled by client" : c.reason;
    e.cancel_requested = true;
    e.stop.request_stop();
    if (e.state == RequestState::kAccepted || e.state == RequestState::kExecuting) {
      // Queued: the worker skips it. Executing: kaboum-exec sees the status and stops.
      std::erase(queue, it->second);
      SetStateLocked(e, RequestState::kCancelled, "cancelled", std::string(reason::kCancelled), why);
    }
    // Preprocessing / planning: the worker ends it once the backend returns.
  }

  void SendBranchLocked(Entry& e, std::uint32_t id) {
    KABOUM_DEMAND(id < e.branches.size());
    protocol::PlanBranch b;
    b.client_id = e.request.client_id;
    b.request_id = e.request.request_id;
    b.branch_id = id;
    b.epoch = e.epoch;
    b.source = source;
    b.slot = e.slot;
    b.branch_json = e.branches[id].dump();
    e.current_branch = id;
    if (id == 0 && e.scene) b.context_json = e.scene->execution.dump();
    if (id == 0 && !e.scene) b.context_json = json::object().dump();
    branch_writer.Write(b);
    ++counters.branches_sent;
  }

  void HandleSensing(const protocol::SensingUpdate& u) {
    std::unique_lock lock(mu);
    ++counters.sensing_updates;
    auto it = entries.find({u.client_id, u.request_id});
    if (it == entries.end()) {
      lock.unlock();
      RejectKey(u.client_id, u.request_id, reason::kUnknownRequest,
                "sensing update for unknown request '" + u.request_id + "' (node '" +
                    u.node_id + "')");
      return;
    }
    Entry& e = *it->second;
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
        SendBranchLocked(e, d.next_branch);
        return;
      case SensingDecision::Kind::kReplan:
        e.history.insert(e.history.end(), d.executed.begin(), d.executed.end());
        e.failed_action = d.failed_action;
        e.replan = true;
        e.phase = "replanning";
        ++counters.replans;
        queue.push_front(it->second);
        cv.notify_one();
        spdlog::info("request {}/{}: {}, replanning", u.client_id, u.request_id, d.message);
        return;
      case SensingDecision::Kind::kBadUpdate:
        IgnoreLocked(it->first, reason::kUnknownRequest, d.message);
        return;
    }
  }

  // The end of an execution. "Succeeded" is decided here, by checking the task's goal in
  // the world the executor reports after the branch it ran (PlannerBackend::VerifyGoal),
  // never by the executor having reached the end of a branch.
  void HandleExecStatus(const protocol::ExecutionStatus& s) {
    if (s.node_id != "__end__") return;
    std::unique_lock lock(mu);
    auto it = entries.find({s.client_id, s.request_id});
    if (it == entries.end()) return;
    std::shared_ptr<Entry> entry = it->second;
    Entry& e = *entry;
    if (e.state != RequestState::kExecuting) return;
    if (s.state != protocol::StepState::kSucceeded) {
      SetStateLocked(e, RequestState::kFailed, "failed", std::string(reason::kExecutionFailed), s.message);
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
    const GoalVerification v = backend->VerifyGoal(job, executed, world);
    lock.lock();
    if (e.state != RequestState::kExecuting || e.epoch != epoch) return;
    if (v.verified) {
      SetStateLocked(e, RequestState::kSucceeded, "done", "", "goal verified");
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
    SetStateLocked(e, RequestState::kFailed, "failed", std::string(reason::kExecutionFailed), message);
  }

  // Precondition: mu not held (Reply takes it for the reply retention).
  void Reply(const protocol::Command& c, bool ok, const std::string& message, const json& body = nullptr) {
    protocol::Reply r;
    r.client_id = c.client_id;
    r.command_id = c.command_id;
    r.ok = ok;
    r.message = message;
    r.body_json = body.is_null() ? "" : body.dump();
    // Each reply takes a slot: the last finished_retention of them stay durable, older
    // slots are vacated and reused.
    std::lock_guard lock(mu);
    r.source = source;
    r.slot = reply_slots.Take();
    reply_writer.Write(r);
    replies.push_back(r.slot);
    while (replies.size() > config.limits.finished_retention) {
      protocol::Reply vacant;
      vacant.source = source;
      vacant.slot = replies.front();
      reply_writer.Write(vacant);
      reply_slots.Release(replies.front());
      replies.pop_front();
    }
  }

  // Returns true when the put was answered.
  bool TryScenePut(const protocol::Command& c, const json& args, bool final_attempt) {
    const std::string hash = args.value("hash", "");
    {
      std::lock_guard lock(prep_mu);
      if (auto it = bad_scenes.find(hash); it != bad_scenes.end()) {
        Reply(c, false, "bad scene: " + it->second);
        return true;
      }
      if (preparing.count(hash)) return false;  // still preprocessing: no deadline applies
    }
    if (auto hit = scenes.GetByHash(hash)) {
      Reply(c, true, "scene " + hash + " stored",
            {{"hash", hash}, {"name", hit->scene->name},
             {"preprocess_s", hit->scene->preprocess_seconds}});
      return true;
    }
    if (final_attempt) {
      Reply(c, false, "scene " + hash + ": chunks did not arrive");
      return true;
    }
    return false;
  }

  void HandleCommand(const protocol::Command& c) {
    json args = json::object();
    if (!c.args_json.empty()) {
      try {
        args = json::parse(c.args_json);
      } catch (const json::exception& e) {
        Reply(c, false, std::string("bad arguments: ") + e.what());
        return;
      }
    }
    if (c.verb == "scene.put") {
      if (!TryScenePut(c, args, false)) pending_puts.emplace_back(c, Clock::now() + 10s);
    } else if (c.verb == "scene.list") {
      json body = json::array();
      for (const auto& [h, n] : scenes.List()) body.push_back({{"hash", h}, {"name", n}});
      Reply(c, true, std::to_string(body.size()) + " scenes", body);
    } else if (c.verb == "scene.rm") {
      const bool ok = scenes.Remove(args.value("hash", ""));
      Reply(c, ok, ok ? "removed" : "no such scene");
    } else if (c.verb == "list") {
      json body = json::array();
      {
        std::lock_guard lock(mu);
        for (const auto& [k, e] : entries) {
          body.push_back({{"client_id", k.first}, {"request_id", k.second},
                          {"state", protocol::ToString(e->state)}, {"phase", e->phase}});
        }
      }
      Reply(c, true, std::to_string(body.size()) + " requests", body);  // takes mu
    } else if (c.verb == "stats") {
      json body;
      {
        std::lock_guard lock(mu);
        body = StatsLocked().ToJson();
      }
      const ServerLimits live = LiveLimits();
      body["limits"] = {{"queue_capacity", live.queue_capacity},
                        {"finished_retention", live.finished_retention},
                        {"max_payload_bytes", live.max_payload_bytes},
                        {"max_scene_bytes", live.max_scene_bytes},
                        {"max_memory_bytes", live.max_memory_bytes},
                        {"default_time_limit_s", live.default_time_limit_s},
                        {"max_time_limit_s", live.max_time_limit_s},
                        {"executor_lost_timeout_s", live.executor_lost_timeout_s},
                        {"log_level", live.log_level}};
      Reply(c, true, "daemon counters", body);
    } else {
      Reply(c, false, "unknown command '" + c.verb + "', expected scene.put|scene.list|scene.rm|list|stats");
    }
  }

  void HandleChunk(const protocol::SceneChunk& c) {
    try {
      if (auto text = chunks.Add(c, LiveLimits().max_scene_bytes)) {
        std::lock_guard lock(prep_mu);
        bad_scenes.erase(c.scene_hash);
        preparing.insert(c.scene_hash);
        prep_queue.push_back(std::move(*text));
        prep_cv.notify_one();
      }
    } catch (const Error& e) {
      std::lock_guard lock(prep_mu);
      bad_scenes[c.scene_hash] = e.what();
      chunks.Forget(c.scene_hash);
    }
  }

  void Preparer() {
    while (true) {
      std::string text;
      {
        std::unique_lock lock(prep_mu);
        prep_cv.wait(lock, [&] { return prep_stop || !prep_queue.empty(); });
        if (prep_stop) return;
        text = std::move(prep_queue.front());
        prep_queue.pop_front();
      }
      const std::string hash = ContentHasher().Add(text).hex();
      std::string error;
      try {
        scenes.Put(text);
      } catch (const std::exception& e) {
        error = e.what();
      }
      std::lock_guard lock(prep_mu);
      if (!error.empty()) bad_scenes[hash] = error;
      preparing.erase(hash);
    }
  }

  DaemonStats StatsLocked() const {
    DaemonStats s = counters;
    s.scenes = scenes.stats();
    s.executors_alive = executors_alive;
    s.journal_bytes = journal.file_bytes();
    s.journal_compactions = journal.compactions();
    return s;
  }

  // ---- workers -----------------------------------------------------------------------

  void Worker() {
    while (true) {
      std::shared_ptr<Entry> e;
      {
        std::unique_lock lock(mu);
        cv.wait(lock, [&] { return stopping || !queue.empty(); });
        if (stopping) return;
        e = queue.front();
        queue.pop_front();
        if (protocol::IsTerminal(e->state)) continue;
      }
      try {
        Process(*e);
      } catch (const std::exception& ex) {
        std::lock_guard lock(mu);
        SetStateLocked(*e, RequestState::kFailed, "failed", std::string(reason::kInternal), ex.what());
      }
    }
  }

  void Process(Entry& e) {
    PlanJob job;
    bool replan = false;
    {
      std::lock_guard lock(mu);
      replan = e.replan;
      e.replan = false;
      e.stats["queue_wait_s"] = Since(e.accepted_at);
      if (!replan) SetStateLocked(e, RequestState::kPreprocessing, "preprocessing");
    }
    job.domain = e.request.domain;
    job.problem = e.request.problem;
    job.options = e.options;
    if (!replan) {
      try {
        if (!e.request.scene_inline.empty()) {
          const auto hit = scenes.Get(e.request.scene_inline);
          job.scene = hit.scene;
          e.stats["scene_source"] = ToString(hit.source);
          e.stats["preprocess_s"] = hit.seconds;
        } else if (!e.request.scene_hash.empty()) {
          const auto hit = scenes.GetByHash(e.request.scene_hash);
          if (!hit) {
            std::lock_guard lock(mu);
            SetStateLocked(e, RequestState::kRejected, "rejected", std::string(reason::kBadScene),
                           "unknown scene hash '" + e.request.scene_hash + "' (upload it with `kaboum scene put`)");
            return;
          }
          job.scene = hit->scene;
          e.stats["scene_source"] = ToString(hit->source);
          e.stats["preprocess_s"] = hit->seconds;
        } else {
          e.stats["scene_source"] = "none";
          e.stats["preprocess_s"] = 0.0;
        }
      } catch (const Error& ex) {
        std::lock_guard lock(mu);
        SetStateLocked(e, RequestState::kRejected, "rejected", std::string(reason::kBadScene), ex.what());
        return;
      }
      e.stats["scenes_preprocessed_total"] = scenes.stats().preprocessed;
      e.scene = job.scene;
    } else {
      job.scene = e.scene;
    }
    std::stop_token token;
    Clock::time_point start;
    {
      std::lock_guard lock(mu);
      if (e.cancel_requested) {
        SetStateLocked(e, RequestState::kCancelled, "cancelled", std::string(reason::kCancelled), "cancelled before planning");
        return;
      }
      job.options.time_limit_s = e.time_limit_s;
      // The deadline and the reported planning time share one start, so a request stopped
      // by the deadline always reports stopped_after_s >= its time limit.
      start = Clock::now();
      e.deadline = start + std::chrono::duration_cast<Clock::duration>(
                               std::chrono::duration<double>(e.time_limit_s));
      SetStateLocked(e, RequestState::kPlanning, replan ? "replanning" : "planning");
      token = e.stop.get_token();
    }
    std::vector<ExecutedStep> history;
    std::string failed_action;
    {
      std::lock_guard lock(mu);
      history = e.history;
      failed_action = e.failed_action;
    }
    PlanOutcome out = replan ? backend->Replan(job, history, failed_action, token)
                             : backend->Plan(job, token);
    const double plan_s = Since(start);
    std::lock_guard lock(mu);
    e.deadline = Clock::time_point::max();
    if (stopping && !e.cancel_requested && !e.timed_out &&
        out.status != PlanOutcome::Status::kSolved) {
      // Stopped by the daemon's shutdown: stays in the journal and resumes on restart.
      spdlog::info("request {}/{}: interrupted by shutdown", e.request.client_id,
                   e.request.request_id);
      return;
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
      case PlanOutcome::Status::kSolved: break;
      case PlanOutcome::Status::kCancelled:
        SetStateLocked(e, RequestState::kCancelled, "cancelled", std::string(reason::kCancelled),
                       "cancelled while planning (stopped after " + std::to_string(plan_s) + " s)");
        return;
      case PlanOutcome::Status::kLimit:
        SetStateLocked(e, RequestState::kFailed, "failed", out.reason, out.message);
        return;
      case PlanOutcome::Status::kNoPlan:
        if (!out.failures.empty()) e.stats["failures"] = out.failures;
        SetStateLocked(e, RequestState::kFailed, "failed",
                       out.reason.empty() ? std::string(reason::kNoPlan) : out.reason, out.message);
        return;
      case PlanOutcome::Status::kBadInput:
        SetStateLocked(e, RequestState::kRejected, "rejected", out.reason, out.message);
        return;
    }
    if (e.cancel_requested) {
      SetStateLocked(e, RequestState::kCancelled, "cancelled", std::string(reason::kCancelled), "cancelled while planning");
      return;
    }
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
      SetStateLocked(e, RequestState::kFailed, "failed", std::string(reason::kInternal),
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
    result.stats_json = e.stats.dump();
    result.source = source;
    result.slot = e.slot;
    result_writer.Write(result);
    if (!e.options.execute) {
      SetStateLocked(e, RequestState::kSucceeded, "done", "", "plan found");
      return;
    }
    e.state = RequestState::kExecuting;  // before the branch, so a fast sensing update finds it
    e.phase = "executing";
    e.stats["executed"] = true;  // tells watchers to expect the executor's "__end__" step
    journal.Executing(e.request.client_id, e.request.request_id);
    SendBranchLocked(e, 0);
    PublishLocked(e);
  }

  // Stops planning requests whose time limit passed (a few ms of slack, well under 100 ms).
  void EnforceDeadlines() {
    std::lock_guard lock(mu);
    const auto now = Clock::now();
    for (auto& [k, e] : entries) {
      if (e->state == RequestState::kPlanning && now >= e->deadline && !e->timed_out) {
        e->timed_out = true;
        e->stop.request_stop();
      }
    }
  }

  // Marks executing requests while no executor is alive (liveliness of its status writer),
  // and unmarks them when one is back (it resumes or aborts them from its journal).
  void WatchExecutor() {
    const std::size_t alive = exec_status.alive_writers();
    std::lock_guard lock(mu);
    FailLostLocked();
    if (alive == executors_alive) return;
    const bool lost = alive == 0;
    executors_alive = alive;
    for (auto& [k, e] : entries) {
      if (e->state != RequestState::kExecuting || e->executor_lost == lost) continue;
      e->executor_lost = lost;
      e->executor_lost_at = Clock::now();
      e->phase = lost ? "executor_lost" : "executing";
      if (lost) {
        ++counters.executor_lost;
        spdlog::warn("request {}/{}: executor lost while executing", k.first, k.second);
        PublishLocked(*e, "executor_lost",
                      "kaboum-exec lost (liveliness) while executing; a restarted executor "
                      "resumes the request if it had not started it, else aborts it from its journal");
      } else {
        PublishLocked(*e);
      }
    }
  }

  // Fails the requests that have waited for a lost executor longer than
  // executor_lost_timeout_s: without an executor they would stay "executing" forever.
  // Precondition: mu held.
  void FailLostLocked() {
    const auto timeout = std::chrono::duration<double>(config.limits.executor_lost_timeout_s);
    const auto now = Clock::now();
    for (auto& [k, e] : entries) {
      if (e->state != RequestState::kExecuting || !e->executor_lost) continue;
      if (now - e->executor_lost_at < timeout) continue;
      SetStateLocked(*e, RequestState::kFailed, "failed", std::string(reason::kExecutorLost),
                     "no kaboum-exec came back within " +
                         std::to_string(config.limits.executor_lost_timeout_s) +
                         " s (executor_lost_timeout_s) after the executor was lost; the "
                         "robot's state is unknown, resubmit to run the task again");
    }
  }

  ReloadResult Reload(const std::function<ServerConfig()>& load) {
    ReloadResult r;
    ServerConfig next;
    try {
      next = load();
      ValidateServerConfig(next);
    } catch (const std::exception& ex) {
      r.message = std::string("configuration rejected, keeping the current one: ") + ex.what();
      spdlog::error("kaboumd: SIGHUP: {}", r.message);
      std::lock_guard lock(mu);
      ++counters.config_reload_failures;
      counters.last_reload = r.message;
      return r;
    }
    std::lock_guard lock(mu);
    const auto restart = RestartOnlyChanges(config, next);
    config.limits = next.limits;
    spdlog::set_level(spdlog::level::from_str(config.limits.log_level));
    ForgetOldLocked();
    r.applied = true;
    r.message = "configuration applied";
    if (!restart.empty()) {
      r.message += "; changes to";
      for (const auto& f : restart) r.message += " " + f;
      r.message += " take effect on restart";
    }
    ++counters.config_reloads;
    counters.last_reload = r.message;
    spdlog::info("kaboumd: SIGHUP: {}", r.message);
    return r;
  }

  void Run(const std::atomic<bool>& stop) {
    for (const auto& r : journal.pending()) Accept(r, true);
    std::vector<std::thread> workers;
    for (int i = 0; i < config.workers; ++i) workers.emplace_back([this] { Worker(); });
    std::thread preparer([this] { Preparer(); });
    ready = true;
    auto next_trim = Clock::now() + 10s;
    spdlog::info("kaboumd: serving on DDS domain {} with {} workers, backend {}",
                 participant.domain_id(), config.workers, backend->name());
    while (!stop) {
      waitset.Wait(10ms);
      try {
        for (const auto& r : requests.Take()) Accept(r, false);
        for (const auto& c : cancels.Take()) HandleCancel(c);
        for (const auto& u : sensing.Take()) HandleSensing(u);
        for (const auto& c : chunk_reader.Take(256)) HandleChunk(c);
        for (const auto& c : commands.Take()) HandleCommand(c);
        for (const auto& s : exec_status.Take(256)) HandleExecStatus(s);
        for (auto it = pending_puts.begin(); it != pending_puts.end();) {
          const json args = json::parse(it->first.args_json.empty() ? "{}" : it->first.args_json);
          if (TryScenePut(it->first, args, Clock::now() > it->second)) {
            it = pending_puts.erase(it);
          } else {
            ++it;
          }
        }
      } catch (const std::exception& ex) {
        // The edge of the request handler: log and keep serving.
        spdlog::error("kaboumd: error while handling a message: {}", ex.what());
      }
      EnforceDeadlines();
      WatchExecutor();
      if (Clock::now() >= next_trim) {
        // A daemon that runs for months: hand freed heap pages back to the system, so the
        // resident size follows the live data rather than the high-water mark of many
        // short-lived requests and DDS participants.
        ::malloc_trim(0);
        next_trim = Clock::now() + 10s;
      }
    }
    spdlog::info("kaboumd: stopping");
    {
      std::lock_guard lock(mu);
      stopping = true;
      for (auto& [k, e] : entries) e->stop.request_stop();
    }
    cv.notify_all();
    for (auto& w : workers) w.join();
    {
      std::lock_guard lock(prep_mu);
      prep_stop = true;
    }
    prep_cv.notify_all();
    preparer.join();
  }
};

Daemon::Daemon(ServerConfig config, std::unique_ptr<PlannerBackend> backend)
    : impl_(std::make_unique<Impl>(std::move(config), std::move(backend))) {}
Daemon::~Daemon() = default;

void Daemon::Run(const std::atomic<bool>& stop) { impl_->Run(stop); }

bool Daemon::WaitReady(std::chrono::milliseconds timeout) const {
  const auto deadline = Clock::now() + timeout;
  while (!impl_->ready) {
    if (Clock::now() > deadline) return false;
    std::this_thread::sleep_for(1ms);
  }
  return true;
}

Daemon::ReloadResult Daemon::Reload(const std::function<ServerConfig()>& load) {
  return impl_->Reload(load);
}

DaemonStats Daemon::stats() const {
  std::lock_guard lock(impl_->mu);
  return impl_->StatsLocked();
}

}  // namespace kaboum::server
