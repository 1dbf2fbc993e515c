#include "kaboum/drivers/executor_service.h"

#include <malloc.h>

#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <spdlog/spdlog.h>

#include "kaboum/common/check.h"
#include "kaboum/common/error.h"
#include "kaboum/drivers/plan_follower.h"
#include "kaboum/protocol/dds.h"
#include "kaboum/protocol/plan_tree.h"

namespace kaboum::drivers {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using protocol::ExecutionStatus;
using protocol::PlanBranch;
using protocol::PlanStatus;
using protocol::SensingUpdate;
using protocol::StepState;

using Key = std::pair<std::string, std::string>;  // (client id, request id)

json ReadJsonFile(const std::string& path, const char* what) {
  std::ifstream in(path);
  if (!in) throw IoError(std::string("cannot read ") + what + " '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return json::parse(ss.str());
  } catch (const json::parse_error& e) {
    throw ParseError({path, 1, e.byte}, std::string("invalid JSON in ") + what + ": " + e.what());
  }
}

// A set of request keys that forgets its oldest beyond a bound, so a long-running
// executor's bookkeeping stays bounded. Forgetting is safe: DDS never delivers the same
// sample twice to one reader, and a restarted executor reads its journal instead.
class BoundedKeySet {
 public:
  static constexpr std::size_t kBound = 4096;
  bool count(const Key& key) const { return keys_.count(key) > 0; }
  void insert(const Key& key) {
    if (!keys_.insert(key).second) return;
    order_.push_back(key);
    if (order_.size() > kBound) {
      keys_.erase(order_.front());
      order_.pop_front();
    }
  }

 private:
  std::set<Key> keys_;
  std::deque<Key> order_;
};

// The ExecutionStatus instances of one executor: kSlots request slots, each with the step
// indices its request used. A request takes the next slot (request sequence modulo
// kSlots) when it first reports; the slot's previous request, the (kSlots)th most recent,
// is vacated: its step instances are overwritten with samples without a request. So the
// last kSlots - 1 finished requests stay durable next to the running one, and the number
// of DDS instances is bounded by kSlots times the longest plan — instances are reused,
// never unregistered. (Cyclone 0.10.2 keeps an unregistered instance's key map entry
// forever: eclipse-cyclonedds/cyclonedds#1487, docs/deploy.md, Soak.)
class StatusSlots {
 public:
  static constexpr std::uint32_t kSlots = 65;

  struct Slot {
    Key key;                                     // the request using the slot
    std::map<std::string, std::uint32_t> steps;  // node id -> step index (1, 2, ...)
    bool used = false;
  };

  // The slot of `key`; a new key takes the next slot and returns the previous occupant in
  // *vacated (its steps to overwrite), with vacated->used false if the slot was free.
  std::uint32_t SlotOf(const Key& key, Slot* vacated) {
    vacated->used = false;
    if (auto it = index_.find(key); it != index_.end()) return it->second;
    const std::uint32_t slot = static_cast<std::uint32_t>(next_++ % kSlots);
    Slot& s = slots_[slot];
    if (s.used) {
      index_.erase(s.key);
      *vacated = std::move(s);
    }
    s = Slot{key, {}, true};
    index_[key] = slot;
    return slot;
  }
  // The step index of node `node` of the request in `slot` (0 for "__end__").
  std::uint32_t StepOf(std::uint32_t slot, const std::string& node) {
    if (node == "__end__") return 0;
    auto& steps = slots_[slot].steps;
    return steps.emplace(node, static_cast<std::uint32_t>(steps.size() + 1)).first->second;
  }

 private:
  std::uint64_t next_ = 0;
  Slot slots_[kSlots];
  std::map<Key, std::uint32_t> index_;  // at most kSlots entries
};

struct RequestRun {
  json context;
  std::map<std::pair<std::uint32_t, std::uint32_t>, json> branches;  // (epoch, id) -> branch
  bool terminal = false;  // daemon says the request is over (cancelled, failed, ...)
  bool succeeded = false;  // ... and succeeded: an earlier executor ran it
  std::string terminal_reason;
};

class Service {
 public:
  Service(const ExecutorOptions& options, const std::atomic<bool>& stop)
      : options_(options),
        stop_(stop),
        participant_(options.dds),
        branches_(participant_),
        statuses_(participant_),
        exec_status_(participant_),
        sensing_(participant_),
        waitset_(participant_) {
    waitset_.Attach(branches_);
    waitset_.Attach(statuses_);
    if (!options_.state_dir.empty()) journal_path_ = options_.state_dir + "/executions.jsonl";
  }

