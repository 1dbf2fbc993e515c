#pragma once
/// @file
/// Always-on internal consistency checks. A failed KABOUM_DEMAND is a bug in KABouM, never
/// a user error: it throws kaboum::InternalError naming the condition, file and line, so
/// the edges (server request handler, driver threads, main) can report it without the
/// process dying mid-request. Use exceptions from error.h for bad user input instead.

#include <sstream>
#include <string>

#include "kaboum/common/error.h"

namespace kaboum::internal {
[[noreturn]] inline void DemandFailed(const char* condition, const char* file, int line,
                                      const std::string& message) {
  std::ostringstream out;
  out << "internal check failed: " << condition << " at " << file << ":" << line;
  if (!message.empty()) out << ": " << message;
  throw InternalError(out.str());
}
}  // namespace kaboum::internal

/// Checks `cond` in every build type; on failure throws kaboum::InternalError.
#define KABOUM_DEMAND(cond)                                                       \
  do {                                                                            \
    if (!(cond)) ::kaboum::internal::DemandFailed(#cond, __FILE__, __LINE__, {}); \
  } while (false)

/// Like KABOUM_DEMAND, with a message (anything streamable into std::ostream).
#define KABOUM_DEMAND_MSG(cond, msg)                                                         \
  do {                                                                                       \
    if (!(cond)) {                                                                           \
      std::ostringstream kaboum_demand_out_;                                                 \
      kaboum_demand_out_ << msg; /* NOLINT(bugprone-macro-parentheses): a << chain */        \
      ::kaboum::internal::DemandFailed(#cond, __FILE__, __LINE__, kaboum_demand_out_.str()); \
    }                                                                                        \
  } while (false)
