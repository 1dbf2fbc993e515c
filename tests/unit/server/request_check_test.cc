#include <gtest/gtest.h>

#include "kaboum/server/request_check.h"

namespace kaboum::server {
namespace {

// (Aggregate-initialised: assigning literals to the fields trips GCC 12's -Wrestrict false
// positive at -O3.)
protocol::PlanRequest Request(const std::string& options = "") {
  return {"c", "r", "domain d\nend\n", "problem p for d\nend\n", "", "", options};
}

// A well-formed request passes with its options parsed and its time limit capped by the
// config (or the config's default when it gives none).
TEST(CheckPlanRequest, AcceptsAndResolvesTheTimeLimit) {
  ServerLimits config;
  config.default_time_limit_s = 7.0;
  config.max_time_limit_s = 20.0;
  const RequestCheck a = CheckPlanRequest(Request(R"({"search":"bfs","time_limit_s":50})"), config);
  ASSERT_TRUE(a) << a.error().message;
  EXPECT_EQ(a->options.search, "bfs");
  EXPECT_EQ(a->time_limit_s, 20.0);
  const RequestCheck b = CheckPlanRequest(Request(), config);
  ASSERT_TRUE(b) << b.error().message;
  EXPECT_EQ(b->time_limit_s, 7.0);
}

// Missing ids, an oversized payload and bad options are each a failure with the
// protocol reason and a message; nothing throws.
TEST(CheckPlanRequest, RejectsWithReason) {
  ServerLimits config;
  config.max_payload_bytes = 100;
  protocol::PlanRequest no_id = Request();
  no_id.request_id.clear();
  EXPECT_EQ(CheckPlanRequest(no_id, config).error().kind, protocol::reason::kBadOptions);
  protocol::PlanRequest big = Request();
  big.problem += std::string(200, 'x');
  const RequestCheck b = CheckPlanRequest(big, config);
  ASSERT_FALSE(b);
  EXPECT_EQ(b.error().kind, protocol::reason::kPayloadTooLarge);
  EXPECT_NE(b.error().message.find("limit 100"), std::string::npos) << b.error().message;
  const RequestCheck o = CheckPlanRequest(Request(R"({"serch":"bfs"})"), config);
  ASSERT_FALSE(o);
  EXPECT_EQ(o.error().kind, protocol::reason::kBadOptions);
  EXPECT_NE(o.error().message.find("serch"), std::string::npos) << o.error().message;
  // A number that overflows a double was a json out_of_range escaping (request_decode_fuzz):
  // the daemon dropped the request without any status.
  const RequestCheck n = CheckPlanRequest(Request(R"({"epsilon": 2e56789})"), config);
  ASSERT_FALSE(n);
  EXPECT_EQ(n.error().kind, protocol::reason::kBadOptions);
  // A count that is a float or negative was undefined behaviour converting to uint64 (fuzz).
  for (const char* options : {R"({"max_expansions": 2.2e54})", R"({"max_expansions": -1})",
                              R"({"max_memory_bytes": 1.5})"}) {
    const RequestCheck c = CheckPlanRequest(Request(options), config);
    ASSERT_FALSE(c) << options;
    EXPECT_EQ(c.error().kind, protocol::reason::kBadOptions) << options;
  }
  EXPECT_TRUE(CheckPlanRequest(Request(R"({"max_expansions": 1000})"), config).has_value());
}

// An inline scene above max_scene_bytes is scene_too_large (before the payload check); the
// planner memory bound is the request's own capped at the config's, or the config's.
TEST(CheckPlanRequest, SceneSizeAndMemoryLimits) {
  ServerLimits config;
  config.max_scene_bytes = 2048;
  config.max_memory_bytes = 4u << 20;
  protocol::PlanRequest r = Request();
  r.scene_inline = std::string(3000, ' ');
  const RequestCheck s = CheckPlanRequest(r, config);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().kind, protocol::reason::kSceneTooLarge);
  EXPECT_NE(s.error().message.find("limit 2048"), std::string::npos) << s.error().message;
  EXPECT_EQ(CheckPlanRequest(Request(), config)->options.max_memory_bytes, 4u << 20);
  EXPECT_EQ(CheckPlanRequest(Request(R"({"max_memory_bytes":2097152})"), config)->options.max_memory_bytes,
            2097152u);
  EXPECT_EQ(CheckPlanRequest(Request(R"({"max_memory_bytes":1073741824})"), config)->options.max_memory_bytes,
            4u << 20);
}

}  // namespace
}  // namespace kaboum::server
