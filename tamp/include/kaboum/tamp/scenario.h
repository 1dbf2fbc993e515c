#pragma once
/// @file
/// Scenarios end to end: a folder with `domain.kab`, `problem.kab` and `scene.json` is
/// planned with the knowledge-level planner and the generic externs only (no scenario C++),
/// then every branch of the plan is replayed geometrically: each action's motion (from the
/// scene's "actions" bindings) is regenerated from the replayed world state and checked
/// densely against the exact primitives (FCL), every grasp and placement must be reachable,
/// and planner::ValidatePlan checks that every goal holds on every branch.
///
/// Timing columns follow the paper's tables (seconds, wall clock, one thread).

#include <filesystem>
#include <string>
#include <vector>

#include "kaboum/planner/planner.h"
#include "kaboum/tamp/trajectory_export.h"
#include "kaboum/tamp/world.h"

namespace kaboum::tamp {

/// The result of replaying a plan geometrically.
struct ReplayResult {
  bool valid = false;
  std::size_t branches = 0;        ///< root-to-goal paths replayed
  std::size_t motions = 0;         ///< motions regenerated and checked
  std::size_t waypoints = 0;       ///< waypoints of all motions of the plan (shared nodes once)
  std::string error;               ///< the first failure: branch, action, what collided
  /// The first failure's structured reason, when a motion could not be made.
  std::optional<MotionFailure> failure;
};

/// One replayed bound action: its plan node, the robot the action-semantics core chose and
/// its motions in execution order (action_motions.h).
struct ReplayedAction {
  std::size_t node = 0;
  int robot = -1;
  std::vector<Motion> motions;
};

/// Replays every branch of `plan` in `world` (see the file comment): each bound action is
/// what ActionMotions (action_motions.h) makes of it in the branch's state, each of its
/// motions checked with ExactActionMotionHit. Never throws for an invalid plan (see
/// ReplayResult::error); throws InvalidArgument if an action's binding names an argument
/// index the action does not have. With `record`, appends each replayed plan node once (in
/// depth-first order) until the first failure.
ReplayResult ReplayPlan(const World& world, const planner::Task& task, const planner::PlanTree& plan,
                        std::vector<ReplayedAction>* record = nullptr);

/// What the geometry says about a task without a plan.
struct NoPlanExplanation {
  /// "no robot can pick: part0, part1" when some object cannot be picked at all, else
  /// "the geometry rules out transfer of bottle0, place of can1" (the stages and objects of
  /// the failures the externs recorded), or empty when the geometry says nothing.
  std::string summary;
  /// For every object no robot can pick at its initial pose, each robot's failure, then
  /// each failure the request's externs recorded (QueryContext::failures, each once, at most
  /// kMaxNoPlanFailures in all); `object` is the object's name. The most informative first:
  /// a collision naming the body it hits, then a reach with its distance or joint, then
  /// the rest.
  std::vector<MotionFailure> failures;
};

/// Bound on NoPlanExplanation::failures (each collision among them is explained by dense
/// replay).
inline constexpr std::size_t kMaxNoPlanFailures = 32;

/// Why no plan exists, as far as the geometry can tell: the objects that no robot can pick
/// at its initial pose (the pick motion exists and is clear of the statics and the other
/// robots at home, as the externs' robot choice) and each robot's reason, then, with the
/// request's `context`, every failure its externs recorded (grasp, pre-grasp, lift,
/// transit, place, retreat, transfer, present, handover, assemble; answers from the
/// extern* cache are asked again, ResolveExternFailures), collisions explained by link,
/// body and waypoint. The offline run (ScenarioReport::no_plan_failures) and the daemon's
/// status both report it. Cost: one pick motion and its collision check per object and
/// robot, and the explanation of each recorded collision.
NoPlanExplanation ExplainNoPlan(const World& world, QueryContext* context = nullptr);

/// Options of RunScenario.
struct ScenarioOptions {
  planner::SearchOptions search;   ///< default: greedy best-first, no limits
  bool validate = true;            ///< replay + ValidatePlan after a plan is found
  WorldOptions world;              ///< bounded (default) or exact predicates
  /// Replaces the folder's problem.kab (e.g. generated instances); empty: use the file.
  std::string problem_text;
  /// Replaces the folder's scene.json; empty: use the file.
  std::string scene_text;
};

/// Everything the paper's tables report about one run.
struct ScenarioReport {
  std::string name;
  planner::PlanResult result;
  GeometryStats geometry;
  double total_seconds = 0;         ///< preprocessing + planning
  double preprocessing_seconds = 0; ///< scene loading, robots, bounding bodies
  double planning_seconds = 0;      ///< Plan() wall clock (symbolic + geometric)
  double symbolic_seconds = 0;      ///< planning minus time spent inside externs
  /// IK done while preprocessing (the check that every location is reachable solves and
  /// caches its grasps); `geometry` counts planning only.
  long preprocessing_ik_calls = 0;
  double preprocessing_ik_seconds = 0;
  std::size_t geometric_states = 0;
  std::size_t actions = 0;
  std::size_t branches = 0;
  ReplayResult replay;
  /// The replay's record (ReplayPlan): each replayed bound plan node once with its robot
  /// and motions (empty for a stateful domain and without validation).
  std::vector<ReplayedAction> replayed;
  /// `replayed` as timed joint trajectories, one per step and robot (trajectory_export.h).
  std::vector<StepTrajectory> trajectories;
  std::string validation_error;     ///< from planner::ValidatePlan, empty if valid
  bool validated = false;
  /// For a run without a plan: why (status and the objects no robot can pick).
  std::string no_plan_reason;
  /// For a run without a plan: why each object no robot can pick cannot be picked, one
  /// failure per robot (`object` is the object's name).
  std::vector<MotionFailure> no_plan_failures;
  bool solved() const { return result.status == planner::PlanStatus::kSolved; }
};

/// Plans and (optionally) validates the scenario in `dir`. Throws IoError / ParseError /
/// InvalidArgument for missing or bad files (naming them); "no plan" is a report with
/// `no_plan_reason` set.
ScenarioReport RunScenario(const std::filesystem::path& dir, const ScenarioOptions& options = {});

/// The report as JSON (the paper's columns plus the plan tree).
std::string ScenarioReportToJson(const ScenarioReport& report);
/// The report as an aligned two-column table plus the plan as indented text.
std::string ScenarioReportToText(const ScenarioReport& report);

}  // namespace kaboum::tamp
