// libFuzzer target for the contingent PDDL front end (planner/src/pddl_parser.cc): the input
// is split at NUL bytes into a domain, a problem and a hidden-state text. Parsing must
// either succeed or throw ParseError (InvalidArgument for semantic checks), never crash;
// accepted tasks are planned under a tiny expansion limit and found plans validated.

#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace kaboum;
  const auto f = fuzz::SplitFields(data, size, 3);
  try {
    fuzz::PlanTiny(planner::ParseContingentPddl(f[0], "fuzz.pddl", f[1], "fuzz_problem.pddl", f[2],
                                                "fuzz.hidden"));
  } catch (const ParseError&) {
  } catch (const InvalidArgument&) {
  }
  return 0;
}
