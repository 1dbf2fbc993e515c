#include "kaboum/server/request_table.h"

#include <gtest/gtest.h>

#include <map>
#include <random>
#include <set>
#include <thread>
#include <vector>

#include "kaboum/protocol/plan_tree.h"
#include "kaboum/server/journal.h"
#include "kaboum/testing/data.h"

namespace kaboum::server {
namespace {

using nlohmann::json;
using protocol::RequestState;
using namespace std::chrono_literals;
namespace reason = protocol::reason;

// Keeps everything the table publishes, as a DDS reader would see it: the last sample of
// each slot, and every status in order.
class RecordingSink final : public RequestSink {
 public:
  void PublishStatus(const protocol::PlanStatus& s) override {
    statuses.push_back(s);
    last[s.slot] = s;
  }
  void PublishResult(protocol::PlanResult r) override { results.push_back(std::move(r)); }
  void PublishBranch(protocol::PlanBranch b) override { branches.push_back(std::move(b)); }
  void Vacate(std::uint32_t slot, std::size_t n) override {
    vacated.emplace_back(slot, n);
    last.erase(slot);
  }
  std::vector<protocol::PlanStatus> statuses;
  std::map<std::uint32_t, protocol::PlanStatus> last;
  std::vector<protocol::PlanResult> results;
  std::vector<protocol::PlanBranch> branches;
  std::vector<std::pair<std::uint32_t, std::size_t>> vacated;
};

protocol::PlanRequest Request(const std::string& id) {
  return {"c", id, "domain d\nend\n", "problem p for d\nend\n", "", "", ""};
}

CheckedRequest Checked(double time_limit_s = 5.0) {
  CheckedRequest check;
  check.time_limit_s = time_limit_s;
  return check;
}

// pick(x); look(x)? [true] goal [false] goal
json Tree() {
  return json::parse(R"J({"id":"a","kind":"action","action":"pick","args":["x"],"next":
    {"id":"s","kind":"sense","action":"look","args":["x"],"sensed":"isEmpty(x)","branches":
      {"true":{"id":"g1","kind":"goal"},"false":{"id":"g2","kind":"goal"}}}})J");
}

struct Fixture {
  explicit Fixture(ServerLimits limits = {}, std::filesystem::path journal_path = {})
      : journal(std::move(journal_path)), table(journal, sink, std::move(limits), "test") {}
  // Accepts, takes from the queue and plans `id`: the entry, in kPlanning.
  std::shared_ptr<RequestEntry> Planning(const std::string& id) {
    EXPECT_EQ(table.Accept(Request(id), Checked(), false), RequestTable::Admission::kQueued);
    auto e = table.queue().Take(lock);
    EXPECT_FALSE(table.BeginRun(*e));
    EXPECT_TRUE(table.StartPlanning(*e, false, RequestClock::now()));
    return e;
  }
  // ... and then executing the plan of Tree().
  std::shared_ptr<RequestEntry> Executing(const std::string& id) {
    auto e = Planning(id);
    e->branches = protocol::SplitIntoBranches(Tree());
    table.StartExecuting(*e);
    return e;
  }
  Journal journal;
  RecordingSink sink;
  RequestTable table;
  std::unique_lock<std::mutex> lock = table.Lock();
};

// The lifecycle publishes one status per transition on the request's slot, ends with
// progress 1, journals the finish and counts it; a terminal state is final.
TEST(RequestTable, WalksTheLifecycleAndTerminalStatesAreFinal) {
  testing::TempDir dir("kaboum-table");
  const auto path = dir.path() / "journal.jsonl";
  {
    Fixture f({}, path);
    auto e = f.Planning("r");
    EXPECT_EQ(e->state, RequestState::kPlanning);
    f.table.SetState(*e, RequestState::kSucceeded, "done", "", "plan found");
    f.table.SetState(*e, RequestState::kFailed, "failed", "x", "ignored");
    std::vector<RequestState> states;
    for (const auto& s : f.sink.statuses) states.push_back(s.state);
    EXPECT_EQ(states,
              (std::vector<RequestState>{RequestState::kAccepted, RequestState::kPreprocessing,
                                         RequestState::kPlanning, RequestState::kSucceeded}));
    EXPECT_EQ(f.sink.statuses.back().progress, 1.0);
    EXPECT_EQ(f.sink.statuses.back().source, "test");
    EXPECT_TRUE(json::parse(f.sink.statuses.back().stats_json).contains("total_s"));
    EXPECT_EQ(f.table.counters().accepted, 1u);
    EXPECT_EQ(f.table.counters().succeeded, 1u);
    EXPECT_EQ(f.table.counters().failed, 0u);
  }
  EXPECT_TRUE(Journal(path).pending().empty());
}

// A duplicate id is ignored (counted, no status); a full queue rejects new submissions on
// a slot of their own, but not requests resumed from the journal.
TEST(RequestTable, DuplicatesAreIgnoredAndTheQueueIsBounded) {
  ServerLimits limits;
  limits.queue_capacity = 1;
  Fixture f(limits);
  EXPECT_EQ(f.table.Accept(Request("a"), Checked(), false), RequestTable::Admission::kQueued);
  const std::size_t published = f.sink.statuses.size();
  EXPECT_EQ(f.table.Accept(Request("a"), Checked(), false), RequestTable::Admission::kDuplicate);
  EXPECT_EQ(f.sink.statuses.size(), published);
  EXPECT_EQ(f.table.counters().ignored, 1u);
  EXPECT_EQ(f.table.Accept(Request("b"), Checked(), false), RequestTable::Admission::kQueueFull);
  EXPECT_EQ(f.sink.statuses.back().reason, reason::kQueueFull);
  EXPECT_NE(f.sink.statuses.back().slot, f.table.Find({"c", "a"})->slot);
  EXPECT_EQ(f.table.Find({"c", "b"}), nullptr);
  EXPECT_EQ(f.table.Accept(Request("b"), Checked(), true), RequestTable::Admission::kQueued);
  EXPECT_EQ(f.table.counters().resumed, 1u);
  EXPECT_EQ(f.table.counters().rejected, 2u);
}

// A finished request's verdict, reason, message, stats and plan survive a restart: the journal
// keeps them (within its retention) and a table built on it publishes the plan result and
// the final status again, on a slot of their own, and retains the entry as finished.
TEST(RequestTable, RestoresFinishedRequestsFromTheJournal) {
  testing::TempDir dir("kaboum-table");
  const auto path = dir.path() / "journal.jsonl";
  JournalOptions options;
  options.finished_retention = 2;
  {
    Journal journal(path, options);
    RecordingSink sink;
    RequestTable table(journal, sink, {}, "test");
    auto lock = table.Lock();
    for (const std::string id : {"a", "b", "c"}) {
      EXPECT_EQ(table.Accept(Request(id), Checked(), false), RequestTable::Admission::kQueued);
      auto e = table.queue().Take(lock);
      EXPECT_FALSE(table.BeginRun(*e));
      EXPECT_TRUE(table.StartPlanning(*e, false, RequestClock::now()));
      e->plan_json = Tree().dump();
      table.SetState(*e, id == "b" ? RequestState::kFailed : RequestState::kSucceeded,
                     id == "b" ? "failed" : "done", id == "b" ? "execution_failed" : "",
                     "the verdict of " + id);
    }
  }
  Journal journal(path, options);
  EXPECT_TRUE(journal.pending().empty());
  ASSERT_EQ(journal.finished().size(), 2u);  // the retention: the oldest one is gone
  RecordingSink sink;
  RequestTable table(journal, sink, {}, "test");
  auto lock = table.Lock();
  EXPECT_EQ(table.Find({"c", "a"}), nullptr);
  ASSERT_EQ(sink.results.size(), 2u);
  ASSERT_EQ(sink.statuses.size(), 2u);
  EXPECT_EQ(sink.results[0].request_id, "b");
  EXPECT_TRUE(sink.results[0].found);
  EXPECT_EQ(json::parse(sink.results[0].plan_json), Tree());
  EXPECT_EQ(sink.statuses[0].request_id, "b");
  EXPECT_EQ(sink.statuses[0].state, RequestState::kFailed);
  EXPECT_EQ(sink.statuses[0].phase, "failed");
  EXPECT_EQ(sink.statuses[0].reason, "execution_failed");
  EXPECT_EQ(sink.statuses[0].message, "the verdict of b");
  EXPECT_EQ(sink.statuses[0].progress, 1.0);
  const json stats = json::parse(sink.statuses[0].stats_json);
  EXPECT_TRUE(stats.contains("total_s")) << stats.dump();  // the stats of its verdict
  EXPECT_EQ(stats["restored"], true);
  EXPECT_EQ(sink.statuses[1].request_id, "c");
  EXPECT_EQ(sink.statuses[1].state, RequestState::kSucceeded);
  EXPECT_NE(sink.statuses[0].slot, sink.statuses[1].slot);
  const auto c = table.Find({"c", "c"});
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->state, RequestState::kSucceeded);
  // Finished entries stay final, and a resubmission of the same id is a duplicate.
  table.SetState(*c, RequestState::kFailed, "failed", "x", "ignored");
  EXPECT_EQ(c->state, RequestState::kSucceeded);
  EXPECT_EQ(table.Accept(Request("c"), Checked(), false), RequestTable::Admission::kDuplicate);
}

