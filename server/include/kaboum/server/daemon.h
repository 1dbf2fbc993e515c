#pragma once
/// @file
/// kaboumd: the planning daemon. Owns the DDS endpoints (protocol/topics.h), a bounded
/// request queue served by worker threads, the scene store (memory + disk cache), the
/// request journal, per-request limits and cancellation, and the branch streaming that
/// drives kaboum-exec:
///  - PlanRequest -> checks (size, duplicate id, options) -> journal -> queue -> worker:
///    scene lookup/preprocessing -> PlannerBackend::Plan under the request's time limit
///    -> PlanResult + root PlanBranch (with the scene's execution context).
///  - SensingUpdate "true"/"false" -> the branch for that outcome; "failed" -> Replan from
///    the executed history -> branches of the next epoch (or the request fails).
///  - ExecutionStatus of the executor's "__end__" step -> the request succeeds or fails.
///  - Cancel -> queued requests end at once, planning stops via its stop token, executing
///    requests are marked cancelled (the executor stops the robot).
///  - Command: "scene.put" (after SceneChunk upload), "scene.list", "scene.rm", "list",
///    "stats" (counters + the live limits).
///  - Faults: a restart re-queues journaled requests that had not reached the executor and
///    fails those that had ("interrupted"); the executor's liveliness lost while requests
///    execute marks them (phase "executor_lost") until a restarted executor resumes them
///    (not yet started) or aborts them from its journal (started: ends execution_failed).
///  - Retention: beyond finished_retention finished requests, the oldest are forgotten.
/// Every bad input gets a PlanStatus kRejected (or Reply ok=false) with a reason; nothing a
/// client sends can stop the daemon.

#include <atomic>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>

#include "kaboum/protocol/messages.h"
#include "kaboum/server/config.h"
#include "kaboum/server/planner_backend.h"

namespace kaboum::server {

/// Monotonic counters of one daemon run.
struct DaemonStats {
  std::uint64_t accepted = 0;
  std::uint64_t rejected = 0;
  std::uint64_t succeeded = 0;
  std::uint64_t failed = 0;
  std::uint64_t cancelled = 0;
  std::uint64_t branches_sent = 0;
  std::uint64_t sensing_updates = 0;
  std::uint64_t replans = 0;
  std::uint64_t resumed = 0;        ///< requests re-queued from the journal at start
  std::uint64_t interrupted = 0;    ///< executing at the last stop: failed "interrupted" at start
  std::uint64_t executor_lost = 0;  ///< times the executor's liveliness was lost mid-execution
  std::uint64_t forgotten = 0;      ///< finished requests dropped beyond finished_retention
  /// Bad messages about an existing request (duplicate id, a sensing update for a node its
  /// plan lacks): counted in `rejected` too, but the request's status is left alone.
  std::uint64_t ignored = 0;
  std::uint64_t config_reloads = 0;          ///< configurations applied by Reload
  std::uint64_t config_reload_failures = 0;  ///< configurations Reload rejected
  std::string last_reload;  ///< what the last Reload did (or why it rejected the file)
  /// Gauge, not a counter: executors whose status writer is alive (liveliness) right now.
  std::uint64_t executors_alive = 0;
  /// Gauge: bytes in the journal file now; counter: its compactions while running.
  std::uint64_t journal_bytes = 0;
  std::uint64_t journal_compactions = 0;
  SceneStoreStats scenes;
  nlohmann::json ToJson() const;
};

class Daemon {
 public:
  /// Validates the config (throws InvalidArgument), opens the state folder (IoError) and
  /// joins DDS (IoError). Journaled requests are re-queued when Run starts.
  Daemon(ServerConfig config, std::unique_ptr<PlannerBackend> backend);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  /// Serves until `stop` becomes true, then stops the workers (planning requests are
  /// stopped; they stay in the journal and resume on the next start). Thread safe to call
  /// once.
  void Run(const std::atomic<bool>& stop);
  /// Blocks until the DDS endpoints and workers are up (or `timeout`); true if they are.
  bool WaitReady(std::chrono::milliseconds timeout) const;
  DaemonStats stats() const;
  /// Calls `observer` on the DDS thread with every PlanRequest taken, before its checks
  /// (kaboumd's live view learns the requests' scenes there), and, when Run starts, with
  /// the journaled ones from before a restart (pending, and finished ones with their ids and
  /// scene document only). Call before Run.
  void ObserveRequests(std::function<void(const protocol::PlanRequest&)> observer);
  /// The daemon's preprocessed scenes (kaboumd's live view draws a request's scene from the
  /// World its planning used). Thread safe (SceneStore is).
  SceneStore& scenes();

  /// What Reload did.
  struct ReloadResult {
    bool applied = false;
    /// "applied" + the restart-only fields that changed, or why the configuration was
    /// rejected (the loader's exception message).
    std::string message;
  };
  /// Replaces the live configuration (limits, queue capacity, time limits, retention, log
  /// level; see RestartOnlyChanges) with `load()`'s, which is validated first. If `load`
  /// throws (unreadable file, bad JSON, a value out of range) nothing changes and the
  /// failure is logged, counted and returned. New limits apply to requests accepted after
  /// the call. Thread safe (SIGHUP handler thread).
  ReloadResult Reload(const std::function<ServerConfig()>& load);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace kaboum::server
