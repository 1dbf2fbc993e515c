// The limits of a search, checked before each expansion.

#include "termination.h"

#include <cmath>

namespace kaboum::planner::internal {

TerminationCondition::TerminationCondition(const SearchOptions& options, std::stop_token stop)
    : max_expansions_(options.max_expansions),
      time_limit_(options.time_limit),
      max_memory_bytes_(options.max_memory_bytes),
      stop_(std::move(stop)),
      start_(std::chrono::steady_clock::now()) {}

std::optional<Stop> TerminationCondition::Reached(std::uint64_t expansions,
                                                  std::uint64_t memory_bytes) const {
  if (stop_.stop_requested()) return Stop{PlanStatus::kCancelled, {}};
  if (max_expansions_ && expansions >= max_expansions_)
    return Stop{PlanStatus::kLimitReached, "expansions"};
  if ((expansions & 63) == 0 && std::isfinite(time_limit_) && elapsed_seconds() > time_limit_)
    return Stop{PlanStatus::kLimitReached, "time"};
  if (max_memory_bytes_ && memory_bytes > max_memory_bytes_)
    return Stop{PlanStatus::kLimitReached, "memory"};
  return std::nullopt;
}

double TerminationCondition::elapsed_seconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

}  // namespace kaboum::planner::internal