// A request journaled as executing before a restart fails "interrupted" when resumed.
TEST(RequestTable, ResumedExecutingRequestIsInterrupted) {
  testing::TempDir dir("kaboum-table");
  const auto path = dir.path() / "journal.jsonl";
  {
    Journal j(path);
    j.Accepted(Request("r"));
    j.Executing("c", "r");
  }
  Fixture f({}, path);
  ASSERT_EQ(f.journal.pending().size(), 1u);
  EXPECT_EQ(f.table.Accept(f.journal.pending()[0], Checked(), true),
            RequestTable::Admission::kInterrupted);
  EXPECT_EQ(f.sink.statuses.back().reason, reason::kInterrupted);
  EXPECT_EQ(f.table.counters().interrupted, 1u);
}

// Several daemons: a request taken over from a lost daemon says so in its first status
// (phase "taken_over") and in the stats of every later one, and is not refused for capacity;
// one the lost daemon was executing fails "interrupted" at once.
TEST(RequestTable, TakenOverRequestIsReportedAndAnExecutingOneIsInterrupted) {
  ServerLimits limits;
  limits.queue_capacity = 1;
  Fixture f(limits);
  EXPECT_EQ(f.table.Accept(Request("a"), Checked(), false), RequestTable::Admission::kQueued);
  const RequestTable::Takeover from_b{"kaboumd#b", false};
  EXPECT_EQ(f.table.Accept(Request("t"), Checked(), false, &from_b),
            RequestTable::Admission::kQueued);
  EXPECT_EQ(f.sink.statuses.back().phase, "taken_over");
  EXPECT_NE(f.sink.statuses.back().message.find("taken over from kaboumd#b"), std::string::npos);
  auto e = f.table.Find({"c", "t"});
  ASSERT_NE(e, nullptr);
  f.table.SetState(*e, RequestState::kSucceeded, "done", "", "plan found");
  EXPECT_EQ(json::parse(f.sink.statuses.back().stats_json)["taken_over_from"], "kaboumd#b");
  const RequestTable::Takeover executing{"kaboumd#b", true};
  EXPECT_EQ(f.table.Accept(Request("x"), Checked(), false, &executing),
            RequestTable::Admission::kInterrupted);
  EXPECT_EQ(f.sink.statuses.back().state, RequestState::kFailed);
  EXPECT_EQ(f.sink.statuses.back().reason, reason::kInterrupted);
}

