#pragma once
/// @file
/// Replanning: ProgressTask() runs a task's initial knowledge through an executed prefix of
/// a plan (the actions done and the sensing outcomes observed, in order) and returns a task
/// whose initial knowledge is the resulting knowledge state. Plan() on that task plans from
/// there, and ValidatePlan() on it checks the new plan against every world consistent with
/// what is known now; both need nothing else. The progressed task shares the domain and
/// keeps the objects and the goal.
///
/// An observation the knowledge did not expect (the opposite of a known fact, or an
/// outcome the Kx groups or clauses rule out) is a belief revision: the world is right, so
/// the constraints on that fact are dropped and the observed value is known from then on;
/// ProgressResult::revised lists such steps.
///
/// Thread safety: ProgressTask() only reads `task` and calls `externs` (see externs.h).

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "kaboum/planner/externs.h"
#include "kaboum/planner/language.h"

namespace kaboum::planner {

/// One executed step: an action with its ground arguments (object names), or the outcome
/// of an observation ("true" / "false" for an atom such as "isSpillable(bottle0)", a value
/// name for a function term such as "colour(block1)"), exactly as in a PlanNode.
struct ExecutedStep {
  enum class Kind { kAction, kObservation };
  Kind kind = Kind::kAction;
  std::string action;                  ///< kAction
  std::vector<std::string> arguments;  ///< kAction
  std::string observation;             ///< kObservation
  std::string outcome;                 ///< kObservation

  static ExecutedStep Action(std::string name, std::vector<std::string> arguments) {
    return {Kind::kAction, std::move(name), std::move(arguments), {}, {}};
  }
  static ExecutedStep Observation(std::string observation, std::string outcome) {
    return {Kind::kObservation, {}, {}, std::move(observation), std::move(outcome)};
  }
};

struct ProgressResult {
  /// The task with the progressed knowledge as its initial knowledge. Hidden-state worlds
  /// of the original problem describe the start, not now: they are dropped.
  Task task;
  /// Indices (into the steps) of observations that contradicted the knowledge.
  std::vector<std::size_t> revised;
  /// A function term whose value is a symbol an extern issued (not an object of the task,
  /// e.g. a geometric state symbol "g7", paper §6) keeps it: the symbol is declared as a new
  /// object of the function's value type, after the task's objects, in order of first use.
  /// Function terms whose issued value cannot be declared (no value type) are listed here:
  /// known before, unknown now. Empty for every well-typed domain.
  std::vector<std::string> forgotten;
};

/// Progresses the initial knowledge of `task` through `steps` (in order), calling
/// `externs` where preconditions or effects need them. Throws InvalidArgument naming the
/// step (index, text) for an unknown action, object, atom or value, a wrong arity or type,
/// an action whose precondition is not known to hold at that point, or an outcome that
/// leaves the knowledge inconsistent even after revision. Cost: one grounding of the task
/// plus one knowledge update per step.
ProgressResult ProgressTask(const Task& task, std::span<const ExecutedStep> steps,
                            const ExternRegistry& externs);

}  // namespace kaboum::planner
