#include "kaboum/server/request_check.h"

#include <algorithm>

#include "kaboum/common/error.h"

namespace kaboum::server {

RequestCheck CheckPlanRequest(const protocol::PlanRequest& r, const ServerLimits& limits) {
  namespace reason = protocol::reason;
  if (r.client_id.empty() || r.request_id.empty()) {
    return MakeFailure(std::string(reason::kBadOptions),
                       "client_id and request_id must be non-empty");
  }
  if (r.scene_inline.size() > limits.max_scene_bytes) {
    return MakeFailure(std::string(reason::kSceneTooLarge),
                       "inline scene is " + std::to_string(r.scene_inline.size()) +
                           " bytes, limit " + std::to_string(limits.max_scene_bytes) +
                           " (max_scene_bytes)");
  }
  const std::size_t size =
      r.domain.size() + r.problem.size() + r.scene_inline.size() + r.options_json.size();
  if (size > limits.max_payload_bytes) {
    return MakeFailure(std::string(reason::kPayloadTooLarge),
                       "request is " + std::to_string(size) + " bytes, limit " +
                           std::to_string(limits.max_payload_bytes) +
                           " (max_payload_bytes; upload large scenes with `kaboum scene put`)");
  }
  CheckedRequest c;
  try {
    c.options = ParseRequestOptions(r.options_json);
  } catch (const Error& e) {
    return MakeFailure(std::string(reason::kBadOptions), e.what());
  }
  c.time_limit_s = c.options.time_limit_s > 0.0
                       ? std::min(c.options.time_limit_s, limits.max_time_limit_s)
                       : limits.default_time_limit_s;
  c.options.max_memory_bytes =
      c.options.max_memory_bytes > 0
          ? std::min<std::uint64_t>(c.options.max_memory_bytes, limits.max_memory_bytes)
          : limits.max_memory_bytes;
  return c;
}

}  // namespace kaboum::server
