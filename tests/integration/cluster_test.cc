// Several kaboumd on one DDS domain (docs/deploy.md, Several daemons): three daemons started
// with --cluster share the requests of many clients, each request is planned by exactly one
// of them, and the requests of a daemon killed mid-run are finished by a survivor, which
// reports the takeover in the request's status stream.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "harness.h"
#include "kaboum/client/client.h"
#include "kaboum/testing/data.h"

namespace kaboum::client {
namespace {

using namespace integration;
using nlohmann::json;

constexpr int kDaemons = 3;

// Clients and requests per client: 30 x 10 by default; $KABOUM_CLUSTER_CLIENTS and
// $KABOUM_CLUSTER_REQUESTS change them (tests/bench/cluster_load.sh).
int EnvCount(const char* name, int fallback) {
  const char* v = std::getenv(name);
  const int n = v && *v ? std::atoi(v) : fallback;
  return n > 0 && n <= 1000 ? n : fallback;
}

// One daemon's journal: the requests it accepted, those it finished, and those it gave a
// verdict (finished other than by yielding to another daemon), as "client/request".
struct JournalCounts {
  std::vector<std::string> accepted, finished, verdicts;
};
JournalCounts ReadJournal(const fs::path& path) {
  JournalCounts out;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    const json j = json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.contains("op")) continue;  // a line being written
    const std::string id =
        j.value("client_id", std::string()) + "/" + j.value("request_id", std::string());
    if (j["op"] == "accepted") out.accepted.push_back(id);
    if (j["op"] == "finished") {
      out.finished.push_back(id);
      if (j.value("state", std::string()) == "succeeded") out.verdicts.push_back(id);
    }
  }
  return out;
}

struct Verdict {
  std::string state, source, taken_over_from;
};