  ExecutorStats Run() {
    spdlog::info("kaboum-exec '{}' on DDS domain {}: ready", options_.executor_id,
                 participant_.domain_id());
    RecoverFromJournal();
    if (options_.on_ready) options_.on_ready();
    while (!stop_) {
      if (options_.heartbeat) options_.heartbeat();
      Poll();
      if (!queue_.empty()) {
        const Key key = queue_.front();
        queue_.pop_front();
        Execute(key);
        continue;
      }
      waitset_.Wait(100ms);
    }
    spdlog::info("kaboum-exec: stopping ({} requests run)", stats_.requests_run);
    return stats_;
  }

 private:
  const ExecutorOptions& options_;
  const std::atomic<bool>& stop_;
  protocol::Participant participant_;
  protocol::Reader<PlanBranch> branches_;
  protocol::Reader<PlanStatus> statuses_;
  protocol::Writer<ExecutionStatus> exec_status_;
  protocol::Writer<SensingUpdate> sensing_;
  protocol::WaitSet waitset_;
  std::map<Key, RequestRun> runs_;
  BoundedKeySet finished_;
  std::deque<Key> queue_;
  ExecutorStats stats_;
  std::string journal_path_;  // <state_dir>/executions.jsonl; empty: no journal
  BoundedKeySet ended_;       // the daemon says these are over (seen before any branch)
  // The step statuses of the last StatusSlots::kSlots - 1 (64) finished requests stay
  // durable; older ones are overwritten (bounded DDS instances, see StatusSlots).
  StatusSlots slots_;
  const std::string source_ = protocol::ProcessSource(options_.executor_id);

  void AppendJournal(const json& line) {
    if (journal_path_.empty()) return;
    std::ofstream log(journal_path_, std::ios::app);
    log << line.dump() << "\n";
    log.flush();
  }

  // The execution journal: {"op":"started"} when a request starts, {"ok":...} when it
  // ends. Requests that ended are never run again (the daemon's branches are durable, so a
  // restarted executor receives them again); requests that started but never ended were
  // interrupted by a crash: the robot's state is unknown, so they are aborted (reported
  // failed), not resumed. Requests that never started run normally.
  void RecoverFromJournal() {
    if (journal_path_.empty()) return;
    ExecutionJournal journal = ReadExecutionJournal(journal_path_);
    for (const auto& problem : journal.problems) spdlog::warn("kaboum-exec: {}", problem);
    for (const auto& key : journal.finished) finished_.insert(key);
    for (const auto& key : journal.interrupted) {
      spdlog::warn("request {}/{}: interrupted by an executor restart; aborting", key.first, key.second);
      Finish(key, false,
             "aborted: kaboum-exec restarted during execution; the robot's state after the "
             "interruption is unknown, so the plan is not resumed",
             json::object());
      finished_.insert(key);
    }
  }

  // Takes every available branch and status sample into runs_.
  void Poll() {
    for (auto& b : branches_.Take(256)) {
      if (b.request_id.empty()) continue;  // a vacated daemon slot
      const Key key{b.client_id, b.request_id};
      if (finished_.count(key)) continue;
      json branch;
      try {
        branch = json::parse(b.branch_json);
      } catch (const json::exception& e) {
        spdlog::warn("request {}/{}: malformed branch {}: {}", key.first, key.second,
                     b.branch_id, e.what());
        continue;
      }
      if (ended_.count(key)) continue;
      const bool is_new = !runs_.count(key);
      RequestRun& run = runs_[key];
      if (!b.context_json.empty()) {
        try {
          run.context = json::parse(b.context_json);
        } catch (const json::exception& e) {
          spdlog::warn("request {}/{}: malformed context: {}", key.first, key.second, e.what());
        }
      }
      run.branches[{b.epoch, b.branch_id}] = std::move(branch);
      if (is_new) queue_.push_back(key);
    }
    for (auto& s : statuses_.Take(256)) {
      // A request the daemon ended stops; one that succeeded (the daemon only says so after
      // an executor finished it) is never run again.
      if (!protocol::IsTerminal(s.state)) continue;
      const Key key{s.client_id, s.request_id};
      auto it = runs_.find(key);
      if (it != runs_.end()) {
        it->second.terminal = true;
        it->second.succeeded = s.state == protocol::RequestState::kSucceeded;
        it->second.terminal_reason = std::string(protocol::ToString(s.state)) + ": " + s.message;
      } else if (!finished_.count(key) && s.state == protocol::RequestState::kSucceeded) {
        ended_.insert(key);
      }
    }
  }

