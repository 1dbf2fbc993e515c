// Security negative tests on the secure profile: a test PKI made by
// deploy/security/make-test-pki.sh in the test's temp folder; kaboumd and kaboum-exec run
// with their own identities (CYCLONEDDS_URI = their role's Cyclone XML); the test's own
// client uses the legitimate client identity. Every other participant is a separate
// kaboum_security_probe process (Cyclone allows one configuration per domain and process),
// so a refused identity is refused exactly as a rogue program on the robot's network would be.
//
// "Refused" is observed, never assumed:
//  - the daemon's "list" (asked by the legitimate client) never holds the refused client's
//    request, while a control probe with the legitimate identity, run at the same time with
//    the same bounded wait, gets its request listed;
//  - a refused reader receives no sample within the wait (and matches no writer), while the
//    control probe's readers receive the durable status and plan samples;
//  - for a client whose permissions lack a topic, creating that writer/reader fails with
//    DDS_RETCODE_NOT_ALLOWED_BY_SECURITY.
// The tests skip (with the reason) when openssl or Cyclone's security plugins are missing.
#include <dds/dds.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "harness.h"
#include "kaboum/client/client.h"
#include "kaboum/protocol/dds.h"
#include "kaboum/protocol/topics.h"
#include "kaboum/testing/data.h"

namespace kaboum::client {
namespace {

using namespace integration;
using nlohmann::json;
using protocol::RequestState;
namespace topic = protocol::topic;

// Where Debian's libddsc0 keeps the DDS Security plugins (same default as the PKI script).
std::string PluginDir() {
  const char* env = std::getenv("KABOUM_DDS_SECURITY_PLUGIN_DIR");
  return env && *env ? env : "/usr/lib/x86_64-linux-gnu/libddsc0debian";
}

// Why the secure profile cannot run here; empty if it can.
std::string MissingPrerequisite() {
  if (FindSibling("openssl").empty())
    return "openssl not found on PATH (deploy/setup.sh installs it)";
  for (const char* lib :
       {"libdds_security_auth.so", "libdds_security_ac.so", "libdds_security_crypto.so"}) {
    if (!fs::exists(fs::path(PluginDir()) / lib)) {
      return std::string("Cyclone DDS security plugin ") + lib + " not found in " + PluginDir() +
             " (Debian package libddsc0debian; or set KABOUM_DDS_SECURITY_PLUGIN_DIR)";
    }
  }
  return "";
}

// Exit status of a finished child (-1 if it did not exit normally).
int ExitCode(int wait_status) { return WIFEXITED(wait_status) ? WEXITSTATUS(wait_status) : -1; }

// The daemon's and executor's timeouts under a loaded CI machine.
constexpr auto kWatchTimeout = 90s;
// How long each probe listens (and its writer waits for a match): the bound of "never".
constexpr int kProbeListenMs = 6000;

class SecureProfile : public ::testing::Test {
 protected:
  void SetUp() override {
    if (const std::string why = MissingPrerequisite(); !why.empty()) GTEST_SKIP() << why;
    // The refused handshakes are logged by Cyclone as errors (on stderr) in this process
    // too; they are the expected outcome here, and the daemon's log keeps them.
    log_mask_ = dds_get_log_mask();
    dds_set_log_mask(DDS_LC_FATAL);
    const Isolation iso = NewIsolation();
    pki_ = pki_dir_.path() / "pki";
    ChildProcess pki(
        {"/bin/bash", (testing::SourceDir() / "deploy/security/make-test-pki.sh").string(),
         pki_.string(), std::to_string(iso.domain_id), iso.tag},
        {}, (pki_dir_.path() / "make-test-pki.log").string());
    const int status = pki.Stop(0, 120s);  // signal 0: only waits for the script to finish
    ASSERT_EQ(ExitCode(status), 0) << ReadFile((pki_dir_.path() / "make-test-pki.log").string());

    SystemSetup setup;
    setup.isolation = iso;
    setup.hidden_world = Scenario("remove_5").hidden;
    setup.daemon_args = daemon_args_;
    setup.daemon_env = {"CYCLONEDDS_URI=" + Uri("daemon")};
    setup.executor_env = {"CYCLONEDDS_URI=" + Uri("executor")};
    setup.client_xml = Uri("client");  // Cyclone takes a file URI where it takes XML
    sys_ = std::make_unique<System>(std::move(setup));
    client_ = std::make_unique<Client>(sys_->Options("legit"));
    ASSERT_TRUE(client_->WaitForDaemon(60s)) << sys_->Logs();
  }

