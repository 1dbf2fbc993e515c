#pragma once
/// @file
/// ValidatePlan(): checks a contingent plan independently of the search by simulating it in
/// concrete worlds consistent with the initial knowledge. Each world fixes every atom the
/// plan may sense (and every Kx group); the simulation tracks both the world and the
/// knowledge state, follows the branch the world's truth selects, and checks on every
/// step that the action's precondition is known, that the plan covers the observed outcome,
/// that what is known is true in the world, and at every goal leaf that the goal is known.

#include <cstdint>
#include <string>
#include <vector>

#include "kaboum/planner/externs.h"
#include "kaboum/planner/language.h"
#include "kaboum/planner/plan_tree.h"

namespace kaboum::planner {

struct ValidateOptions {
  /// Enumerate every world when there are at most this many; otherwise sample.
  std::uint64_t max_enumerated_worlds = 4096;
  /// Number of seeded samples when enumerating is too costly.
  std::uint64_t samples = 512;
  std::uint64_t seed = 1234;
  /// Largest number of steps on one branch before reporting a (cyclic) plan as invalid.
  std::uint64_t max_steps = 1000000;
  /// Function terms (e.g. "geo" or "geo()" for a 0-ary state-symbol function, "at(b1)")
  /// whose values are recorded before and after every action node (ValidationResult::trace).
  /// A name that is not a ground function term of the task throws InvalidArgument.
  std::vector<std::string> trace_terms;
};

/// The traced values at one plan node (value names, "<unknown>" if unknown; one entry per
/// ValidateOptions::trace_terms), from the first world that reached the node.
struct NodeTrace {
  bool visited = false;
  std::vector<std::string> before, after;
};

struct ValidationResult {
  bool valid = false;
  std::uint64_t worlds_checked = 0;
  /// True if every consistent world was simulated (hidden-state files or enumeration).
  bool exhaustive = false;
  /// First failure: which world, which node, what went wrong.
  std::string error;
  /// Indexed like plan.nodes when ValidateOptions::trace_terms is not empty (action nodes
  /// only; other nodes stay unvisited), else empty.
  std::vector<NodeTrace> trace;
};

/// Simulates `plan` in every world (problem hidden states if given, else all assignments,
/// else seeded samples). Throws InvalidArgument if the plan names an unknown action or
/// object or has the wrong arity, or fails PlanTree::Validate().
ValidationResult ValidatePlan(const Task& task, const PlanTree& plan, const ExternRegistry& externs,
                              const ValidateOptions& options = {});

}  // namespace kaboum::planner
