// The live feed's JSON endpoints without a browser: a LiveFeed on a private loopback DDS
// domain, a plan result published to it as kaboumd publishes one, and raw HTTP requests
// for /requests (and /api/requests), /api/scene and /api/step: status codes, the JSON
// shape of each answer, and 404 for an unknown request, an unknown node or no scene.

#include "kaboum/view/live_feed.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <map>
#include <string>
#include <thread>

#include "kaboum/common/error.h"
#include "kaboum/protocol/dds.h"
#include "kaboum/testing/data.h"
#include "kaboum/testing/http.h"

namespace kaboum::view {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using testing::HttpBody;
using testing::HttpGet;
using testing::HttpStatus;

// Scene documents answered from a fixed table (view/ knows no geometry; kaboumd's own
// implementation draws the daemon's preprocessed World): a link pose per joint value.
class TableScenes final : public LiveScenes {
 public:
  std::optional<json> Scene(const std::string& document) override {
    if (document == "no geometry") return std::nullopt;
    return json{{"name", document}, {"robots", json::array()}};
  }
  json LinkPoses(const std::string&, const std::string& robot, const json& positions) override {
    if (robot != "arm") throw InvalidArgument("robot '" + robot + "': no such robot");
    json out = json::array();
    for (const json& q : positions) {
      json poses = json::array();
      for (const json& v : q) poses.push_back({{"x", v}});
      out.push_back(std::move(poses));
    }
    return out;
  }
  json HeldPoses(const std::string&, const std::string&, const json& positions,
                 const json& held) override {
    json out = json::array();
    for (std::size_t k = 0; k < positions.size(); ++k) {
      json entry = nullptr;
      for (const json& run : held) {
        if (k >= run["from"].get<std::size_t>() && k <= run["to"].get<std::size_t>())
          entry = {{"object", run["object"]}, {"type", run["type"]}, {"pose", run["X_TO"]}};
      }
      out.push_back(std::move(entry));
    }
    return out;
  }
};

protocol::DdsConfig PrivateDomain() {
  protocol::DdsConfig c;
  c.domain_id = static_cast<std::uint32_t>(100 + ::getpid() % 99);
  c.xml = protocol::LoopbackXml("unit-live-feed-" + std::to_string(::getpid()));
  return c;
}

LiveFeedOptions Options(bool with_scenes) {
  LiveFeedOptions o;
  o.http.port = 0;
  o.web_dir = kaboum::testing::SourceDir() / "web";
  o.dds = PrivateDomain();
  if (with_scenes) o.scenes = std::make_shared<TableScenes>();
  return o;
}

protocol::PlanRequest Submission(const std::string& id, const std::string& document) {
  return {std::string("c"), id, "", "", "", document, ""};
}

json GetJson(int port, const std::string& target, int* status) {
  const std::string answer = HttpGet(port, target);
  *status = HttpStatus(answer);
  return *status == 200 ? json::parse(HttpBody(answer)) : json();
}

// /requests and /api/requests list every request with status, plan and steps; /api/scene
// answers a submitted request's scene and 404 for an unknown request or one without
// geometry; /api/step answers a plan node's motions with their link poses once the plan
// result arrived, and 404 for an unknown node or request.
TEST(LiveFeed, AnswersRequestsScenesAndSteps) {
  LiveFeed feed(Options(true));
  const int port = feed.port();
  int status = 0;
  json list = GetJson(port, "/requests", &status);
  ASSERT_EQ(status, 200);
  EXPECT_TRUE(list["seq"].is_number());
  EXPECT_EQ(list["requests"], json::array());

  feed.Submitted(Submission("r1", "the scene"));
  feed.Submitted(Submission("r2", "no geometry"));
  for (const char* target : {"/requests", "/api/requests"}) {
    list = GetJson(port, target, &status);
    ASSERT_EQ(status, 200) << target;
    ASSERT_EQ(list["requests"].size(), 2u) << target;
    const json& r = list["requests"][0];
    EXPECT_EQ(r["client_id"], "c");
    EXPECT_EQ(r["request_id"], "r1");
    EXPECT_TRUE(r["status"].is_null());
    EXPECT_TRUE(r["plan"].is_null());
    EXPECT_EQ(r["steps"], json::array());
  }

  const json scene = GetJson(port, "/api/scene?client_id=c&request_id=r1", &status);
  ASSERT_EQ(status, 200);
  EXPECT_EQ(scene["name"], "the scene");
  GetJson(port, "/api/scene?client_id=c&request_id=r2", &status);
  EXPECT_EQ(status, 404);  // no geometry
  GetJson(port, "/api/scene?client_id=c&request_id=nope", &status);
  EXPECT_EQ(status, 404);
  GetJson(port, "/api/scene", &status);
  EXPECT_EQ(status, 404);
  GetJson(port, "/api/step?client_id=c&request_id=r1&node=n0", &status);
  EXPECT_EQ(status, 404);  // no plan yet

  // The plan, as kaboumd publishes it: one moving step, then the goal.
  protocol::Participant participant(PrivateDomain());
  protocol::Writer<protocol::PlanResult> results(participant);
  ASSERT_TRUE(results.WaitForReaders(1, 10s));
  const std::string plan = json{{"id", "n0"},
                                {"kind", "action"},
                                {"action", "pick"},
                                {"args", {"b0"}},
                                {"trajectories",
                                 {{{"robot", "arm"},
                                   {"joints", {"j1", "j2"}},
                                   {"times", {0.0, 1.0}},
                                   {"positions", {{0.0, 0.5}, {1.0, 1.5}}},
                                   {"held",
                                    {{{"from", 1},
                                      {"to", 1},
                                      {"object", "b0"},
                                      {"type", "bottle"},
                                      {"X_TO", {{"p", {0, 0, 0.1}}, {"q", {0, 0, 0, 1}}}}}}}}}},
                                {"next", {{"id", "n1"}, {"kind", "goal"}}}}
                               .dump();
  results.Write({std::string("c"), std::string("r1"), true, plan, "", "kaboumd#test", 0});
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (feed.Snapshot()["requests"][0]["plan"].is_null() &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(10ms);
  }
  list = GetJson(port, "/requests", &status);
  ASSERT_EQ(list["requests"][0]["plan"]["id"], "n0");

  const json step = GetJson(port, "/api/step?client_id=c&request_id=r1&node=n0", &status);
  ASSERT_EQ(status, 200);
  EXPECT_EQ(step["node"], "n0");
  EXPECT_EQ(step["action"], "pick");
  ASSERT_EQ(step["motions"].size(), 1u);
  const json& m = step["motions"][0];
  EXPECT_EQ(m["robot"], "arm");
  EXPECT_EQ(m["joints"], json({"j1", "j2"}));
  EXPECT_EQ(m["times"], json({0.0, 1.0}));
  EXPECT_EQ(m["waypoints"], json({{0.0, 0.5}, {1.0, 1.5}}));
  ASSERT_EQ(m["links"].size(), 2u);  // a pose list per waypoint
  EXPECT_EQ(m["links"][1][1]["x"], 1.5);
  ASSERT_EQ(m["held"].size(), 2u);  // per waypoint: nothing, then b0
  EXPECT_TRUE(m["held"][0].is_null());
  EXPECT_EQ(m["held"][1]["object"], "b0");
  EXPECT_EQ(m["held"][1]["pose"]["p"], json({0, 0, 0.1}));
  const json goal = GetJson(port, "/api/step?client_id=c&request_id=r1&node=n1", &status);
  ASSERT_EQ(status, 200);
  EXPECT_EQ(goal["motions"], json::array());
  GetJson(port, "/api/step?client_id=c&request_id=r1&node=zz", &status);
  EXPECT_EQ(status, 404);
  GetJson(port, "/api/step?client_id=c&request_id=nope&node=n0", &status);
  EXPECT_EQ(status, 404);
}

// Without a scene source the 3D endpoints answer 404 (the page shows no 3D) and the
// request list is served as before.
TEST(LiveFeed, WithoutScenesTheThreeDEndpointsAre404) {
  LiveFeed feed(Options(false));
  feed.Submitted(Submission("r1", "the scene"));
  int status = 0;
  GetJson(feed.port(), "/api/scene?client_id=c&request_id=r1", &status);
  EXPECT_EQ(status, 404);
  GetJson(feed.port(), "/api/step?client_id=c&request_id=r1&node=n0", &status);
  EXPECT_EQ(status, 404);
  const json list = GetJson(feed.port(), "/requests", &status);
  EXPECT_EQ(status, 200);
  EXPECT_EQ(list["requests"].size(), 1u);
}

}  // namespace
}  // namespace kaboum::view