  // Writes `s` (request, node and payload set) on its request's slot and step instance;
  // a request's first status vacates the slot's previous request.
  void WriteStatus(ExecutionStatus& s) {
    StatusSlots::Slot vacated;
    s.source = source_;
    s.slot = slots_.SlotOf({s.client_id, s.request_id}, &vacated);
    s.step = slots_.StepOf(s.slot, s.node_id);
    if (vacated.used) {
      ExecutionStatus empty;
      empty.source = source_;
      empty.slot = s.slot;
      empty.stamp_ns = protocol::SteadyNowNs();
      for (std::uint32_t step = 0; step <= vacated.steps.size(); ++step) {
        empty.step = step;
        exec_status_.Write(empty);
      }
    }
    exec_status_.Write(s);
  }

  void Publish(const Key& key, const StepReport& r) {
    ExecutionStatus s;
    s.client_id = key.first;
    s.request_id = key.second;
    s.node_id = r.node_id;
    s.action = r.label;
    s.state = r.state;
    s.progress = r.progress;
    s.message = r.message;
    s.stamp_ns = protocol::SteadyNowNs();
    WriteStatus(s);
  }

  // Test hook (hidden world "lose_motion": action names): the steps of those actions lose
  // their motion parts, as a daemon that failed to attach them would send them.
  void LoseMotions(json* branch) const {
    const json& hidden = options_.hidden_world;
    if (!hidden.is_object() || !hidden.contains("lose_motion") || !hidden["lose_motion"].is_array()) return;
    std::set<std::string> lose;
    for (const auto& a : hidden["lose_motion"])
      if (a.is_string()) lose.insert(a.get<std::string>());
    if (!branch->contains("steps") || !(*branch)["steps"].is_array()) return;
    for (auto& step : (*branch)["steps"])
      if (step.is_object() && lose.count(step.value("action", ""))) step.erase("parts");
  }

  void Finish(const Key& key, bool ok, const std::string& message, const json& world) {
    ExecutionStatus s;
    s.client_id = key.first;
    s.request_id = key.second;
    s.node_id = "__end__";
    s.action = "end";
    s.state = ok ? StepState::kSucceeded : StepState::kFailed;
    s.progress = 1.0;
    s.message = message;
    s.world_json = world.dump();
    s.stamp_ns = protocol::SteadyNowNs();
    WriteStatus(s);
    if (ok) ++stats_.requests_succeeded;
    AppendJournal({{"client_id", key.first}, {"request_id", key.second}, {"ok", ok},
                   {"message", message}, {"world", world}});
    spdlog::info("request {}/{}: execution {} ({})", key.first, key.second,
                 ok ? "succeeded" : "failed", message);
  }

  bool DaemonLost() const { return branches_.alive_writers() == 0; }

  // Waits until branch (epoch, id) of `key` arrived, the request ended, or timeout.
  const json* AwaitBranch(const Key& key, std::uint32_t epoch, std::uint32_t id,
                          std::string* why) {
    const auto deadline = std::chrono::steady_clock::now() + options_.branch_timeout;
    while (true) {
      Poll();
      RequestRun& run = runs_[key];
      auto it = run.branches.find({epoch, id});
      if (it != run.branches.end()) return &it->second;
      if (run.terminal) {
        *why = run.terminal_reason;
        return nullptr;
      }
      if (stop_) {
        *why = "executor shutting down";
        return nullptr;
      }
      if (DaemonLost()) {
        *why = "daemon lost (liveliness)";
        return nullptr;
      }
      if (std::chrono::steady_clock::now() >= deadline) {
        *why = "timed out waiting for branch " + std::to_string(id);
        return nullptr;
      }
      if (options_.heartbeat) options_.heartbeat();
      waitset_.Wait(50ms);
    }
  }

