// Many clients on one host (docs/deploy.md, Many clients): clients take no DDS participant
// index, so any number of `kaboum` processes run beside kaboumd and kaboum-exec; each ends
// with a verdict or the daemon's admission refusal, never a failure to start or a hang; and
// a DDS resource that does run out is named, with its limit, the setting that raises it and
// its own exit code (ExitCode::kResourceExhausted).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdlib>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "harness.h"
#include "kaboum/client/client.h"
#include "kaboum/common/exit_code.h"
#include "kaboum/protocol/dds.h"
#include "kaboum/testing/data.h"

namespace kaboum::client {
namespace {

using namespace integration;
using nlohmann::json;

// Concurrent clients: 60 by default (within the CI budget on two cores), more with
// $KABOUM_MANY_CLIENTS (the benchmark, tests/bench/system_load.sh, runs 300).
int ClientCount() {
  const char* n = std::getenv("KABOUM_MANY_CLIENTS");
  const int count = n && *n ? std::atoi(n) : 60;
  return count > 0 && count <= 1000 ? count : 60;
}

int ExitStatus(int wait_status) { return WIFEXITED(wait_status) ? WEXITSTATUS(wait_status) : -1; }

// N concurrent `kaboum submit --no-execute --watch` processes (a fact-table REMOVE 5)
// against kaboumd (one worker, a queue of 4, so bursts are refused) and kaboum-exec: every
// one exits with `succeeded` (0) or `rejected` queue_full naming the queue length (2); none
// fails to join DDS; the daemon accepted exactly the requests that succeeded. The whole run
// is bounded: clients still running after the deadline fail the test and are killed.
TEST(ManyClients, ConcurrentSubmitsSucceedOrAreRejectedQueueFull) {
  const DemoScenario s = Scenario("remove_5");
  SystemSetup setup;
  setup.hidden_world = s.hidden;
  setup.daemon_args = {"--workers", "1", "--queue-capacity", "4", "--log-level", "warn"};
  System sys(setup);
  Client probe(sys.Options());
  ASSERT_TRUE(probe.WaitForDaemon(60s)) << sys.Logs();

  const int n = ClientCount();
  std::vector<std::unique_ptr<ChildProcess>> clients;
  for (int k = 0; k < n; ++k) {
    clients.push_back(std::make_unique<ChildProcess>(
        std::vector<std::string>{(testing::BinaryDir() / "client/kaboum").string(), "submit",
                                 s.domain, s.problem, s.scene, "--no-execute", "--watch", "--json",
                                 "--timeout", "240"},
        sys.Env(), (sys.dir() / ("client" + std::to_string(k) + ".out")).string()));
  }
  const auto deadline = std::chrono::steady_clock::now() + 300s;
  int succeeded = 0, queue_full = 0;
  for (int k = 0; k < n; ++k) {
    ChildProcess& c = *clients[static_cast<std::size_t>(k)];
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    const auto status = c.Wait(std::max(left, std::chrono::milliseconds(0)));
    const std::string out = ReadFile(c.log_path());
    ASSERT_TRUE(status.has_value()) << "client " << k << " still runs at the deadline\n" << out;
    EXPECT_EQ(out.find("participant index"), std::string::npos) << out;
    const auto brace = out.find('{');
    ASSERT_NE(brace, std::string::npos) << "client " << k << " printed no verdict\n" << out;
    const json r = json::parse(out.substr(brace), nullptr, false);
    ASSERT_FALSE(r.is_discarded()) << out;
    if (r["state"] == "succeeded") {
      EXPECT_EQ(ExitStatus(*status), ToInt(ExitCode::kSuccess)) << out;
      ++succeeded;
    } else {
      EXPECT_EQ(r["state"], "rejected") << out;
      EXPECT_EQ(r["reason"], protocol::reason::kQueueFull) << out;
      EXPECT_NE(r["message"].get<std::string>().find("requests waiting (queue_capacity 4)"),
                std::string::npos)
          << out;
      EXPECT_EQ(ExitStatus(*status), ToInt(ExitCode::kLimitReached)) << out;
      ++queue_full;
    }
  }
  EXPECT_EQ(succeeded + queue_full, n);
  EXPECT_GT(succeeded, 0);
  const json stats = json::parse(probe.Command("stats", nullptr, 30s).body_json);
  EXPECT_EQ(stats["accepted"].get<int>(), succeeded) << stats.dump();
  RecordProperty("clients", n);
  RecordProperty("succeeded", succeeded);
  RecordProperty("queue_full", queue_full);
}

// A client submits to a daemon, not to whatever reads the request topic: with another
// participant's request reader and status and plan writers matched (in the client's own
// process, so they match at once) and no kaboumd running yet, Submit waits until a kaboumd's
// request reader and its status and plan writers match, so the request started afterwards
// reaches the daemon and succeeds (a rule that counted matched endpoints would send it to the
// other reader only, and the watch would time out).
TEST(ManyClients, SubmitWaitsForADaemonNotForAnyRequestReader) {
  const DemoScenario s = Scenario("remove_5");
  SystemSetup setup;
  setup.start_daemon = false;
  System sys(setup);
  Client client(sys.Options());
  protocol::Participant other(sys.Dds());
  protocol::Reader<protocol::PlanRequest> other_requests(other);
  protocol::Writer<protocol::PlanStatus> other_statuses(other);
  protocol::Writer<protocol::PlanResult> other_results(other);
  WatchResult watched;
  std::thread submitter([&] {
    const std::string id = client.Submit(SubmissionFor(s, {{"execute", false}}));
    watched = client.Watch(id, {}, 120s);
  });
  // The other endpoints match the client's before any daemon exists.
  ASSERT_TRUE(other_requests.WaitForWriters(1, 60s));
  ASSERT_TRUE(other_statuses.WaitForReaders(1, 60s));
  ASSERT_TRUE(other_results.WaitForReaders(1, 60s));
  sys.StartDaemon();
  submitter.join();
  ASSERT_FALSE(watched.timed_out) << sys.Logs();
  EXPECT_EQ(watched.final_status.state, protocol::RequestState::kSucceeded) << sys.Logs();
}

// A client with too few free file descriptors for Cyclone's sockets stops before Cyclone
// would crash, exits with kResourceExhausted and names the resource, its limit and the setting.
TEST(ManyClients, OutOfFileDescriptorsIsNamedWithItsOwnExitCode) {
  System sys;
  ChildProcess c({"/bin/sh", "-c", "ulimit -n 7 && exec \"$0\" list --timeout 5",
                  (testing::BinaryDir() / "client/kaboum").string()},
                 sys.Env(), (sys.dir() / "client.out").string());
  const auto status = c.Wait(60s);
  ASSERT_TRUE(status.has_value());
  const std::string out = ReadFile(c.log_path());
  EXPECT_EQ(ExitStatus(*status), ToInt(ExitCode::kResourceExhausted)) << out;
  EXPECT_NE(out.find("out of file descriptors"), std::string::npos) << out;
  EXPECT_NE(out.find("RLIMIT_NOFILE 7"), std::string::npos) << out;
  EXPECT_NE(out.find("ulimit -n"), std::string::npos) << out;
}

// Services take participant indices, clients none: with a configuration of one service
// index, a second kaboumd exits with kResourceExhausted naming the participant indices, their
// limit and Discovery/MaxAutoParticipantIndex, while clients still reach the first one.
TEST(ManyClients, ServiceBeyondTheParticipantIndicesIsNamedClientsAreNotLimited) {
  SystemSetup setup;
  const std::string one_index =
      protocol::LoopbackXml(setup.isolation.tag, protocol::DdsRole::kService, 1);
  setup.daemon_env = {"KABOUM_DDS_XML=" + one_index};
  System sys(setup);
  Client client(sys.Options());
  ASSERT_TRUE(client.WaitForDaemon(60s)) << sys.Logs();
  ChildProcess second({(testing::BinaryDir() / "server/kaboumd").string(), "--state-dir",
                       (sys.dir() / "second-state").string()},
                      MergeEnv(sys.Env(), {"KABOUM_DDS_XML=" + one_index}),
                      (sys.dir() / "second.log").string());
  const auto status = second.Wait(60s);
  ASSERT_TRUE(status.has_value()) << "a second kaboumd runs without a participant index";
  const std::string log = ReadFile(second.log_path());
  EXPECT_EQ(ExitStatus(*status), ToInt(ExitCode::kResourceExhausted)) << log;
  EXPECT_NE(log.find("out of DDS participant indices: 1 per host and domain"), std::string::npos)
      << log;
  EXPECT_NE(log.find("Discovery/MaxAutoParticipantIndex"), std::string::npos) << log;
  // Clients (the test's own and three `kaboum list` processes) take no index.
  std::vector<std::unique_ptr<ChildProcess>> lists;
  for (int k = 0; k < 3; ++k) {
    lists.push_back(std::make_unique<ChildProcess>(
        std::vector<std::string>{(testing::BinaryDir() / "client/kaboum").string(), "list",
                                 "--timeout", "60"},
        sys.Env(), (sys.dir() / ("list" + std::to_string(k) + ".out")).string()));
  }
  for (auto& l : lists) {
    const auto done = l->Wait(90s);
    ASSERT_TRUE(done.has_value());
    EXPECT_EQ(ExitStatus(*done), 0) << ReadFile(l->log_path());
  }
  EXPECT_TRUE(client.Command("stats", nullptr, 30s).ok);
}

}  // namespace
}  // namespace kaboum::client
