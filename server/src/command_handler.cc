#include "kaboum/server/command_handler.h"

#include <utility>

namespace kaboum::server {
namespace {

using nlohmann::json;

// The "hash" argument: a string, "" when absent.
Expected<std::string, Failure> HashArgument(const json& args) {
  if (!args.contains("hash")) return std::string();
  if (!args["hash"].is_string()) {
    return MakeFailure("bad_arguments",
                       "bad arguments: \"hash\" must be a string, got " + args["hash"].dump());
  }
  return args["hash"].get<std::string>();
}

}  // namespace

Expected<DaemonCommand, Failure> ParseCommand(const std::string& verb,
                                              const std::string& args_json) {
  json args = json::object();
  if (!args_json.empty()) {
    try {
      args = json::parse(args_json);
    } catch (const json::exception& e) {
      return MakeFailure("bad_arguments", std::string("bad arguments: ") + e.what());
    }
    if (!args.is_object()) {
      return MakeFailure("bad_arguments",
                         "bad arguments: expected a JSON object, got " + args.dump());
    }
  }
  if (verb == "scene.put" || verb == "scene.rm") {
    auto hash = HashArgument(args);
    if (!hash) return MakeUnexpected(hash.error());
    if (verb == "scene.put") return DaemonCommand{ScenePut{std::move(*hash)}};
    return DaemonCommand{SceneRemove{std::move(*hash)}};
  }
  if (verb == "scene.list") return DaemonCommand{SceneList{}};
  if (verb == "list") return DaemonCommand{ListRequests{}};
  if (verb == "stats") return DaemonCommand{ShowStats{}};
  return MakeFailure("unknown_command", "unknown command '" + verb +
                                            "', expected scene.put|scene.list|scene.rm|list|stats");
}

CommandHandler::CommandHandler(SceneStore& scenes, const SceneUploads& uploads, RequestTable& table,
                               StatsFn stats, Clock::duration put_wait)
    : scenes_(scenes),
      uploads_(uploads),
      table_(table),
      stats_(std::move(stats)),
      put_wait_(put_wait) {}

std::optional<CommandOutcome> CommandHandler::Handle(const protocol::Command& command,
                                                     Clock::time_point now) {
  auto parsed = ParseCommand(command.verb, command.args_json);
  if (!parsed) return CommandOutcome(MakeUnexpected(parsed.error()));
  if (const auto* put = std::get_if<ScenePut>(&*parsed)) {
    auto answer = Put(*put, false);
    if (!answer) waiting_.push_back({command, *put, now + put_wait_});
    return answer;
  }
  return Run(*parsed);
}

std::vector<CommandHandler::Answer> CommandHandler::Poll(Clock::time_point now) {
  std::vector<Answer> answered;
  for (auto it = waiting_.begin(); it != waiting_.end();) {
    if (auto answer = Put(it->put, now > it->deadline)) {
      answered.push_back({std::move(it->command), std::move(*answer)});
      it = waiting_.erase(it);
    } else {
      ++it;
    }
  }
  return answered;
}

std::optional<CommandOutcome> CommandHandler::Put(const ScenePut& put, bool final_attempt) {
  const std::string& hash = put.hash;
  std::string why;
  switch (uploads_.Find(hash, &why)) {
    case SceneUploads::State::kBad:
      return CommandOutcome(MakeFailure("bad_scene", "bad scene: " + why));
    case SceneUploads::State::kPreparing:
      return std::nullopt;  // no deadline applies
    case SceneUploads::State::kNone:
      break;
  }
  if (auto hit = scenes_.GetByHash(hash)) {
    return CommandOutcome(CommandAnswer{"scene " + hash + " stored",
                                        {{"hash", hash},
                                         {"name", hit->scene->name},
                                         {"preprocess_s", hit->scene->preprocess_seconds}}});
  }
  if (final_attempt) {
    return CommandOutcome(
        MakeFailure("upload_incomplete", "scene " + hash + ": chunks did not arrive"));
  }
  return std::nullopt;
}

CommandOutcome CommandHandler::Run(const DaemonCommand& command) {
  if (std::holds_alternative<SceneList>(command)) {
    json body = json::array();
    for (const auto& [h, n] : scenes_.List()) body.push_back({{"hash", h}, {"name", n}});
    return CommandAnswer{std::to_string(body.size()) + " scenes", body};
  }
  if (const auto* rm = std::get_if<SceneRemove>(&command)) {
    if (!scenes_.Remove(rm->hash)) return MakeFailure("unknown_scene", "no such scene");
    return CommandAnswer{"removed", nullptr};
  }
  if (std::holds_alternative<ListRequests>(command)) {
    json body;
    {
      auto lock = table_.Lock();
      body = table_.List();
    }
    return CommandAnswer{std::to_string(body.size()) + " requests", body};
  }
  if (std::holds_alternative<ShowStats>(command)) return CommandAnswer{"daemon counters", stats_()};
  // ScenePut is answered by Put (Handle, Poll).
  return MakeFailure("unknown_command", "scene.put is answered once its scene is stored");
}

}  // namespace kaboum::server
