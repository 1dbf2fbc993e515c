#pragma once
/// @file
/// The daemon's requests: their lifecycle state machine, the queue the planning workers
/// take from, the retention of finished requests and rejections, the DDS key slots of their
/// samples, the counters and the journal calls. It knows nothing of DDS: every status it
/// publishes goes to a RequestSink (StatusPublisher in the daemon, a recording sink in the
/// unit tests), so the lifecycle is unit-tested without a participant.
///
/// Lifecycle (protocol::RequestState): Accept -> kAccepted (queued) -> BeginRun ->
/// kPreprocessing -> StartPlanning -> kPlanning -> StartExecuting -> kExecuting -> a
/// terminal state (kSucceeded, kFailed, kCancelled, kRejected) set by SetState. Terminal
/// states are final: later transitions are ignored. Each terminal transition is journaled
/// (Journal::Finished, with the verdict and the plan, so a restarted daemon restores the
/// entry), counted and publishes the final status; beyond
/// ServerLimits::finished_retention the oldest finished requests are forgotten and their
/// slots vacated for reuse.
///
/// Thread safety: one mutex guards the whole table and its WorkQueue. Every method except
/// Lock requires the caller to hold Lock()'s lock; WorkQueue::Take releases it while it waits.
/// Entries are shared with the planning worker that runs them, and every field of an entry is
/// guarded by the same lock, except `request`, `options` and `slot`, which are set once by Accept.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <stop_token>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "kaboum/common/clock.h"
#include "kaboum/protocol/messages.h"
#include "kaboum/server/daemon.h"
#include "kaboum/server/journal.h"
#include "kaboum/server/request_check.h"

namespace kaboum::server {

using RequestClock = SteadyClock;
/// (client id, request id).
using RequestKey = std::pair<std::string, std::string>;

/// One request the daemon knows (queued, running, or finished and retained).
struct RequestEntry {
  protocol::PlanRequest request;
  RequestOptions options;
  protocol::RequestState state = protocol::RequestState::kAccepted;
  std::string phase = "queued";
  std::stop_source stop;
  bool cancel_requested = false;
  bool timed_out = false;
  RequestClock::time_point accepted_at = RequestClock::now();
  RequestClock::time_point deadline = RequestClock::time_point::max();  ///< while planning
  double time_limit_s = 0.0;
  std::shared_ptr<const Scene> scene;
  std::vector<nlohmann::json> branches;
  /// The plan tree of its last PlanResult (JSON text; empty: none), journaled with its verdict.
  std::string plan_json;
  std::uint32_t epoch = 0;
  std::vector<ExecutedStep> history;
  std::uint32_t current_branch = 0;  ///< the branch last sent to the executor
  std::string failed_action;
  bool replan = false;                        ///< the next worker run is a replan
  bool executor_lost = false;                 ///< marked while the executor's liveliness is lost
  RequestClock::time_point executor_lost_at;  ///< when it was marked
  nlohmann::json stats = nlohmann::json::object();
  std::uint32_t slot = 0;        ///< DDS key of its status, result and branches
  std::size_t max_branches = 0;  ///< most branches of any epoch (instances to vacate)
};

/// Where the table's samples go.
class RequestSink {
 public:
  virtual ~RequestSink() = default;
  /// Publishes a status (of an entry, or of a rejection on a slot of its own).
  virtual void PublishStatus(const protocol::PlanStatus& status) = 0;
  /// Publishes a plan result / a branch of an executing request (on the entry's slot).
  virtual void PublishResult(protocol::PlanResult result) = 0;
  virtual void PublishBranch(protocol::PlanBranch branch) = 0;
  /// Overwrites the status, result and the first `branches` branch instances of `slot`
  /// with samples without a request (readers match by request id, so the old request is
  /// gone for late joiners). The table reuses the slot afterwards.
  virtual void Vacate(std::uint32_t slot, std::size_t branches) = 0;
};

/// DDS key slots: the lowest free one is taken, released ones are reused, so the instances
/// the daemon creates are bounded by the retained requests (replies) at any time — Cyclone
/// DDS 0.10.2 never frees an unregistered instance (docs/deploy.md, Soak). Not thread safe.
class SlotPool {
 public:
  std::uint32_t Take();
  void Release(std::uint32_t slot) { free_.insert(slot); }

 private:
  std::uint32_t next_ = 0;
  std::set<std::uint32_t> free_;
};

/// The requests waiting for a planning worker, in the order they run: new ones at the back,
/// one to replan at the front. It has no lock of its own: the RequestTable that owns it
/// guards it with the table's lock, which every method requires held (Take releases it while
/// it waits). The table alone adds and removes requests; the workers Take them.
class WorkQueue {
 public:
  /// Queues `e` last / first and wakes a waiting worker.
  void PushBack(std::shared_ptr<RequestEntry> e);
  void PushFront(std::shared_ptr<RequestEntry> e);
  /// Takes `e` out of the queue (no-op if it is not queued).
  void Remove(const std::shared_ptr<RequestEntry>& e);
  std::size_t size() const { return entries_.size(); }
  /// Blocks (releasing `lock`, the table's) until a non-terminal request is queued, and takes
  /// it (terminal ones are dropped on the way); null once Close was called.
  std::shared_ptr<RequestEntry> Take(std::unique_lock<std::mutex>& lock);
  /// The daemon stops: every waiting and later Take returns null.
  void Close();
  bool closed() const { return closed_; }

 private:
  std::condition_variable cv_;
  std::deque<std::shared_ptr<RequestEntry>> entries_;
  bool closed_ = false;
};

class RequestTable {
 public:
  /// `journal` and `sink` must outlive the table. `source` is the ProcessSource stamped on
  /// every status. The journal's kept finished requests (Journal::finished, from before a
  /// restart) are restored as retained finished entries: their plan result and final status
  /// are published again.
  RequestTable(Journal& journal, RequestSink& sink, ServerLimits limits, std::string source);

