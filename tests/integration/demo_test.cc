// `kaboum demo DIR` as a user runs it: the CLI process starts its own kaboumd and
// kaboum-exec on a private loopback domain, submits the folder's task and ends when the
// daemon has verified the goal in the executed world.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include "harness.h"
#include "kaboum/client/client.h"
#include "kaboum/common/exit_code.h"
#include "kaboum/testing/data.h"
#include "kaboum/testing/doc_scenario.h"

namespace kaboum::client {
namespace {

using namespace std::chrono_literals;

// The tutorial's scenario of docs/own_robot.md (built from the text's own snippets, the
// generated robots only: no shared data), run with `kaboum demo DIR`, exits 0 with the goal
// verified by kaboumd.
TEST(DemoCommand, TutorialScenarioFolderEndsWithTheGoalVerified) {
  kaboum::testing::TempDir dir("kaboum-demo-dir");
  const auto cell = kaboum::testing::WriteOwnRobotScenario(dir.path() / "tutorial");
  const auto log = dir.path() / "demo.log";
  ChildProcess p({(kaboum::testing::BinaryDir() / "client/kaboum").string(), "demo", cell.string(),
                  "--time-scale", "0", "--timeout", "60"},
                 {}, log.string());
  const auto status = p.Wait(90s);
  const std::string out = ReadFile(log.string());
  ASSERT_TRUE(status.has_value()) << out;
  ASSERT_TRUE(WIFEXITED(*status)) << out;
  EXPECT_EQ(WEXITSTATUS(*status), ToInt(ExitCode::kSuccess)) << out;
  EXPECT_NE(out.find("succeeded"), std::string::npos) << out;
  EXPECT_NE(out.find("goal verified"), std::string::npos) << out;
  EXPECT_NE(out.find("demo: success"), std::string::npos) << out;
}

}  // namespace
}  // namespace kaboum::client