// Several daemons: a request yielded to a better claim leaves without a status of its own
// (its slot is vacated); a worker that was planning it ends it silently.
TEST(RequestTable, YieldedRequestLeavesWithoutAStatus) {
  Fixture f;
  auto running = f.Planning("p");
  EXPECT_EQ(f.table.Accept(Request("q"), Checked(), false), RequestTable::Admission::kQueued);
  const std::size_t published = f.sink.statuses.size();
  EXPECT_TRUE(f.table.Yield({"c", "q"}));
  EXPECT_TRUE(f.table.Yield({"c", "p"}));
  EXPECT_FALSE(f.table.Yield({"c", "p"}));
  EXPECT_EQ(f.table.Find({"c", "q"}), nullptr);
  EXPECT_TRUE(running->stop.stop_requested());
  f.table.SetState(*running, RequestState::kSucceeded, "done");
  EXPECT_EQ(f.sink.statuses.size(), published);
  EXPECT_EQ(f.sink.vacated.size(), 2u);
  EXPECT_EQ(f.table.queue().size(), 0u);
}

// Property (seeded): whatever the mix of finished requests and rejections, at most
// finished_retention of each stay; the forgotten ones are vacated (their branches too),
// no live slot is ever vacated or shared, and freed slots are reused, so the slots in use
// stay below twice the retention plus the running requests.
TEST(RequestTable, RetentionBoundsEntriesAndReusesSlots) {
  ServerLimits limits;
  limits.finished_retention = 3;
  Fixture f(limits);
  std::mt19937 rng(7);
  std::uint32_t max_slot = 0;
  for (int i = 0; i < 200; ++i) {
    std::string id = std::to_string(i);
    id.insert(0, 1, 'r');  // (not "r" + ...: GCC 12 -Wrestrict false positive at -O3)
    if (rng() % 3 == 0) {
      f.table.Reject("c", id, reason::kBadOptions, "bad");
      max_slot = std::max(max_slot, f.sink.statuses.back().slot);
      continue;
    }
    auto e = f.Planning(id);
    max_slot = std::max(max_slot, e->slot);
    e->max_branches = rng() % 4;
    f.table.SetState(*e, RequestState::kFailed, "failed", std::string(reason::kNoPlan), "");
    // The live slots: every retained status is its own request's.
    std::set<std::string> ids;
    for (const auto& [slot, s] : f.sink.last) ids.insert(s.request_id);
    EXPECT_EQ(ids.size(), f.sink.last.size());
    EXPECT_LE(f.sink.last.size(), 2 * limits.finished_retention);
  }
  EXPECT_LT(max_slot, 2 * limits.finished_retention + 1);
  EXPECT_GT(f.table.counters().forgotten, 0u);
  EXPECT_EQ(f.table.List().size(), limits.finished_retention);
  EXPECT_EQ(f.table.Find({"c", "r0"}), nullptr);
}

