#pragma once
/// @file
/// kaboum-exec's DDS service: receives PlanBranch samples from kaboumd, runs each request's
/// plan on a fresh driver (ExecutorOptions::make_driver; by default a SimulatedDriver with
/// the world of the request's execution context and sensing from the hidden world), reports
/// ExecutionStatus for every step, sends SensingUpdate after each sensing step (or "failed"
/// after a failed step) and follows the branch the daemon answers with. Requests run one at a time in arrival order. It stops the robot when the request is
/// cancelled or when the daemon's liveliness is lost.

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "kaboum/drivers/driver.h"
#include "kaboum/drivers/simulated_driver.h"
#include "kaboum/protocol/dds_options.h"
#include "kaboum/protocol/topics.h"

namespace kaboum::drivers {

/// Configuration of kaboum-exec (deploy/config/kaboum-exec.json documents every key).
struct ExecutorOptions {
  protocol::DdsConfig dds;
  /// Identifies this executor in SensingUpdate. Default "exec".
  std::string executor_id = "exec";
  /// The hidden world (see simulated_driver.h); null = nothing sensable.
  nlohmann::json hidden_world;
  SimulatedDriverOptions simulation;
  /// How long to wait for the daemon's next branch after a sensing update. Default 30 s.
  std::chrono::milliseconds branch_timeout{30000};
  /// Folder for executions.jsonl (one line per finished request: id, outcome, final
  /// world). Empty: none. Default empty.
  std::string state_dir;
  /// Called from the executor's loop at least every 100 ms (systemd watchdog kicks).
  std::function<void()> heartbeat;
  /// Called once the DDS endpoints are up (systemd READY).
  std::function<void()> on_ready;
  /// Makes the driver that runs one request, from the "world" of its execution context
  /// (the scene's, as the daemon sends it with the root branch) and these options. Empty:
  /// a SimulatedDriver over `hidden_world` with `simulation`. A kaboum::Error it throws
  /// fails the request ("bad execution context: ...") and the executor goes on.
  std::function<std::unique_ptr<Driver>(const nlohmann::json& world, const ExecutorOptions&)>
      make_driver;
};

/// Loads an ExecutorOptions JSON file ({"executor_id", "hidden_world" (path),
/// "time_scale", "control_rate_hz", "branch_timeout_ms"}) over `defaults`. Throws IoError if
/// unreadable, ParseError on bad JSON, InvalidArgument on bad values.
ExecutorOptions LoadExecutorOptions(const std::string& path, ExecutorOptions defaults = {});
/// Reads a hidden-world JSON file. Throws IoError / ParseError.
nlohmann::json LoadHiddenWorld(const std::string& path);

/// kaboum-exec's command line (kaboum-exec --help); empty / negative = not given.
struct ExecutorFlags {
  std::string config_path;   ///< --config: JSON file over the defaults
  std::string hidden_world;  ///< --hidden-world: JSON file answering sensing (simulation)
  double time_scale = -1.0;  ///< --time-scale: simulated seconds per second (0 = instant)
  std::string state_dir;     ///< --state-dir: folder of executions.jsonl (created)
  protocol::DdsFlags dds;    ///< --domain, --dds-tag, --dds-xml
};

/// kaboum-exec's options: the defaults (protocol::DefaultDdsConfig of a service), the
/// configuration file, then the flags. Creates the state folder. Throws what
/// LoadExecutorOptions and LoadHiddenWorld throw, std::filesystem::filesystem_error if the
/// folder cannot be created.
ExecutorOptions BuildExecutorOptions(const ExecutorFlags& flags);

/// (client id, request id) of one request.
using RequestKey = std::pair<std::string, std::string>;

/// What kaboum-exec's execution journal (<state_dir>/executions.jsonl) says at start.
struct ExecutionJournal {
  /// Requests that finished executing (a line with "ok"), in journal order.
  std::vector<RequestKey> finished;
  /// Requests that started executing but never finished (a crash), in journal order.
  std::vector<RequestKey> interrupted;
  /// Lines skipped, each as "<path>:<line>: <what was expected>" (for the log).
  std::vector<std::string> problems;
};

/// Reads an execution journal: lines {"op": "started", "client_id", "request_id"} and
/// {"client_id", "request_id", "ok": bool, ...}. A missing file is an empty journal; a torn
/// last line (crash mid-write) is skipped silently; any other line that is not JSON or not
/// such a record is skipped and described in `problems`. Never throws for bad content.
ExecutionJournal ReadExecutionJournal(const std::string& path);

/// Counters of one executor run (for logs and tests).
struct ExecutorStats {
  std::size_t requests_run = 0;
  std::size_t requests_succeeded = 0;
  std::size_t steps_run = 0;
  std::size_t sensing_updates = 0;
};

/// Runs the executor until `stop` becomes true (SIGTERM/SIGINT in main). Throws IoError if
/// DDS cannot start. Returns the counters.
ExecutorStats RunExecutor(const ExecutorOptions& options, const std::atomic<bool>& stop);

}  // namespace kaboum::drivers
