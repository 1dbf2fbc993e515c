// The exit codes of docs/cli.md (kaboum::ExitCode) as `kaboum` returns them for each outcome
// it can reach without a daemon, and the mapping from a request's verdict and reason, from a
// planning outcome and from an exception to its code.
#include "kaboum/common/exit_code.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

#include "cli_test_util.h"
#include "kaboum/client/cli.h"
#include "kaboum/client/client.h"
#include "kaboum/protocol/messages.h"
#include "kaboum/testing/data.h"

namespace kaboum::client {
namespace {

using kaboum::client::testing::RunKaboum;

std::string Write(const kaboum::testing::TempDir& dir, const std::string& name,
                  const std::string& text) {
  const auto path = dir.path() / name;
  std::ofstream(path) << text;
  return path.string();
}

// The values are part of the interface: scripts compare them.
TEST(ExitCode, ValuesAndNamesAreStable) {
  EXPECT_EQ(ToInt(ExitCode::kSuccess), 0);
  EXPECT_EQ(ToInt(ExitCode::kFailed), 1);
  EXPECT_EQ(ToInt(ExitCode::kBadInput), 2);
  EXPECT_EQ(ToInt(ExitCode::kUnsolvable), 3);
  EXPECT_EQ(ToInt(ExitCode::kLimitReached), 4);
  EXPECT_EQ(ToInt(ExitCode::kCancelled), 5);
  EXPECT_EQ(ToInt(ExitCode::kUnreachable), 6);
  EXPECT_EQ(ToInt(ExitCode::kResourceExhausted), 7);
  EXPECT_EQ(ToInt(ExitCode::kInternalError), 8);
  EXPECT_EQ(ToString(ExitCode::kUnsolvable), "unsolvable");
  EXPECT_EQ(ToString(ExitCode::kResourceExhausted), "resource_exhausted");
}

// Exceptions that reach a binary's edge map to their kind of failure.
TEST(ExitCode, ExceptionsMapToTheirKind) {
  EXPECT_EQ(ExitCodeForException(InvalidArgument("x")), ExitCode::kBadInput);
  EXPECT_EQ(ExitCodeForException(IoError("x")), ExitCode::kBadInput);
  EXPECT_EQ(ExitCodeForException(ParseError({"f", 1, 2}, "x")), ExitCode::kBadInput);
  EXPECT_EQ(ExitCodeForException(LimitExceeded("x")), ExitCode::kLimitReached);
  EXPECT_EQ(ExitCodeForException(ResourceExhausted("x")), ExitCode::kResourceExhausted);
  EXPECT_EQ(ExitCodeForException(Unreachable("x")), ExitCode::kUnreachable);
  EXPECT_EQ(ExitCodeForException(InternalError("x")), ExitCode::kInternalError);
  EXPECT_EQ(ExitCodeForException(std::bad_alloc()), ExitCode::kInternalError);
}

// A watched request's verdict and reason decide its code; no status at all is "unreachable".
TEST(ExitCode, WatchedRequestVerdicts) {
  using protocol::RequestState;
  namespace reason = protocol::reason;
  const auto code = [](RequestState state, std::string_view why, bool timed_out = false) {
    WatchResult r;
    r.timed_out = timed_out;
    r.final_status.state = state;
    r.final_status.reason = std::string(why);
    if (state != RequestState::kAccepted) r.status_history.push_back(r.final_status);
    return ExitCodeFor(r);
  };
  EXPECT_EQ(code(RequestState::kSucceeded, ""), 0);
  EXPECT_EQ(code(RequestState::kFailed, reason::kNoPlan), 3);
  EXPECT_EQ(code(RequestState::kFailed, reason::kTimeLimit), 4);
  EXPECT_EQ(code(RequestState::kFailed, reason::kExpansionLimit), 4);
  EXPECT_EQ(code(RequestState::kFailed, reason::kMemoryLimit), 4);
  EXPECT_EQ(code(RequestState::kFailed, reason::kExecutionFailed), 1);
  EXPECT_EQ(code(RequestState::kFailed, reason::kExecutorLost), 1);
  EXPECT_EQ(code(RequestState::kFailed, reason::kInternal), 8);
  EXPECT_EQ(code(RequestState::kCancelled, reason::kCancelled), 5);
  EXPECT_EQ(code(RequestState::kRejected, reason::kMalformedDomain), 2);
  EXPECT_EQ(code(RequestState::kRejected, reason::kQueueFull), 4);
  EXPECT_EQ(code(RequestState::kAccepted, "", /*timed_out=*/true), 6);
  EXPECT_EQ(code(RequestState::kPlanning, "", /*timed_out=*/true), 4);
}

// A watch that timed out says what it waited for: no status at all, or the last state and
// phase, how many statuses came and whether the plan did.
TEST(ExitCode, TimedOutWatchSaysWhatItWaitedFor) {
  WatchResult r;
  r.timed_out = true;
  EXPECT_EQ(TimeoutMessage(r, "c", "r1", 600),
            "request c/r1: no status from any kaboumd within 600 s");
  r.final_status.state = protocol::RequestState::kPlanning;
  r.final_status.phase = "planning";
  r.status_history = {r.final_status, r.final_status};
  EXPECT_EQ(
      TimeoutMessage(r, "c", "r1", 2.5),
      "request c/r1: no verdict within 2.5 s; last state planning (phase planning) after 2 status "
      "samples, plan not received");
}

// Offline planning outcomes.
TEST(ExitCode, PlanningOutcomes) {
  EXPECT_EQ(ExitCodeFor(planner::PlanStatus::kSolved), 0);
  EXPECT_EQ(ExitCodeFor(planner::PlanStatus::kUnsolvable), 3);
  EXPECT_EQ(ExitCodeFor(planner::PlanStatus::kLimitReached), 4);
  EXPECT_EQ(ExitCodeFor(planner::PlanStatus::kCancelled), 5);
}

// `kaboum plan` end to end: solved 0, proved unsolvable 3, stopped by its expansion limit 4,
// unreadable or malformed input 2; `kaboum geometry check` of a mesh that is not enclosed 1.
TEST(ExitCode, KaboumReturnsEachOfflineOutcome) {
  kaboum::testing::TempDir dir;
  const std::string domain =
      Write(dir, "d.pddl",
            "(define (domain d) (:requirements :strips) (:predicates (p) (q) (r))\n"
            " (:action make-q :parameters () :precondition (p) :effect (q))\n"
            " (:action make-p :parameters () :precondition (r) :effect (p)))\n");
  const std::string solvable =
      Write(dir, "ok.pddl", "(define (problem ok) (:domain d) (:init (r)) (:goal (q)))\n");
  const std::string unsolvable =
      Write(dir, "no.pddl", "(define (problem no) (:domain d) (:init) (:goal (q)))\n");
  const std::string broken =
      Write(dir, "broken.pddl", "(define (problem b) (:domain d) (:init (r)\n");
  EXPECT_EQ(RunKaboum({"plan", domain, solvable}), 0);
  EXPECT_EQ(RunKaboum({"plan", domain, unsolvable}), 3);
  EXPECT_EQ(RunKaboum({"plan", domain, solvable, "--max-expansions", "1"}), 4);
  EXPECT_EQ(RunKaboum({"plan", domain, broken}), 2);
  EXPECT_EQ(RunKaboum({"plan", "/nonexistent/d.kab", "/nonexistent/p.kab"}), 2);
  EXPECT_EQ(RunKaboum({"no-such-command"}), 2);

  // A unit cube checked against a smaller cube as its "approximation": vertices outside.
  const auto cube = [](double s) {
    std::string t;
    for (int i = 0; i < 8; ++i)
      t += "v " + std::to_string(i & 1 ? s : -s) + " " + std::to_string(i & 2 ? s : -s) + " " +
           std::to_string(i & 4 ? s : -s) + "\n";
    t += "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
    return t;
  };
  const std::string mesh = Write(dir, "cube.obj", cube(1.0));
  const std::string small = Write(dir, "small.obj", cube(0.5));
  EXPECT_EQ(RunKaboum({"geometry", "check", mesh, mesh}), 0);
  EXPECT_EQ(RunKaboum({"geometry", "check", mesh, small}), 1);
}

}  // namespace
}  // namespace kaboum::client
