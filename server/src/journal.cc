#include "kaboum/server/journal.h"

#include <map>

#include <nlohmann/json.hpp>

#include "kaboum/common/error.h"

namespace kaboum::server {
namespace {
using nlohmann::json;

json ToJson(const protocol::PlanRequest& r) {
  return {{"client_id", r.client_id},   {"request_id", r.request_id},
          {"domain", r.domain},         {"problem", r.problem},
          {"scene_hash", r.scene_hash}, {"scene_inline", r.scene_inline},
          {"options_json", r.options_json}};
}
protocol::PlanRequest FromJson(const json& j) {
  return {j.at("client_id"),  j.at("request_id"),   j.at("domain"),      j.at("problem"),
          j.at("scene_hash"), j.at("scene_inline"), j.at("options_json")};
}
}  // namespace

Journal::Journal(std::filesystem::path path) : path_(std::move(path)) {
  if (path_.empty()) return;
  std::vector<std::string> order;
  std::map<std::string, protocol::PlanRequest> open;
  {
    std::ifstream in(path_);
    std::string line, next;
    bool have = static_cast<bool>(std::getline(in, line));
    for (std::size_t n = 1; have; ++n, line.swap(next)) {
      const bool last = !std::getline(in, next);
      have = !last;
      const std::string where = path_.string() + ":" + std::to_string(n) + ": ";
      json j;
      try {
        j = json::parse(line);
      } catch (const json::exception& e) {
        // The last line may be torn by a crash mid-write; anything else is damage.
        if (!last) problems_.push_back(where + "not JSON, skipped (" + e.what() + ")");
        continue;
      }
      const auto str = [&](const char* key) { return j.is_object() && j.contains(key) && j[key].is_string(); };
      const std::string op = str("op") ? j["op"].get<std::string>() : "";
      const bool accepted = op == "accepted" && str("domain") && str("problem") && str("scene_hash") &&
                            str("scene_inline") && str("options_json");
      if (!str("client_id") || !str("request_id") ||
          !(accepted || op == "executing" || op == "finished")) {
        problems_.push_back(where +
                            "expected a record {\"op\": \"accepted\" (with string domain, problem, "
                            "scene_hash, scene_inline, options_json) | \"executing\" | \"finished\", "
                            "\"client_id\": string, \"request_id\": string}, skipped");
        continue;
      }
      const auto id = std::make_pair(j["client_id"].get<std::string>(), j["request_id"].get<std::string>());
      const std::string key = id.first + "\n" + id.second;
      if (accepted) {
        if (!open.count(key)) order.push_back(key);
        open[key] = FromJson(j);
      } else if (op == "executing") {
        executing_.insert(id);
      } else {
        open.erase(key);
        executing_.erase(id);
      }
    }
  }
  for (const auto& key : order) {
    if (open.count(key)) pending_.push_back(open[key]);
  }
  if (path_.has_parent_path()) std::filesystem::create_directories(path_.parent_path());
  // Compact: rewrite only what is still pending, then append from there.
  const auto tmp = path_.string() + ".tmp";
  {
    std::ofstream c(tmp, std::ios::trunc);
    if (!c) throw IoError("cannot write journal '" + tmp + "'");
    for (const auto& r : pending_) {
      json j = ToJson(r);
      j["op"] = "accepted";
      c << j.dump() << "\n";
      if (was_executing(r.client_id, r.request_id)) {
        c << json{{"op", "executing"}, {"client_id", r.client_id}, {"request_id", r.request_id}}.dump()
          << "\n";
      }
    }
  }
  std::filesystem::rename(tmp, path_);
  out_.open(path_, std::ios::app);
  if (!out_) throw IoError("cannot append to journal '" + path_.string() + "'");
}

void Journal::Append(const std::string& line) {
  if (path_.empty()) return;
  std::lock_guard lock(mutex_);
  out_ << line << "\n";
  out_.flush();
}

void Journal::Accepted(const protocol::PlanRequest& request) {
  json j = ToJson(request);
  j["op"] = "accepted";
  Append(j.dump());
}

void Journal::Executing(const std::string& client_id, const std::string& request_id) {
  Append(json{{"op", "executing"}, {"client_id", client_id}, {"request_id", request_id}}.dump());
}

void Journal::Finished(const std::string& client_id, const std::string& request_id,
                       protocol::RequestState state) {
  Append(json{{"op", "finished"},
              {"client_id", client_id},
              {"request_id", request_id},
              {"state", std::string(protocol::ToString(state))}}
             .dump());
}

}  // namespace kaboum::server
