#include "kaboum/tamp/scenario.h"

#include <algorithm>
#include <chrono>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "kaboum/common/error.h"
#include "kaboum/common/file.h"
#include "kaboum/tamp/action_motions.h"
#include "kaboum/tamp/externs.h"

namespace kaboum::tamp {
namespace {

using Clock = std::chrono::steady_clock;
using M = ActionBindingSpec::Motion;

// Walks every branch of the plan from the initial state; each bound action's motions are
// the action-semantics core's (action_motions.h), each checked densely against the exact
// meshes in the state the action starts in.
class Replayer {
 public:
  Replayer(const World& world, const planner::PlanTree& plan, std::vector<ReplayedAction>* record)
      : world_(world), plan_(plan), record_(record) {}

  ReplayResult Run() {
    result_.valid = true;
    Walk(plan_.root, InitialState(world_), "");
    if (!result_.valid) result_.waypoints = 0;
    return result_;
  }

 private:
  void Fail(const std::string& where, const std::string& what,
            const std::optional<MotionFailure>& why = {}) {
    if (result_.valid) {
      result_.valid = false;
      result_.error = where + ": " + what + (why ? ": " + Describe(*why) : "");
      result_.failure = why;
    }
  }

  void Walk(std::size_t node_index, GeometricState state, const std::string& path) {
    if (!result_.valid) return;
    const planner::PlanNode& node = plan_.nodes[node_index];
    if (node.kind == planner::PlanNode::Kind::kGoal) {
      ++result_.branches;
      return;
    }
    if (node.kind == planner::PlanNode::Kind::kBranch) {
      for (const auto& e : node.branches)
        Walk(e.node, state, path + "[" + node.observation + "=" + e.outcome + "] ");
      return;
    }
    const std::string where = path + node.ActionText();
    if (const ActionBindingSpec* b = world_.scene().FindAction(node.action);
        b && b->motion != M::kNone) {
      auto outcome = ActionMotions(world_, state, *b, node.arguments);
      if (!outcome) {
        Fail(where, outcome.error().what, outcome.error().why);
        return;
      }
      for (const ActionMotion& m : outcome->motions) {
        if (!m.replayed) continue;
        ++result_.motions;
        if (std::string hit = ExactActionMotionHit(world_, state, m); !hit.empty()) {
          Fail(where, hit);
          return;
        }
      }
      if (counted_.insert(node_index).second) {
        result_.waypoints += outcome->waypoints;
        if (record_) {
          ReplayedAction r{node_index, outcome->robot, {}};
          for (const ActionMotion& m : outcome->motions) r.motions.push_back(m.motion);
          record_->push_back(std::move(r));
        }
      }
      state = std::move(outcome->after);
    }
    Walk(node.next, std::move(state), path + node.ActionText() + " ");
  }