  void TearDown() override {
    client_.reset();
    sys_.reset();
    if (log_mask_) dds_set_log_mask(*log_mask_);
  }

  std::string Uri(const std::string& role) const {
    return "file://" + (pki_ / role / "cyclonedds.xml").string();
  }

  // Plans and executes REMOVE 5 as the legitimate client; afterwards the durable status and
  // plan topics hold samples that a reader could see.
  WatchResult RunLegitimateTask() {
    const std::string id = client_->Submit(SubmissionFor(Scenario("remove_5")));
    return client_->Watch(id, {}, kWatchTimeout);
  }

  // Starts a probe as `role` ("" = no security configuration at all).
  std::unique_ptr<ChildProcess> StartProbe(const std::string& role, const std::string& client_id,
                                           const std::vector<std::string>& args) {
    std::vector<std::string> argv = {
        (testing::BinaryDir() / "tests/kaboum_security_probe").string(),
        "--client-id",
        client_id,
        "--listen-ms",
        std::to_string(kProbeListenMs),
        "--out",
        (pki_dir_.path() / (client_id + ".json")).string()};
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<std::string> env = sys_->Env();
    env.push_back("CYCLONEDDS_URI=" + (role.empty() ? std::string() : Uri(role)));
    return std::make_unique<ChildProcess>(argv, env,
                                          (pki_dir_.path() / (client_id + ".log")).string());
  }
  // Waits for a probe to finish and returns its report.
  json FinishProbe(ChildProcess& probe, const std::string& client_id) {
    const int status = probe.Stop(0, std::chrono::milliseconds(kProbeListenMs) + 60s);
    EXPECT_EQ(ExitCode(status), 0) << ReadFile(probe.log_path());
    const fs::path out = pki_dir_.path() / (client_id + ".json");
    if (!fs::exists(out)) return json::object();
    return json::parse(ReadFile(out.string()));
  }

  // Request ids the daemon holds for `client_id` (its "list" command).
  std::vector<std::string> DaemonRequestsOf(const std::string& client_id) {
    const auto reply = client_->Command("list", nullptr, 30s);
    EXPECT_TRUE(reply.ok) << reply.message;
    std::vector<std::string> ids;
    for (const auto& e : json::parse(reply.body_json)) {
      if (e["client_id"] == client_id) ids.push_back(e["request_id"]);
    }
    return ids;
  }

  // Runs the refused probe and a control probe with the legitimate identity at the same
  // time (same arguments, same bounded wait); checks the control got through.
  json RunAgainstControl(const std::string& role, const std::string& client_id,
                         const std::vector<std::string>& args) {
    auto control = StartProbe("client", "control", args);
    auto probe = StartProbe(role, client_id, args);
    json c = FinishProbe(*control, "control");
    json p = FinishProbe(*probe, client_id);
    // The control: authenticated and permitted, it submits and reads.
    EXPECT_EQ(c["writers"][topic::kPlanRequest]["matched"], 1) << c.dump(2);
    EXPECT_EQ(c["replies_for_me"], 1) << c.dump(2);
    for (const char* t : {topic::kPlanStatus, topic::kPlanResult}) {
      EXPECT_EQ(c["readers"][t]["ok"], true) << c.dump(2);
      EXPECT_GE(c["readers"][t]["samples"], 1) << t << "\n" << c.dump(2);
    }
    const WatchResult r = client_->Watch("probe-req", {}, kWatchTimeout, "control");
    EXPECT_FALSE(r.timed_out) << sys_->Logs();
    EXPECT_EQ(DaemonRequestsOf("control"), std::vector<std::string>{"probe-req"});
    return p;
  }

