#include "kaboum/server/knowledge_backend.h"

#include <algorithm>
#include <fstream>
#include <optional>
#include <sstream>

#include <spdlog/spdlog.h>

#include "kaboum/common/check.h"
#include "kaboum/common/error.h"
#include "kaboum/planner/planner.h"
#include "kaboum/protocol/messages.h"
#include "kaboum/server/tamp_backend.h"
#include "kaboum/tamp/externs.h"
#include "kaboum/tamp/state_map.h"

namespace kaboum::server {
namespace {

using nlohmann::json;
namespace reason = protocol::reason;

json Convert(const planner::PlanTree& plan, std::size_t index, std::map<std::size_t, int>& visits,
             std::size_t depth) {
  if (depth > 100000) throw InvalidArgument("plan deeper than 100000 nodes");
  KABOUM_DEMAND(index < plan.nodes.size());
  const planner::PlanNode& node = plan.nodes[index];
  const int visit = visits[index]++;
  const std::string id = "n" + std::to_string(index) + (visit ? "_" + std::to_string(visit) : "");
  auto branches = [&](const planner::PlanNode& b) {
    json out = json::object();
    for (const auto& edge : b.branches) out[edge.outcome] = Convert(plan, edge.node, visits, depth + 1);
    return out;
  };
  switch (node.kind) {
    case planner::PlanNode::Kind::kGoal:
      return {{"id", id}, {"kind", "goal"}};
    case planner::PlanNode::Kind::kBranch:
      return {{"id", id},
              {"kind", "sense"},
              {"action", "observe"},
              {"args", json::array({node.observation})},
              {"sensed", node.observation},
              {"branches", branches(node)}};
    case planner::PlanNode::Kind::kAction: {
      const planner::PlanNode& next = plan.nodes[node.next];
      if (next.kind == planner::PlanNode::Kind::kBranch) {
        ++visits[node.next];
        return {{"id", id},
                {"kind", "sense"},
                {"action", node.action},
                {"args", node.arguments},
                {"sensed", next.observation},
                {"branches", branches(next)}};
      }
      return {{"id", id},
              {"kind", "action"},
              {"action", node.action},
              {"args", node.arguments},
              {"next", Convert(plan, node.next, visits, depth + 1)}};
    }
  }
  return {};
}

PlanOutcome Bad(std::string_view why, const std::string& message) {
  PlanOutcome out;
  out.status = PlanOutcome::Status::kBadInput;
  out.reason = std::string(why);
  out.message = message;
  return out;
}

// A ToJson() document of an extern* cache without the entries of `procs`. The stateful
// TAMP externs' answers are symbols of the World's StateMap (state_map.h), which a new
// process never issued: they must neither be persisted nor loaded.
std::string WithoutProcedures(const std::string& cache_json, const std::vector<std::string>& procs) {
  json entries = json::parse(cache_json);
  if (!entries.is_array()) return cache_json;
  json kept = json::array();
  for (auto& e : entries) {
    const std::string proc = e.is_object() ? e.value("proc", "") : "";
    if (std::find(procs.begin(), procs.end(), proc) == procs.end()) kept.push_back(std::move(e));
  }
  return kept.dump();
}

}  // namespace

json PlanTreeToProtocol(const planner::PlanTree& plan) {
  if (plan.empty()) throw InvalidArgument("PlanTreeToProtocol: empty plan");
  std::map<std::size_t, int> visits;
  return Convert(plan, plan.root, visits, 0);
}

KnowledgeBackend::KnowledgeBackend(std::filesystem::path cache_dir) : cache_dir_(std::move(cache_dir)) {
  if (!cache_dir_.empty()) std::filesystem::create_directories(cache_dir_);
}

std::shared_ptr<planner::ExternCache> KnowledgeBackend::CacheFor(const std::string& hash, bool tamp) {
  std::lock_guard lock(mutex_);
  auto& cache = caches_[hash];
  if (!cache) {
    cache = std::make_shared<planner::ExternCache>();
    if (!cache_dir_.empty() && !hash.empty()) {
      std::ifstream in(cache_dir_ / (hash + ".externs.json"));
      if (in) {
        std::stringstream ss;
        ss << in.rdbuf();
        try {
          cache->LoadJson(tamp ? WithoutProcedures(ss.str(), tamp::StateExternNames()) : ss.str());
        } catch (const std::exception& e) {
          // A corrupt cache file is only a lost optimisation, but say which file and why.
          spdlog::warn("kaboumd: ignoring extern cache '{}': {}",
                       (cache_dir_ / (hash + ".externs.json")).string(), e.what());
          cache->Clear();
        }
      }
    }
  }
  return cache;
}

void KnowledgeBackend::Persist(const std::string& hash, const planner::ExternCache& cache, bool tamp) {
  if (cache_dir_.empty() || hash.empty()) return;
  std::lock_guard lock(mutex_);
  const auto path = cache_dir_ / (hash + ".externs.json");
  const auto tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp);
    out << (tamp ? WithoutProcedures(cache.ToJson(), tamp::StateExternNames()) : cache.ToJson());
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
}

