#pragma once
/// @file
/// The joint trajectories of a plan's executed steps, as the simulated executor runs them:
/// each certified motion's waypoints timed rest to rest by quintic segments under the
/// robot's joint limits (drivers/trajectory.h: a segment moving joint j by Δ_j takes
/// T = max_j max(1.875 |Δ_j| / v_j, sqrt(5.7735 |Δ_j| / a_j))). The velocity limits are the
/// URDF's, kDefaultMaxVelocity where a joint has none, and every joint's acceleration limit
/// is kDefaultMaxAcceleration (a URDF gives none): the limits kaboumd hands the executor.
///
/// Thread safety: free functions on an immutable World (safe).

#include <Eigen/Core>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "kaboum/planner/plan_tree.h"
#include "kaboum/tamp/world.h"

namespace kaboum::tamp {

struct ReplayedAction;  // scenario.h

/// The velocity limit of a joint the URDF gives none (rad/s or m/s).
inline constexpr double kDefaultMaxVelocity = 2.0;
/// The acceleration limit of every joint (rad/s² or m/s²).
inline constexpr double kDefaultMaxAcceleration = 4.0;

/// Robot r's velocity limits per degree of freedom (the URDF's, else kDefaultMaxVelocity).
std::vector<double> MaxVelocities(const World& world, int r);

/// The time (s) at each waypoint of `m` from its start (times[0] = 0), as above.
std::vector<double> WaypointTimes(const World& world, const Motion& m);

/// One robot's trajectory during one executed step: its motions of the step in execution
/// order, times from the step's start (a two-robot step runs its motions one after the
/// other, so the second robot's times start where the first robot's motion ended).
struct StepTrajectory {
  std::size_t node = 0;             ///< the plan node
  std::string action;               ///< "pickUp(bottle0, robotleft)"
  std::string robot;                ///< the robot's scene name
  std::vector<std::string> joints;  ///< joint names, one per degree of freedom
  std::vector<double> times;        ///< s, one per position, non-decreasing
  std::vector<Eigen::VectorXd> positions;
  /// held[i]: what the robot holds at positions[i] (Motion::held of the segment after it;
  /// at a motion's last waypoint, of the segment before it); nullopt: nothing.
  std::vector<std::optional<Held>> held;
  /// The object the step moves (its action binding's object argument); "" when unknown.
  std::string object;
  /// The step's waypoint count and duration (s), for summaries.
  double duration() const { return times.empty() ? 0.0 : times.back() - times.front(); }
};

/// The trajectories of one step whose motions run in the order given: one entry per robot
/// that moves (in the order they first move), each with `node` and `action` as given.
std::vector<StepTrajectory> StepTrajectoriesOf(const World& world, std::size_t node,
                                               const std::string& action,
                                               const std::vector<Motion>& motions);

/// The trajectories of `replayed` (ReplayPlan's record: each bound plan node once, in
/// depth-first order), one entry per node and robot that moves (StepTrajectoriesOf).
std::vector<StepTrajectory> StepTrajectories(const World& world, const planner::PlanTree& plan,
                                             const std::vector<ReplayedAction>& replayed);

/// [{"node", "action", "robot", "joints": [...], "times": [...], "positions": [[...]...]}].
nlohmann::json StepTrajectoriesToJson(const std::vector<StepTrajectory>& steps);
/// One entry of StepTrajectoriesToJson without "node" (for a plan tree node that carries it).
/// A trajectory that holds something also has "held": [{"from": i, "to": j, "object",
/// "type", "X_TO": POSE}...], each run of positions i..j holding one thing (X_TO: its pose
/// in the tool frame, POSE as tamp/scene_view.h), so the object's world pose at position k
/// is the tool's pose there times X_TO.
nlohmann::json StepTrajectoryToJson(const StepTrajectory& step);

/// Graphviz DOT of `plan` (boxes for actions, diamonds for branches with outcome edges,
/// double circles for goals) whose action boxes also say, per robot that moves in the
/// step, MotionSummary.
std::string PlanTreeToDotWithMotions(const planner::PlanTree& plan,
                                     const std::vector<StepTrajectory>& steps);

/// "robotleft: 23 waypoints, 4.1 s" per robot of the node, "; "-separated ("" for none).
std::string MotionSummary(const std::vector<StepTrajectory>& steps, std::size_t node);

}  // namespace kaboum::tamp