  // A refused participant: its writer/readers exist locally but nothing matches them,
  // no sample reaches them, and the daemon never saw its request.
  void ExpectIsolated(json p, const std::string& client_id) {
    ASSERT_EQ(p["participant"]["ok"], true) << p.dump(2);
    EXPECT_EQ(p["writers"][topic::kPlanRequest]["matched"], 0) << p.dump(2);
    for (const char* t : {topic::kPlanStatus, topic::kPlanResult, topic::kPlanBranch,
                          topic::kExecutionStatus, topic::kReply}) {
      EXPECT_EQ(p["readers"][t]["samples"], 0) << t << "\n" << p.dump(2);
      EXPECT_EQ(p["readers"][t]["matched"], 0) << t << "\n" << p.dump(2);
    }
    EXPECT_EQ(p["replies_for_me"], 0) << p.dump(2);
    EXPECT_TRUE(DaemonRequestsOf(client_id).empty());
  }

  const std::vector<std::string> kAllTopics = {
      "--submit", "probe-req",        "--command", "stats",
      "--read",   topic::kPlanStatus, "--read",    topic::kPlanResult,
      "--read",   topic::kPlanBranch, "--read",    topic::kExecutionStatus,
      "--read",   topic::kReply};

  // The first daemon's arguments (a subclass sets them before SetUp).
  std::vector<std::string> daemon_args_;
  std::optional<std::uint32_t> log_mask_;
  testing::TempDir pki_dir_{"kaboum-sec"};
  fs::path pki_;
  std::unique_ptr<System> sys_;
  std::unique_ptr<Client> client_;
};

// The legitimate client, with the daemon and executor on their own identities, submits,
// follows the status, gets the plan and sees it executed; its commands are answered.
TEST_F(SecureProfile, LegitimateClientSubmitsReadsStatusAndPlans) {
  const WatchResult r = RunLegitimateTask();
  ASSERT_FALSE(r.timed_out) << sys_->Logs();
  ASSERT_EQ(r.final_status.state, RequestState::kSucceeded)
      << r.final_status.reason << ": " << r.final_status.message << "\n"
      << sys_->Logs();
  ASSERT_TRUE(r.result.has_value());
  EXPECT_TRUE(r.result->found);
  ASSERT_TRUE(r.steps.count("__end__"));  // the executor ran it (its identity works)
  EXPECT_EQ(r.steps.at("__end__").state, protocol::StepState::kSucceeded);
  const auto stats = json::parse(client_->Command("stats", nullptr, 30s).body_json);
  EXPECT_EQ(stats["accepted"], 1);
  EXPECT_EQ(stats["succeeded"], 1);
}

// A client whose certificate comes from another CA (same subject name, valid permissions)
// is refused: it cannot submit, and reads no plan, status, branch or reply.
TEST_F(SecureProfile, ClientFromAnotherCaIsRefused) {
  ASSERT_EQ(RunLegitimateTask().final_status.state, RequestState::kSucceeded) << sys_->Logs();
  json p = RunAgainstControl("rogue", "rogue", kAllTopics);
  ExpectIsolated(p, "rogue");
}

// A participant without any security configuration is refused the same way.
TEST_F(SecureProfile, NonSecureParticipantIsRefused) {
  ASSERT_EQ(RunLegitimateTask().final_status.state, RequestState::kSucceeded) << sys_->Logs();
  json p = RunAgainstControl("", "plain", kAllTopics);
  ExpectIsolated(p, "plain");
}

// A client whose permissions lack the request topic (it may only send commands and read
// replies) cannot create a request writer nor status/plan readers
// (NOT_ALLOWED_BY_SECURITY); its permitted command is answered, so it is authenticated.
TEST_F(SecureProfile, ClientWithoutRequestPermissionCannotSubmitOrRead) {
  ASSERT_EQ(RunLegitimateTask().final_status.state, RequestState::kSucceeded) << sys_->Logs();
  json p = RunAgainstControl("client-noreq", "noreq", kAllTopics);
  ASSERT_EQ(p["participant"]["ok"], true) << p.dump(2);
  EXPECT_EQ(p["writers"][topic::kPlanRequest]["ok"], false) << p.dump(2);
  EXPECT_EQ(p["writers"][topic::kPlanRequest]["rc"], DDS_RETCODE_NOT_ALLOWED_BY_SECURITY)
      << p.dump(2);
  EXPECT_EQ(p["submitted"], false);
  for (const char* t :
       {topic::kPlanStatus, topic::kPlanResult, topic::kPlanBranch, topic::kExecutionStatus}) {
    EXPECT_EQ(p["readers"][t]["ok"], false) << t << "\n" << p.dump(2);
    EXPECT_EQ(p["readers"][t]["rc"], DDS_RETCODE_NOT_ALLOWED_BY_SECURITY) << t << "\n" << p.dump(2);
  }
  // What it is permitted works: the command reaches the daemon and the reply comes back.
  EXPECT_EQ(p["writers"][topic::kCommand]["ok"], true) << p.dump(2);
  EXPECT_EQ(p["readers"][topic::kReply]["ok"], true) << p.dump(2);
  EXPECT_EQ(p["replies_for_me"], 1) << p.dump(2);
  EXPECT_TRUE(DaemonRequestsOf("noreq").empty());
}

// Two daemons on the secure profile, both with the daemon's identity, on one domain and one
// scene cache folder: both are authenticated and permitted (each answers the legitimate
// client's commands), a scene uploaded once reaches both, and only one of them preprocesses
// it (the other loads it from the shared folder).
TEST_F(SecureProfile, TwoDaemonsAnswerAndShareTheSceneCache) {
  SystemSetup second;
  second.isolation = sys_->isolation();
  second.daemon_env = {"CYCLONEDDS_URI=" + Uri("daemon")};
  // The first daemon's cache is its state folder's scenes/ (no --cache-dir).
  second.daemon_args = {"--cache-dir", (sys_->dir() / "state").string()};
  System b(second);
  // The test's own participant (the client identity) addresses every daemon: one command,
  // one reply per daemon (replies are keyed by the daemon's source).
  protocol::Participant participant(sys_->Dds());
  protocol::Writer<protocol::Command> commands(participant);
  protocol::Reader<protocol::Reply> replies(participant);
  ASSERT_TRUE(commands.WaitForReaders(2, 60s)) << sys_->Logs() << b.Logs();
  ASSERT_TRUE(replies.WaitForWriters(2, 60s)) << sys_->Logs() << b.Logs();
  int sent = 0;
  auto ask_both = [&](const std::string& verb, const json& args) {
    const std::string id = "both-" + std::to_string(++sent);
    commands.Write({"legit-both", id, verb, args.dump()});
    std::map<std::string, protocol::Reply> by_daemon;
    const auto deadline = std::chrono::steady_clock::now() + kWatchTimeout;
    while (by_daemon.size() < 2 && std::chrono::steady_clock::now() < deadline) {
      for (auto& r : replies.Take()) {
        if (r.client_id == "legit-both" && r.command_id == id) by_daemon[r.source] = r;
      }
      replies.WaitForData(200ms);
    }
    EXPECT_EQ(by_daemon.size(), 2u) << verb << "\n" << sys_->Logs() << b.Logs();
    return by_daemon;
  };
  // The scene's chunks are durable: both daemons get them from one upload.
  const std::string hash = client_->PutScene(ReadFile(Scenario("remove_5").scene), kWatchTimeout);
  for (const auto& [source, reply] : ask_both("scene.put", {{"hash", hash}})) {
    EXPECT_TRUE(reply.ok) << source << ": " << reply.message;
  }
  int preprocessed = 0, shared = 0;
  for (const auto& [source, reply] : ask_both("stats", json::object())) {
    const json stats = json::parse(reply.body_json);
    preprocessed += stats["scenes_preprocessed"].get<int>();
    shared += stats["scene_shared_hits"].get<int>();
  }
  EXPECT_EQ(preprocessed, 1) << sys_->Logs() << b.Logs();
  EXPECT_EQ(shared, 1) << sys_->Logs() << b.Logs();
}

// The secure profile with several `kaboumd --cluster` (docs/deploy.md, Several daemons).
class SecureCluster : public SecureProfile {
 protected:
  SecureCluster() { daemon_args_ = {"--cluster", "--workers", "1"}; }
};

// One daemon's journal: request -> how many verdicts it wrote, and the requests it accepted.
struct SecureJournal {
  std::map<std::string, int> verdicts;
  std::set<std::string> accepted;
};
SecureJournal ReadSecureJournal(const fs::path& path) {
  SecureJournal out;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    const json j = json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.contains("op")) continue;  // a line being written
    const std::string id = j.value("request_id", std::string());
    if (j["op"] == "accepted") out.accepted.insert(id);
    // A request yielded to the other daemon is journaled finished "cancelled": no verdict.
    if (j["op"] == "finished" && j.value("state", std::string()) != "cancelled") ++out.verdicts[id];
  }
  return out;
}