  void SendUpdate(const Key& key, const std::string& node, const std::string& outcome,
                  std::uint32_t epoch, const std::string& knowledge) {
    // The daemon's reader must be matched before writing, or the update is lost.
    if (!sensing_.WaitForReaders(1, 5s)) {
      spdlog::warn("request {}/{}: no daemon reading sensing updates", key.first, key.second);
    }
    SensingUpdate u;
    u.client_id = key.first;
    u.request_id = key.second;
    u.node_id = node;
    u.executor_id = options_.executor_id;
    u.source = source_;
    u.outcome = outcome;
    u.epoch = epoch;
    u.knowledge_json = knowledge;
    sensing_.Write(u);
    ++stats_.sensing_updates;
  }

  void Execute(const Key& key) {
    Poll();  // a status saying the request is over may have arrived with its branch
    RequestRun& run = runs_[key];
    if (run.succeeded || finished_.count(key)) {
      spdlog::info("request {}/{}: not run again (already executed)", key.first, key.second);
      finished_.insert(key);
      runs_.erase(key);
      return;
    }
    ++stats_.requests_run;
    AppendJournal({{"op", "started"}, {"client_id", key.first}, {"request_id", key.second}});
    spdlog::info("request {}/{}: executing", key.first, key.second);
    std::unique_ptr<Driver> driver;
    try {
      const json world = run.context.value("world", json::object());
      if (options_.make_driver) {
        driver = options_.make_driver(world, options_);
        KABOUM_DEMAND(driver != nullptr);
      } else {
        driver = std::make_unique<SimulatedDriver>(world, options_.hidden_world, options_.simulation);
      }
    } catch (const Error& e) {
      Finish(key, false, std::string("bad execution context: ") + e.what(), json::object());
      finished_.insert(key);
      runs_.erase(key);
      return;
    }
    driver->Start();
    PlanFollower follower(*driver, run.context.value("actions", json::object()));
    std::string stop_reason;
    auto should_stop = [&]() {
      if (options_.heartbeat) options_.heartbeat();
      Poll();
      if (stop_) stop_reason = "executor shutting down";
      else if (runs_[key].terminal) stop_reason = runs_[key].terminal_reason;
      else if (DaemonLost()) stop_reason = "daemon lost (liveliness)";
      return !stop_reason.empty();
    };
    auto report = [&](const StepReport& r) {
      if (r.state == StepState::kRunning && r.progress == 0.0) ++stats_.steps_run;
      Publish(key, r);
    };
    std::uint32_t epoch = 0;
    std::uint32_t branch_id = 0;
    bool ok = false;
    std::string message;
    while (true) {
      std::string why;
      const json* branch = AwaitBranch(key, epoch, branch_id, &why);
      if (!branch) {
        message = why;
        break;
      }
      json current = *branch;  // runs_ may rehash while we run
      LoseMotions(&current);
      BranchOutcome out;
      try {
        out = follower.RunBranch(current, report, should_stop);
      } catch (const Error& e) {
        out.kind = BranchOutcome::Kind::kFailed;
        out.message = e.what();
      }
      if (out.kind == BranchOutcome::Kind::kGoal) {
        ok = true;
        message = "branch completed";
        break;
      }
      if (out.kind == BranchOutcome::Kind::kRefused) {
        message = out.message;
        break;
      }
      if (out.kind == BranchOutcome::Kind::kStopped) {
        driver->Stop();
        message = "stopped: " + (stop_reason.empty() ? out.message : stop_reason);
        break;
      }
      if (out.kind == BranchOutcome::Kind::kSensed) {
        const std::string outcome = out.sensed ? "true" : "false";
        SendUpdate(key, out.node_id, outcome, epoch, json{{"node", out.node_id}}.dump());
        branch_id = current["sense"]["outcomes"][outcome].get<std::uint32_t>();
        continue;
      }
      // A failed step: tell the daemon, which replans (next epoch, branch 0) or gives up.
      SendUpdate(key, out.node_id, "failed", epoch,
                 json{{"node", out.node_id}, {"message", out.message}}.dump());
      ++epoch;
      branch_id = 0;
      message = out.message;
    }
    driver->Stop();
    Finish(key, ok, message, driver->WorldJson());
    finished_.insert(key);
    runs_.erase(key);
    ::malloc_trim(0);  // long-running: return the freed pages of this request to the system
  }
};

}  // namespace

