#pragma once
/// @file
/// The KABouM protocol: C++ values of the DDS messages exchanged by `kaboum` (client),
/// `kaboumd` (daemon) and `kaboum-exec` (executor). Each struct mirrors one IDL type of
/// protocol/idl/kaboum.idl (generated C types stay private to protocol/src); the typed
/// readers and writers of dds.h convert between the two. Strings carry UTF-8 text or JSON.
///
/// Flow of one request: PlanRequest (client) -> PlanStatus* and PlanResult (daemon) ->
/// PlanBranch (daemon, root branch first) -> ExecutionStatus* and SensingUpdate (executor)
/// -> PlanBranch for the sensed outcome (daemon) -> ... -> final ExecutionStatus.

#include <cstdint>
#include <string>
#include <string_view>

namespace kaboum::protocol {

/// Lifecycle of a request as reported in PlanStatus::state.
enum class RequestState : std::int32_t {
  kAccepted = 0,       ///< journaled and queued
  kPreprocessing = 1,  ///< loading / preprocessing the scene
  kPlanning = 2,       ///< the planner is searching
  kExecuting = 3,      ///< plan found, the executor follows it
  kSucceeded = 4,      ///< terminal: planned (and executed when requested)
  kFailed = 5,         ///< terminal: no plan, limit exceeded, execution failed
  kCancelled = 6,      ///< terminal: cancelled by a client
  kRejected = 7,       ///< terminal: bad input (see PlanStatus::reason)
};
/// True for kSucceeded, kFailed, kCancelled and kRejected.
bool IsTerminal(RequestState state);
/// "accepted", "preprocessing", ... (stable names used in logs and `--json` output).
std::string_view ToString(RequestState state);

/// State of one executed step in ExecutionStatus::state.
enum class StepState : std::int32_t {
  kPending = 0,
  kRunning = 1,
  kSucceeded = 2,
  kFailed = 3,
};
std::string_view ToString(StepState state);

/// Machine-readable reasons in PlanStatus::reason (free text goes to `message`).
namespace reason {
inline constexpr std::string_view kMalformedDomain = "malformed_domain";
inline constexpr std::string_view kMalformedProblem = "malformed_problem";
inline constexpr std::string_view kBadScene = "bad_scene";
inline constexpr std::string_view kBadOptions = "bad_options";
inline constexpr std::string_view kDuplicateRequest = "duplicate_request";
inline constexpr std::string_view kUnknownRequest = "unknown_request";
inline constexpr std::string_view kPayloadTooLarge = "payload_too_large";
inline constexpr std::string_view kQueueFull = "queue_full";
inline constexpr std::string_view kSceneTooLarge = "scene_too_large";
inline constexpr std::string_view kMemoryLimit = "memory_limit";
/// The daemon restarted while the request was executing (the executor stopped the robot).
inline constexpr std::string_view kInterrupted = "interrupted";
/// The executor was lost while executing and none came back within executor_lost_timeout_s.
inline constexpr std::string_view kExecutorLost = "executor_lost";
inline constexpr std::string_view kTimeLimit = "time_limit";
inline constexpr std::string_view kExpansionLimit = "expansion_limit";
inline constexpr std::string_view kCancelled = "cancelled";
inline constexpr std::string_view kNoPlan = "no_plan";
inline constexpr std::string_view kExecutionFailed = "execution_failed";
inline constexpr std::string_view kInternal = "internal_error";
}  // namespace reason

/// Client -> daemon. Keys: (client_id, request_id). Exactly one of scene_hash /
/// scene_inline is normally set; both empty means "no scene" (pure symbolic task).
struct PlanRequest {
  std::string client_id;
  std::string request_id;
  std::string domain;
  std::string problem;
  std::string scene_hash;
  std::string scene_inline;
  std::string options_json;  ///< see server RequestOptions; "" = defaults
};

/// Daemon -> clients (durable, last value per request). The DDS key of the daemon's
/// messages (PlanStatus, PlanResult, PlanBranch, Reply) is (source, slot[, branch_id]), a
/// bounded set per daemon process (kaboum_wire.idl); match samples by client_id and
/// request_id (command_id). A sample with an empty request_id vacates a slot.
struct PlanStatus {
  std::string client_id;
  std::string request_id;
  RequestState state = RequestState::kAccepted;
  std::string phase;
  double progress = 0.0;
  std::string reason;
  std::string message;
  std::string stats_json;
  std::int64_t stamp_ns = 0;
  std::string source;      ///< DDS key: the daemon process ("kaboumd#<random hex>")
  std::uint32_t slot = 0;  ///< DDS key: the request's slot
};

/// Daemon -> clients: the full plan tree (plan_tree.h JSON) once planning finished.
struct PlanResult {
  std::string client_id;
  std::string request_id;
  bool found = false;
  std::string plan_json;
  std::string stats_json;
  std::string source;      ///< DDS key: the daemon process
  std::uint32_t slot = 0;  ///< DDS key: the slot
};

/// Daemon -> executor: one branch (plan_tree.h, `Branch`) of a request's plan.
struct PlanBranch {
  std::string client_id;
  std::string request_id;
  std::uint32_t branch_id = 0;
  std::uint32_t epoch = 0;
  std::string branch_json;
  std::string context_json;
  std::string source;      ///< DDS key: the daemon process
  std::uint32_t slot = 0;  ///< DDS key: the slot
};

/// Executor -> daemon: a sensing outcome ("true"/"false") or a failed step ("failed").
/// The DDS key is `source` alone (one instance per executor process; kaboum_wire.idl).
struct SensingUpdate {
  std::string client_id;
  std::string request_id;
  std::string node_id;
  std::string executor_id;
  std::string outcome;
  std::uint32_t epoch = 0;
  std::string knowledge_json;
  std::string source;  ///< DDS key: the executor process ("<executor_id>#<random hex>")
};

/// Executor -> everyone (durable, last value per step). The DDS key is (source, slot,
/// step), a bounded set per executor process (kaboum_wire.idl); match samples by client_id,
/// request_id and node_id. A sample with an empty request_id vacates a slot's step (its
/// request left the executor's retention).
struct ExecutionStatus {
  std::string client_id;
  std::string request_id;
  std::string node_id;
  std::string action;
  StepState state = StepState::kPending;
  double progress = 0.0;
  std::string message;
  std::string world_json;
  std::int64_t stamp_ns = 0;
  std::string source;      ///< DDS key: the executor process ("<executor_id>#<random hex>")
  std::uint32_t slot = 0;  ///< DDS key: the request's slot, 0..retention
  std::uint32_t step = 0;  ///< DDS key: 0 for "__end__", else the step's report order (1, 2, ...)
};

/// Client -> daemon.
struct Cancel {
  std::string client_id;
  std::string request_id;
  std::string reason;
};

/// Client -> daemon: chunk `index` of `count` of a payload whose content hash
/// (kaboum::ContentHasher hex) is scene_hash.
struct SceneChunk {
  std::string scene_hash;
  std::uint32_t index = 0;
  std::uint32_t count = 0;
  std::uint64_t total_bytes = 0;
  std::string data;
};

/// Client -> daemon management command: verb is "scene.put" (args {"hash","count","name"}),
/// "scene.list", "scene.rm" (args {"hash"}) or "list" (requests).
struct Command {
  std::string client_id;
  std::string command_id;
  std::string verb;
  std::string args_json;
};

/// Daemon -> client: the answer to one Command. A wire sample (the C++ side of the IDL's
/// Reply), so the command handler's Expected outcome travels as `ok` + `message` +
/// `body_json` (a DDS type has no variant): the daemon fills them from the Expected, the
/// client maps them to its exit code or an error.
struct Reply {
  std::string client_id;
  std::string command_id;
  bool ok = false;  ///< the outcome held a value (body_json); else `message` says why not
  std::string message;
  std::string body_json;
  std::string source;      ///< DDS key: the daemon process
  std::uint32_t slot = 0;  ///< DDS key: the slot
};

/// A daemon's claim on a request when several kaboumd share one domain (server/claim.h), or
/// its heartbeat (empty request_id). Keyed by the daemon process only.
struct Claim {
  std::string client_id;
  std::string request_id;  ///< empty: a heartbeat
  std::uint32_t epoch = 0;
  bool started = false;
  std::string source;  ///< DDS key: the daemon process
};

/// Nanoseconds of std::chrono::steady_clock (comparable between processes of one machine).
std::int64_t SteadyNowNs();

}  // namespace kaboum::protocol
