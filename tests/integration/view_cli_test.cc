// `kaboum view` as a process, without a browser: it serves the page, three.js and the JSON
// endpoints of scenarios/bartender on a free loopback port, answers bad queries with 400 and
// hostile requests as the server's rules say, refuses a non-loopback host without
// --allow-remote, and exits 0 on SIGTERM. (The page itself: the ctest view_browser.)
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <thread>

#include "kaboum/client/client.h"
#include "kaboum/common/exit_code.h"
#include "kaboum/testing/data.h"
#include "kaboum/testing/http.h"

namespace kaboum::client {
namespace {

using namespace std::chrono_literals;
using kaboum::testing::HttpBody;
using kaboum::testing::HttpGet;
using kaboum::testing::HttpStatus;

std::string Kaboum() { return (kaboum::testing::BinaryDir() / "client/kaboum").string(); }
std::string Bartender() { return (kaboum::testing::SourceDir() / "scenarios/bartender").string(); }

// The port `kaboum view` prints in its log ("serving http://127.0.0.1:P/"), waiting up to 60 s.
int ServedPort(ChildProcess& view) {
  const std::regex served(R"(serving http://127\.0\.0\.1:([0-9]+)/)");
  for (int i = 0; i < 600 && view.Running(); ++i) {
    std::smatch m;
    const std::string log = ReadFile(view.log_path());
    if (std::regex_search(log, m, served)) return std::stoi(m[1]);
    std::this_thread::sleep_for(100ms);
  }
  return -1;
}

TEST(ViewCli, ServesTheSceneAndRefusesWhatItShould) {
  if (!std::filesystem::exists(kaboum::testing::SourceDir() /
                               "web/node_modules/three/build/three.module.min.js")) {
    GTEST_SKIP()
        << "three.js is not installed in web/node_modules (run deploy/setup.sh: npm ci in web/)";
  }
  kaboum::testing::TempDir dir;
  ChildProcess view({Kaboum(), "view", Bartender(), "--port", "0", "--no-plan"}, {},
                    (dir.path() / "view.log").string());
  const int port = ServedPort(view);
  ASSERT_GT(port, 0) << ReadFile(view.log_path());

  EXPECT_EQ(HttpStatus(HttpGet(port, "/")), 200);
  EXPECT_EQ(HttpStatus(HttpGet(port, "/three/build/three.module.min.js")), 200);
  const auto scene = nlohmann::json::parse(HttpBody(HttpGet(port, "/api/scene")));
  const auto file = nlohmann::json::parse(ReadFile(Bartender() + "/scene.json"));
  ASSERT_EQ(scene["robots"].size(), file["robots"].size());
  for (std::size_t r = 0; r < file["robots"].size(); ++r) {
    EXPECT_EQ(scene["robots"][r]["name"], file["robots"][r]["name"]);
    EXPECT_EQ(scene["robots"][r]["home"].size(), file["robots"][r]["home"].size());
    EXPECT_EQ(scene["robots"][r]["links"].size(), 8u);  // kaboum_arm6.urdf
  }
  ASSERT_EQ(scene["objects"].size(), file["objects"].size());
  for (std::size_t i = 0; i < file["objects"].size(); ++i) {
    EXPECT_EQ(scene["objects"][i]["name"], file["objects"][i]["name"]);
    EXPECT_FALSE(scene["objects"][i]["pieces"].empty());
  }
  EXPECT_EQ(scene["regions"][0]["name"], "dishwasher");
  EXPECT_EQ(scene["statics"][0]["name"], "bar");
  EXPECT_EQ(nlohmann::json::parse(HttpBody(HttpGet(port, "/api/plan")))["available"], false);

  const auto pose =
      nlohmann::json::parse(HttpBody(HttpGet(port, "/api/pose?robot=robotleft&q=0,0,0,0,0,0")));
  EXPECT_EQ(pose["links"].size(), 8u);
  const std::string short_q = HttpGet(port, "/api/pose?robot=robotleft&q=1,2");
  EXPECT_EQ(HttpStatus(short_q), 400);
  EXPECT_NE(HttpBody(short_q).find("expected 6"), std::string::npos);
  EXPECT_EQ(HttpStatus(HttpGet(port, "/api/pose?robot=nobody&q=0")), 400);
  EXPECT_EQ(HttpStatus(HttpGet(port, "/api/step?node=abc")), 400);
  EXPECT_EQ(HttpStatus(HttpGet(port, "/api/step?node=0")), 404);  // no plan
  EXPECT_EQ(HttpStatus(HttpGet(port, "/../README.md")), 403);
  EXPECT_EQ(HttpStatus(HttpGet(port, "/three/../package.json")), 403);
  EXPECT_EQ(
      HttpStatus(kaboum::testing::HttpExchange(
          port,
          "POST /api/scene HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\nConnection: close\r\n\r\n")),
      405);

  const int status = view.Stop(SIGTERM, 10s);
  ASSERT_TRUE(WIFEXITED(status)) << status;
  EXPECT_EQ(WEXITSTATUS(status), ToInt(ExitCode::kSuccess));
}

TEST(ViewCli, RefusesANonLoopbackHostWithoutTheFlag) {
  kaboum::testing::TempDir dir;
  ChildProcess view({Kaboum(), "view", Bartender(), "--host", "0.0.0.0", "--no-plan"}, {},
                    (dir.path() / "view.log").string());
  const auto status = view.Wait(60s);
  ASSERT_TRUE(status && WIFEXITED(*status));
  EXPECT_EQ(WEXITSTATUS(*status), ToInt(ExitCode::kBadInput));
  EXPECT_NE(ReadFile(view.log_path()).find("allow-remote"), std::string::npos);
}

}  // namespace
}  // namespace kaboum::client