// Two `kaboumd --cluster` with the daemon identity on one secure domain: they hear each
// other on kaboum/claim and each of ten requests is planned by exactly one of them (one
// verdict over both journals); the daemon that accepted a slow request is killed (SIGKILL)
// while it plans it, and the survivor takes it over (its final status names the lost daemon
// and the status stream has the `taken_over` phase) and gives the verdict.
TEST_F(SecureCluster, TwoClusterDaemonsPlanOnceAndTakeOverAKilledOne) {
  SystemSetup second;
  second.isolation = sys_->isolation();
  second.daemon_env = {"CYCLONEDDS_URI=" + Uri("daemon")};
  second.daemon_args = {"--cluster", "--workers", "1"};
  System b(second);
  ASSERT_TRUE(client_->WaitForDaemons(2, 60s)) << sys_->Logs() << b.Logs();
  const std::vector<fs::path> journals = {sys_->dir() / "state" / "journal.jsonl",
                                          b.dir() / "state" / "journal.jsonl"};
  const auto logs = [&] { return sys_->Logs() + b.Logs(); };

  std::vector<std::string> fast;
  for (int k = 0; k < 10; ++k) {
    fast.push_back(client_->Submit(SubmissionFor(Scenario("remove_5"), {{"execute", false}})));
  }
  for (const auto& id : fast) {
    const WatchResult r = client_->Watch(id, {}, kWatchTimeout);
    ASSERT_FALSE(r.timed_out) << id << "\n" << logs();
    EXPECT_EQ(r.final_status.state, RequestState::kSucceeded) << id << "\n" << logs();
  }
  std::map<std::string, int> verdicts;
  for (const auto& path : journals) {
    for (const auto& [id, n] : ReadSecureJournal(path).verdicts) verdicts[id] += n;
  }
  for (const auto& id : fast) EXPECT_EQ(verdicts[id], 1) << id << "\n" << logs();

  // A request that plans until its 2 s time limit; its owner is killed while it plans.
  const std::string slow = client_->Submit(
      SlowSubmission({{"search", "bfs"}, {"execute", false}, {"time_limit_s", 2.0}}));
  int owner = -1;
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (owner < 0 && std::chrono::steady_clock::now() < deadline) {
    for (int d = 0; d < 2; ++d) {
      if (ReadSecureJournal(journals[static_cast<std::size_t>(d)]).accepted.count(slow)) owner = d;
    }
    if (owner < 0) client_->Watch(slow, {}, 10ms);  // lets samples arrive; returns at timeout
  }
  ASSERT_GE(owner, 0) << "no daemon accepted " << slow << "\n" << logs();
  (owner == 0 ? *sys_ : b).StopDaemon(SIGKILL);
  const WatchResult r = client_->Watch(slow, {}, kWatchTimeout);
  ASSERT_FALSE(r.timed_out) << logs();
  EXPECT_EQ(r.final_status.reason, protocol::reason::kTimeLimit) << logs();
  const json stats = json::parse(r.final_status.stats_json, nullptr, false);
  ASSERT_TRUE(stats.is_object()) << r.final_status.stats_json;
  EXPECT_FALSE(stats.value("taken_over_from", std::string()).empty()) << stats.dump();
  EXPECT_NE(stats.value("taken_over_from", std::string()), r.final_status.source);
  // The `taken_over` phase is one status sample among the survivor's next ones (planning,
  // the verdict) on a keep-last status instance, so a watcher may or may not see it; the
  // final status naming the lost daemon is what every watcher gets.
  // The survivor's journal holds the verdict.
  EXPECT_EQ(ReadSecureJournal(journals[static_cast<std::size_t>(1 - owner)]).verdicts[slow], 1)
      << logs();
}

}  // namespace
}  // namespace kaboum::client