ExecutionJournal ReadExecutionJournal(const std::string& path) {
  ExecutionJournal out;
  std::ifstream in(path);
  std::vector<RequestKey> started;
  std::set<RequestKey> seen_start, seen_end;
  std::string line, next;
  bool have = static_cast<bool>(std::getline(in, line));
  for (std::size_t n = 1; have; ++n, line.swap(next)) {
    const bool last = !std::getline(in, next);
    have = !last;
    const std::string where = path + ":" + std::to_string(n) + ": ";
    json j;
    try {
      j = json::parse(line);
    } catch (const json::exception& e) {
      if (!last) out.problems.push_back(where + "not JSON, skipped (" + e.what() + ")");
      continue;  // the last line may be torn by a crash mid-write
    }
    const auto str = [&](const char* k) { return j.is_object() && j.contains(k) && j[k].is_string(); };
    const bool is_start = str("op") && j["op"] == "started";
    const bool is_end = j.is_object() && !j.contains("op") && j.contains("ok") && j["ok"].is_boolean();
    if (!str("client_id") || !str("request_id") || !(is_start || is_end)) {
      out.problems.push_back(where +
                             "expected {\"op\": \"started\", \"client_id\": string, "
                             "\"request_id\": string} or {\"client_id\", \"request_id\", "
                             "\"ok\": bool, ...}, skipped");
      continue;
    }
    RequestKey key{j["client_id"].get<std::string>(), j["request_id"].get<std::string>()};
    if (is_end) {
      seen_end.insert(key);
      out.finished.push_back(std::move(key));
    } else if (seen_start.insert(key).second) {
      started.push_back(std::move(key));
    }
  }
  for (auto& key : started) {
    if (!seen_end.count(key)) out.interrupted.push_back(std::move(key));
  }
  return out;
}

json LoadHiddenWorld(const std::string& path) { return ReadJsonFile(path, "hidden world"); }

ExecutorOptions BuildExecutorOptions(const ExecutorFlags& flags) {
  ExecutorOptions options;
  options.dds = protocol::DefaultDdsConfig(protocol::DdsRole::kService);
  if (!flags.config_path.empty()) options = LoadExecutorOptions(flags.config_path, options);
  if (!flags.hidden_world.empty()) options.hidden_world = LoadHiddenWorld(flags.hidden_world);
  if (flags.time_scale >= 0.0) options.simulation.time_scale = flags.time_scale;
  flags.dds.ApplyTo(options.dds, protocol::DdsRole::kService);
  if (!flags.state_dir.empty()) {
    std::filesystem::create_directories(flags.state_dir);
    options.state_dir = flags.state_dir;
  }
  return options;
}

ExecutorOptions LoadExecutorOptions(const std::string& path, ExecutorOptions o) {
  const json j = ReadJsonFile(path, "executor configuration");
  if (!j.is_object()) throw InvalidArgument("executor configuration '" + path + "': expected an object");
  try {
    o.executor_id = j.value("executor_id", o.executor_id);
    if (j.contains("hidden_world") && j["hidden_world"].is_string() &&
        !j["hidden_world"].get<std::string>().empty()) {
      o.hidden_world = LoadHiddenWorld(j["hidden_world"]);
    }
    o.simulation.time_scale = j.value("time_scale", o.simulation.time_scale);
    o.simulation.control_rate_hz = j.value("control_rate_hz", o.simulation.control_rate_hz);
    o.branch_timeout = std::chrono::milliseconds(
        j.value("branch_timeout_ms", static_cast<std::int64_t>(o.branch_timeout.count())));
  } catch (const json::exception& e) {
    throw InvalidArgument("executor configuration '" + path + "': " + e.what());
  }
  if (!(o.simulation.time_scale >= 0.0) || !(o.simulation.control_rate_hz > 0.0) ||
      o.branch_timeout.count() <= 0) {
    throw InvalidArgument("executor configuration '" + path +
                          "': time_scale must be >= 0, control_rate_hz > 0, branch_timeout_ms > 0");
  }
  return o;
}

ExecutorStats RunExecutor(const ExecutorOptions& options, const std::atomic<bool>& stop) {
  Service service(options, stop);
  return service.Run();
}

}  // namespace kaboum::drivers