// Cancel: a queued request ends at once and leaves the queue; a planning one is stopped
// and left to its worker; an unknown key is rejected; a cancel before planning starts
// ends the request instead of planning it.
TEST(RequestTable, CancelsByState) {
  Fixture f;
  ASSERT_EQ(f.table.Accept(Request("queued"), Checked(), false), RequestTable::Admission::kQueued);
  ASSERT_EQ(f.table.Accept(Request("next"), Checked(), false), RequestTable::Admission::kQueued);
  EXPECT_TRUE(f.table.Cancel({"c", "queued", "stop"}));
  EXPECT_EQ(f.table.Find({"c", "queued"})->state, RequestState::kCancelled);
  EXPECT_EQ(f.sink.statuses.back().message, "stop");
  auto next = f.table.queue().Take(f.lock);
  EXPECT_EQ(next->request.request_id, "next");
  f.table.BeginRun(*next);
  EXPECT_TRUE(f.table.Cancel({"c", "next", ""}));
  EXPECT_EQ(next->state, RequestState::kPreprocessing);
  EXPECT_TRUE(next->stop.stop_requested());
  EXPECT_FALSE(f.table.StartPlanning(*next, false, RequestClock::now()));
  EXPECT_EQ(next->state, RequestState::kCancelled);
  EXPECT_FALSE(f.table.Cancel({"c", "nobody", ""}));
  EXPECT_EQ(f.sink.statuses.back().reason, reason::kUnknownRequest);
  EXPECT_EQ(f.table.counters().cancelled, 2u);
  f.table.Stop();
  EXPECT_EQ(f.table.queue().Take(f.lock), nullptr);
}

// The deadline is the planning start plus the request's time limit.
TEST(RequestTable, DeadlineStopsPlanning) {
  Fixture f;
  ASSERT_EQ(f.table.Accept(Request("r"), Checked(2.0), false), RequestTable::Admission::kQueued);
  auto e = f.table.queue().Take(f.lock);
  f.table.BeginRun(*e);
  const auto start = RequestClock::now();
  ASSERT_TRUE(f.table.StartPlanning(*e, false, start));
  f.table.ExpireDeadlines(start + 1s);
  EXPECT_FALSE(e->stop.stop_requested());
  f.table.ExpireDeadlines(start + 3s);
  EXPECT_TRUE(e->stop.stop_requested());
  EXPECT_TRUE(e->timed_out);
}