  /// The table's lock; every other method requires it held.
  std::unique_lock<std::mutex> Lock() const { return std::unique_lock(mu_); }

  /// What Accept did.
  enum class Admission {
    kQueued,       ///< entered the queue (a worker takes it)
    kDuplicate,    ///< its key exists: ignored, the existing request goes on
    kQueueFull,    ///< rejected with reason "queue_full" (new submissions only)
    kInterrupted,  ///< resumed from the journal but it was executing: failed "interrupted"
  };
  /// A request another daemon had started and lost (several daemons, cluster.h).
  struct Takeover {
    std::string from;            ///< the lost daemon's id
    bool was_executing = false;  ///< it was executing the request
  };
  /// Admits a request that passed CheckPlanRequest (`checked`). `resumed`: re-queued from
  /// the journal at start (not journaled again, never refused for capacity). `takeover`
  /// (several daemons): taken over from a lost daemon; its first status has phase
  /// "taken_over" and every status's stats say "taken_over_from"; one that was executing
  /// fails "interrupted" at once (the executor stopped the robot). Never refused for
  /// capacity either: it was accepted before.
  Admission Accept(const protocol::PlanRequest& request, const CheckedRequest& checked,
                   bool resumed, const Takeover* takeover = nullptr);
  /// Several daemons: another daemon won `key` after this one started it. The request is
  /// dropped without a status (its winner publishes them): a queued one leaves the queue, a
  /// running one is stopped and its worker publishes nothing; its slot is vacated. False if
  /// it is unknown or already has its verdict.
  bool Yield(const RequestKey& key);
  /// The requests waiting for a worker (the workers Take from it).
  WorkQueue& queue() { return queue_; }
  /// A rejection for a message whose key has no entry: only a status is published, on a
  /// slot of its own, retained (and vacated) like finished requests, so a peer that sends
  /// bad messages cannot grow the daemon's durable history.
  void Reject(const std::string& client_id, const std::string& request_id, std::string_view why,
              const std::string& message);
  /// The entry of `key`, or null.
  std::shared_ptr<RequestEntry> Find(const RequestKey& key) const;

  /// Moves an entry to `state`; terminal states are final. Publishes the status.
  void SetState(RequestEntry& e, protocol::RequestState state, const std::string& phase,
                const std::string& why = "", const std::string& message = "");
  /// A client's cancel: an unknown key is rejected ("unknown_request"); a queued or
  /// executing request ends kCancelled at once; a preprocessing or planning one is stopped
  /// (its stop token) and its worker ends it. False for an unknown key.
  bool Cancel(const protocol::Cancel& cancel);
  /// A sensing update from the executor (CheckSensingUpdate against the request's
  /// branches): the next branch is sent, or the request is put at the front of the queue
  /// to be replanned from its executed history; an unknown key is rejected, an update that
  /// names no node or outcome of the plan is ignored, one for another epoch or a request
  /// that is not executing is dropped.
  void Sense(const protocol::SensingUpdate& update);

  /// A worker starts running `e`: records its queue wait; returns whether it is a replan
  /// (else the entry moves to kPreprocessing).
  bool BeginRun(RequestEntry& e);
  /// Planning starts at `now` with the entry's time limit as its deadline: the stop token
  /// the backend gets, or none when the request was cancelled meanwhile (then it ends
  /// kCancelled).
  std::optional<std::stop_token> StartPlanning(RequestEntry& e, bool replan,
                                               RequestClock::time_point now);
  /// The plan (`e.branches`) goes to the executor: kExecuting, journaled
  /// (Journal::Executing), the root branch sent (with the scene's execution context).
  void StartExecuting(RequestEntry& e);
  /// Stops the planning requests whose deadline is before `now` (their workers end them
  /// with reason "time_limit").
  void ExpireDeadlines(RequestClock::time_point now);
  /// `alive` executors are alive at `now` (liveliness of their status writers): executing
  /// requests are marked "executor_lost" while none is, unmarked when one is back, and
  /// failed "executor_lost" once marked longer than executor_lost_timeout_s.
  void WatchExecutors(std::size_t alive, RequestClock::time_point now);
  /// The daemon stops: the queue closes (its Take returns null) and every request's stop
  /// token is stopped.
  void Stop();

  /// New live limits (a configuration reload): retention applies at once.
  void SetLimits(const ServerLimits& limits);
  const ServerLimits& limits() const { return limits_; }
  /// Every retained request as {client_id, request_id, state, phase}.
  nlohmann::json List() const;
  /// The request counters and the executors alive (the daemon adds its own gauges).
  const DaemonStats& counters() const { return counters_; }

 private:
  void Publish(const RequestEntry& e, const std::string& why = "", const std::string& message = "",
               double progress = 0.0);
  // A bad message about a request that exists: counted (rejected and ignored) and logged;
  // no status is published, because the key's status belongs to the request.
  void Ignore(const RequestKey& key, std::string_view why, const std::string& message);
  void SendBranch(RequestEntry& e, std::uint32_t id);
  void ForgetOld();

  Journal& journal_;
  RequestSink& sink_;
  ServerLimits limits_;
  const std::string source_;
  mutable std::mutex mu_;
  std::map<RequestKey, std::shared_ptr<RequestEntry>> entries_;
  WorkQueue queue_;
  std::deque<RequestKey> finished_;           // terminal entries, oldest first
  SlotPool slots_;                            // status / result / branch instances
  std::deque<std::uint32_t> rejected_slots_;  // rejections without an entry, oldest first
  DaemonStats counters_;
};

}  // namespace kaboum::server
