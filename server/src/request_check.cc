#include "kaboum/server/request_check.h"

#include <algorithm>

#include "kaboum/common/error.h"

namespace kaboum::server {

RequestCheck CheckPlanRequest(const protocol::PlanRequest& r, const ServerLimits& limits) {
  RequestCheck c;
  if (r.client_id.empty() || r.request_id.empty()) {
    c.reason = protocol::reason::kBadOptions;
    c.message = "client_id and request_id must be non-empty";
    return c;
  }
  if (r.scene_inline.size() > limits.max_scene_bytes) {
    c.reason = protocol::reason::kSceneTooLarge;
    c.message = "inline scene is " + std::to_string(r.scene_inline.size()) + " bytes, limit " +
                std::to_string(limits.max_scene_bytes) + " (max_scene_bytes)";
    return c;
  }
  const std::size_t size =
      r.domain.size() + r.problem.size() + r.scene_inline.size() + r.options_json.size();
  if (size > limits.max_payload_bytes) {
    c.reason = protocol::reason::kPayloadTooLarge;
    c.message = "request is " + std::to_string(size) + " bytes, limit " +
                std::to_string(limits.max_payload_bytes) +
                " (max_payload_bytes; upload large scenes with `kaboum scene put`)";
    return c;
  }
  try {
    c.options = ParseRequestOptions(r.options_json);
  } catch (const Error& e) {
    c.reason = protocol::reason::kBadOptions;
    c.message = e.what();
    return c;
  }
  c.time_limit_s = c.options.time_limit_s > 0.0
                       ? std::min(c.options.time_limit_s, limits.max_time_limit_s)
                       : limits.default_time_limit_s;
  c.options.max_memory_bytes =
      c.options.max_memory_bytes > 0
          ? std::min<std::uint64_t>(c.options.max_memory_bytes, limits.max_memory_bytes)
          : limits.max_memory_bytes;
  c.ok = true;
  return c;
}

}  // namespace kaboum::server
