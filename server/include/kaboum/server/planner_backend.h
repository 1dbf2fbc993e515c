#pragma once
/// @file
/// The daemon's seam to planning: a PlannerBackend turns (domain, problem, scene, options)
/// into a protocol plan tree (protocol/plan_tree.h) or an expected failure. The knowledge-
/// level planner backend (knowledge_backend.h) binds a scene's fact tables as externs; a
/// TAMP binding will provide a backend whose externs call the geometry.

#include <cstdint>
#include <memory>
#include <stop_token>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "kaboum/server/scene_store.h"

namespace kaboum::server {

/// Per-request options (PlanRequest::options_json), every key optional:
/// {"search": "gbfs", "epsilon": 0.01, "time_limit_s": <config default>,
///  "max_expansions": 0, "max_memory_bytes": 0, "execute": true, "validate": true}
struct RequestOptions {
  /// bfs | dfs | ids | gbfs | astar. Default "gbfs".
  std::string search = "gbfs";
  /// Geometric precision ε in metres (> 0), for geometric backends. Default 0.01.
  double epsilon = 0.01;
  /// Planning wall-clock limit in seconds, (0, config max]; 0 here = config default.
  double time_limit_s = 0.0;
  /// Expansion limit (0 = none). Default 0.
  std::uint64_t max_expansions = 0;
  /// Bound on the planner's stored states in bytes (0 = the daemon's max_memory_bytes; a
  /// larger value is capped to it). Default 0.
  std::uint64_t max_memory_bytes = 0;
  /// Send the plan to the executor. Default true.
  bool execute = true;
  /// Validate the plan (ValidatePlan) before accepting it. Default true.
  bool validate = true;
};

/// Parses options JSON ("" = defaults). Throws InvalidArgument naming the bad key/value.
RequestOptions ParseRequestOptions(const std::string& json_text);

/// One planning job.
struct PlanJob {
  std::string domain;
  std::string problem;
  std::shared_ptr<const Scene> scene;  ///< may be null (no scene)
  RequestOptions options;
};

/// A step the executor already ran (for replanning from the current knowledge state).
struct ExecutedStep {
  std::string action;
  std::vector<std::string> args;
  std::string observation;  ///< for a sensing step: the observed literal
  std::string outcome;      ///< "true" / "false" for sensing, "" otherwise
};

struct PlanOutcome {
  enum class Status { kSolved, kNoPlan, kLimit, kCancelled, kBadInput };
  Status status = Status::kNoPlan;
  /// Machine reason (protocol::reason::...) when not solved.
  std::string reason;
  std::string message;
  /// kSolved: the plan in protocol form.
  nlohmann::json tree;
  /// Counters: expansions, extern calls, cache hits, seconds, validation; for TAMP scenes
  /// "geometry" (tamp::GeometryStats of this request, tamp_backend.h).
  nlohmann::json stats = nlohmann::json::object();
  /// kSolved on a TAMP scene: driver parts of the motion steps by node id
  /// (tamp::MotionsForPlan, kaboum/tamp/driver_parts.h); the daemon attaches them to the branches.
  nlohmann::json motions = nlohmann::json::object();
  /// kNoPlan on a TAMP scene: why, as the geometry tells it (tamp::ExplainNoPlan), one
  /// tamp::MotionFailureToJson object per robot and object, the most informative first.
  /// The daemon publishes them unchanged as the status's stats "failures".
  nlohmann::json failures = nlohmann::json::array();
};

/// Whether an executed branch reached the task's goal in the world the executor reports.
struct GoalVerification {
  bool verified = false;
  /// Not verified: the goal's ground conjuncts that do not hold (planner::GoalCheck::unmet).
  std::vector<std::string> unmet;
  /// Why the goal could not be checked, or what was taken from the world.
  std::string message;
};

class PlannerBackend {
 public:
  virtual ~PlannerBackend() = default;
  /// Plans; must return promptly (within a few ms) once `stop` is requested. Must not
  /// throw for bad input: return kBadInput with reason malformed_domain/problem/bad_scene.
  /// Called concurrently from several workers.
  virtual PlanOutcome Plan(const PlanJob& job, std::stop_token stop) = 0;
  /// Plans again from the knowledge state reached by executing `history` from the initial
  /// state (after a failed step, `history` ends before it). Default: kNoPlan ("replanning
  /// not supported by this backend").
  virtual PlanOutcome Replan(const PlanJob& job, const std::vector<ExecutedStep>& history,
                             const std::string& failed_action, std::stop_token stop);
  /// Checks the goal of `job` after `executed` (every step of the executed branches, in
  /// order, sensing outcomes included) in the executor's final `world` (SimulatedDriver::
  /// WorldJson form: objects with position, location, held_by). Must not throw. Default:
  /// not verified ("this backend cannot verify goals").
  virtual GoalVerification VerifyGoal(const PlanJob& job, const std::vector<ExecutedStep>& executed,
                                      const nlohmann::json& world);
  /// Short name for logs ("knowledge", "fake").
  virtual std::string name() const = 0;
};

}  // namespace kaboum::server
