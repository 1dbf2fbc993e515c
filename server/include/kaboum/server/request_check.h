#pragma once
/// @file
/// The daemon's first look at a PlanRequest sample as it arrives from DDS, before it
/// touches any daemon state: ids present, inline scene and payload within the size limits,
/// options that parse, the effective time and memory limits. A pure function, so it is unit-tested
/// and fuzzed (tests/fuzz/request_decode_fuzz.cc) without DDS. Duplicate ids and the queue capacity
/// are checked afterwards by the daemon, against its state.

#include <string>

#include "kaboum/common/expected.h"
#include "kaboum/common/failure.h"
#include "kaboum/protocol/messages.h"
#include "kaboum/server/config.h"
#include "kaboum/server/planner_backend.h"

namespace kaboum::server {

/// A request that passed CheckPlanRequest: what the daemon plans it with.
struct CheckedRequest {
  /// The parsed options; max_memory_bytes is the effective bound (the request's own, capped
  /// at limits.max_memory_bytes, or limits.max_memory_bytes).
  RequestOptions options;
  /// Planning time limit in seconds: the request's own (capped at limits.max_time_limit_s)
  /// or limits.default_time_limit_s.
  double time_limit_s = 0.0;
};
/// The outcome of CheckPlanRequest; a failure's kind is the protocol::reason::k… of the
/// rejection (bad_options, scene_too_large, payload_too_large), its message the
/// human-readable explanation for the PlanStatus.
using RequestCheck = Expected<CheckedRequest, Failure>;

/// Checks a received PlanRequest against the daemon's live `limits`. Never throws for bad
/// input (every problem is a failure); thread safe; linear in the request's size.
RequestCheck CheckPlanRequest(const protocol::PlanRequest& request, const ServerLimits& limits);

}  // namespace kaboum::server
