// The documented exit codes (docs/cli.md, kaboum::ExitCode) as each binary returns them when
// run as a process: usage errors and unreadable configuration of kaboumd and kaboum-exec, the
// `kaboum` client's verdicts against a real daemon (solved, proved unsolvable, cancelled by
// `kaboum cancel`) and without one (unreachable), its offline outcomes (solved, a failed
// check, bad input, unsolvable, a limit), too few file descriptors for DDS and an internal
// error of each binary (the KABOUM_TEST_INTERNAL_ERROR hook throws the exception a bug would).
#include "kaboum/common/exit_code.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <fstream>
#include <thread>

#include "harness.h"
#include "kaboum/client/client.h"
#include "kaboum/testing/data.h"

namespace kaboum::client {
namespace {

using namespace integration;
using namespace std::chrono_literals;

// The exit code in a waitpid status (128 + the signal if a signal ended it).
int CodeOf(int status) { return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status); }

// Runs argv to completion with `env`; returns its exit code (-1 if it had to be killed).
int ExitOf(const std::vector<std::string>& argv, const std::vector<std::string>& env,
           const kaboum::testing::TempDir& dir, std::string* log_text = nullptr) {
  static int n = 0;
  const auto log = dir.path() / ("run-" + std::to_string(n++) + ".log");
  ChildProcess p(argv, env, log.string());
  const auto status = p.Wait(60s);
  if (log_text) *log_text = ReadFile(log.string());
  if (!status) {
    p.Stop(SIGKILL, 1s);
    return -1;
  }
  return CodeOf(*status);
}

std::string Bin(const char* path) { return (kaboum::testing::BinaryDir() / path).string(); }

// kaboumd and kaboum-exec: --help succeeds, an unknown flag or an unreadable file is bad input.
TEST(ExitCodes, DaemonAndExecutorUsageAndBadInput) {
  kaboum::testing::TempDir dir;
  const std::vector<std::string> env;
  for (const char* bin : {"server/kaboumd", "drivers/kaboum-exec"}) {
    SCOPED_TRACE(bin);
    EXPECT_EQ(ExitOf({Bin(bin), "--help"}, env, dir), ToInt(ExitCode::kSuccess));
    EXPECT_EQ(ExitOf({Bin(bin), "--no-such-flag"}, env, dir), ToInt(ExitCode::kBadInput));
    EXPECT_EQ(ExitOf({Bin(bin), "-c", "/nonexistent/config.json"}, env, dir),
              ToInt(ExitCode::kBadInput));
  }
  EXPECT_EQ(
      ExitOf({Bin("drivers/kaboum-exec"), "--hidden-world", "/nonexistent/hidden.json"}, env, dir),
      ToInt(ExitCode::kBadInput));
}

// `kaboum` against a real kaboumd: a solved planning-only request exits 0, a task the planner
// proves unsolvable 3; watching with no daemon on the domain is "unreachable" (6).
TEST(ExitCodes, ClientVerdictsAgainstARealDaemon) {
  kaboum::testing::TempDir dir;
  const std::string domain =
      (kaboum::testing::SourceDir() / "data/domains/force_sensing.kab").string();
  const std::string solvable =
      (kaboum::testing::SourceDir() / "data/domains/force_sensing_2.kab").string();
  const std::string unsolvable = (dir.path() / "no_gripper.kab").string();
  std::ofstream(unsolvable)
      << "problem noGripper for forceSensing\n"
         "  objects: bottle0 : object\n"
         "  init: add(Kf, !isRemoved(bottle0)), add(Kf, !isGrasped(bottle0)), "
         "add(Kf, !emptyGripper)\n"
         "  goal: K(isRemoved(bottle0))\n"
         "end\n";
  const std::string kaboum = Bin("client/kaboum");
  {
    System sys;  // daemon only: planning-only requests
    std::string log;
    EXPECT_EQ(
        ExitOf({kaboum, "submit", domain, solvable, "--no-execute", "--watch", "--timeout", "60"},
               sys.Env(), dir, &log),
        ToInt(ExitCode::kSuccess))
        << log << sys.Logs();
    EXPECT_EQ(
        ExitOf({kaboum, "submit", domain, unsolvable, "--no-execute", "--watch", "--timeout", "60"},
               sys.Env(), dir, &log),
        ToInt(ExitCode::kUnsolvable))
        << log << sys.Logs();
  }
  const Isolation nobody = NewIsolation();
  EXPECT_EQ(ExitOf({kaboum, "watch", "nobody/nothing", "--timeout", "1", "--grace", "0"},
                   {"KABOUM_DDS_DOMAIN=" + std::to_string(nobody.domain_id),
                    "KABOUM_DDS_TAG=" + nobody.tag},
                   dir),
            ToInt(ExitCode::kUnreachable));
}

// `kaboum submit --watch` of a long planning request (breadth-first over 40 objects) that
// `kaboum cancel` cancels while it plans: the cancel command exits 0 (the request ended
// cancelled), the watching submit 5.
TEST(ExitCodes, ClientWatchingACancelledRequest) {
  kaboum::testing::TempDir dir;
  const Submission slow = SlowSubmission({});
  const std::string domain = (dir.path() / "domain.kab").string();
  const std::string problem = (dir.path() / "slow.kab").string();
  const std::string scene = (dir.path() / "scene.json").string();
  std::ofstream(domain) << slow.domain;
  std::ofstream(problem) << slow.problem;
  std::ofstream(scene) << slow.scene_inline;
  const std::string kaboum = Bin("client/kaboum");
  System sys;
  ChildProcess submit({kaboum, "submit", domain, problem, scene, "--search", "bfs", "--no-execute",
                       "--id", "to-cancel", "--watch", "--timeout", "60"},
                      sys.Env(), (dir.path() / "submit.log").string());
  // The submitting process's client id, read from the daemon's list once the request plans.
  Client lister(sys.Options());
  ASSERT_TRUE(lister.WaitForDaemon(20s)) << sys.Logs();
  std::string owner;
  const auto until = std::chrono::steady_clock::now() + 30s;
  while (owner.empty() && std::chrono::steady_clock::now() < until) {
    const auto reply = lister.Command("list", nullptr, 5s);
    if (!reply.body_json.empty())
      for (const auto& r : nlohmann::json::parse(reply.body_json))
        if (r.value("request_id", "") == "to-cancel" && r.value("state", "") == "planning")
          owner = r.value("client_id", "");
    if (owner.empty()) std::this_thread::sleep_for(50ms);
  }
  ASSERT_FALSE(owner.empty()) << ReadFile(submit.log_path()) << sys.Logs();
  std::string log;
  EXPECT_EQ(
      ExitOf({kaboum, "cancel", owner + "/to-cancel", "--reason", "test"}, sys.Env(), dir, &log),
      ToInt(ExitCode::kSuccess))
      << log << sys.Logs();
  const auto status = submit.Wait(30s);
  ASSERT_TRUE(status.has_value()) << ReadFile(submit.log_path()) << sys.Logs();
  EXPECT_EQ(CodeOf(*status), ToInt(ExitCode::kCancelled))
      << ReadFile(submit.log_path()) << sys.Logs();
}

// `kaboum` as a process without a daemon: a solved plan 0, a check that finds a violation 1,
// a usage error or malformed input 2, a proved unsolvable task 3, an expansion limit 4.
TEST(ExitCodes, ClientOfflineOutcomes) {
  kaboum::testing::TempDir dir;
  const auto write = [&](const std::string& name, const std::string& text) {
    std::string path = (dir.path() / name).string();
    std::ofstream(path) << text;
    return path;
  };
  const std::string domain =
      write("d.pddl",
            "(define (domain d) (:requirements :strips) (:predicates (p) (q) (r))\n"
            " (:action make-q :parameters () :precondition (p) :effect (q))\n"
            " (:action make-p :parameters () :precondition (r) :effect (p)))\n");
  const std::string solvable =
      write("ok.pddl", "(define (problem ok) (:domain d) (:init (r)) (:goal (q)))\n");
  const std::string unsolvable =
      write("no.pddl", "(define (problem no) (:domain d) (:init) (:goal (q)))\n");
  const std::string broken = write("broken.pddl", "(define (problem b) (:domain d) (:init (r)\n");
  // A cube of half-size s, and a smaller one that does not enclose the larger.
  const auto cube = [](double s) {
    std::string t;
    for (int i = 0; i < 8; ++i)
      t += "v " + std::to_string(i & 1 ? s : -s) + " " + std::to_string(i & 2 ? s : -s) + " " +
           std::to_string(i & 4 ? s : -s) + "\n";
    return t + "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
  };
  const std::string mesh = write("cube.obj", cube(1.0));
  const std::string small = write("small.obj", cube(0.5));
  const std::string kaboum = Bin("client/kaboum");
  const std::vector<std::string> env;
  const std::vector<std::pair<std::vector<std::string>, ExitCode>> runs = {
      {{kaboum, "plan", domain, solvable}, ExitCode::kSuccess},
      {{kaboum, "geometry", "check", mesh, small}, ExitCode::kFailed},
      {{kaboum, "--no-such-flag"}, ExitCode::kBadInput},
      {{kaboum, "plan", domain, broken}, ExitCode::kBadInput},
      {{kaboum, "plan", domain, unsolvable}, ExitCode::kUnsolvable},
      {{kaboum, "plan", domain, solvable, "--max-expansions", "1"}, ExitCode::kLimitReached},
  };
  for (const auto& [argv, code] : runs) {
    std::string log;
    EXPECT_EQ(ExitOf(argv, env, dir, &log), ToInt(code)) << argv[1] << " " << argv.back() << "\n"
                                                         << log;
  }
}

// With too few free file descriptors for a DDS domain, each binary stops before Cyclone
// would fail and exits with resource_exhausted (7), naming the resource and the setting.
TEST(ExitCodes, OutOfFileDescriptorsOfEachBinary) {
  kaboum::testing::TempDir dir;
  const Isolation alone = NewIsolation();
  const std::vector<std::string> env = {"KABOUM_DDS_DOMAIN=" + std::to_string(alone.domain_id),
                                        "KABOUM_DDS_TAG=" + alone.tag};
  const std::vector<std::vector<std::string>> runs = {
      {Bin("client/kaboum"), "list", "--timeout", "5"},
      {Bin("server/kaboumd"), "--state-dir", (dir.path() / "state").string()},
      {Bin("drivers/kaboum-exec")},
  };
  for (const auto& argv : runs) {
    SCOPED_TRACE(argv[0]);
    std::vector<std::string> limited = {"/bin/sh", "-c", "ulimit -n 7 && exec \"$@\"", "sh"};
    limited.insert(limited.end(), argv.begin(), argv.end());
    std::string log;
    EXPECT_EQ(ExitOf(limited, env, dir, &log), ToInt(ExitCode::kResourceExhausted)) << log;
    EXPECT_NE(log.find("out of file descriptors"), std::string::npos) << log;
    EXPECT_NE(log.find("ulimit -n"), std::string::npos) << log;
  }
}

// An exception that is not a KABouM error reaching a binary's edge is an internal error (8),
// for all three binaries; the message names the exception.
TEST(ExitCodes, InternalErrorOfEachBinary) {
  kaboum::testing::TempDir dir;
  const std::vector<std::string> env = {"KABOUM_TEST_INTERNAL_ERROR=1"};
  const std::vector<std::vector<std::string>> runs = {
      {Bin("client/kaboum"), "plan", "--help"},
      {Bin("server/kaboumd")},
      {Bin("drivers/kaboum-exec")},
  };
  for (const auto& argv : runs) {
    SCOPED_TRACE(argv[0]);
    std::string log;
    EXPECT_EQ(ExitOf(argv, env, dir, &log), ToInt(ExitCode::kInternalError)) << log;
    EXPECT_NE(log.find("error: KABOUM_TEST_INTERNAL_ERROR is set"), std::string::npos) << log;
  }
}

}  // namespace
}  // namespace kaboum::client
