#pragma once
/// @file
/// The protocol's JSON form of contingent plan trees and of the linear branches the daemon
/// streams to the executor. Independent of the planner's C++ types, so the executor and the
/// client need no planner code.
///
/// Plan tree node (recursive):
///   {"id": "n3", "kind": "action", "action": "pickUp", "args": ["b0","left","loc0"],
///    "next": NODE}                                     — an ordinary action
///   {"id": "n4", "kind": "sense", "action": "senseIfEmpty", "args": ["b0"],
///    "sensed": "isEmpty(b0)", "branches": {"true": NODE, "false": NODE}}
///                                   (Kv sensing: one branch per value name)
///   {"id": "n9", "kind": "goal"}                        — a leaf (the goal holds)
/// Branch (what one PlanBranch carries):
///   {"branch_id": 0, "steps": [STEP...], "sense": null | STEP + {"outcomes": {"true": 1,
///    "false": 2}}}      with STEP = {"node", "action", "args"} (+ "motion" added by the
///   daemon from the scene for the executor).

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace kaboum::protocol {

/// Checks a plan tree against the schema above (unique ids, kinds, non-empty actions, at
/// least one branch per sensing node). Throws InvalidArgument naming the offending node.
void ValidatePlanTree(const nlohmann::json& tree);

/// Splits a plan tree into linear branches: branch 0 starts at the root; a branch ends at a
/// goal leaf or at a sensing node, whose outcomes name the branch ids that follow. Branch
/// ids are assigned depth-first ("true" before "false" before other outcomes). Precondition: ValidatePlanTree passes.
std::vector<nlohmann::json> SplitIntoBranches(const nlohmann::json& tree);

/// "pickUp(b0,left,loc0)".
std::string StepLabel(const nlohmann::json& step_or_node);

/// An indented, human-readable rendering of a plan tree (one line per node, sensing
/// outcomes as "[true]" / "[false]" sub-trees).
std::string RenderPlanTree(const nlohmann::json& tree);

/// Statistics of a tree: number of action/sense nodes, goal leaves, and maximum depth.
struct PlanTreeStats {
  std::size_t actions = 0;
  std::size_t sensing = 0;
  std::size_t leaves = 0;
  std::size_t depth = 0;
};
PlanTreeStats ComputePlanTreeStats(const nlohmann::json& tree);

}  // namespace kaboum::protocol
