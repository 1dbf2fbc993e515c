#pragma once
// Helpers shared by the libFuzzer targets of tests/fuzz/ (header-only, no test framework).

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "kaboum/common/error.h"
#include "kaboum/planner/planner.h"

namespace kaboum::fuzz {

/// Aborts (a finding for libFuzzer, like a crash) when a property does not hold.
inline void Require(bool condition) {
  if (!condition) std::abort();
}

/// The fuzzer's bytes split at NUL bytes into exactly `n` fields (missing ones empty, the
/// last one keeps any further NULs).
inline std::vector<std::string> SplitFields(const std::uint8_t* data, std::size_t size,
                                            std::size_t n) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (fields.size() + 1 < n) {
    const std::size_t nul = input.find('\0', start);
    if (nul == std::string::npos) break;
    fields.push_back(input.substr(start, nul - start));
    start = nul + 1;
  }
  fields.push_back(start <= input.size() ? input.substr(start) : std::string());
  fields.resize(n);
  return fields;
}

/// Plans a parsed task under a tiny budget (no externs bound) and validates a found plan,
/// as the daemon would. A task naming an unbound extern is InvalidArgument: expected.
inline void PlanTiny(const planner::Task& task) {
  const planner::ExternRegistry externs;
  planner::SearchOptions options;
  options.max_expansions = 50;
  options.time_limit = 1.0;
  try {
    const planner::PlanResult r = planner::Plan(task, externs, options);
    if (r.status == planner::PlanStatus::kSolved) planner::ValidatePlan(task, r.plan, externs);
  } catch (const InvalidArgument&) {
  }
}

}  // namespace kaboum::fuzz
