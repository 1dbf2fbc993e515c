// `kaboum submit|watch|cancel|list|scene|demo`: the client side of the system (docs/cli.md).
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include "kaboum/client/cli.h"
#include "kaboum/client/client.h"
#include "kaboum/common/error.h"
#include "kaboum/protocol/dds_options.h"
#include "kaboum/protocol/plan_tree.h"
#include "kaboum/tamp/failure.h"

namespace kaboum::client {
namespace {

using nlohmann::json;
using protocol::RequestState;
using protocol::StepState;

std::string Bar(double p, int width = 24) {
  p = std::clamp(p, 0.0, 1.0);
  const int filled = static_cast<int>(std::lround(p * width));
  return "[" + std::string(static_cast<std::size_t>(filled), '#') +
         std::string(static_cast<std::size_t>(width - filled), '.') + "]";
}

// Options shared by every system command.
struct Common {
  protocol::DdsFlags dds;
  double timeout_s = 300.0;
  double grace_s = 2.0;
  bool json = false;
  std::vector<CLI::Option*> timeout_options;  // one per subcommand sharing this Common

  void Add(CLI::App* cmd) {
    protocol::AddDdsOptions(*cmd, dds, /*with_xml=*/false);
    timeout_options.push_back(cmd->add_option(
        "--timeout", timeout_s,
        "seconds to wait (default 300); also how long to look for kaboumd (default 15)"));
    cmd->add_flag("--json", json, "machine-readable JSON output");
  }
  // For the commands that follow a request (WatchOptions::grace_after_verdict).
  void AddGrace(CLI::App* cmd) {
    cmd->add_option("--grace", grace_s,
                    "seconds to keep waiting after the verdict for the plan result and the "
                    "executor's last step (default 2)")
        ->check(CLI::NonNegativeNumber);
  }
  ClientOptions Options() const {
    ClientOptions o;
    dds.ApplyTo(o.dds, protocol::DdsRole::kClient);
    // A loaded machine (hundreds of clients starting at once) can take longer than the
    // default to discover the daemon; an explicit --timeout bounds that wait too.
    if (std::any_of(timeout_options.begin(), timeout_options.end(),
                    [](const CLI::Option* t) { return t->count() > 0; })) {
      o.discovery_timeout = timeout();
    }
    return o;
  }
  std::chrono::milliseconds timeout() const {
    return std::chrono::milliseconds(static_cast<long>(timeout_s * 1000));
  }
};

// "client/request" -> (client, request); "request" -> ("", request).
std::pair<std::string, std::string> SplitId(const std::string& id) {
  const auto slash = id.find('/');
  if (slash == std::string::npos) return {"", id};
  return {id.substr(0, slash), id.substr(slash + 1)};
}

int WatchAndReport(Client& client, const std::string& request, const std::string& owner,
                   const Common& common) {
  ProgressPrinter printer(std::cout, !common.json && ::isatty(STDOUT_FILENO) != 0);
  WatchCallbacks cb = common.json ? WatchCallbacks{} : printer.callbacks();
  WatchOptions options;
  options.timeout = common.timeout();
  options.grace_after_verdict = std::chrono::milliseconds(static_cast<long>(common.grace_s * 1000));
  options.client_id = owner;
  const auto result = client.Watch(request, cb, options);
  if (common.json) {
    std::cout << WatchResultToJson(result).dump(2) << "\n";
  } else {
    printer.Summary(result);
  }
  if (result.timed_out) {
    std::cerr << "kaboum: "
              << TimeoutMessage(result, owner.empty() ? client.client_id() : owner, request,
                                common.timeout_s)
              << "\n";
  }
  return ExitCodeFor(result);
}

// Reads an input file; on failure prints why and sets exit code 2 (bad input).
std::optional<std::string> ReadInput(const std::string& path, int* exit_code) {
  try {
    return ReadFile(path);
  } catch (const IoError& e) {
    std::cerr << "kaboum: error: " << e.what() << "\n";
    *exit_code = ToInt(ExitCode::kBadInput);
    return std::nullopt;
  }
}

// A scene argument (SceneDocumentFor); on failure prints why and sets exit code 2.
std::optional<std::string> ReadSceneInput(const std::string& path, const std::string& tamp_dir,
                                          int* exit_code) {
  try {
    return SceneDocumentFor(path, tamp_dir);
  } catch (const IoError& e) {
    std::cerr << "kaboum: error: " << e.what() << "\n";
    *exit_code = ToInt(ExitCode::kBadInput);
    return std::nullopt;
  }
}

}  // namespace

ProgressPrinter::ProgressPrinter(std::ostream& out, bool live) : out_(out), live_(live) {}

WatchCallbacks ProgressPrinter::callbacks() {
  WatchCallbacks cb;
  cb.on_status = [this](const protocol::PlanStatus& s) {
    const std::string phase = s.phase.empty() ? std::string(protocol::ToString(s.state)) : s.phase;
    // Several daemons: a request whose daemon was lost is finished by another; a watcher that
    // joins late sees only the last status, whose stats still name the lost daemon.
    if (!takeover_shown_) {
      const json stats = json::parse(s.stats_json.empty() ? "{}" : s.stats_json, nullptr, false);
      if (stats.is_object() && stats.contains("taken_over_from") &&
          stats["taken_over_from"].is_string()) {
        takeover_shown_ = true;
        if (!open_line_.empty()) {
          out_ << "\n";
          open_line_.clear();
        }
        out_ << "[daemon] " << std::left << std::setw(14) << "taken_over"
             << " from " << stats["taken_over_from"].get<std::string>()
             << " (its liveliness was lost) by " << s.source << "\n";
        if (phase == "taken_over") {
          last_phase_ = phase;
          out_.flush();
          return;
        }
      }
    }
    if (phase == last_phase_) return;
    last_phase_ = phase;
    if (!open_line_.empty()) {
      out_ << "\n";
      open_line_.clear();
    }
    out_ << "[daemon] " << std::left << std::setw(14) << phase;
    if (s.state == RequestState::kPlanning) out_ << " searching ...";
    if (s.state == RequestState::kPreprocessing) out_ << " scene ...";
    if (protocol::IsTerminal(s.state)) {
      out_ << " " << protocol::ToString(s.state);
      if (!s.reason.empty()) out_ << " (" << s.reason << ")";
      if (!s.message.empty()) out_ << ": " << s.message;
    }
    out_ << "\n";
    out_.flush();
  };
  cb.on_result = [this](const protocol::PlanResult& r) {
    try {
      const json tree = json::parse(r.plan_json);
      const json stats = r.stats_json.empty() ? json::object() : json::parse(r.stats_json);
      const auto ts = protocol::ComputePlanTreeStats(tree);
      out_ << "\nPlan tree (" << ts.actions << " actions, " << ts.sensing << " sensing, "
           << ts.leaves << " branches";
      if (stats.contains("plan_s"))
        out_ << ", planned in " << std::fixed << std::setprecision(3)
             << stats["plan_s"].get<double>() << " s";
      if (stats.contains("scene_source"))
        out_ << ", scene " << stats["scene_source"].get<std::string>();
      out_ << "):\n" << protocol::RenderPlanTree(tree) << "\n";
      out_ << std::defaultfloat;
    } catch (const std::exception& e) {
      out_ << "(unreadable plan: " << e.what() << ")\n";
    }
    out_.flush();
  };
  cb.on_step = [this](const protocol::ExecutionStatus& e) {
    if (e.node_id == "__end__") return;
    if (live_) {
      if (!open_line_.empty() && open_line_ != e.node_id) out_ << "\n";
      out_ << "\r[exec]   " << Bar(e.progress) << " " << std::setw(3)
           << static_cast<int>(std::lround(e.progress * 100)) << "% " << e.action;
      if (e.state == StepState::kSucceeded || e.state == StepState::kFailed) {
        out_ << (e.state == StepState::kSucceeded ? "  ok" : "  FAILED");
        if (!e.message.empty()) out_ << "  " << e.message;
        out_ << "\n";
        open_line_.clear();
      } else {
        open_line_ = e.node_id;
      }
    } else if (e.state != StepState::kRunning || e.progress == 0.0) {
      out_ << "[exec]   " << std::left << std::setw(9) << protocol::ToString(e.state) << " "
           << e.action;
      if (!e.message.empty()) out_ << "  " << e.message;
      out_ << "\n";
    }
    out_.flush();
  };
  return cb;
}

void ProgressPrinter::Summary(const WatchResult& r) {
  if (!open_line_.empty()) out_ << "\n";
  const auto& s = r.final_status;
  out_ << "\nSummary: request " << s.client_id << "/" << s.request_id << " "
       << (r.timed_out ? "TIMED OUT" : std::string(protocol::ToString(s.state)));
  if (!s.reason.empty()) out_ << " (" << s.reason << ")";
  out_ << "\n";
  if (!s.message.empty()) out_ << "  " << s.message << "\n";
  std::size_t ok = 0, failed = 0;
  for (const auto& [node, step] : r.steps) {
    if (node == "__end__") continue;
    if (step.state == StepState::kSucceeded) ++ok;
    if (step.state == StepState::kFailed) ++failed;
  }
  if (!r.steps.empty())
    out_ << "  executed steps: " << ok << " succeeded, " << failed << " failed\n";
  if (!s.stats_json.empty()) {
    try {
      const json st = json::parse(s.stats_json);
      out_ << "  times: queue " << st.value("queue_wait_s", 0.0) << " s, preprocessing "
           << st.value("preprocess_s", 0.0) << " s (scene " << st.value("scene_source", "?")
           << "), planning " << st.value("plan_s", 0.0) << " s, total " << st.value("total_s", 0.0)
           << " s\n";
      if (st.contains("failures") && st["failures"].is_array()) {
        out_ << "  why (" << st["failures"].size() << " motion failure"
             << (st["failures"].size() == 1 ? "" : "s") << "):\n";
        for (const auto& f : st["failures"]) {
          const auto failure = tamp::MotionFailureFromJson(f.dump());
          out_ << "    " << (failure.object.empty() ? "" : failure.object + ": ")
               << tamp::Describe(failure) << "\n";
        }
      }
    } catch (const std::exception&) {
    }
  }
  out_.flush();
}

namespace {

// Moves the "trajectories" of every node of a TAMP plan tree (tamp::AttachTrajectories)
// out of it, in depth-first order, each entry with its node id: one per step and robot
// that moves, as `kaboum scenario run --json`'s "steps".
json TakeTrajectories(json& tree) {
  json out = json::array();
  std::vector<json*> stack = {&tree};
  while (!stack.empty()) {
    json& node = *stack.back();
    stack.pop_back();
    if (!node.is_object()) continue;
    if (node.contains("trajectories") && node["trajectories"].is_array()) {
      for (json& t : node["trajectories"]) {
        t["node"] = node.value("id", "");
        out.push_back(std::move(t));
      }
      node.erase("trajectories");
    }
    if (node.contains("branches") && node["branches"].is_object()) {
      std::vector<json*> children;
      for (auto& [outcome, child] : node["branches"].items()) children.push_back(&child);
      for (auto it = children.rbegin(); it != children.rend(); ++it) stack.push_back(*it);
    }
    if (node.contains("next")) stack.push_back(&node["next"]);
  }
  return out;
}

}  // namespace

json WatchResultToJson(const WatchResult& r) {
  const auto& s = r.final_status;
  json out = {{"client_id", s.client_id},
              {"request_id", s.request_id},
              {"state", r.timed_out ? "timed_out" : std::string(protocol::ToString(s.state))},
              {"reason", s.reason},
              {"message", s.message},
              {"exit_code", ExitCodeFor(r)}};
  try {
    out["stats"] = s.stats_json.empty() ? json::object() : json::parse(s.stats_json);
    // Why there is no plan, as the geometry tells it (tamp/failure.h objects, unchanged).
    if (out["stats"].contains("failures")) out["failures"] = out["stats"]["failures"];
    if (r.result) {
      out["plan"] = json::parse(r.result->plan_json);
      out["trajectories"] = TakeTrajectories(out["plan"]);
    }
  } catch (const json::exception&) {
  }
  json steps = json::array();
  for (const auto& e : r.step_history) {
    if (e.state == StepState::kRunning && e.progress > 0.0) continue;
    json step = {{"node", e.node_id},
                 {"action", e.action},
                 {"state", std::string(protocol::ToString(e.state))},
                 {"message", e.message}};
    if (!e.world_json.empty()) step["world"] = json::parse(e.world_json, nullptr, false);
    steps.push_back(step);
  }
  out["steps"] = steps;
  return out;
}

std::string TimeoutMessage(const WatchResult& r, const std::string& client_id,
                           const std::string& request_id, double timeout_s) {
  std::ostringstream out;
  out << "request " << client_id << "/" << request_id << ": ";
  if (r.status_history.empty()) {
    out << "no status from any kaboumd within " << timeout_s << " s";
    return out.str();
  }
  const auto& s = r.final_status;
  out << "no verdict within " << timeout_s << " s; last state " << protocol::ToString(s.state);
  if (!s.phase.empty()) out << " (phase " << s.phase << ")";
  out << " after " << r.status_history.size() << " status sample"
      << (r.status_history.size() == 1 ? "" : "s") << ", plan "
      << (r.result ? "received" : "not received");
  return out.str();
}

int ExitCodeFor(const WatchResult& r) {
  const auto code = [&] {
    // No status at all: nobody answered. A status but no verdict: the client's own --timeout.
    if (r.timed_out)
      return r.status_history.empty() ? ExitCode::kUnreachable : ExitCode::kLimitReached;
    const std::string& why = r.final_status.reason;
    switch (r.final_status.state) {
      case RequestState::kSucceeded:
        return ExitCode::kSuccess;
      case RequestState::kCancelled:
        return ExitCode::kCancelled;
      case RequestState::kRejected:
        return why == protocol::reason::kQueueFull ? ExitCode::kLimitReached : ExitCode::kBadInput;
      case RequestState::kFailed:
        if (why == protocol::reason::kNoPlan) return ExitCode::kUnsolvable;
        if (why == protocol::reason::kTimeLimit || why == protocol::reason::kExpansionLimit ||
            why == protocol::reason::kMemoryLimit)
          return ExitCode::kLimitReached;
        if (why == protocol::reason::kInternal) return ExitCode::kInternalError;
        return ExitCode::kFailed;
      default:
        return ExitCode::kInternalError;  // not a terminal state
    }
  }();
  return ToInt(code);
}

void AddSystemCommands(CLI::App& app, int* exit_code) {
  // submit
  {
    auto* cmd = app.add_subcommand("submit", "submit a task to kaboumd");
    struct Args {
      Common common;
      std::string domain, problem, scene, scene_hash, tamp_dir, search = "gbfs", id;
      double time_limit = 0;
      bool watch = false, no_execute = false, no_validate = false;
    };
    auto a = std::make_shared<Args>();
    cmd->add_option("DOMAIN", a->domain, "domain file (.kab)")->required();
    cmd->add_option("PROBLEM", a->problem, "problem file (.kab)")->required();
    cmd->add_option("SCENE", a->scene,
                    "scene file (JSON) sent inline; a TAMP scenario folder or scene.json is sent "
                    "as a TAMP scene "
                    "of that folder");
    cmd->add_option("--scene-hash", a->scene_hash, "a scene uploaded with `kaboum scene put`");
    cmd->add_option("--tamp-dir", a->tamp_dir,
                    "the folder of SCENE (a TAMP scene.json) under kaboumd's scene root (default: "
                    "its folder's name)");
    cmd->add_option("--search", a->search, "bfs|dfs|ids|gbfs|astar (default gbfs)");
    cmd->add_option("--time-limit", a->time_limit, "planning time limit in seconds");
    cmd->add_option("--id", a->id, "request id (default generated)");
    cmd->add_flag("--watch", a->watch, "follow the request until it ends");
    cmd->add_flag("--no-execute", a->no_execute, "plan only, do not send to the executor");
    cmd->add_flag("--no-validate", a->no_validate, "skip plan validation");
    a->common.Add(cmd);
    a->common.AddGrace(cmd);
    cmd->callback([a, exit_code] {
      Submission s;
      const auto domain = ReadInput(a->domain, exit_code);
      const auto problem = domain ? ReadInput(a->problem, exit_code) : std::nullopt;
      const auto scene = a->scene.empty() || !problem
                             ? std::optional<std::string>("")
                             : ReadSceneInput(a->scene, a->tamp_dir, exit_code);
      if (!domain || !problem || !scene) return;
      s.domain = *domain;
      s.problem = *problem;
      s.scene_inline = *scene;
      s.scene_hash = a->scene_hash;
      json o = {{"search", a->search}, {"execute", !a->no_execute}, {"validate", !a->no_validate}};
      if (a->time_limit > 0) o["time_limit_s"] = a->time_limit;
      s.options_json = o.dump();
      s.request_id = a->id;
      Client client(a->common.Options());
      const std::string id = client.Submit(s);
      if (!a->watch) {
        if (a->common.json) {
          std::cout << json{{"client_id", client.client_id()}, {"request_id", id}}.dump() << "\n";
        } else {
          std::cout << client.client_id() << "/" << id << "\n";
        }
        *exit_code = ToInt(ExitCode::kSuccess);
        return;
      }
      if (!a->common.json) std::cout << "submitted " << client.client_id() << "/" << id << "\n";
      *exit_code = WatchAndReport(client, id, "", a->common);
    });
  }
  // watch
  {
    auto* cmd =
        app.add_subcommand("watch", "follow a request (CLIENT/REQUEST as printed by submit)");
    struct Args {
      Common common;
      std::string id;
    };
    auto a = std::make_shared<Args>();
    cmd->add_option("ID", a->id, "CLIENT/REQUEST")->required();
    a->common.Add(cmd);
    a->common.AddGrace(cmd);
    cmd->callback([a, exit_code] {
      auto [owner, request] = SplitId(a->id);
      if (owner.empty()) throw InvalidArgument("watch: ID '" + a->id + "' must be CLIENT/REQUEST");
      Client client(a->common.Options());
      *exit_code = WatchAndReport(client, request, owner, a->common);
    });
  }
  // cancel
  {
    auto* cmd = app.add_subcommand("cancel", "cancel a request (CLIENT/REQUEST)");
    struct Args {
      Common common;
      std::string id, reason;
    };
    auto a = std::make_shared<Args>();
    a->common.timeout_s = 10;
    cmd->add_option("ID", a->id, "CLIENT/REQUEST")->required();
    cmd->add_option("--reason", a->reason, "why (reported in the status)");
    a->common.Add(cmd);
    cmd->callback([a, exit_code] {
      auto [owner, request] = SplitId(a->id);
      if (owner.empty()) throw InvalidArgument("cancel: ID '" + a->id + "' must be CLIENT/REQUEST");
      Client client(a->common.Options());
      client.Cancel(request, a->reason, owner);
      const auto r = client.Watch(request, {}, a->common.timeout(), owner);
      if (a->common.json) {
        std::cout << WatchResultToJson(r).dump(2) << "\n";
      } else {
        std::cout << a->id << ": "
                  << (r.timed_out ? "no answer"
                                  : std::string(protocol::ToString(r.final_status.state)))
                  << (r.final_status.message.empty() ? "" : " (" + r.final_status.message + ")")
                  << "\n";
      }
      // The command succeeds when the request ends cancelled; otherwise the request's own code.
      *exit_code = (!r.timed_out && r.final_status.state == RequestState::kCancelled)
                       ? ToInt(ExitCode::kSuccess)
                       : ExitCodeFor(r);
    });
  }
  // list
  {
    auto* cmd = app.add_subcommand("list", "list the daemon's requests");
    auto common = std::make_shared<Common>();
    common->timeout_s = 10;
    common->Add(cmd);
    cmd->callback([common, exit_code] {
      Client client(common->Options());
      const auto reply = client.Command("list", nullptr, common->timeout());
      const json body = reply.body_json.empty() ? json::array() : json::parse(reply.body_json);
      if (common->json) {
        std::cout << body.dump(2) << "\n";
      } else {
        for (const auto& r : body) {
          std::cout << std::left << std::setw(40)
                    << (r["client_id"].get<std::string>() + "/" +
                        r["request_id"].get<std::string>())
                    << " " << std::setw(12) << r["state"].get<std::string>() << " "
                    << r["phase"].get<std::string>() << "\n";
        }
        std::cout << reply.message << "\n";
      }
      *exit_code = ToInt(reply.ok ? ExitCode::kSuccess : ExitCode::kFailed);
    });
  }
  // scene put|list|rm
  {
    auto* scene = app.add_subcommand("scene", "manage the daemon's scenes");
    scene->require_subcommand(1);
    auto common = std::make_shared<Common>();
    common->timeout_s = 30;
    auto file = std::make_shared<std::string>();
    auto hash = std::make_shared<std::string>();
    auto tamp_dir = std::make_shared<std::string>();
    auto* put = scene->add_subcommand("put", "upload a scene (chunked) and preprocess it");
    put->add_option("FILE", *file,
                    "scene JSON, or a TAMP scenario folder / its scene.json as it is")
        ->required();
    put->add_option(
        "--tamp-dir", *tamp_dir,
        "the folder of a TAMP scene under kaboumd's scene root (default: its folder's name)");
    common->Add(put);
    put->callback([common, file, tamp_dir, exit_code] {
      const auto text = ReadSceneInput(*file, *tamp_dir, exit_code);
      if (!text) return;
      Client client(common->Options());
      std::string h;
      try {
        h = client.PutScene(*text, common->timeout());
      } catch (const InvalidArgument& e) {
        std::cerr << "kaboum: error: " << e.what() << "\n";
        *exit_code = ToInt(ExitCode::kBadInput);
        return;
      }
      std::cout << (common->json ? json{{"hash", h}}.dump() : h) << "\n";
      *exit_code = ToInt(ExitCode::kSuccess);
    });
    auto* ls = scene->add_subcommand("list", "list stored scenes");
    common->Add(ls);
    ls->callback([common, exit_code] {
      Client client(common->Options());
      const auto reply = client.Command("scene.list", nullptr, common->timeout());
      const json body = reply.body_json.empty() ? json::array() : json::parse(reply.body_json);
      if (common->json) {
        std::cout << body.dump(2) << "\n";
      } else {
        for (const auto& s : body)
          std::cout << s["hash"].get<std::string>() << "  " << s["name"].get<std::string>() << "\n";
      }
      *exit_code = ToInt(reply.ok ? ExitCode::kSuccess : ExitCode::kFailed);
    });
    auto* rm = scene->add_subcommand("rm", "remove a stored scene");
    rm->add_option("HASH", *hash, "scene hash")->required();
    common->Add(rm);
    rm->callback([common, hash, exit_code] {
      Client client(common->Options());
      const auto reply = client.Command("scene.rm", {{"hash", *hash}}, common->timeout());
      std::cout << reply.message << "\n";
      *exit_code = ToInt(reply.ok ? ExitCode::kSuccess : ExitCode::kFailed);
    });
  }
  // demo
  {
    auto* cmd = app.add_subcommand(
        "demo", "run a scenario end to end: kaboumd + kaboum-exec + client on loopback");
    auto o = std::make_shared<DemoOptions>();
    cmd->add_option("SCENARIO", o->scenario,
                    "a scenario folder (domain.kab, problem.kab, scene.json) | bartender (default) "
                    "| force_sensing | remove_5");
    cmd->add_option("--hidden-world", o->hidden_world,
                    "the hidden world kaboum-exec simulates (default: the scenario's)");
    cmd->add_flag("--facts", o->facts, "bartender: the fact-table scene instead of real geometry");
    cmd->add_option("--time-scale", o->time_scale, "simulated seconds per second (default 8)");
    cmd->add_option("--timeout", o->timeout_s, "seconds before giving up (default 120)");
    cmd->add_flag("--json", o->json, "also print the result as JSON");
    cmd->add_flag("--keep-logs", o->keep_logs, "keep the daemon/executor logs");
    cmd->callback([o, exit_code] { *exit_code = RunDemo(*o, std::cout); });
  }
}

}  // namespace kaboum::client