// Execution: the root branch goes out with the execution context; a sensing outcome sends
// its branch; "failed" requeues the request at the front for a replan; updates for an
// unknown key are rejected, for a node the plan lacks ignored.
TEST(RequestTable, SensingStreamsBranchesOrReplans) {
  Fixture f;
  auto e = f.Executing("r");
  ASSERT_EQ(f.sink.branches.size(), 1u);
  EXPECT_EQ(f.sink.branches[0].branch_id, 0u);
  EXPECT_EQ(f.sink.branches[0].context_json, "{}");
  EXPECT_EQ(f.sink.statuses.back().state, RequestState::kExecuting);
  f.table.Sense({"c", "r", "s", "exec", "true", 0, ""});
  ASSERT_EQ(f.sink.branches.size(), 2u);
  EXPECT_EQ(e->current_branch, f.sink.branches[1].branch_id);
  EXPECT_EQ(e->history.size(), 2u);
  f.table.Sense({"c", "r", "nowhere", "exec", "true", 0, ""});
  EXPECT_EQ(f.table.counters().ignored, 1u);
  f.table.Sense({"c", "ghost", "s", "exec", "true", 0, ""});
  EXPECT_EQ(f.sink.statuses.back().reason, reason::kUnknownRequest);
  f.table.Sense({"c", "r", "a", "exec", "failed", 0, ""});
  EXPECT_TRUE(e->replan);
  EXPECT_EQ(e->failed_action, "pick(x)");
  EXPECT_EQ(f.table.queue().Take(f.lock), e);
  EXPECT_TRUE(f.table.BeginRun(*e));
  EXPECT_EQ(f.table.counters().replans, 1u);
  EXPECT_EQ(f.table.counters().sensing_updates, 4u);
}

// Executing requests are marked while no executor is alive, unmarked when one is back,
// and failed once marked longer than executor_lost_timeout_s.
TEST(RequestTable, ExecutorLostMarksThenFails) {
  ServerLimits limits;
  limits.executor_lost_timeout_s = 5.0;
  Fixture f(limits);
  auto e = f.Executing("r");
  const auto t0 = RequestClock::now();
  f.table.WatchExecutors(1, t0);
  EXPECT_EQ(f.table.counters().executors_alive, 1u);
  f.table.WatchExecutors(0, t0);
  EXPECT_EQ(e->phase, "executor_lost");
  EXPECT_EQ(f.sink.statuses.back().reason, "executor_lost");
  f.table.WatchExecutors(1, t0 + 1s);
  EXPECT_EQ(e->phase, "executing");
  f.table.WatchExecutors(0, t0 + 2s);
  f.table.WatchExecutors(0, t0 + 4s);
  EXPECT_EQ(e->state, RequestState::kExecuting);
  f.table.WatchExecutors(0, t0 + 8s);
  EXPECT_EQ(e->state, RequestState::kFailed);
  EXPECT_EQ(f.sink.statuses.back().reason, reason::kExecutorLost);
  EXPECT_EQ(f.table.counters().executor_lost, 2u);
}

// Lowering the retention (a configuration reload) forgets the excess at once.
TEST(RequestTable, SetLimitsAppliesRetentionAtOnce) {
  Fixture f;
  for (const char* id : {"a", "b", "c"}) {
    auto e = f.Planning(id);
    f.table.SetState(*e, RequestState::kSucceeded, "done");
  }
  ServerLimits limits;
  limits.finished_retention = 1;
  f.table.SetLimits(limits);
  EXPECT_EQ(f.table.List().size(), 1u);
  EXPECT_EQ(f.table.List()[0]["request_id"], "c");
  EXPECT_EQ(f.sink.vacated.size(), 2u);
}

// The work queue runs requests in order, a replan first; a removed or terminal request is
// never handed out; a worker thread in Take gets the request pushed next, and returns null
// once the queue closes.
TEST(WorkQueue, HandsOutInOrderAndClosesWaitingWorkers) {
  std::mutex mu;
  std::unique_lock lock(mu);
  WorkQueue queue;
  std::vector<std::shared_ptr<RequestEntry>> e;
  for (int i = 0; i < 4; ++i) e.push_back(std::make_shared<RequestEntry>());
  queue.PushBack(e[0]);
  queue.PushBack(e[1]);
  queue.PushBack(e[2]);
  queue.PushFront(e[3]);
  queue.Remove(e[1]);
  e[0]->state = RequestState::kCancelled;
  EXPECT_EQ(queue.size(), 3u);
  EXPECT_EQ(queue.Take(lock), e[3]);
  EXPECT_EQ(queue.Take(lock), e[2]);
  EXPECT_EQ(queue.size(), 0u);

  std::vector<std::shared_ptr<RequestEntry>> taken;
  std::condition_variable took;
  std::thread worker([&] {
    std::unique_lock worker_lock(mu);
    while (auto next = queue.Take(worker_lock)) {
      taken.push_back(std::move(next));
      took.notify_one();
    }
  });
  queue.PushBack(e[1]);
  took.wait(lock, [&] { return !taken.empty(); });
  queue.Close();
  EXPECT_TRUE(queue.closed());
  lock.unlock();
  worker.join();
  EXPECT_EQ(taken, std::vector{e[1]});
}

}  // namespace
}  // namespace kaboum::server