  const World& world_;
  const planner::PlanTree& plan_;
  std::vector<ReplayedAction>* record_;
  ReplayResult result_;
  std::set<std::size_t> counted_;
};

}  // namespace

ReplayResult ReplayPlan(const World& world, const planner::Task& /*task*/,
                        const planner::PlanTree& plan, std::vector<ReplayedAction>* record) {
  if (plan.empty()) return ReplayResult{false, 0, 0, 0, "empty plan"};
  Replayer replayer(world, plan, record);
  return replayer.Run();
}

NoPlanExplanation ExplainNoPlan(const World& world, QueryContext* context) {
  NoPlanExplanation out;
  std::string unpickable;
  std::set<std::string> grasped;
  for (const auto& r : world.scene().robots)
    for (const auto& g : r.grasps) grasped.insert(g.object_type);
  for (const auto& o : world.scene().objects) {
    // An object of a type no robot grasps is a fixture (an assembly base), never picked.
    if (!grasped.count(o.type)) continue;
    bool any = false;
    std::vector<MotionFailure> why;
    for (int r = 0; r < world.num_robots() && !any; ++r) {
      const auto m = PickMotion(world, r, o.type, o.X_WO);
      any = m && !MotionCollides(world, *m, MotionCheckRequest::Environment());
      if (!any)
        why.push_back(m ? CollisionFailure(world, *m, "the pick motion of " + o.name) : m.error());
    }
    if (any) continue;
    unpickable += (unpickable.empty() ? "" : ", ") + o.name;
    for (auto& f : why) {
      f.object = o.name;
      out.failures.push_back(std::move(f));
    }
  }
  // What the request's externs found, in the order they were asked, each failure once.
  std::vector<std::string> ruled_out;
  if (context) {
    ResolveExternFailures(world, *context);
    for (const FailureRecord::Call& call : context->failures.calls()) {
      for (const RecordedFailure& r : call.failures) {
        if (out.failures.size() >= kMaxNoPlanFailures) break;
        MotionFailure f = r.failure;
        if (r.collided) {
          f = CollisionFailure(world, *r.collided, "the motion of " + r.failure.object, r.objects);
          f.object = r.failure.object;
          if (f.stage == MotionStage::kUnknown) f.stage = r.failure.stage;
        }
        if (std::find(out.failures.begin(), out.failures.end(), f) != out.failures.end()) continue;
        const std::string what = std::string(ToString(f.stage)) + " of " + f.object;
        if (std::find(ruled_out.begin(), ruled_out.end(), what) == ruled_out.end())
          ruled_out.push_back(what);
        out.failures.push_back(std::move(f));
      }
    }
  }
  if (out.failures.empty()) return out;
  // The most informative first: a collision that names what was hit, then a reach with
  // its distance or joint, then the rest (stable, so robots keep the scene's order).
  const auto rank = [](const MotionFailure& f) {
    if (f.kind == MotionFailure::Kind::kCollision && !f.body.empty()) return 0;
    if (f.distance_m || !f.joint.empty()) return 1;
    return 2;
  };
  std::stable_sort(
      out.failures.begin(), out.failures.end(),
      [&](const MotionFailure& a, const MotionFailure& b) { return rank(a) < rank(b); });
  if (!unpickable.empty()) {
    out.summary = "no robot can pick: " + unpickable;
  } else {
    out.summary = "the geometry rules out ";
    for (std::size_t i = 0; i < ruled_out.size() && i < 4; ++i)
      out.summary += (i ? ", " : "") + ruled_out[i];
    if (ruled_out.size() > 4)
      out.summary += " and " + std::to_string(ruled_out.size() - 4) + " more";
  }
  return out;
}

ScenarioReport RunScenario(const std::filesystem::path& dir, const ScenarioOptions& options) {
  ScenarioReport report;
  report.name = dir.filename().string();
  if (report.name.empty()) report.name = dir.parent_path().filename().string();
  const auto t0 = Clock::now();
  const std::filesystem::path scene_path = dir / "scene.json";
  Scene scene = options.scene_text.empty() ? LoadScene(scene_path)
                                           : ParseScene(options.scene_text, scene_path);
  auto world = std::make_shared<const World>(std::move(scene), options.world);
  report.preprocessing_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  {
    const GeometryStats pre = world->stats();
    report.preprocessing_ik_calls = pre.ik_calls;
    report.preprocessing_ik_seconds = pre.ik_seconds;
  }
  world->ResetStats();

  const std::string domain_text = ReadFile(dir / "domain.kab");
  const std::string problem_text =
      options.problem_text.empty() ? ReadFile(dir / "problem.kab") : options.problem_text;
  planner::Task task = planner::ParseTask(domain_text, (dir / "domain.kab").string(), problem_text,
                                          (dir / "problem.kab").string());
  planner::ExternRegistry registry;
  QueryContext context;  // the externs' failure record, for a run without a plan
  const std::shared_ptr<StateMap> states = RegisterGenericExterns(registry, world, &context);
  const bool stateful = UsesStateExterns(task);

  const auto t1 = Clock::now();
  report.result = planner::Plan(task, registry, options.search);
  report.planning_seconds = std::chrono::duration<double>(Clock::now() - t1).count();
  double extern_seconds = 0;
  for (const auto& [name, st] : registry.all_stats()) extern_seconds += st.seconds;
  report.symbolic_seconds = std::max(0.0, report.planning_seconds - extern_seconds);
  report.geometry = world->stats();
  report.geometry.preprocessing_seconds = report.preprocessing_seconds;
  report.geometric_states = stateful ? states->size() : world->num_geometric_states();
  report.total_seconds = report.preprocessing_seconds + report.planning_seconds;

  if (!report.solved()) {
    std::string reason = "no plan: " + std::string(planner::ToString(report.result.status));
    if (!report.result.limit.empty()) reason += " (limit: " + report.result.limit + ")";
    NoPlanExplanation why = ExplainNoPlan(*world, &context);
    report.no_plan_failures = std::move(why.failures);
    if (!why.summary.empty()) reason += "; " + why.summary;
    report.no_plan_reason = reason;
    return report;
  }
  report.actions = report.result.plan.num_actions();
  report.branches = report.result.plan.num_leaves();
  if (options.validate) {
    report.replay = stateful ? ReplayStatePlan(*world, *states, task, report.result.plan, registry)
                             : ReplayPlan(*world, task, report.result.plan, &report.replayed);
    report.trajectories = StepTrajectories(*world, report.result.plan, report.replayed);
    const planner::ValidationResult v = planner::ValidatePlan(task, report.result.plan, registry);
    report.validation_error = v.valid ? "" : v.error;
    report.validated = report.replay.valid && v.valid;
  }
  return report;
}

std::string ScenarioReportToJson(const ScenarioReport& r) {
  nlohmann::json j;
  j["scenario"] = r.name;
  j["status"] = std::string(planner::ToString(r.result.status));
  if (!r.no_plan_reason.empty()) j["no_plan_reason"] = r.no_plan_reason;
  if (!r.no_plan_failures.empty()) {
    j["no_plan_failures"] = nlohmann::json::array();
    for (const auto& f : r.no_plan_failures)
      j["no_plan_failures"].push_back(nlohmann::json::parse(MotionFailureToJson(f)));
  }
  const GeometryStats& g = r.geometry;
  j["columns"] = {{"total_time_s", r.total_seconds},
                  {"preprocessing_s", r.preprocessing_seconds},
                  {"planning_s", r.planning_seconds},
                  {"symbolic_planning_s", r.symbolic_seconds},
                  {"ik_calls", g.ik_calls},
                  {"ik_s", g.ik_seconds},
                  {"preprocessing_ik_calls", r.preprocessing_ik_calls},
                  {"preprocessing_ik_s", r.preprocessing_ik_seconds},
                  {"path_planning_calls", g.path_calls},
                  {"path_planning_s", g.path_seconds},
                  {"swept_volume_s", g.sweep_seconds},
                  {"convex_bodies", g.convex_bodies},
                  {"collision_checks", g.collision_checks},
                  {"collision_s", g.collision_seconds},
                  {"positive_collision_checks_pct",
                   g.collision_checks ? 100.0 * g.positive_checks / g.collision_checks : 0.0},
                  {"geometric_states", r.geometric_states},
                  {"actions", r.actions},
                  {"branches", r.branches},
                  {"waypoints", r.replay.waypoints}};
  j["validation"] = {{"validated", r.validated},
                     {"replay_valid", r.replay.valid},
                     {"replay_branches", r.replay.branches},
                     {"replay_motions", r.replay.motions},
                     {"replay_error", r.replay.error},
                     {"symbolic_error", r.validation_error}};
  if (r.replay.failure)
    j["validation"]["replay_failure"] =
        nlohmann::json::parse(MotionFailureToJson(*r.replay.failure));
  if (r.solved()) j["plan"] = nlohmann::json::parse(planner::PlanTreeToJson(r.result.plan));
  // Each replayed step's joint waypoints and their times (trajectory_export.h).
  if (r.solved()) j["steps"] = StepTrajectoriesToJson(r.trajectories);
  return j.dump(2);
}

std::string ScenarioReportToText(const ScenarioReport& r) {
  std::ostringstream out;
  const GeometryStats& g = r.geometry;
  auto row = [&](const std::string& k, const std::string& v) {
    out << "  " << k << std::string(k.size() < 34 ? 34 - k.size() : 1, ' ') << v << "\n";
  };
  auto num = [](double v) {
    char b[32];
    std::snprintf(b, sizeof(b), "%.4f", v);
    return std::string(b);
  };
  out << "scenario " << r.name << ": " << planner::ToString(r.result.status) << "\n";
  if (!r.no_plan_reason.empty()) out << "  " << r.no_plan_reason << "\n";
  for (const auto& f : r.no_plan_failures) out << "    " << f.object << ": " << Describe(f) << "\n";
  row("Total time [s]", num(r.total_seconds));
  row("Preprocessing [s]", num(r.preprocessing_seconds));
  row("Symbolic planning [s]", num(r.symbolic_seconds));
  row("Inverse kinematics [s]", num(g.ik_seconds));
  row("Inverse kinematics calls", std::to_string(g.ik_calls));
  row("  IK calls in preprocessing",
      std::to_string(r.preprocessing_ik_calls) + " (" + num(r.preprocessing_ik_seconds) + " s)");
  row("Path planning [s]", num(g.path_seconds));
  row("Path planning calls", std::to_string(g.path_calls));
  row("Swept volume generation [s]", num(g.sweep_seconds));
  row("Convex bodies generated", std::to_string(g.convex_bodies));
  row("Collision checks", std::to_string(g.collision_checks));
  row("Collision checking [s]", num(g.collision_seconds));
  row("Positive collision checks [%]",
      num(g.collision_checks ? 100.0 * g.positive_checks / g.collision_checks : 0.0));
  row("Geometric states", std::to_string(r.geometric_states));
  row("Actions in plan", std::to_string(r.actions));
  row("Branches", std::to_string(r.branches));
  row("Waypoints in plan", std::to_string(r.replay.waypoints));
  if (r.solved()) {
    row("Geometric validation (exact replay)",
        r.replay.valid ? "ok, " + std::to_string(r.replay.branches) + " branches, " +
                             std::to_string(r.replay.motions) + " motions"
                       : "FAILED: " + r.replay.error);
    row("Symbolic validation", r.validation_error.empty() ? "ok" : "FAILED: " + r.validation_error);
    out << "plan:\n" << planner::PlanTreeToText(r.result.plan);
  }
  return out.str();
}

}  // namespace kaboum::tamp
