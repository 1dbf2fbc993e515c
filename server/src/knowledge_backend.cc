#include "kaboum/server/knowledge_backend.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <fstream>
#include <optional>
#include <sstream>

#include "kaboum/common/check.h"
#include "kaboum/common/error.h"
#include "kaboum/common/file.h"
#include "kaboum/planner/goal_check.h"
#include "kaboum/planner/planner.h"
#include "kaboum/protocol/messages.h"
#include "kaboum/server/tamp_backend.h"
#include "kaboum/tamp/driver_parts.h"
#include "kaboum/tamp/externs.h"
#include "kaboum/tamp/failure.h"
#include "kaboum/tamp/scenario.h"
#include "kaboum/tamp/scene_check.h"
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
    for (const auto& edge : b.branches)
      out[edge.outcome] = Convert(plan, edge.node, visits, depth + 1);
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
std::string WithoutProcedures(const std::string& cache_json,
                              const std::vector<std::string>& procs) {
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

KnowledgeBackend::KnowledgeBackend(std::filesystem::path cache_dir)
    : cache_dir_(std::move(cache_dir)) {
  if (!cache_dir_.empty()) std::filesystem::create_directories(cache_dir_);
}

std::shared_ptr<planner::ExternCache> KnowledgeBackend::CacheFor(const std::string& hash,
                                                                 bool tamp) {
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

void KnowledgeBackend::Persist(const std::string& hash, const planner::ExternCache& cache,
                               bool tamp) {
  if (cache_dir_.empty() || hash.empty()) return;
  std::lock_guard lock(mutex_);
  const auto path = cache_dir_ / (hash + ".externs.json");
  // Daemons may share cache_dir: each sees a whole file or none. No fsync: a damaged file
  // is ignored when it is loaded (the externs are evaluated again).
  const std::string entries =
      tamp ? WithoutProcedures(cache.ToJson(), tamp::StateExternNames()) : cache.ToJson();
  const auto written = WriteFileAtomically(path, entries, {Sync::kNone, {}});
  if (!written) {
    spdlog::warn("kaboumd: extern cache not saved: {}", written.error().message);
  }
}

PlanOutcome KnowledgeBackend::Plan(const PlanJob& job, std::stop_token stop) {
  return Run(job, nullptr, stop);
}

PlanOutcome KnowledgeBackend::Replan(const PlanJob& job, const std::vector<ExecutedStep>& history,
                                     const std::string& /*failed_action*/, std::stop_token stop) {
  return Run(job, &history, stop);
}

struct KnowledgeBackend::Bound {
  planner::Task task;
  std::shared_ptr<const planner::Domain> domain;
  std::string hash;  // of the extern* cache
  std::shared_ptr<planner::ExternCache> cache;
  std::unique_ptr<planner::ExternRegistry> externs;
  std::shared_ptr<const tamp::World> world;
  std::shared_ptr<tamp::StateMap> states;
  // What the request's externs ask of the World (their counters); outlives `externs`'s use.
  std::unique_ptr<tamp::QueryContext> geometry = std::make_unique<tamp::QueryContext>();
  std::optional<PlanOutcome> error;  // bad input
};

KnowledgeBackend::Bound KnowledgeBackend::Bind(const PlanJob& job) {
  Bound b;
  try {
    b.domain = planner::ParseDomain(job.domain, "<request domain>");
  } catch (const Error& e) {
    b.error = Bad(reason::kMalformedDomain, e.what());
    return b;
  }
  const std::shared_ptr<const planner::Domain>& domain = b.domain;
  b.task.domain = domain;
  try {
    b.task.problem = planner::ParseProblem(job.problem, "<request problem>", *domain);
  } catch (const Error& e) {
    b.error = Bad(reason::kMalformedProblem, e.what());
    return b;
  }
  b.hash = !job.scene                            ? ""
           : job.scene->extern_cache_key.empty() ? job.scene->hash
                                                 : job.scene->extern_cache_key;
  b.world = job.scene ? job.scene->world : nullptr;
  b.cache = CacheFor(b.hash, b.world != nullptr);
  b.externs = std::make_unique<planner::ExternRegistry>(b.cache);
  planner::ExternRegistry& externs = *b.externs;
  if (b.world) {
    const auto& generic = tamp::GenericExternNames();
    for (const auto& decl : domain->externs) {
      if (std::find(generic.begin(), generic.end(), decl.name) == generic.end()) {
        b.error = Bad(reason::kBadScene,
                      "extern '" + decl.name + "' declared by domain '" + domain->name +
                          "' is not a generic TAMP extern (kaboum/tamp/externs.h)");
        return b;
      }
    }
    // A binding the domain does not know would leave its action without motion.
    const auto findings =
        tamp::CheckActionBindings(b.world->scene(), job.scene->scene_text, *domain);
    if (!findings.empty()) {
      std::string message;
      for (const auto& f : findings) message += (message.empty() ? "" : "; ") + tamp::ToString(f);
      b.error = Bad(reason::kBadScene, message);
      return b;
    }
    b.states = tamp::RegisterGenericExterns(externs, b.world, b.geometry.get());
  }
  for (const auto& decl : domain->externs) {
    if (b.world) break;
    const std::set<std::vector<std::string>>* table = nullptr;
    if (job.scene) {
      auto it = job.scene->facts.find(decl.name);
      if (it != job.scene->facts.end()) table = &it->second;
    }
    if (!table) {
      b.error = Bad(reason::kBadScene, "the scene has no fact table for extern '" + decl.name +
                                           "' declared by domain '" + domain->name + "'");
      return b;
    }
    if (decl.returns_truth()) {
      externs.RegisterPredicate(decl.name, [table](std::span<const std::string> args) {
        return table->count(std::vector<std::string>(args.begin(), args.end())) > 0;
      });
    } else {
      externs.RegisterFunction(decl.name, [table,
                                           name = decl.name](std::span<const std::string> args) {
        for (const auto& row : *table) {
          if (row.size() == args.size() + 1 && std::equal(args.begin(), args.end(), row.begin())) {
            return row.back();
          }
        }
        throw InvalidArgument("scene fact table '" + name + "' has no row for these arguments");
      });
    }
  }
  return b;
}

PlanOutcome KnowledgeBackend::Run(const PlanJob& job, const std::vector<ExecutedStep>* history,
                                  std::stop_token stop) {
  Bound bound = Bind(job);
  if (bound.error) return *bound.error;
  planner::Task task = std::move(bound.task);
  const std::string& hash = bound.hash;
  const std::shared_ptr<const tamp::World>& world = bound.world;
  const auto& cache = bound.cache;
  planner::ExternRegistry& externs = *bound.externs;
  const std::shared_ptr<tamp::StateMap>& states = bound.states;
  // This request's geometry counters (the World is shared by concurrent requests): the
  // externs were bound to bound.geometry.
  const tamp::GeometryStats& geometry = bound.geometry->stats;
  std::vector<tamp::ExecutedAction> prefix;
  std::vector<std::string> prefix_states;  // a stateful replan: the symbols the prefix went through
  if (history) {
    std::vector<planner::ExecutedStep> steps;
    for (const auto& h : *history) {
      if (!h.action.empty() && h.action != "observe") {
        steps.push_back(planner::ExecutedStep::Action(h.action, h.args));
        prefix.push_back({h.action, h.args});
      }
      if (!h.outcome.empty())
        steps.push_back(planner::ExecutedStep::Observation(h.observation, h.outcome));
    }
    try {
      if (world && !tamp::StateSymbolFunction(task).empty())
        prefix_states = tamp::StateSymbolsAlong(task, steps, externs);
      task = planner::ProgressTask(task, steps, externs).task;
    } catch (const Error& e) {
      PlanOutcome failed;
      failed.status = PlanOutcome::Status::kNoPlan;
      failed.reason = std::string(reason::kExecutionFailed);
      failed.message =
          std::string("cannot replan: the executed steps do not progress the task: ") + e.what();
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
    result = planner::Plan(task, externs, options, std::move(stop));
  } catch (const Error& e) {
    return Bad(reason::kBadScene,
               std::string("planning failed on the scene's externs: ") + e.what());
  }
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
    case planner::PlanStatus::kSolved:
      break;
    case planner::PlanStatus::kUnsolvable:
      out.status = PlanOutcome::Status::kNoPlan;
      out.reason = std::string(reason::kNoPlan);
      out.message = "the planner proved that no contingent plan exists";
      // A TAMP task: say what the geometry rules out (from the initial state only: after a
      // replan, objects are no longer where the scene puts them).
      if (world && !history) {
        const tamp::NoPlanExplanation why = tamp::ExplainNoPlan(*world, bound.geometry.get());
        for (const auto& f : why.failures)
          out.failures.push_back(json::parse(tamp::MotionFailureToJson(f)));
        if (!why.failures.empty()) {
          out.message = why.summary + "; " + why.failures.front().object + ": " +
                        tamp::Describe(why.failures.front());
          if (why.failures.size() > 1)
            out.message +=
                " (" + std::to_string(why.failures.size() - 1) + " more in stats.failures)";
        }
      }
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
  json trajectories;  // each moving step's timed joint waypoints, by node id
  if (world && state_function.empty()) {
    out.motions = tamp::MotionsForPlan(*world, out.tree, prefix, &trajectories);
  } else if (world) {
    if (!job.options.validate)
      trace = planner::ValidatePlan(task, result.plan, externs, validate_options).trace;
    out.motions =
        tamp::StateMotionsForPlan(*world, *states, out.tree, trace, prefix_states, &trajectories);
  }
  if (world) {
    // A step that must move and has no motion would report success while nothing moved.
    const auto missing = tamp::MissingMotions(*world, out.tree, out.motions,
                                              state_function.empty() ? nullptr : &trace);
    if (!missing.empty()) {
      std::string list;
      for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
      out = PlanOutcome{};
      out.status = PlanOutcome::Status::kNoPlan;
      out.reason = std::string(reason::kInternal);
      out.message =
          "internal error: plan step(s) bound to geometry have no motion, not dispatched: " + list;
      return out;
    }
    // The plan result the clients receive carries each step's trajectories (watch --json).
    tamp::AttachTrajectories(out.tree, trajectories);
  }
  return out;
}

namespace {

// The executor's world for the domain's location-valued functions: f(o) = the location the
// world puts o at (KnowledgeBackend::VerifyGoal in knowledge_backend.h). Rewrites the task's
// initial knowledge and returns what it took from the world ("getObjectLocation(b1) = dw0").
std::vector<std::string> TakeLocationsFromWorld(planner::Task* task, const json& execution,
                                                const json& world) {
  std::vector<std::string> taken;
  const json places = execution.contains("world")
                          ? execution["world"].value("locations", json::object())
                          : json::object();
  const json objects = world.value("objects", json::object());
  if (!places.is_object() || !objects.is_object()) return taken;
  const planner::Domain& d = *task->domain;
  auto find_object = [&](const std::string& name) -> int {
    for (std::size_t i = 0; i < task->num_objects(); ++i)
      if (task->object(i).name == name) return static_cast<int>(i);
    return -1;
  };
  auto position = [](const json& p) -> std::optional<Eigen::Vector3d> {
    if (!p.is_array() || p.size() != 3) return std::nullopt;
    for (const auto& x : p)
      if (!x.is_number()) return std::nullopt;
    return Eigen::Vector3d(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
  };
  for (std::size_t f = 0; f < d.functions.size(); ++f) {
    const planner::FunctionDecl& fn = d.functions[f];
    if (fn.parameter_types.size() != 1) continue;
    // The locations of the value type: task objects the execution context places.
    std::vector<std::pair<int, Eigen::Vector3d>> locations;
    for (std::size_t i = 0; i < task->num_objects(); ++i) {
      const auto& o = task->object(i);
      if (!d.IsSubtype(o.type, fn.value_type) || !places.contains(o.name)) continue;
      if (const auto p = position(places[o.name])) locations.emplace_back(static_cast<int>(i), *p);
    }
    if (locations.empty()) continue;
    for (const auto& [name, reported] : objects.items()) {
      const int o = find_object(name);
      if (o < 0 ||
          !d.IsSubtype(task->object(static_cast<std::size_t>(o)).type, fn.parameter_types[0]))
        continue;
      int value = -1;
      if (reported.value("held_by", "").empty()) {
        const std::string at = reported.value("location", "");
        for (const auto& [l, p] : locations)
          if (task->object(static_cast<std::size_t>(l)).name == at) value = l;
        if (value < 0) {
          if (const auto p = position(reported.value("position", json()))) {
            double best = 0.02;
            for (const auto& [l, lp] : locations)
              if ((lp - *p).norm() <= best) {
                best = (lp - *p).norm();
                value = l;
              }
          }
        }
      }
      auto is_term = [&](const planner::Term& t) {
        return t.kind == planner::Term::Kind::kFunction && t.index == static_cast<int>(f) &&
               t.args.size() == 1 && t.args[0].kind == planner::Term::Kind::kObject &&
               t.args[0].index == o;
      };
      auto& init = task->problem.init;
      init.erase(std::remove_if(init.begin(), init.end(),
                                [&](const planner::Effect& e) {
                                  return (e.kind == planner::Effect::Kind::kAdd ||
                                          e.kind == planner::Effect::Kind::kDel) &&
                                         e.database == planner::Database::kKf &&
                                         e.atom.kind == planner::Atom::Kind::kEquals &&
                                         e.atom.args.size() == 2 &&
                                         (is_term(e.atom.args[0]) || is_term(e.atom.args[1]));
                                }),
                 init.end());
      std::string text = fn.name + "(" + name + ") = ";
      if (value >= 0) {
        planner::Effect e;
        e.kind = planner::Effect::Kind::kAdd;
        e.database = planner::Database::kKf;
        e.atom.kind = planner::Atom::Kind::kEquals;
        planner::Term lhs;
        lhs.kind = planner::Term::Kind::kFunction;
        lhs.index = static_cast<int>(f);
        planner::Term arg;
        arg.kind = planner::Term::Kind::kObject;
        arg.index = o;
        lhs.args.push_back(arg);
        planner::Term rhs;
        rhs.kind = planner::Term::Kind::kObject;
        rhs.index = value;
        e.atom.args = {lhs, rhs};
        init.push_back(std::move(e));
        text += task->object(static_cast<std::size_t>(value)).name;
      } else {
        text += "unknown";
      }
      taken.push_back(std::move(text));
    }
  }
  return taken;
}

// The executor's world for unary predicates over objects: the fact scene's abstraction, or
// for a TAMP scene what its bindings say — a predicate a pick or grasp binding's action adds
// for its object means "held", one a drop binding's action adds means "removed" (the drop
// lets go of it at "<object>@removed", action_motions.h). Rewrites the task's initial
// knowledge; returns what it took ("isGrasped(o2) = false").
std::vector<std::string> TakePredicatesFromWorld(planner::Task* task, const Scene& scene,
                                                 const json& world) {
  struct Rule {
    int predicate = -1;
    enum class Kind { kHeld, kRegion, kRemoved } kind = Kind::kHeld;
    std::vector<std::string> regions;
  };
  const planner::Domain& d = *task->domain;
  std::vector<Rule> rules;
  if (scene.world) {
    using M = tamp::ActionBindingSpec::Motion;
    for (const auto& b : scene.world->scene().actions) {
      const bool holds = b.motion == M::kPick || b.motion == M::kGrasp;
      if (!holds && !b.drop) continue;
      const int a = d.FindAction(b.action);
      if (a < 0) continue;
      for (const auto& e : d.actions[static_cast<std::size_t>(a)].effects) {
        if (e.kind != planner::Effect::Kind::kAdd || e.database != planner::Database::kKf ||
            !e.positive || e.atom.kind != planner::Atom::Kind::kPredicate ||
            e.atom.args.size() != 1 || e.atom.args[0].kind != planner::Term::Kind::kVariable ||
            e.atom.args[0].index != b.object_arg)
          continue;
        Rule r;
        r.predicate = e.atom.index;
        r.kind = b.drop ? Rule::Kind::kRemoved : Rule::Kind::kHeld;
        bool seen = false;
        for (const auto& other : rules) seen = seen || other.predicate == r.predicate;
        if (!seen) rules.push_back(std::move(r));
      }
    }
  } else {
    for (const auto& [name, rule] : scene.abstraction.items()) {
      Rule r;
      r.predicate = d.FindPredicate(name);
      if (r.predicate < 0) continue;
      if (rule.contains("in_region")) {
        r.kind = Rule::Kind::kRegion;
        for (const auto& g : rule["in_region"]) r.regions.push_back(g.get<std::string>());
      }
      rules.push_back(std::move(r));
    }
  }
  std::vector<std::string> taken;
  const json objects = world.value("objects", json::object());
  const json regions = world.value("regions", json::object());
  if (!objects.is_object()) return taken;
  for (const Rule& rule : rules) {
    const planner::PredicateDecl& decl = d.predicates[static_cast<std::size_t>(rule.predicate)];
    if (decl.parameter_types.size() != 1) continue;
    for (std::size_t o = 0; o < task->num_objects(); ++o) {
      const std::string& name = task->object(o).name;
      if (!objects.contains(name) || !d.IsSubtype(task->object(o).type, decl.parameter_types[0]))
        continue;
      const json& reported = objects[name];
      bool truth = false;
      switch (rule.kind) {
        case Rule::Kind::kHeld:
          truth = !reported.value("held_by", "").empty();
          break;
        case Rule::Kind::kRemoved: {
          const std::string at = reported.value("location", "");
          truth = at.size() > 8 && at.compare(at.size() - 8, 8, "@removed") == 0;
          break;
        }
        case Rule::Kind::kRegion:
          for (const auto& g : rule.regions)
            if (regions.contains(g) && regions[g].is_array())
              for (const auto& inside : regions[g]) truth = truth || inside == name;
          break;
      }
      auto& init = task->problem.init;
      init.erase(std::remove_if(init.begin(), init.end(),
                                [&](const planner::Effect& e) {
                                  return (e.kind == planner::Effect::Kind::kAdd ||
                                          e.kind == planner::Effect::Kind::kDel) &&
                                         e.database == planner::Database::kKf &&
                                         e.atom.kind == planner::Atom::Kind::kPredicate &&
                                         e.atom.index == rule.predicate &&
                                         e.atom.args.size() == 1 &&
                                         e.atom.args[0].kind == planner::Term::Kind::kObject &&
                                         e.atom.args[0].index == static_cast<int>(o);
                                }),
                 init.end());
      planner::Effect e;
      e.kind = planner::Effect::Kind::kAdd;
      e.database = planner::Database::kKf;
      e.positive = truth;
      e.atom.kind = planner::Atom::Kind::kPredicate;
      e.atom.index = rule.predicate;
      planner::Term arg;
      arg.kind = planner::Term::Kind::kObject;
      arg.index = static_cast<int>(o);
      e.atom.args = {arg};
      init.push_back(std::move(e));
      taken.push_back(decl.name + "(" + name + ") = " + (truth ? "true" : "false"));
    }
  }
  return taken;
}

}  // namespace

GoalVerification KnowledgeBackend::VerifyGoal(const PlanJob& job,
                                              const std::vector<ExecutedStep>& executed,
                                              const json& world) {
  GoalVerification out;
  try {
    Bound bound = Bind(job);
    if (bound.error) {
      out.message = "cannot verify the goal: " + bound.error->message;
      return out;
    }
    std::vector<planner::ExecutedStep> steps;
    for (const auto& h : executed) {
      if (!h.action.empty() && h.action != "observe")
        steps.push_back(planner::ExecutedStep::Action(h.action, h.args));
      if (!h.outcome.empty())
        steps.push_back(planner::ExecutedStep::Observation(h.observation, h.outcome));
    }
    planner::Task task = planner::ProgressTask(bound.task, steps, *bound.externs).task;
    std::vector<std::string> taken;
    if (job.scene) {
      taken = TakeLocationsFromWorld(&task, job.scene->execution, world);
      const auto predicates = TakePredicatesFromWorld(&task, *job.scene, world);
      taken.insert(taken.end(), predicates.begin(), predicates.end());
    }
    const planner::GoalCheck check = planner::CheckGoal(task, *bound.externs);
    out.verified = check.holds;
    out.unmet = check.unmet;
    out.message = std::to_string(taken.size()) + " fluent(s) taken from the executed world";
    if (!taken.empty()) out.message += ": " + taken.front() + (taken.size() > 1 ? ", ..." : "");
  } catch (const std::exception& e) {
    out.verified = false;
    out.message = std::string("cannot verify the goal: ") + e.what();
  }
  return out;
}

}  // namespace kaboum::server
