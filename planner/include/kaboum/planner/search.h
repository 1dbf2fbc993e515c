#pragma once
/// @file
/// Plan(): forward search over knowledge states for a contingent plan whose every branch
/// reaches the goal. Sensing is handled by branching: as soon as a state holds Kw(φ) with φ
/// unknown in Kf (or Kv(t) with t's value unknown), the only move is a branch node with one
/// child per outcome (AND node); choosing among applicable actions is an OR node.
///
/// Engines: breadth-first (optimal depth), depth-first, iterative deepening (optimal depth,
/// little memory), greedy best-first and weighted A* with a delete-relaxation heuristic
/// over Kf (sensing relaxed optimistically: both outcomes become reachable). All detect
/// duplicate states (canonical, hashed knowledge states) and prove unsolvability when the
/// reachable space is exhausted.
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

struct SearchOptions {
  SearchAlgorithm algorithm = SearchAlgorithm::kGreedyBestFirst;
  /// Wall-clock limit in seconds (> 0; infinity = none).
  double time_limit = std::numeric_limits<double>::infinity();
  /// Maximum number of expanded states (0 = none).
  std::uint64_t max_expansions = 0;
  /// Approximate bound on the memory of stored states in bytes (0 = none).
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
