#pragma once
/// @file
/// The KABouM client library: talks to kaboumd over DDS (submit, watch, cancel, list,
/// scene management) and starts local processes (the `kaboum demo` job and integration
/// tests). Every blocking call takes a timeout; nothing waits forever.
///
/// Thread safety: a Client is used by one thread at a time.

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "kaboum/common/file.h"
#include "kaboum/protocol/messages.h"
#include "kaboum/protocol/topics.h"

namespace kaboum::client {

struct ClientOptions {
  protocol::DdsConfig dds = protocol::DefaultDdsConfig(protocol::DdsRole::kClient);
  /// Identifies this client in every message; empty = "<host>-<pid>-<random>".
  std::string client_id;
  /// How long Submit / commands wait for kaboumd to be discovered. Default 15 s.
  std::chrono::milliseconds discovery_timeout{15000};
};

/// What to plan.
struct Submission {
  std::string domain;        ///< domain text
  std::string problem;       ///< problem text
  std::string scene_inline;  ///< scene JSON text, or
  std::string scene_hash;    ///< the hash of a scene uploaded with PutScene
  std::string options_json;  ///< server RequestOptions ("" = defaults)
  std::string request_id;    ///< empty: generated ("r<counter>-<random>")
};

/// Called while watching a request.
struct WatchCallbacks {
  std::function<void(const protocol::PlanStatus&)> on_status;
  std::function<void(const protocol::PlanResult&)> on_result;
  std::function<void(const protocol::ExecutionStatus&)> on_step;
};

/// How Watch follows a request.
struct WatchOptions {
  /// Give up (WatchResult::timed_out) after this long. Default 300 s.
  std::chrono::milliseconds timeout{300000};
  /// After the terminal verdict, how long to keep waiting for the samples that travel on
  /// other topics (DDS orders samples only within one topic): the PlanResult of a succeeded
  /// request and, if it executed, the executor's "__end__" step. Watch returns as soon as
  /// both are in, so a longer grace only costs time when one is late (packet loss, a loaded
  /// machine); a zero grace returns at the verdict. Default 2 s. Must not be negative.
  std::chrono::milliseconds grace_after_verdict{2000};
  /// The request's owner; empty (default): this client.
  std::string client_id;
};

/// Everything seen about one request.
struct WatchResult {
  bool timed_out = false;
  protocol::PlanStatus final_status;
  std::optional<protocol::PlanResult> result;
  /// Last status of every executed step by node id (the "__end__" step included).
  std::map<std::string, protocol::ExecutionStatus> steps;
  /// Every status sample seen, in arrival order (for checks and logs).
  std::vector<protocol::PlanStatus> status_history;
  std::vector<protocol::ExecutionStatus> step_history;
  /// Samples with this request id but another client id (skipped; counted so tests can
  /// show that no reply is mistaken for another client's).
  std::size_t foreign_samples = 0;
};

class Client {
 public:
  /// Joins DDS. Throws IoError if DDS cannot start.
  explicit Client(ClientOptions options = {});
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  const std::string& client_id() const;
  /// Waits until a kaboumd is ready for this client's requests: its request reader and its
  /// status and result writers all matched this client (one daemon's, told from other
  /// endpoints of those topics by their role, protocol::PeerRole); returns whether one is.
  bool WaitForDaemon(std::chrono::milliseconds timeout);
  /// The same for `count` daemons (several kaboumd on one domain, each reading every
  /// request); returns whether they are.
  bool WaitForDaemons(std::size_t count, std::chrono::milliseconds timeout);
  /// Sends a PlanRequest (after waiting for the daemon); returns the request id. Throws
  /// Unreachable if no daemon is found within discovery_timeout.
  std::string Submit(const Submission& submission);
  /// Uploads a scene in chunks and waits for the daemon's confirmation; returns its hash.
  /// Throws Unreachable on timeout, InvalidArgument if the daemon rejects the scene.
  std::string PutScene(const std::string& text, std::chrono::milliseconds timeout);
  /// Sends a management command and waits for its reply. Throws Unreachable on timeout.
  protocol::Reply Command(const std::string& verb, const nlohmann::json& args,
                          std::chrono::milliseconds timeout);
  /// Asks the daemon to cancel a request of `client_id` (empty: this client).
  void Cancel(const std::string& request_id, const std::string& reason = "",
              const std::string& client_id = "");
  /// Follows a request until it is terminal (and, if it executed, until the executor's
  /// final step arrived) or `timeout`. `client_id` empty: this client's request.
  WatchResult Watch(const std::string& request_id, const WatchCallbacks& callbacks,
                    std::chrono::milliseconds timeout, const std::string& client_id = "");
  /// The same with every setting in `options` (see WatchOptions). Throws InvalidArgument
  /// for a negative grace_after_verdict.
  WatchResult Watch(const std::string& request_id, const WatchCallbacks& callbacks,
                    const WatchOptions& options);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A child process with stdout/stderr sent to a log file; terminated (SIGTERM, then
/// SIGKILL after a grace period) when destroyed.
class ChildProcess {
 public:
  /// Starts `argv[0]` (a path) with `argv` and the current environment plus `env`
  /// ("KEY=VALUE"). Throws IoError if it cannot be started.
  ChildProcess(const std::vector<std::string>& argv, const std::vector<std::string>& env,
               const std::string& log_path);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  int pid() const { return pid_; }
  /// True while the process runs.
  bool Running();
  /// Sends `signal`; waits up to `grace` for exit, then SIGKILLs. Returns the exit status
  /// (as from waitpid) or -1.
  int Stop(int signal, std::chrono::milliseconds grace);
  /// Waits up to `timeout` for the process to exit by itself; returns its exit status (as
  /// from waitpid) or nullopt if it still runs.
  std::optional<int> Wait(std::chrono::milliseconds timeout);
  const std::string& log_path() const { return log_path_; }

 private:
  int pid_ = -1;
  int status_ = -1;
  std::string log_path_;
};

/// Finds an executable next to the running binary (build tree: ../server/kaboumd,
/// ../drivers/kaboum-exec; install: same folder), then on $PATH. Empty if not found.
std::string FindSibling(const std::string& name);
/// Finds the project's data folder (containing demo/): $KABOUM_DATA_DIR, ./data, or a
/// "data" folder above the running binary. Empty if not found.
std::string FindDataDir();
/// Reads a whole file (common/file.h). Throws IoError naming it.
using kaboum::ReadFile;

/// The files of one demo scenario (absolute paths).
struct DemoScenario {
  std::string name;
  std::string domain, problem, scene, hidden;
  /// TAMP scenarios (real geometry): the scene's folder under `scene_root` (kaboumd
  /// --scene-root); `scene` is its scene.json, sent as TampSceneDocument(tamp_dir, ...).
  /// Empty for fact-table scenarios.
  std::string tamp_dir, scene_root;
};

/// A TAMP scene document ("kaboum-tamp-scene/1", docs/system.md) carrying `scene_text`
/// (a scene.json) verbatim; `dir` names its folder under the daemon's first scene root.
std::string TampSceneDocument(const std::string& dir, const std::string& scene_text);
/// The scene document to send for `path`: a TAMP scenario folder (its scene.json) or a
/// TAMP scene.json (`"format": "kaboum-scene/1"`) becomes TampSceneDocument(dir, text) with
/// `dir` = `tamp_dir`, or (empty) the name of the folder holding the scene.json (kaboumd
/// resolves it under its first scene root); any other file (a fact-table scene, a
/// document already wrapped) is sent as it is. Throws IoError if the file cannot be read.
std::string SceneDocumentFor(const std::string& path, const std::string& tamp_dir = "");
/// The scenarios folder: $KABOUM_SCENARIOS_DIR, else "scenarios" beside `data_dir`.
/// Empty if neither holds bartender/scene.json.
std::string FindScenariosDir(const std::string& data_dir);
/// The TAMP (real geometry) demo scenario `name`: "bartender" (scenarios/bartender, hidden
/// world data/demo/bartender_tamp.hidden.json). nullopt for other names. Throws IoError if
/// a file is missing.
std::optional<DemoScenario> FindTampDemoScenario(const std::string& name,
                                                 const std::string& data_dir);
/// A scenario folder as a demo scenario (real geometry: the folder's parent is the scene
/// root): its domain.kab, problem.kab, scene.json; the hidden world `hidden_world`, else
/// the folder's hidden.json, else none. nullopt if `dir` is not a folder; throws IoError if
/// a file is missing.
std::optional<DemoScenario> FindFolderDemoScenario(const std::string& dir,
                                                   const std::string& hidden_world = {});
/// The submission of `s` (inline scene; a TAMP scenario's scene wrapped as a document).
Submission DemoSubmission(const DemoScenario& s, const std::string& options_json);
/// The scenario `name` (bartender | force_sensing | remove_5) under `data_dir`; nullopt if
/// the name is unknown. Throws IoError if a file is missing.
std::optional<DemoScenario> FindDemoScenario(const std::string& name, const std::string& data_dir);

/// Prints a request's progress as it is watched: phases, the plan tree when it arrives,
/// one line per executed step (a live progress bar on terminals), and a summary.
class ProgressPrinter {
 public:
  ProgressPrinter(std::ostream& out, bool live);
  WatchCallbacks callbacks();
  /// Prints the final summary of `result`.
  void Summary(const WatchResult& result);

 private:
  std::ostream& out_;
  bool live_;
  std::string last_phase_;
  bool takeover_shown_ = false;  // "taken over from ..." printed
  std::string open_line_;        // the step whose progress bar is on the current line
};

/// A WatchResult as JSON (for `--json`): request, state, reason, message, stats, plan,
/// steps, and for a TAMP plan "trajectories": each moving step's timed joint waypoints, one
/// entry per step and robot {"node", "action", "robot", "joints", "times", "positions"}
/// (tamp/trajectory_export.h; the plan result carries them, the "plan" printed without).
nlohmann::json WatchResultToJson(const WatchResult& result);
/// The exit code (kaboum::ExitCode) of a watched request: its verdict and reason (no plan →
/// kUnsolvable, a limit or a full queue → kLimitReached, …; docs/cli.md), kUnreachable when
/// no status came at all, kLimitReached when the verdict did not come within the timeout.
int ExitCodeFor(const WatchResult& result);

/// Options of `kaboum demo`.
struct DemoOptions {
  /// A scenario folder (domain.kab, problem.kab, scene.json; hidden.json if present), or a
  /// built-in name: bartender | force_sensing | remove_5.
  std::string scenario = "bartender";
  /// The hidden world kaboum-exec simulates (simulated_driver.h); empty: the scenario's own.
  std::string hidden_world;
  /// bartender: the fact-table scene (data/demo) instead of real geometry (scenarios/).
  bool facts = false;
  double time_scale = 8.0;   ///< simulated seconds per second
  bool json = false;         ///< print a JSON summary instead of text
  bool keep_logs = false;    ///< keep the daemon/executor logs folder
  double timeout_s = 120.0;  ///< whole-demo timeout
};

/// Runs the demo end to end: starts kaboumd (with the scenarios folder as its scene root)
/// and kaboum-exec on a private loopback domain,
/// submits the scenario, prints the plan tree and the execution live and the final simulated
/// world, stops the processes. Success is the daemon's "succeeded: goal verified" (the
/// task's goal checked in the world the executor reports). Returns the exit code (0 =
/// success, 1 = the task failed, 2 = setup problem).
int RunDemo(const DemoOptions& options, std::ostream& out);

}  // namespace kaboum::client
