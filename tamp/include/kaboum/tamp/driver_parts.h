#pragma once
/// @file
/// The executor's view of a plan's motions: every step of a protocol plan tree that moves an
/// arm gets its driver parts (robot, the certified joint waypoints, gripper commands), which
/// kaboum-exec time-parameterises (drivers/plan_follower.h "parts"). For a bound domain the
/// motions are the action-semantics core's (action_motions.h), the same ones the offline
/// replay checks; for a stateful domain (state_map.h) they are the transitions its state map
/// recorded. The location names are the ones of the daemon's execution context
/// (action_motions.h NamedPlace).
///
/// A part is {"robot", "from": [q...], "path": [[q...]...], "move_to", "at", "grip",
/// "object", "assemble_into", "assembled_offset"}: one stretch of a certified motion;
/// `from` is the configuration it starts at (the previous part's last waypoint of that
/// robot; the follower refuses to run it from anywhere else), `path` the waypoints after
/// it; it ends at location `move_to` (`at` [x, y, z] m, world frame, when the name is not
/// in the execution context: a release, handover or assembly pose) and then grips or lets
/// go of `object`. A part without a path only grips (the object where the robot already
/// is). A release that inserts the object into another names it (`assemble_into`) with the
/// child's position minus the parent's (`assembled_offset`, world frame).
///
/// Thread safety: free functions; the World is immutable and safe to share (world.h).

#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "kaboum/planner/validate.h"
#include "kaboum/tamp/state_map.h"
#include "kaboum/tamp/trajectory_export.h"
#include "kaboum/tamp/world.h"

namespace kaboum::tamp {

/// One executed step of a plan prefix (for motions after a replan): action and arguments.
struct ExecutedAction {
  std::string action;
  std::vector<std::string> args;
};

/// Driver parts of every motion step of `tree` (protocol plan tree: nodes with "id",
/// "kind" action / sense / goal, "action", "args", "next", "branches"), keyed by node id.
/// Each bound step's motions are ActionMotions of its binding in the state its branch
/// reached, starting from the scene's initial state advanced through `prefix` (already
/// executed). Steps whose action has no motion binding get none (symbolic); once a motion
/// cannot be made or written the rest of that branch gets none (MissingMotions finds them).
/// Never throws for an unreplayable plan.
///
/// With `trajectories`, also sets trajectories[id] for every step given parts: the step's
/// motions as timed joint trajectories, one StepTrajectoryToJson object per robot that moves
/// (trajectory_export.h; the same motions, so the same times and positions as the offline
/// replay's export).
nlohmann::json MotionsForPlan(const World& world, const nlohmann::json& tree, std::span<const ExecutedAction> prefix = {},
                              nlohmann::json* trajectories = nullptr);

/// The same for a plan of a stateful domain (state_map.h): `trace` is planner::ValidatePlan's
/// trace of the state-symbol function (StateSymbolFunction) indexed like the plan's nodes,
/// whose ids in `tree` are "n<index>" or "n<index>_<visit>"; each action node that changes
/// the symbol gets the parts of the transition `states` recorded for it (every motion starts
/// where the state puts its robot, so consecutive parts of a robot join). A replanned plan
/// gives `prefix_states`, the symbols the executed prefix went through (StateSymbolsAlong):
/// their transitions are replayed first so that the driver's view (where each object lies,
/// who holds it, each robot's last location) is the one the executor is in.
/// `trajectories` as for MotionsForPlan (the transition's motions).
nlohmann::json StateMotionsForPlan(const World& world, const StateMap& states, const nlohmann::json& tree,
                                   const std::vector<planner::NodeTrace>& trace,
                                   std::span<const std::string> prefix_states = {},
                                   nlohmann::json* trajectories = nullptr);

/// Moves trajectories[id] (MotionsForPlan's) into the node of `tree` with that id, as its
/// "trajectories" array: the plan the clients receive then says how each step moves.
void AttachTrajectories(nlohmann::json& tree, const nlohmann::json& trajectories);

/// The ids and actions of the steps of `tree` that must move and have no parts in
/// `motions`: a bound domain's steps whose binding has a motion; a stateful domain's steps
/// whose state symbol changes (`trace` given, as for StateMotionsForPlan). Such a plan must
/// not be dispatched. Each entry is "n<index> <action>(<args>)".
std::vector<std::string> MissingMotions(const World& world, const nlohmann::json& tree, const nlohmann::json& motions,
                                        const std::vector<planner::NodeTrace>* trace = nullptr);

}  // namespace kaboum::tamp
