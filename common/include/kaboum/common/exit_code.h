#pragma once
/// @file
/// The process exit codes of every KABouM binary (`kaboum`, `kaboumd`, `kaboum-exec`), one
/// table for all three so a script can tell "no plan exists" from "the daemon is not running"
/// without parsing messages. docs/cli.md lists them; the values are stable.

#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string_view>

#include "kaboum/common/error.h"

namespace kaboum {

enum class ExitCode : int {
  kSuccess = 0,            ///< the command did what it was asked (a request: goal verified)
  kFailed = 1,             ///< it ran and failed: execution failed, a check found a violation
  kBadInput = 2,           ///< usage error, unreadable or malformed input, request rejected
  kUnsolvable = 3,         ///< the planner proved that no (contingent) plan exists
  kLimitReached = 4,       ///< a time, expansion, memory or queue limit stopped it
  kCancelled = 5,          ///< a client cancelled the request
  kUnreachable = 6,        ///< no daemon answered within the timeout
  kResourceExhausted = 7,  ///< a system resource ran out (the message names the setting)
  kInternalError = 8,      ///< a bug: an internal check failed or an exception escaped
};

/// The value to return from main().
constexpr int ToInt(ExitCode code) { return static_cast<int>(code); }

/// "success", "failed", "bad_input", … (stable names, used in `--json` output).
constexpr std::string_view ToString(ExitCode code) {
  switch (code) {
    case ExitCode::kSuccess:
      return "success";
    case ExitCode::kFailed:
      return "failed";
    case ExitCode::kBadInput:
      return "bad_input";
    case ExitCode::kUnsolvable:
      return "unsolvable";
    case ExitCode::kLimitReached:
      return "limit_reached";
    case ExitCode::kCancelled:
      return "cancelled";
    case ExitCode::kUnreachable:
      return "unreachable";
    case ExitCode::kResourceExhausted:
      return "resource_exhausted";
    case ExitCode::kInternalError:
      return "internal_error";
  }
  return "internal_error";
}

/// The exit code of a command line the argument parser stopped on, from the status the
/// parser itself would return: success when it only printed help or a version (status 0),
/// bad_input for anything else (the parser's own codes are not part of the interface).
constexpr ExitCode ExitCodeForUsage(int parser_status) {
  return parser_status == 0 ? ExitCode::kSuccess : ExitCode::kBadInput;
}

/// The exit code for an exception that reached a binary's edge: bad input (ParseError,
/// InvalidArgument, IoError) → kBadInput, LimitExceeded → kLimitReached, ResourceExhausted →
/// kResourceExhausted, Unreachable → kUnreachable, anything else (InternalError,
/// std::bad_alloc, …) → kInternalError.
inline ExitCode ExitCodeForException(const std::exception& e) {
  if (dynamic_cast<const Unreachable*>(&e) != nullptr) return ExitCode::kUnreachable;
  if (dynamic_cast<const ResourceExhausted*>(&e) != nullptr) return ExitCode::kResourceExhausted;
  if (dynamic_cast<const LimitExceeded*>(&e) != nullptr) return ExitCode::kLimitReached;
  if (dynamic_cast<const InvalidArgument*>(&e) != nullptr ||
      dynamic_cast<const IoError*>(&e) != nullptr || dynamic_cast<const ParseError*>(&e) != nullptr)
    return ExitCode::kBadInput;
  return ExitCode::kInternalError;
}

/// Test hook: with the environment variable KABOUM_TEST_INTERNAL_ERROR set (non-empty),
/// throws the std::logic_error a bug would throw, so a test can check that a binary maps an
/// exception escaping to its edge to kInternalError. Each binary calls it inside its guard.
inline void ThrowIfInternalErrorTestHook() {
  const char* hook = std::getenv("KABOUM_TEST_INTERNAL_ERROR");
  if (hook != nullptr && *hook != '\0')
    throw std::logic_error("KABOUM_TEST_INTERNAL_ERROR is set (test hook for internal_error)");
}

}  // namespace kaboum
