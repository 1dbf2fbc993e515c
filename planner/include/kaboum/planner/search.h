#pragma once
/// @file
/// Plan(): forward search over knowledge states for a contingent plan whose every branch
/// reaches the goal. Sensing is handled by branching: as soon as a state holds Kw(φ) with φ
/// unknown in Kf (or Kv(t) with t's value unknown), the only move is a branch node with one
/// child per outcome (AND node); choosing among applicable actions is an OR node.
///
/// Engines (all with duplicate detection on canonical, hashed knowledge states; all prove
/// unsolvability when the reachable space is exhausted):
///  - kBreadthFirst: explicit AND/OR graph in breadth-first order with solve-labelling;
///    shortest plans for deterministic tasks (for contingent tasks: the first complete
///    solution found in breadth-first order, extracted with minimal depth).
///  - kDepthFirst: the same graph in depth-first order.
///  - kIterativeDeepening: depth-first AND/OR search with a transposition table and an
///    increasing bound on actions per branch; minimal depth.
///  - kGreedyBestFirst: FF's enforced hill-climbing with helpful actions on the
///    relaxed-plan heuristic, recursing into every outcome of a branch; a path that comes
///    back to a state of its own branch is cut out. For compact contingent trees a
///    strictly better state without a branch beats a branch found at the same depth (an
///    action before a branch is one plan node, after it one per outcome), and when the
///    helpful actions only lead to branches every applicable action is tried for such a
///    state first; among branches, the one whose hardest outcome has the largest h goes
///    first (its work then sits near the root, copied into fewer branches). Where hill-climbing gets stuck, complete
///    best-first AND/OR search ordered by g + 2h (helpful successors first) from that
///    state; if that finds nothing, the same search from the initial state (complete).
///  - kAStar: best-first AND/OR search on g + astar_weight * h.
/// The heuristic relaxes Kf deletes (sensing gives both outcomes of unknown atoms, Kx
/// groups and clauses become unit-propagation rules) and adds the cost of restoring goals
/// and consumed shared facts the relaxed plan destroys. Memoised extern queries K(extern*)
/// whose arguments are constants or function terms are resolved by asking the extern for
/// each value of those terms (at most 256 combinations, each asked once per Plan()): an
/// action whose extern precondition never holds is left out of the relaxation, and a goal
/// such as K(extern*(includes(region, location(o)))) becomes "location(o) is one of the
/// values for which it holds". Other extern queries are assumed to hold (optimistic).
///
/// Conjunctions and disjunctions are evaluated knowledge tests first, extern calls last,
/// so an extern (a geometric query in the TAMP binding) is only called when the cheap
/// tests of its precondition already hold.
///
/// Thread safety: Plan() may run concurrently on the same Task and ExternRegistry.

#include <chrono>
#include <cstdint>
#include <limits>
#include <map>
#include <stop_token>
#include <string>

#include "kaboum/planner/externs.h"
#include "kaboum/planner/language.h"
#include "kaboum/planner/plan_tree.h"

namespace kaboum::planner {

enum class SearchAlgorithm { kBreadthFirst, kDepthFirst, kIterativeDeepening, kGreedyBestFirst, kAStar };

/// "bfs", "dfs", "ids", "gbfs", "astar".
std::string_view ToString(SearchAlgorithm algorithm);
/// Inverse of ToString. Throws InvalidArgument naming the accepted values.
SearchAlgorithm ParseSearchAlgorithm(std::string_view name);

/// The estimate of gbfs and astar.
///  - kRelaxed: the Kf relaxation described above (world-conditional effects as if
///    unconditional).
///  - kWorlds: the same relaxation in worlds that decide the unknown: a world takes one
///    open member of every Kx group and unit-propagates the clauses; world-conditional
///    effects fire where their condition holds in the world, sensing reveals the world's
///    value, and the estimate is the size of the union of the worlds' relaxed plans (the
///    cost of achieving the goal in all of them without knowing which one holds). Equal to
///    kRelaxed on a task without Kx groups, clauses and world-conditional effects.
///  - kAuto: kWorlds when the task has Kx groups or clauses initially or world-conditional
///    effects (contingent PDDL's oneof / or / when), else kRelaxed.
enum class HeuristicKind { kAuto, kRelaxed, kWorlds };
/// "auto", "relaxed", "worlds".
std::string_view ToString(HeuristicKind heuristic);
/// Inverse of ToString. Throws InvalidArgument naming the accepted values.
HeuristicKind ParseHeuristicKind(std::string_view name);

struct SearchOptions {
  SearchAlgorithm algorithm = SearchAlgorithm::kGreedyBestFirst;
  /// The heuristic of gbfs and astar.
  HeuristicKind heuristic = HeuristicKind::kAuto;
  /// Wall-clock limit in seconds (> 0; infinity = none).
  double time_limit = std::numeric_limits<double>::infinity();
  /// Maximum number of expanded states (0 = none).
  std::uint64_t max_expansions = 0;
  /// Approximate bound on the memory of stored states and of the heuristic's cache of
  /// estimates, in bytes (0 = none).
  std::uint64_t max_memory_bytes = 0;
  /// Weight of the heuristic in kAStar (f = g + weight * h, weight >= 1).
  double astar_weight = 1.0;
  /// Depth-first and iterative deepening: largest plan depth explored (actions per branch).
  int max_depth = 10000;
};

enum class PlanStatus { kSolved, kUnsolvable, kLimitReached, kCancelled };
std::string_view ToString(PlanStatus status);

struct SearchStatistics {
  std::uint64_t expansions = 0;
  std::uint64_t generated = 0;
  std::uint64_t duplicates = 0;
  std::uint64_t evaluations = 0;  ///< heuristic evaluations
  std::uint64_t stored_states = 0;
  double seconds = 0.0;
  /// Extern calls made during this Plan() (procedure executions, cache hits) by name.
  std::map<std::string, ExternStats> externs;
  std::uint64_t extern_calls() const;
};

struct PlanResult {
  PlanStatus status = PlanStatus::kLimitReached;
  /// Non-empty iff status == kSolved.
  PlanTree plan;
  SearchStatistics statistics;
  /// For kLimitReached: which limit ("time", "expansions", "memory", "depth").
  std::string limit;
};

/// Plans for `task`. Throws InvalidArgument for bad options or an extern the domain declares
/// but `externs` does not bind (named in the message); rethrows exceptions from externs.
/// Never throws for "no plan" / limits / cancellation: see PlanResult::status.
PlanResult Plan(const Task& task, const ExternRegistry& externs, const SearchOptions& options = {},
                std::stop_token stop = {});

}  // namespace kaboum::planner
