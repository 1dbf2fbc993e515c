// libFuzzer target for the .kab domain/problem reader (planner/src/kab_parser.cc): the input
// is split at the first NUL byte into a domain and a problem text. Parsing must either
// succeed or throw ParseError (InvalidArgument for semantic checks), never crash; accepted
// tasks are grounded and planned under a tiny expansion limit and found plans validated.
// The whole input is also parsed as a domain alone.

#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace kaboum;
  const auto f = fuzz::SplitFields(data, size, 2);
  try {
    fuzz::PlanTiny(planner::ParseTask(f[0], "fuzz.kab", f[1], "fuzz_problem.kab"));
  } catch (const ParseError&) {
  } catch (const InvalidArgument&) {
  }
  try {
    planner::ParseDomain(std::string_view(reinterpret_cast<const char*>(data), size), "whole.kab");
  } catch (const ParseError&) {
  }
  return 0;
}
