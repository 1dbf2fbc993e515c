#pragma once
// When a search ends without an answer: a stop request, or a limit on expansions, time or
// memory (not installed).

#include <chrono>
#include <cstdint>
#include <optional>
#include <stop_token>
#include <string>

#include "kaboum/planner/search.h"

namespace kaboum::planner::internal {

/// Why a search ended without an answer (thrown by the engines, caught by Plan()).
struct Stop {
  PlanStatus status;
  std::string limit;
};

/// The limits of one search (SearchOptions' max_expansions, time_limit and
/// max_memory_bytes, and a stop token), with the time measured from construction.
class TerminationCondition {
 public:
  TerminationCondition(const SearchOptions& options, std::stop_token stop);

  /// The reason to end a search that has made `expansions` expansions and holds
  /// `memory_bytes` of states, or none. Checked in this order: the stop request, the
  /// expansion limit, the time limit (the clock is read when `expansions` is a multiple of
  /// 64), the memory limit.
  std::optional<Stop> Reached(std::uint64_t expansions, std::uint64_t memory_bytes) const;
  /// Seconds since construction.
  double elapsed_seconds() const;

 private:
  std::uint64_t max_expansions_;
  double time_limit_;
  std::uint64_t max_memory_bytes_;
  std::stop_token stop_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace kaboum::planner::internal
