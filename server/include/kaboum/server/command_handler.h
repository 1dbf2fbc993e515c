#pragma once
/// @file
/// The daemon's commands (protocol::Command samples from `kaboum scene …`, `kaboum list`,
/// `kaboum stats`): the verb and its JSON arguments are parsed into a typed DaemonCommand,
/// which CommandHandler answers against the scene store, the scene uploads and the request
/// table. Neither touches DDS: the daemon publishes the answers as protocol::Reply
/// samples (ok = the outcome has a value), so both are unit-tested without a participant.
///
/// Verbs: "scene.put" {"hash"} (answered once the uploaded scene is stored, or bad, or its
/// chunks did not arrive within the put wait), "scene.list", "scene.rm" {"hash"}, "list"
/// (the retained requests), "stats" (counters and the live limits).

#include <chrono>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "kaboum/common/expected.h"
#include "kaboum/common/failure.h"
#include "kaboum/protocol/messages.h"
#include "kaboum/server/request_table.h"
#include "kaboum/server/scene_store.h"
#include "kaboum/server/scene_uploads.h"

namespace kaboum::server {

/// "scene.put": answer once the scene uploaded as chunks with this content hash is stored.
struct ScenePut {
  std::string hash;
};
/// "scene.list": the stored scenes, [{"hash", "name"}].
struct SceneList {};
/// "scene.rm": removes a stored scene.
struct SceneRemove {
  std::string hash;
};
/// "list": the retained requests, [{"client_id", "request_id", "state", "phase"}].
struct ListRequests {};
/// "stats": the daemon's counters and its live limits.
struct ShowStats {};
using DaemonCommand = std::variant<ScenePut, SceneList, SceneRemove, ListRequests, ShowStats>;

/// Parses a command's verb and arguments (a JSON object, or empty). Failure kinds:
/// "bad_arguments" (not JSON, not an object, a hash that is not a string),
/// "unknown_command" (the message lists the verbs).
Expected<DaemonCommand, Failure> ParseCommand(const std::string& verb,
                                              const std::string& args_json);

/// A successful answer: the reply's message and body (null: no body).
struct CommandAnswer {
  std::string message;
  nlohmann::json body;
};
/// Failure kinds of an answer: those of ParseCommand, "bad_scene" (the upload was
/// rejected), "upload_incomplete" (its chunks did not arrive), "unknown_scene" (scene.rm).
using CommandOutcome = Expected<CommandAnswer, Failure>;

class CommandHandler {
 public:
  using Clock = std::chrono::steady_clock;
  /// The "stats" body (the daemon's counters and live limits).
  using StatsFn = std::function<nlohmann::json()>;
  /// Every reference must outlive the handler. A scene.put waits up to `put_wait` for its
  /// chunks (a scene being preprocessed is waited for without a deadline).
  CommandHandler(SceneStore& scenes, const SceneUploads& uploads, RequestTable& table,
                 StatsFn stats, Clock::duration put_wait = std::chrono::seconds(10));

  /// The answer to a command received at `now`, or none yet for a scene.put that waits for
  /// its scene (Poll answers it later).
  std::optional<CommandOutcome> Handle(const protocol::Command& command, Clock::time_point now);
  /// A waiting command answered by Poll.
  struct Answer {
    protocol::Command command;
    CommandOutcome outcome;
  };
  /// The waiting scene.puts answered by `now`: stored, bad, or out of time.
  std::vector<Answer> Poll(Clock::time_point now);
  /// scene.puts waiting.
  std::size_t waiting() const { return waiting_.size(); }

 private:
  struct Waiting {
    protocol::Command command;
    ScenePut put;
    Clock::time_point deadline;
  };
  std::optional<CommandOutcome> Put(const ScenePut& put, bool final_attempt);
  CommandOutcome Run(const DaemonCommand& command);

  SceneStore& scenes_;
  const SceneUploads& uploads_;
  RequestTable& table_;
  StatsFn stats_;
  Clock::duration put_wait_;
  std::vector<Waiting> waiting_;
};

}  // namespace kaboum::server