PlanOutcome KnowledgeBackend::Plan(const PlanJob& job, std::stop_token stop) {
  return Run(job, nullptr, stop);
}

PlanOutcome KnowledgeBackend::Replan(const PlanJob& job, const std::vector<ExecutedStep>& history,
                                     const std::string& /*failed_action*/, std::stop_token stop) {
  return Run(job, &history, stop);
}

PlanOutcome KnowledgeBackend::Run(const PlanJob& job, const std::vector<ExecutedStep>* history,
                                  std::stop_token stop) {
  std::shared_ptr<const planner::Domain> domain;
  try {
    domain = planner::ParseDomain(job.domain, "<request domain>");
  } catch (const Error& e) {
    return Bad(reason::kMalformedDomain, e.what());
  }
  planner::Task task;
  task.domain = domain;
  try {
    task.problem = planner::ParseProblem(job.problem, "<request problem>", *domain);
  } catch (const Error& e) {
    return Bad(reason::kMalformedProblem, e.what());
  }
  const std::string hash = !job.scene ? ""
                           : job.scene->extern_cache_key.empty() ? job.scene->hash
                                                                 : job.scene->extern_cache_key;
  const std::shared_ptr<const tamp::World> world = job.scene ? job.scene->world : nullptr;
  auto cache = CacheFor(hash, world != nullptr);
  planner::ExternRegistry externs(cache);
  // This request's geometry counters (the World is shared by concurrent requests).
  tamp::GeometryStats geometry;
  std::optional<tamp::World::StatsScope> geometry_scope;
  std::shared_ptr<tamp::StateMap> states;
  if (world) {
    const auto& generic = tamp::GenericExternNames();
    for (const auto& decl : domain->externs) {
      if (std::find(generic.begin(), generic.end(), decl.name) == generic.end()) {
        return Bad(reason::kBadScene, "extern '" + decl.name + "' declared by domain '" + domain->name +
                                          "' is not a generic TAMP extern (kaboum/tamp/externs.h)");
      }
    }
    states = tamp::RegisterGenericExterns(externs, world);
    geometry_scope.emplace(*world, &geometry);
  }
  for (const auto& decl : domain->externs) {
    if (world) break;
    const std::set<std::vector<std::string>>* table = nullptr;
    if (job.scene) {
      auto it = job.scene->facts.find(decl.name);
      if (it != job.scene->facts.end()) table = &it->second;
    }
    if (!table) {
      return Bad(reason::kBadScene, "the scene has no fact table for extern '" + decl.name +
                                        "' declared by domain '" + domain->name + "'");
    }
    if (decl.returns_truth()) {
      externs.RegisterPredicate(decl.name, [table](std::span<const std::string> args) {
        return table->count(std::vector<std::string>(args.begin(), args.end())) > 0;
      });
    } else {
      externs.RegisterFunction(decl.name, [table, name = decl.name](std::span<const std::string> args) {
        for (const auto& row : *table) {
          if (row.size() == args.size() + 1 && std::equal(args.begin(), args.end(), row.begin())) {
            return row.back();
          }
        }
        throw InvalidArgument("scene fact table '" + name + "' has no row for these arguments");
      });
    }
  }
  std::vector<ExecutedAction> prefix;
  std::vector<std::string> prefix_states;  // a stateful replan: the symbols the prefix went through
  if (history) {
    std::vector<planner::ExecutedStep> steps;
    for (const auto& h : *history) {
      if (!h.action.empty() && h.action != "observe") {
        steps.push_back(planner::ExecutedStep::Action(h.action, h.args));
        prefix.push_back({h.action, h.args});
      }
      if (!h.outcome.empty()) steps.push_back(planner::ExecutedStep::Observation(h.observation, h.outcome));
    }
    try {
      if (world && !tamp::StateSymbolFunction(task).empty()) prefix_states = tamp::StateSymbolsAlong(task, steps, externs);
      task = planner::ProgressTask(task, steps, externs).task;
    } catch (const Error& e) {
      PlanOutcome failed;
      failed.status = PlanOutcome::Status::kNoPlan;
      failed.reason = std::string(reason::kExecutionFailed);
      failed.message = std::string("cannot replan: the executed steps do not progress the task: ") + e.what();
      return failed;
    }
  }
  planner::SearchOptions options;
  PlanOutcome out;
  try {
    options.algorithm = planner::ParseSearchAlgorithm(job.options.search);
    options.time_limit = job.options.time_limit_s > 0 ? job.options.time_limit_s
                                                      : std::numeric_limits<double>::infinity();
    options.max_expansions = job.options.max_expansions;
    options.max_memory_bytes = job.options.max_memory_bytes;
  } catch (const Error& e) {
    return Bad(reason::kBadOptions, e.what());
  }
  planner::PlanResult result;
  try {
    result = planner::Plan(task, externs, options, stop);
  } catch (const Error& e) {
    return Bad(reason::kBadScene, std::string("planning failed on the scene's externs: ") + e.what());
  }
  geometry_scope.reset();
  const auto& st = result.statistics;
  std::uint64_t hits = 0, executions = 0;
  for (const auto& [name, s] : st.externs) {
    hits += s.cache_hits;
    executions += s.calls;
  }
  out.stats = {{"expansions", st.expansions},
               {"generated", st.generated},
               {"search_s", st.seconds},
               {"extern_calls", st.extern_calls()},
               {"extern_cache_hits", hits},
               {"extern_executions", executions},  // calls the cache did not answer
               {"extern_cache_size", cache->size()}};
  if (world) out.stats["geometry"] = GeometryStatsToJson(geometry);
  if (history) out.stats["replanned_from_steps"] = history->size();
  switch (result.status) {
    case planner::PlanStatus::kSolved: break;
    case planner::PlanStatus::kUnsolvable:
      out.status = PlanOutcome::Status::kNoPlan;
      out.reason = std::string(reason::kNoPlan);
      out.message = "the planner proved that no contingent plan exists";
      return out;
    case planner::PlanStatus::kCancelled:
      out.status = PlanOutcome::Status::kCancelled;
      return out;
    case planner::PlanStatus::kLimitReached:
      out.status = PlanOutcome::Status::kLimit;
      out.reason = std::string(result.limit == "time"     ? reason::kTimeLimit
                               : result.limit == "memory" ? reason::kMemoryLimit
                                                          : reason::kExpansionLimit);
      out.message = "planner limit reached: " + result.limit;
      return out;
  }
  // A stateful domain's motions are its state map's transitions: the validation traces
  // the state symbol at every node (run once more for them when validation is off).
  const std::string state_function = world ? tamp::StateSymbolFunction(task) : std::string();
  planner::ValidateOptions validate_options;
  if (!state_function.empty()) validate_options.trace_terms = {state_function};
  std::vector<planner::NodeTrace> trace;
  if (job.options.validate) {
    auto v = planner::ValidatePlan(task, result.plan, externs, validate_options);
    trace = std::move(v.trace);
    out.stats["validated"] = v.valid;
    out.stats["validation_worlds"] = v.worlds_checked;
    out.stats["validation_exhaustive"] = v.exhaustive;
    if (!v.valid) {
      out.status = PlanOutcome::Status::kNoPlan;
      out.reason = std::string(reason::kInternal);
      out.message = "the plan failed validation: " + v.error;
      return out;
    }
  }
  Persist(hash, *cache, world != nullptr);
  out.status = PlanOutcome::Status::kSolved;
  out.tree = PlanTreeToProtocol(result.plan);
  out.stats["plan_text"] = planner::PlanTreeToText(result.plan);
  if (world && state_function.empty()) {
    out.motions = MotionsForPlan(*world, out.tree, prefix);
  } else if (world) {
    if (!job.options.validate) trace = planner::ValidatePlan(task, result.plan, externs, validate_options).trace;
    out.motions = StateMotionsForPlan(*world, *states, out.tree, trace, prefix_states);
  }
  return out;
}

}  // namespace kaboum::server