// Three daemons (one worker each) and 30 clients of 10 planning-only fact-table requests
// (REMOVE 5). Daemon 0 is killed (SIGKILL) once it has accepted a quarter of the requests,
// finished some and holds others it accepted: every request still ends `succeeded`; per request,
// the daemons' journals hold exactly one verdict (planned once), each daemon accepted at least 20 %
// of the requests first, the requests daemon 0 held unfinished are finished by a survivor (their
// final status names daemon 0 as taken over from), and `kaboum watch` of one of them prints the
// takeover and the verdict.
TEST(Cluster, ThreeDaemonsPlanEachRequestOnceAndTakeOverAKilledOne) {
  const DemoScenario s = Scenario("remove_5");
  SystemSetup setup;
  setup.start_daemon = false;
  System sys(setup);
  std::vector<std::unique_ptr<ChildProcess>> daemons;
  for (int d = 0; d < kDaemons; ++d) {
    const fs::path state = sys.dir() / (std::string("state") + std::to_string(d));
    daemons.push_back(std::make_unique<ChildProcess>(
        std::vector<std::string>{(testing::BinaryDir() / "server/kaboumd").string(), "--cluster",
                                 "--state-dir", state.string(), "--workers", "1",
                                 "--queue-capacity", "2000", "--finished-retention", "2000",
                                 "--journal-compact-bytes", "1000000000", "--log-level", "info"},
        sys.Env(), (sys.dir() / (std::string("kaboumd") + std::to_string(d) + ".log")).string()));
  }
  const auto journal = [&](int d) {
    return sys.dir() / (std::string("state") + std::to_string(d)) / "journal.jsonl";
  };
  const auto logs = [&] {
    std::string out;
    for (int d = 0; d < kDaemons; ++d) {
      out += std::string("--- kaboumd") + std::to_string(d) + "\n" +
             ReadFile((sys.dir() / (std::string("kaboumd") + std::to_string(d) + ".log")).string());
    }
    return out;
  };

  const int clients = EnvCount("KABOUM_CLUSTER_CLIENTS", 30);
  const int per_client = EnvCount("KABOUM_CLUSTER_REQUESTS", 10);
  const int total = clients * per_client;
  const Submission sub = SubmissionFor(s, {{"execute", false}});
  std::vector<std::unique_ptr<Client>> cs;
  for (int c = 0; c < clients; ++c) {
    cs.push_back(std::make_unique<Client>(sys.Options(std::string("c") + std::to_string(c))));
  }
  for (auto& c : cs) ASSERT_TRUE(c->WaitForDaemons(kDaemons, 60s)) << logs();
  // The daemons know each other (heartbeats) before the first claim: wait for their grace.
  std::this_thread::sleep_for(2500ms);

  // Daemon 0 is killed once it accepted a quarter of the requests, finished a few and holds
  // some it has not finished.
  std::atomic<bool> killed{false}, done{false};
  std::set<std::string> held_at_kill;
  std::thread killer([&] {
    const auto deadline = std::chrono::steady_clock::now() + 120s;
    while (!done && std::chrono::steady_clock::now() < deadline) {
      const JournalCounts j = ReadJournal(journal(0));
      const std::set<std::string> finished(j.finished.begin(), j.finished.end());
      std::set<std::string> held;
      for (const auto& id : j.accepted) {
        if (!finished.count(id)) held.insert(id);
      }
      // Late enough that it accepted its share (a quarter of the requests), early enough that
      // it still holds some.
      if (j.finished.size() >= 5 && held.size() >= 3 &&
          static_cast<int>(j.accepted.size()) * 4 >= total) {
        daemons[0]->Stop(SIGKILL, 5s);
        // What it held when it died (it may have finished more since the read above).
        const JournalCounts last = ReadJournal(journal(0));
        held_at_kill.insert(last.accepted.begin(), last.accepted.end());
        for (const auto& id : last.finished) held_at_kill.erase(id);
        killed = true;
        return;
      }
      std::this_thread::sleep_for(2ms);
    }
  });

  std::mutex mu;
  std::map<std::string, Verdict> verdicts;  // "client/request" -> final status
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      Client& client = *cs[static_cast<std::size_t>(c)];
      std::vector<std::string> ids;
      for (int k = 0; k < per_client; ++k) ids.push_back(client.Submit(sub));
      for (const auto& id : ids) {
        const WatchResult w = client.Watch(id, {}, 120s);
        Verdict v;
        v.state = w.final_status.request_id.empty()
                      ? "no status"
                      : std::string(protocol::ToString(w.final_status.state));
        v.source = w.final_status.source;
        const json stats = json::parse(
            w.final_status.stats_json.empty() ? "{}" : w.final_status.stats_json, nullptr, false);
        if (stats.is_object()) v.taken_over_from = stats.value("taken_over_from", std::string());
        std::lock_guard lock(mu);
        verdicts[client.client_id() + "/" + id] = v;
      }
    });
  }
  for (auto& t : threads) t.join();
  done = true;
  killer.join();
  ASSERT_TRUE(killed) << "daemon 0 never held unfinished requests\n" << logs();

  // Every request ends succeeded.
  ASSERT_EQ(static_cast<int>(verdicts.size()), total);
  std::map<std::string, int> by_source;
  for (const auto& [id, v] : verdicts) {
    EXPECT_EQ(v.state, "succeeded") << id << "\n" << logs();
    ++by_source[v.source];
  }
  // Planned exactly once: one verdict per request over the three journals; the first
  // acceptances split the load.
  std::map<std::string, int> finished_count, accepted_count;
  std::vector<int> first_accepts(kDaemons, 0);
  for (int d = 0; d < kDaemons; ++d) {
    const JournalCounts j = ReadJournal(journal(d));
    for (const auto& id : j.verdicts) ++finished_count[id];
    for (const auto& id : j.accepted) {
      if (accepted_count[id]++ == 0) ++first_accepts[static_cast<std::size_t>(d)];
    }
  }
  int planned_once = 0;
  for (const auto& [id, v] : verdicts) {
    EXPECT_EQ(finished_count[id], 1) << id << " has " << finished_count[id] << " verdicts";
    if (finished_count[id] == 1) ++planned_once;
  }
  EXPECT_EQ(planned_once, total);
  for (int d = 0; d < kDaemons; ++d) {
    EXPECT_GE(first_accepts[static_cast<std::size_t>(d)] * 5, total)
        << "daemon " << d << " accepted " << first_accepts[static_cast<std::size_t>(d)] << " of "
        << total;
  }
  // The requests daemon 0 held at its death were finished by a survivor, as takeovers.
  ASSERT_FALSE(held_at_kill.empty());
  std::string taken_over_id;
  for (const auto& id : held_at_kill) {
    ASSERT_TRUE(verdicts.count(id)) << id;
    const Verdict& v = verdicts[id];
    EXPECT_EQ(v.state, "succeeded") << id;
    EXPECT_EQ(v.source.rfind("kaboumd#", 0), 0u) << id;
    EXPECT_FALSE(v.taken_over_from.empty()) << id << " finished by " << v.source;
    EXPECT_NE(v.source, v.taken_over_from) << id;
    if (!v.taken_over_from.empty()) taken_over_id = id;
  }
  ASSERT_FALSE(taken_over_id.empty());
  // `kaboum watch` of a taken-over request shows the takeover and the verdict.
  ChildProcess watch({(testing::BinaryDir() / "client/kaboum").string(), "watch", taken_over_id,
                      "--timeout", "60"},
                     sys.Env(), (sys.dir() / "watch.out").string());
  const auto status = watch.Wait(90s);
  ASSERT_TRUE(status.has_value());
  const std::string out = ReadFile(watch.log_path());
  EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0) << out;
  EXPECT_NE(out.find("taken_over"), std::string::npos) << out;
  EXPECT_NE(out.find("from " + verdicts[taken_over_id].taken_over_from), std::string::npos) << out;
  EXPECT_NE(out.find("succeeded"), std::string::npos) << out;

  RecordProperty("requests", total);
  RecordProperty("taken_over", static_cast<int>(held_at_kill.size()));
  for (int d = 0; d < kDaemons; ++d) {
    RecordProperty(std::string("first_accepts_") + std::to_string(d),
                   first_accepts[static_cast<std::size_t>(d)]);
  }
  std::cout << "cluster: " << total
            << " requests, first accepted by daemon 0/1/2: " << first_accepts[0] << "/"
            << first_accepts[1] << "/" << first_accepts[2] << ", daemon 0 killed holding "
            << held_at_kill.size() << " unfinished, all taken over and succeeded\n";
}

}  // namespace
}  // namespace kaboum::client
