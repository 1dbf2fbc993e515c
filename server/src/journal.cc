#include "kaboum/server/journal.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <iterator>
#include <nlohmann/json.hpp>
#include <optional>

#include "kaboum/common/error.h"
#include "kaboum/common/file.h"

namespace kaboum::server {
namespace {
using nlohmann::json;
using Id = std::pair<std::string, std::string>;

json ToJson(const protocol::PlanRequest& r) {
  return {{"client_id", r.client_id},
          {"request_id", r.request_id},
          {"domain", r.domain},
          {"problem", r.problem},
          {"scene_hash", r.scene_hash},
          {"scene_inline", r.scene_inline},
          {"options_json", r.options_json}};
}
protocol::PlanRequest FromJson(const json& j) {
  return {j.at("client_id"),  j.at("request_id"),   j.at("domain"),      j.at("problem"),
          j.at("scene_hash"), j.at("scene_inline"), j.at("options_json")};
}

std::string AcceptedLine(const protocol::PlanRequest& r) {
  json j = ToJson(r);
  j["op"] = "accepted";
  return j.dump();
}
std::string ExecutingLine(const Id& id) {
  return json{{"op", "executing"}, {"client_id", id.first}, {"request_id", id.second}}.dump();
}
std::string FinishedLine(const Id& id, protocol::RequestState state) {
  return json{{"op", "finished"},
              {"client_id", id.first},
              {"request_id", id.second},
              {"state", std::string(protocol::ToString(state))}}
      .dump();
}
// A finished request kept: the finished record with what FinishedRequest holds.
std::string KeptLine(const FinishedRequest& f) {
  json j = json::parse(FinishedLine({f.client_id, f.request_id}, f.state));
  j["kept"] = {{"phase", f.phase},
               {"reason", f.reason},
               {"message", f.message},
               {"plan_json", f.plan_json},
               {"scene_inline", f.scene_inline},
               {"stats_json", f.stats_json}};
  return j.dump();
}
// The FinishedRequest of a finished record with a valid "kept" object, else nullopt.
std::optional<FinishedRequest> KeptFrom(const json& j) {
  if (!j.contains("kept") || !j["kept"].is_object() || !j.contains("state") ||
      !j["state"].is_string()) {
    return std::nullopt;
  }
  const json& k = j["kept"];
  for (const char* field :
       {"phase", "reason", "message", "plan_json", "scene_inline", "stats_json"}) {
    if (!k.contains(field) || !k[field].is_string()) return std::nullopt;
  }
  FinishedRequest f{j["client_id"], j["request_id"],   protocol::RequestState::kSucceeded,
                    k["phase"],     k["reason"],       k["message"],
                    k["plan_json"], k["scene_inline"], k["stats_json"]};
  const std::string state = j["state"];
  for (const auto s : {protocol::RequestState::kSucceeded, protocol::RequestState::kFailed,
                       protocol::RequestState::kCancelled, protocol::RequestState::kRejected}) {
    if (protocol::ToString(s) == state) {
      f.state = s;
      return f;
    }
  }
  return std::nullopt;
}

// What a journal file holds: the requests accepted and not finished (oldest first), which
// of them were executing, the last `retention` kept finished requests (oldest first), and
// the lines that had to be skipped.
struct Records {
  std::vector<protocol::PlanRequest> pending;
  std::set<Id> executing;
  std::deque<FinishedRequest> finished;
  std::vector<std::string> problems;
};

Records ReadRecords(const std::filesystem::path& path, std::size_t retention) {
  Records out;
  std::vector<std::string> order;
  std::map<std::string, protocol::PlanRequest> open;
  std::ifstream in(path);
  std::string line, next;
  bool have = static_cast<bool>(std::getline(in, line));
  for (std::size_t n = 1; have; ++n, line.swap(next)) {
    const bool last = !std::getline(in, next);
    have = !last;
    const std::string where = path.string() + ":" + std::to_string(n) + ": ";
    json j;
    try {
      j = json::parse(line);
    } catch (const json::exception& e) {
      // The last line may be torn by a crash mid-write; anything else is damage.
      if (!last) out.problems.push_back(where + "not JSON, skipped (" + e.what() + ")");
      continue;
    }
    const auto str = [&](const char* key) {
      return j.is_object() && j.contains(key) && j[key].is_string();
    };
    const std::string op = str("op") ? j["op"].get<std::string>() : "";
    const bool accepted = op == "accepted" && str("domain") && str("problem") &&
                          str("scene_hash") && str("scene_inline") && str("options_json");
    if (!str("client_id") || !str("request_id") ||
        !(accepted || op == "executing" || op == "finished")) {
      out.problems.push_back(
          where +
          "expected a record {\"op\": \"accepted\" (with string domain, problem, "
          "scene_hash, scene_inline, options_json) | \"executing\" | \"finished\", "
          "\"client_id\": string, \"request_id\": string}, skipped");
      continue;
    }
    const Id id{j["client_id"].get<std::string>(), j["request_id"].get<std::string>()};
    const std::string key = id.first + "\n" + id.second;
    if (accepted) {
      if (!open.count(key)) order.push_back(key);
      open[key] = FromJson(j);
      std::erase_if(out.finished, [&id](const FinishedRequest& f) {
        return f.client_id == id.first && f.request_id == id.second;
      });
    } else if (op == "executing") {
      out.executing.insert(id);
    } else {
      open.erase(key);
      out.executing.erase(id);
      if (std::optional<FinishedRequest> kept = KeptFrom(j); kept && retention > 0) {
        out.finished.push_back(std::move(*kept));
        if (out.finished.size() > retention) out.finished.pop_front();
      }
    }
  }
  for (const auto& key : order) {
    if (open.count(key)) out.pending.push_back(open[key]);
  }
  // An "executing" line without a pending request (finished, or never accepted) is gone.
  std::set<Id> executing;
  for (const auto& r : out.pending) {
    if (out.executing.count({r.client_id, r.request_id}))
      executing.insert({r.client_id, r.request_id});
  }
  out.executing = std::move(executing);
  return out;
}

// Writes `records`' kept finished requests, then its pending requests (and their executing
// marks) through WriteFileAtomically (file and folder fsynced); `hook(false)` runs before
// the new file replaces `path`, `hook(true)` after.
// Returns the bytes of each pending request's records, by request, and sets `kept` to the
// bytes of each kept finished request's record, oldest first.
std::map<Id, std::uint64_t> WriteCompacted(const std::filesystem::path& path,
                                           const Records& records,
                                           const std::function<void(bool)>& hook,
                                           std::deque<std::pair<Id, std::uint64_t>>* kept) {
  std::map<Id, std::uint64_t> live;
  std::string text;
  kept->clear();
  for (const auto& f : records.finished) {
    const std::string line = KeptLine(f) + "\n";
    kept->emplace_back(Id{f.client_id, f.request_id}, line.size());
    text += line;
  }
  for (const auto& r : records.pending) {
    const Id id{r.client_id, r.request_id};
    std::string lines = AcceptedLine(r) + "\n";
    if (records.executing.count(id)) lines += ExecutingLine(id) + "\n";
    live[id] += lines.size();
    text += lines;
  }
  AtomicWriteOptions write_options{Sync::kFileAndFolder, {}};
  if (hook) write_options.before_rename = [&hook] { hook(false); };
  if (auto written = WriteFileAtomically(path, text, write_options); !written)
    throw IoError("journal: " + written.error().message);
  if (hook) hook(true);
  return live;
}
}  // namespace

Journal::Journal(std::filesystem::path path, JournalOptions options)
    : path_(std::move(path)), options_(std::move(options)) {
  options_.compact_bytes = std::max<std::uint64_t>(options_.compact_bytes, 1024);
  if (path_.empty()) return;
  Records records = ReadRecords(path_, options_.finished_retention);
  if (path_.has_parent_path()) std::filesystem::create_directories(path_.parent_path());
  // Compact: rewrite only what is still pending or kept, then append from there.
  live_ = WriteCompacted(path_, records, {}, &kept_);
  for (const auto& [id, bytes] : live_) live_bytes_ += bytes;
  for (const auto& [id, bytes] : kept_) live_bytes_ += bytes;
  file_bytes_ = live_bytes_;
  pending_ = std::move(records.pending);
  finished_.assign(std::make_move_iterator(records.finished.begin()),
                   std::make_move_iterator(records.finished.end()));
  executing_ = std::move(records.executing);
  problems_ = std::move(records.problems);
  out_.open(path_, std::ios::app);
  if (!out_) throw IoError("cannot append to journal '" + path_.string() + "'");
}

std::uint64_t Journal::file_bytes() const {
  std::lock_guard lock(mutex_);
  return file_bytes_;
}

std::size_t Journal::compactions() const {
  std::lock_guard lock(mutex_);
  return compactions_;
}

std::string Journal::compaction_error() const {
  std::lock_guard lock(mutex_);
  return compaction_error_;
}

void Journal::Append(const Id& id, const std::string& line, Op op, bool keep) {
  if (path_.empty()) return;
  std::lock_guard lock(mutex_);
  out_ << line << "\n";
  out_.flush();
  const std::uint64_t bytes = line.size() + 1;
  file_bytes_ += bytes;
  if (op == Op::kFinished) {
    if (auto it = live_.find(id); it != live_.end()) {
      live_bytes_ -= it->second;
      live_.erase(it);
    }
    if (keep && options_.finished_retention > 0) {
      kept_.emplace_back(id, bytes);
      live_bytes_ += bytes;
      if (kept_.size() > options_.finished_retention) {
        live_bytes_ -= kept_.front().second;
        kept_.pop_front();
      }
    }
  } else if (op == Op::kAccepted || live_.count(id)) {
    live_[id] += bytes;
    live_bytes_ += bytes;
  }
  if (file_bytes_ > std::max(retry_bytes_, options_.compact_bytes) &&
      file_bytes_ > 2 * live_bytes_) {
    CompactLocked();
  }
}

// Re-reads the file rather than keeping the pending requests' records in memory (an inline
// scene may be megabytes); it is at most max(compact_bytes, 2 x pending) long.
// A compaction that fails (disk full, say) leaves the old file, which is complete, and is
// retried once the file has grown by another compact_bytes; the error is kept for the log.
void Journal::CompactLocked() {
  out_.close();
  try {
    const Records records = ReadRecords(path_, options_.finished_retention);
    live_ = WriteCompacted(path_, records, options_.on_compaction, &kept_);
    live_bytes_ = 0;
    for (const auto& [id, bytes] : live_) live_bytes_ += bytes;
    for (const auto& [id, bytes] : kept_) live_bytes_ += bytes;
    file_bytes_ = live_bytes_;
    retry_bytes_ = 0;
    ++compactions_;
  } catch (const std::exception& e) {
    compaction_error_ = e.what();
    retry_bytes_ = file_bytes_ + options_.compact_bytes;
  }
  out_.open(path_, std::ios::app);
}

void Journal::Accepted(const protocol::PlanRequest& request) {
  Append({request.client_id, request.request_id}, AcceptedLine(request), Op::kAccepted);
}

void Journal::Executing(const std::string& client_id, const std::string& request_id) {
  const Id id{client_id, request_id};
  Append(id, ExecutingLine(id), Op::kExecuting);
}

void Journal::Finished(const std::string& client_id, const std::string& request_id,
                       protocol::RequestState state) {
  const Id id{client_id, request_id};
  Append(id, FinishedLine(id, state), Op::kFinished);
}

void Journal::Finished(const FinishedRequest& finished) {
  Append({finished.client_id, finished.request_id}, KeptLine(finished), Op::kFinished,
         /*keep=*/true);
}

}  // namespace kaboum::server
