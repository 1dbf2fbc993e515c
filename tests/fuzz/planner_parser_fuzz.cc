// libFuzzer target for the planner's readers: the input is split at the first NUL byte
// into a domain and a problem text; both the .kab and the contingent PDDL front ends must
// either accept it or throw kaboum::Error (ParseError, InvalidArgument), never crash.
// Accepted tasks are also grounded and planned under a tiny expansion limit.

#include <cstddef>
#include <cstdint>
#include <string>

#include "kaboum/common/error.h"
#include "kaboum/planner/planner.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  const std::size_t split = input.find('\0');
  const std::string domain = input.substr(0, split);
  const std::string problem = split == std::string::npos ? std::string() : input.substr(split + 1);
  using namespace kaboum::planner;
  const auto try_plan = [](const Task& task) {
    const ExternRegistry externs;
    SearchOptions options;
    options.max_expansions = 50;
    options.time_limit = 1.0;
    try {
      const PlanResult r = Plan(task, externs, options);
      if (r.status == PlanStatus::kSolved) ValidatePlan(task, r.plan, externs);
    } catch (const kaboum::InvalidArgument&) {
      // e.g. an extern without a binding: expected
    }
  };
  try {
    try_plan(ParseTask(domain, "fuzz.kab", problem, "fuzz_problem.kab"));
  } catch (const kaboum::ParseError&) {
  } catch (const kaboum::InvalidArgument&) {
  }
  try {
    try_plan(ParseContingentPddl(domain, "fuzz.pddl", problem, "fuzz_problem.pddl"));
  } catch (const kaboum::ParseError&) {
  } catch (const kaboum::InvalidArgument&) {
  }
  try {
    ParseDomain(input, "whole.kab");
  } catch (const kaboum::ParseError&) {
  }
  return 0;
}
