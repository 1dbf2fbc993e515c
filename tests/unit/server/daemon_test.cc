#include "kaboum/server/daemon.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <fstream>
#include <latch>
#include <map>
#include <random>
#include <set>
#include <thread>

#include "kaboum/common/error.h"
#include "kaboum/common/file.h"
#include "kaboum/common/hash.h"
#include "kaboum/protocol/dds.h"
#include "kaboum/server/config.h"
#include "kaboum/server/journal.h"
#include "kaboum/server/scene_store.h"
#include "kaboum/testing/data.h"

namespace kaboum::server {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using protocol::RequestState;

const char* kScene = R"J({"name":"s","externs":{"isReachable":[["l0","left"]]},
  "world":{"locations":{"l0":[0,0,0]}},"actions":{}})J";

// ---- scene store, chunks, journal, config, options -------------------------------------

// The same scene text is preprocessed once; a second store on the same folder (a daemon
// restart) loads it from the disk cache without preprocessing.
TEST(SceneStore, PreprocessesOnceAndReusesDiskCache) {
  testing::TempDir dir("kaboum-scenes");
  {
    SceneStore store(dir.path());
    const auto first = store.Get(kScene);
    EXPECT_EQ(first.source, SceneSource::kPreprocessed);
    const auto second = store.Get(kScene);
    EXPECT_EQ(second.source, SceneSource::kMemory);
    EXPECT_EQ(second.seconds, 0.0);
    EXPECT_EQ(store.stats().preprocessed, 1u);
    EXPECT_EQ(first.scene->facts.at("isReachable").count({"l0", "left"}), 1u);
  }
  SceneStore restarted(dir.path());
  const auto third = restarted.Get(kScene);
  EXPECT_EQ(third.source, SceneSource::kDisk);
  EXPECT_EQ(restarted.stats().preprocessed, 0u);
  EXPECT_EQ(restarted.List().size(), 1u);
  EXPECT_TRUE(restarted.Remove(third.scene->hash));
  EXPECT_FALSE(restarted.GetByHash(third.scene->hash).has_value());
}

// Two stores on one folder (two daemons sharing a cache) asked for a new scene at the same
// moment preprocess it once: the second waits on the scene's lock file and loads the first's
// entry, counted as a shared hit.
TEST(SceneStore, TwoStoresOnOneFolderPreprocessOnce) {
  testing::TempDir dir("kaboum-scenes");
  std::atomic<int> calls{0};
  auto slow = [&](const json& scene) {
    ++calls;
    std::this_thread::sleep_for(200ms);  // a long preprocessing, so the lookups overlap
    return SceneStore::PreprocessFactScene(scene);
  };
  SceneStore a(dir.path(), slow), b(dir.path(), slow);
  std::latch start(2);
  SceneLookup from_a, from_b;
  std::thread ta([&] {
    start.arrive_and_wait();
    from_a = a.Get(kScene);
  });
  std::thread tb([&] {
    start.arrive_and_wait();
    from_b = b.Get(kScene);
  });
  ta.join();
  tb.join();
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(a.stats().preprocessed + b.stats().preprocessed, 1u);
  SceneStore& waited = a.stats().preprocessed ? b : a;
  EXPECT_EQ(waited.stats().disk_hits, 1u);
  EXPECT_EQ(waited.stats().shared_hits, 1u);
  EXPECT_EQ(from_a.scene->facts, from_b.scene->facts);
  // A store's own entries are disk hits but not shared hits.
  SceneStore& wrote = a.stats().preprocessed ? a : b;
  const std::string other = R"({"name":"t","externs":{"isReachable":[["l1","left"]]}})";
  wrote.Get(other);
  ASSERT_TRUE(wrote.Remove(wrote.Get(kScene).scene->hash));  // memory and disk
  SceneStore third(dir.path());
  EXPECT_EQ(third.Get(other).source, SceneSource::kDisk);
  EXPECT_EQ(third.stats().shared_hits, 1u);
}

// A corrupt, truncated, empty or misplaced (another scene's) cache entry is a miss: the scene
// is preprocessed again and its entry rewritten, which the next store then loads.
TEST(SceneStore, CorruptCacheEntriesAreMissesAndRewritten) {
  testing::TempDir dir("kaboum-scenes");
  const std::string other = R"({"name":"t","externs":{"isReachable":[["l1","left"]]}})";
  const std::string hash = ContentHasher().Add(kScene).hex();
  const auto entry = dir.path() / (hash + ".scene.json");
  std::string valid, misplaced;
  {
    SceneStore store(dir.path());
    store.Get(kScene);
    valid = ReadFile(entry.string());
    misplaced = ReadFile((dir.path() / (store.Get(other).scene->hash + ".scene.json")).string());
  }
  for (const std::string& bad :
       {valid.substr(0, valid.size() / 2), std::string("{not json"), std::string(), misplaced,
        std::string(R"({"hash":")") + hash + R"(","facts":{"isReachable":[[1]]}})"}) {
    {
      std::ofstream out(entry, std::ios::binary | std::ios::trunc);
      out << bad;
    }
    SceneStore store(dir.path());
    const auto lookup = store.Get(kScene);
    EXPECT_EQ(lookup.source, SceneSource::kPreprocessed) << bad;
    EXPECT_EQ(lookup.scene->facts.at("isReachable").count({"l0", "left"}), 1u) << bad;
    EXPECT_EQ(store.stats().disk_hits, 0u) << bad;
    SceneStore next(dir.path());
    EXPECT_EQ(next.Get(kScene).source, SceneSource::kDisk) << bad;
  }
}

// Malformed scenes are rejected with a "bad scene" message naming the problem.
TEST(SceneStore, RejectsBadScenes) {
  SceneStore store;
  EXPECT_THROW(store.Get("{not json"), InvalidArgument);
  EXPECT_THROW(store.Get(R"({"name": 1})"), InvalidArgument);  // was a json type_error (fuzz)
  EXPECT_THROW(store.Get("12E12099"), InvalidArgument);        // was json out_of_range (fuzz)
  try {
    store.Get(R"({"externs":{"isReachable":[["l0", 3]]}})");
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("isReachable"), std::string::npos);
  }
}

// A payload split into chunks (in any order) reassembles to the same text; a tampered or
// oversized payload is rejected.
TEST(Chunks, RoundTripAndRejectTampering) {
  std::string text(200000, 'x');
  for (std::size_t i = 0; i < text.size(); i += 7) text[i] = static_cast<char>('a' + i % 26);
  auto chunks = MakeChunks(text, 65536);
  ASSERT_EQ(chunks.size(), 4u);
  ChunkAssembler a;
  std::optional<std::string> out;
  for (int i = 3; i >= 0; --i) out = a.Add(chunks[static_cast<std::size_t>(i)], 1 << 20);
  ASSERT_TRUE(out.has_value());
  EXPECT_EQ(*out, text);
  chunks[1].data[5] ^= 1;
  ChunkAssembler b;
  EXPECT_THROW(
      {
        for (const auto& c : chunks) b.Add(c, 1 << 20);
      },
      InvalidArgument);
  ChunkAssembler c;
  EXPECT_THROW(c.Add(chunks[0], 1000), InvalidArgument);
}

// Accepted-but-unfinished requests survive reopening the journal; finished ones do not.
TEST(Journal, KeepsPendingRequestsAcrossRestart) {
  testing::TempDir dir("kaboum-journal");
  {
    Journal j(dir.path() / "journal.jsonl");
    j.Accepted({"c", "r1", "d", "p", "", "", ""});
    j.Accepted({"c", "r2", "d", "p", "", "", ""});
    j.Finished("c", "r1", RequestState::kSucceeded);
  }
  Journal reopened(dir.path() / "journal.jsonl");
  ASSERT_EQ(reopened.pending().size(), 1u);
  EXPECT_EQ(reopened.pending()[0].request_id, "r2");
}

// A request handed to the executor is marked in the journal until it finishes, and the
// mark survives compaction.
TEST(Journal, MarksExecutingRequests) {
  testing::TempDir dir("kaboum-journal");
  {
    Journal j(dir.path() / "journal.jsonl");
    j.Accepted({"c", "r1", "d", "p", "", "", ""});
    j.Accepted({"c", "r2", "d", "p", "", "", ""});
    j.Executing("c", "r1");
    j.Executing("c", "r2");
    j.Finished("c", "r2", RequestState::kSucceeded);
  }
  {
    Journal compacted(dir.path() / "journal.jsonl");
    EXPECT_TRUE(compacted.was_executing("c", "r1"));
    EXPECT_FALSE(compacted.was_executing("c", "r2"));
  }
  Journal again(dir.path() / "journal.jsonl");
  ASSERT_EQ(again.pending().size(), 1u);
  EXPECT_TRUE(again.was_executing("c", "r1"));
}

// With a retention, the journal keeps the last finished requests' records (verdict, phase,
// reason, message, plan, scene document) across reopening, oldest first; a finish without
// a record (a request another daemon holds) and one beyond the retention are not kept.
TEST(Journal, KeepsTheLastFinishedRequestsWithinItsRetention) {
  testing::TempDir dir("kaboum-journal");
  const auto path = dir.path() / "journal.jsonl";
  JournalOptions options;
  options.finished_retention = 2;
  {
    Journal j(path, options);
    for (const char* id : {"r1", "r2", "r3", "r4"}) j.Accepted({"c", id, "d", "p", "", "", ""});
    j.Finished(FinishedRequest{"c", "r1", RequestState::kSucceeded, "done", "", "m1", "{}", "s1"});
    j.Finished(
        FinishedRequest{"c", "r2", RequestState::kFailed, "failed", "no_plan", "m2", "", ""});
    j.Finished("c", "r3", RequestState::kCancelled);
    j.Finished(FinishedRequest{"c", "r4", RequestState::kCancelled, "cancelled", "cancelled", "m4",
                               R"({"id":"n0"})", "s4"});
  }
  for (int reopen = 0; reopen < 2; ++reopen) {  // the second one reads the compacted file
    Journal j(path, options);
    EXPECT_TRUE(j.pending().empty());
    ASSERT_EQ(j.finished().size(), 2u);
    const FinishedRequest& a = j.finished()[0];
    EXPECT_EQ(a.request_id, "r2");
    EXPECT_EQ(a.state, RequestState::kFailed);
    EXPECT_EQ(a.phase, "failed");
    EXPECT_EQ(a.reason, "no_plan");
    EXPECT_EQ(a.message, "m2");
    EXPECT_EQ(a.plan_json, "");
    const FinishedRequest& b = j.finished()[1];
    EXPECT_EQ(b.request_id, "r4");
    EXPECT_EQ(b.state, RequestState::kCancelled);
    EXPECT_EQ(b.plan_json, R"({"id":"n0"})");
    EXPECT_EQ(b.scene_inline, "s4");
  }
  // Without a retention nothing finished is kept.
  EXPECT_TRUE(Journal(path).finished().empty());
}

// With finished requests kept, the journal still stays bounded while running: over 5,000
// records (each finish keeping a 200-byte record, 4 kept) its file never exceeds
// max(compact_bytes, 2 x (pending + kept records)) plus one record, and reopening gives the
// last 4 finished requests of the sequence.
TEST(Journal, StaysBoundedWithFinishedRequestsKept) {
  testing::TempDir dir("kaboum-journal");
  const auto path = dir.path() / "journal.jsonl";
  JournalOptions options{4096, {}};
  options.finished_retention = 4;
  Journal j(path, options);
  std::mt19937 rng(1234);
  std::vector<std::string> pending, finished;
  std::size_t next = 0;
  for (std::size_t i = 0; i < 1500; ++i) {
    if (pending.empty() || (rng() % 2 == 0 && pending.size() < 8)) {
      pending.push_back("r" + std::to_string(next++));
      j.Accepted({"c", pending.back(), "d", "p", "", "", std::string(100, 'o')});
    } else {
      const std::size_t k = rng() % pending.size();
      j.Finished(FinishedRequest{"c", pending[k], RequestState::kSucceeded, "done", "", "ok",
                                 std::string(200, 'p'), ""});
      finished.push_back(pending[k]);
      pending.erase(pending.begin() + static_cast<std::ptrdiff_t>(k));
    }
    const std::uint64_t bytes = std::filesystem::file_size(path);
    ASSERT_EQ(bytes, j.file_bytes()) << "after record " << i;
    ASSERT_LE(bytes, std::max<std::uint64_t>(4096, std::uint64_t{2} * (8 * 300 + 4 * 400)) + 400)
        << "after record " << i;
  }
  EXPECT_GT(j.compactions(), 30u);
  std::filesystem::copy_file(path, path.string() + ".copy");
  Journal reopened(path.string() + ".copy", options);
  ASSERT_EQ(reopened.finished().size(), 4u);
  for (std::size_t k = 0; k < 4; ++k)
    EXPECT_EQ(reopened.finished()[k].request_id, finished[finished.size() - 4 + k]);
  EXPECT_EQ(reopened.pending().size(), pending.size());
}

// A damaged journal line (not JSON, or JSON of the wrong shape) is skipped and described
// with file, line and the expected record; a torn last line (crash mid-write) is skipped
// silently; the good records still count.
TEST(Journal, ReportsDamagedLinesAndSkipsTornLastLine) {
  testing::TempDir dir("kaboum-journal");
  const auto path = dir.path() / "journal.jsonl";
  {
    Journal j(path);
    j.Accepted({"c", "r1", "d", "p", "", "", ""});
  }
  {
    std::ofstream out(path, std::ios::app);
    out << R"({"op": "accepted", "client_id": "c", "request_id": "r2", "domain": 5})"
        << "\n";
    out << "not json at all\n";
    out << R"([1, 2, 3])"
        << "\n";
    out << R"({"op":"accepted","client_id":"c","request_id":"r3","domain":"d","problem":"p",)"
        << R"("scene_hash":"","scene_inline":"","options_json":""})"
        << "\n";
    out << R"({"op": "finished", "client_id": "c", "requ)";  // torn
  }
  Journal reopened(path);
  ASSERT_EQ(reopened.pending().size(), 2u);
  EXPECT_EQ(reopened.pending()[0].request_id, "r1");
  EXPECT_EQ(reopened.pending()[1].request_id, "r3");
  ASSERT_EQ(reopened.problems().size(), 3u);
  EXPECT_NE(reopened.problems()[0].find(path.string() + ":2: expected a record"), std::string::npos)
      << reopened.problems()[0];
  EXPECT_NE(reopened.problems()[1].find(":3: not JSON"), std::string::npos)
      << reopened.problems()[1];
  EXPECT_NE(reopened.problems()[2].find(":4: expected"), std::string::npos)
      << reopened.problems()[2];
}

// A seeded sequence of journal records over `ids` requests with at most 8 pending at a
// time, and the pending requests it leaves after each record (the oracle).
struct JournalOps {
  struct Op {
    char kind;  // 'a'ccepted, 'e'xecuting, 'f'inished
    std::string id;
  };
  std::vector<Op> ops;
  explicit JournalOps(std::size_t n, unsigned seed) {
    std::mt19937 rng(seed);
    std::vector<std::string> pending;
    std::size_t next = 0;
    while (ops.size() < n) {
      const int pick = static_cast<int>(rng() % 3);
      if (pending.empty() || (pick == 0 && pending.size() < 8)) {
        pending.push_back("r" + std::to_string(next++));
        ops.push_back({'a', pending.back()});
      } else {
        const std::size_t i = rng() % pending.size();
        ops.push_back({pick == 1 ? 'e' : 'f', pending[i]});
        if (pick != 1) pending.erase(pending.begin() + static_cast<std::ptrdiff_t>(i));
      }
    }
  }
  // Applies ops[from, to) to `j`; `at` is set to the index being applied.
  void Apply(Journal& j, std::size_t from, std::size_t to, std::size_t* at = nullptr) const {
    for (std::size_t i = from; i < to; ++i) {
      if (at) *at = i;
      const Op& op = ops[i];
      if (op.kind == 'a') j.Accepted({"c", op.id, "d", "p", "", "", std::string(100, 'o')});
      if (op.kind == 'e') j.Executing("c", op.id);
      if (op.kind == 'f') j.Finished("c", op.id, RequestState::kSucceeded);
    }
  }
  // Pending requests (oldest first) and whether each was executing, after ops[0, to).
  std::vector<std::pair<std::string, bool>> PendingAfter(std::size_t to) const {
    std::vector<std::pair<std::string, bool>> out;
    for (std::size_t i = 0; i < to; ++i) {
      const auto it =
          std::find_if(out.begin(), out.end(), [&](const auto& p) { return p.first == ops[i].id; });
      if (ops[i].kind == 'a') out.emplace_back(ops[i].id, false);
      if (ops[i].kind == 'e') it->second = true;
      if (ops[i].kind == 'f') out.erase(it);
    }
    return out;
  }
};

std::vector<std::pair<std::string, bool>> PendingIn(const std::filesystem::path& path) {
  std::filesystem::copy_file(path, path.string() + ".copy",
                             std::filesystem::copy_options::overwrite_existing);
  Journal j(path.string() + ".copy");
  EXPECT_TRUE(j.problems().empty()) << j.problems().front();
  std::vector<std::pair<std::string, bool>> out;
  for (const auto& r : j.pending())
    out.emplace_back(r.request_id, j.was_executing("c", r.request_id));
  return out;
}

// While running, the journal is compacted whenever it exceeds compact_bytes and twice its
// pending records: over 5,000 records its file never exceeds max(compact_bytes, 2 x the
// pending records) plus one record, and reopening it at any point gives exactly the
// pending requests (and executing marks) of a model of the sequence.
TEST(Journal, CompactsWhileRunningAndStaysBounded) {
  testing::TempDir dir("kaboum-journal");
  const auto path = dir.path() / "journal.jsonl";
  const JournalOps seq(5000, 1234);
  Journal j(path, JournalOptions{4096, {}});
  std::uint64_t largest = 0;
  for (std::size_t i = 0; i < seq.ops.size(); ++i) {
    seq.Apply(j, i, i + 1);
    const std::uint64_t bytes = std::filesystem::file_size(path);
    ASSERT_EQ(bytes, j.file_bytes()) << "after record " << i;
    largest = std::max(largest, bytes);
    // A pending request's records are under 300 bytes and at most 8 are pending.
    ASSERT_LE(bytes, std::max<std::uint64_t>(4096, std::uint64_t{2} * 8 * 300) + 300)
        << "after record " << i;
    if (i % 997 == 0) {
      ASSERT_EQ(PendingIn(path), seq.PendingAfter(i + 1)) << "after record " << i;
    }
  }
  EXPECT_GT(j.compactions(), 100u);
  EXPECT_GT(largest, 4096u);
  EXPECT_TRUE(j.compaction_error().empty());
  EXPECT_EQ(PendingIn(path), seq.PendingAfter(seq.ops.size()));
}

// kill -9 of a process while its journal is being compacted (the new file written and
// synced, not yet renamed) or right after (renamed, the append stream not yet reopened)
// loses no accepted request: the journal reopened afterwards holds exactly the requests
// accepted and not finished up to the record that triggered the compaction.
TEST(Journal, KillDuringOrRightAfterCompactionLosesNoAcceptedRequest) {
  GTEST_FLAG_SET(death_test_style, "fast");  // the child must write into this test's folder
  const JournalOps seq(400, 99);
  for (const bool replaced : {false, true}) {
    for (const std::size_t k : {1u, 4u, 17u}) {
      testing::TempDir dir("kaboum-journal");
      // A dry run finds the record during which the k-th compaction happens.
      std::size_t at = 0, kill_at = 0, seen = 0;
      {
        Journal dry(dir.path() / "dry.jsonl", JournalOptions{1024, [&](bool r) {
                                                               if (r == replaced && ++seen == k)
                                                                 kill_at = at;
                                                             }});
        seq.Apply(dry, 0, seq.ops.size(), &at);
        ASSERT_GE(seen, k);
      }
      const auto path = dir.path() / "journal.jsonl";
      EXPECT_EXIT(
          {
            std::size_t calls = 0;
            Journal j(path, JournalOptions{1024, [&](bool r) {
                                             if (r == replaced && ++calls == k)
                                               ::kill(::getpid(), SIGKILL);
                                           }});
            seq.Apply(j, 0, seq.ops.size());
            std::exit(0);
          },
          ::testing::KilledBySignal(SIGKILL), "");
      EXPECT_EQ(PendingIn(path), seq.PendingAfter(kill_at + 1))
          << (replaced ? "after" : "during") << " compaction " << k << " (record " << kill_at
          << ")";
    }
  }
}

// BuildServerConfig: file over defaults, flags over the file; the limit keys are parsed
// and range-checked, naming the field.
TEST(Config, FlagsOverrideFileAndLimitsAreChecked) {
  testing::TempDir dir("kaboum-config");
  const auto path = dir.path() / "c.json";
  std::ofstream(path)
      << R"({"queue_capacity": 7, "max_scene_bytes": 5000, "max_memory_bytes": 2097152,
                            "finished_retention": 9, "dds_domain": 3})";
  ServerFlags f;
  f.config_path = path;
  f.max_scene_bytes = 6000;
  f.dds.domain = 5;
  const ServerConfig c = BuildServerConfig(f);
  EXPECT_EQ(c.limits.queue_capacity, 7u);
  EXPECT_EQ(c.limits.max_scene_bytes, 6000u);
  EXPECT_EQ(c.limits.max_memory_bytes, 2097152u);
  EXPECT_EQ(c.limits.finished_retention, 9u);
  EXPECT_EQ(c.dds.domain_id, 5u);
  ServerConfig d = c;
  d.workers = c.workers + 1;
  EXPECT_EQ(RestartOnlyChanges(c, d), std::vector<std::string>{"workers"});
  ServerConfig live = c;  // every reloadable field lives in `limits`: no restart needed
  live.limits.queue_capacity = 1;
  live.limits.executor_lost_timeout_s = 5.0;
  live.limits.log_level = "debug";
  EXPECT_TRUE(RestartOnlyChanges(c, live).empty());
  std::ofstream(path) << R"({"executor_lost_timeout_s": 0})";
  EXPECT_THROW(BuildServerConfig(f), InvalidArgument);
  std::ofstream(path) << R"({"executor_lost_timeout_s": 2.5})";
  EXPECT_EQ(BuildServerConfig(f).limits.executor_lost_timeout_s, 2.5);
  std::ofstream(path) << R"({"max_memory_bytes": 10})";
  try {
    BuildServerConfig(f);
    ADD_FAILURE() << "accepted max_memory_bytes 10";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("max_memory_bytes = 10"), std::string::npos) << e.what();
  }
  std::ofstream(path) << R"({"log_level": "loud"})";
  EXPECT_THROW(BuildServerConfig(f), InvalidArgument);
}

// Configuration files reject unknown keys and out-of-range values, naming them.
TEST(Config, ValidatesKeysAndRanges) {
  testing::TempDir dir("kaboum-config");
  const auto path = dir.path() / "c.json";
  std::ofstream(path) << R"({"workers": 3, "state_dir": "/tmp/x"})";
  const auto c = LoadServerConfig(path);
  EXPECT_EQ(c.workers, 3);
  EXPECT_EQ(c.state_dir, "/tmp/x");
  std::ofstream(path) << R"({"wrokers": 3})";
  EXPECT_THROW(LoadServerConfig(path), InvalidArgument);
  std::ofstream(path) << R"({"workers": 0})";
  EXPECT_THROW(LoadServerConfig(path), InvalidArgument);
  std::ofstream(path) << R"({"journal_compact_bytes": 4096})";
  EXPECT_EQ(LoadServerConfig(path).journal_compact_bytes, 4096u);
  std::ofstream(path) << R"({"journal_compact_bytes": 1000})";
  EXPECT_THROW(LoadServerConfig(path), InvalidArgument);
  EXPECT_THROW(LoadServerConfig(dir.path() / "missing.json"), IoError);
}

// Request options accept documented keys and reject others with the key named.
TEST(Options, ParsesAndRejects) {
  const auto o = ParseRequestOptions(R"({"search":"bfs","time_limit_s":2,"execute":false})");
  EXPECT_EQ(o.search, "bfs");
  EXPECT_EQ(o.time_limit_s, 2.0);
  EXPECT_FALSE(o.execute);
  EXPECT_THROW(ParseRequestOptions(R"({"serch":"bfs"})"), InvalidArgument);
  EXPECT_THROW(ParseRequestOptions(R"({"search":"magic"})"), InvalidArgument);
  EXPECT_THROW(ParseRequestOptions("[1]"), InvalidArgument);
}

// ---- the daemon over DDS with a fake backend -----------------------------------------

// Domain "block" plans until stopped; "malformed" is bad input; anything else gets a
// one-sensing-node plan.
class FakeBackend : public PlannerBackend {
 public:
  PlanOutcome Plan(const PlanJob& job, std::stop_token stop) override {
    PlanOutcome out;
    if (job.domain == "block") {
      while (!stop.stop_requested()) std::this_thread::sleep_for(1ms);
      out.status = PlanOutcome::Status::kCancelled;
      return out;
    }
    if (job.domain == "malformed") {
      out.status = PlanOutcome::Status::kBadInput;
      out.reason = protocol::reason::kMalformedDomain;
      out.message = "domain:1:1: error: expected 'domain'";
      return out;
    }
    out.status = PlanOutcome::Status::kSolved;
    out.tree = json::parse(R"J({"id":"a","kind":"action","action":"pick","args":["x"],"next":
      {"id":"s","kind":"sense","action":"look","args":["x"],"sensed":"isEmpty(x)","branches":
        {"true":{"id":"t","kind":"action","action":"drop","args":["x"],"next":{"id":"g1","kind":"goal"}},
         "false":{"id":"g2","kind":"goal"}}}})J");
    if (job.domain == "one-branch") out.tree["next"]["branches"].erase("false");
    return out;
  }
  // Records what it was asked and plans one action to the goal.
  PlanOutcome Replan(const PlanJob&, const std::vector<ExecutedStep>& history,
                     const std::string& failed, std::stop_token) override {
    replan_history = history;
    replan_failed = failed;
    PlanOutcome out;
    out.status = PlanOutcome::Status::kSolved;
    out.tree = json::parse(
        R"J({"id":"n0","kind":"action","action":"drop","args":["x"],"next":{"id":"n1","kind":"goal"}})J");
    return out;
  }
  std::string name() const override { return "fake"; }
  static inline std::vector<ExecutedStep> replan_history;
  static inline std::string replan_failed;
};

class DaemonTest : public ::testing::Test {
 protected:
  void SetUp() override {
    config_.dds.domain_id = static_cast<std::uint32_t>(1 + ::getpid() % 99);
    config_.dds.xml = protocol::LoopbackXml("unit-server-" + std::to_string(::getpid()),
                                            protocol::DdsRole::kService, 8);
    config_.limits.max_payload_bytes = std::size_t{64} * 1024;
    config_.state_dir = state_.path();
    config_.limits.log_level = "off";
    StartDaemon();
    participant_ = std::make_unique<protocol::Participant>(config_.dds);
    requests_ = std::make_unique<protocol::Writer<protocol::PlanRequest>>(*participant_);
    cancels_ = std::make_unique<protocol::Writer<protocol::Cancel>>(*participant_);
    sensing_ = std::make_unique<protocol::Writer<protocol::SensingUpdate>>(*participant_);
    statuses_ = std::make_unique<protocol::Reader<protocol::PlanStatus>>(*participant_);
    branches_ = std::make_unique<protocol::Reader<protocol::PlanBranch>>(*participant_);
    ASSERT_TRUE(requests_->WaitForReaders(1, 10s));
    ASSERT_TRUE(cancels_->WaitForReaders(1, 10s));
    ASSERT_TRUE(sensing_->WaitForReaders(1, 10s));
  }
  void TearDown() override { StopDaemon(); }

  void StartDaemon() {
    stop_ = false;
    daemon_ = std::make_unique<Daemon>(config_, std::make_unique<FakeBackend>());
    thread_ = std::thread([this] { daemon_->Run(stop_); });
    ASSERT_TRUE(daemon_->WaitReady(10s));
  }
  void StopDaemon() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    daemon_.reset();
  }

  void Submit(const std::string& id, const std::string& domain, std::string scene = kScene,
              const std::string& options = R"({"execute":false})") {
    requests_->Write({"client", id, domain, "problem", "", std::move(scene), options});
  }

  // Waits (bounded) for the first status of `id` satisfying pred.
  protocol::PlanStatus AwaitStatus(const std::string& id,
                                   const std::function<bool(const protocol::PlanStatus&)>& pred,
                                   std::chrono::seconds timeout = 20s) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      for (auto& s : statuses_->Take(256)) {
        seen_[s.request_id].push_back(s);
      }
      for (auto& s : seen_[id]) {
        if (pred(s)) return s;
      }
      statuses_->WaitForData(50ms);
    }
    ADD_FAILURE() << "no matching status for " << id;
    return {};
  }
  // Polls `pred` (daemon counters) until it holds or 20 s passed.
  static bool AwaitCounter(const std::function<bool()>& pred) {
    const auto deadline = std::chrono::steady_clock::now() + 20s;
    while (!pred()) {
      if (std::chrono::steady_clock::now() > deadline) return false;
      std::this_thread::sleep_for(2ms);
    }
    return true;
  }
  protocol::PlanStatus AwaitTerminal(const std::string& id) {
    return AwaitStatus(id, [](const auto& s) { return protocol::IsTerminal(s.state); });
  }

  testing::TempDir state_{"kaboum-daemon"};
  ServerConfig config_;
  std::atomic<bool> stop_{false};
  std::unique_ptr<Daemon> daemon_;
  std::thread thread_;
  std::unique_ptr<protocol::Participant> participant_;
  std::unique_ptr<protocol::Writer<protocol::PlanRequest>> requests_;
  std::unique_ptr<protocol::Writer<protocol::Cancel>> cancels_;
  std::unique_ptr<protocol::Writer<protocol::SensingUpdate>> sensing_;
  std::unique_ptr<protocol::Reader<protocol::PlanStatus>> statuses_;
  std::unique_ptr<protocol::Reader<protocol::PlanBranch>> branches_;
  std::map<std::string, std::vector<protocol::PlanStatus>> seen_;
};

// A request is planned; the same scene submitted again is not preprocessed again.
TEST_F(DaemonTest, PlansAndCachesScenes) {
  Submit("r1", "ok");
  auto s1 = AwaitTerminal("r1");
  EXPECT_EQ(s1.state, RequestState::kSucceeded) << s1.message;
  EXPECT_EQ(json::parse(s1.stats_json)["scene_source"], "preprocessed");
  Submit("r2", "ok");
  auto s2 = AwaitTerminal("r2");
  EXPECT_EQ(json::parse(s2.stats_json)["scene_source"], "memory");
  EXPECT_EQ(json::parse(s2.stats_json)["preprocess_s"], 0.0);
  EXPECT_EQ(daemon_->stats().scenes.preprocessed, 1u);
}

// With execution, the root branch goes out first; a sensing update selects the next one.
TEST_F(DaemonTest, StreamsBranchesOnSensing) {
  Submit("r1", "ok", kScene, "{}");
  AwaitStatus("r1", [](const auto& s) { return s.state == RequestState::kExecuting; });
  ASSERT_TRUE(branches_->WaitForData(10s));
  auto b = branches_->Take();
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b[0].branch_id, 0u);
  EXPECT_NE(b[0].context_json.find("locations"), std::string::npos);
  const json root = json::parse(b[0].branch_json);
  sensing_->Write({"client", "r1", "s", "exec", "true", 0, ""});
  ASSERT_TRUE(branches_->WaitForData(10s));
  b = branches_->Take();
  ASSERT_EQ(b.size(), 1u);
  EXPECT_EQ(b[0].branch_id, root["sense"]["outcomes"]["true"].get<std::uint32_t>());
  EXPECT_EQ(json::parse(b[0].branch_json)["steps"][0]["action"], "drop");
}

// An observation the plan has no branch for is recorded with the executed prefix and the
// daemon streams a replanned tree (next epoch, node ids prefixed with it).
TEST_F(DaemonTest, ReplansOnAnObservationThePlanHasNoBranchFor) {
  Submit("r1", "one-branch", kScene, "{}");
  AwaitStatus("r1", [](const auto& s) { return s.state == RequestState::kExecuting; });
  ASSERT_TRUE(branches_->WaitForData(10s));
  ASSERT_EQ(branches_->Take().size(), 1u);
  sensing_->Write({"client", "r1", "s", "exec", "false", 0, ""});
  protocol::PlanBranch replanned;
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (replanned.epoch == 0 && std::chrono::steady_clock::now() < deadline) {
    for (auto& b : branches_->Take()) replanned = b;
    branches_->WaitForData(50ms);
  }
  ASSERT_EQ(replanned.epoch, 1u);
  EXPECT_EQ(replanned.branch_id, 0u);
  const json branch = json::parse(replanned.branch_json);
  EXPECT_EQ(branch["steps"][0]["node"], "e1.n0");
  ASSERT_EQ(FakeBackend::replan_history.size(), 2u);
  EXPECT_EQ(FakeBackend::replan_history[0].action, "pick");
  EXPECT_EQ(FakeBackend::replan_history[1].observation, "isEmpty(x)");
  EXPECT_EQ(FakeBackend::replan_history[1].outcome, "false");
  EXPECT_TRUE(FakeBackend::replan_failed.empty());
  EXPECT_EQ(daemon_->stats().replans, 1u);
}

// Bad input case: a malformed domain gets a rejected status with reason malformed_domain.
TEST_F(DaemonTest, RejectsMalformedDomain) {
  Submit("bad", "malformed");
  const auto s = AwaitTerminal("bad");
  EXPECT_EQ(s.state, RequestState::kRejected);
  EXPECT_EQ(s.reason, protocol::reason::kMalformedDomain);
  EXPECT_NE(s.message.find("expected"), std::string::npos);
}

// Bad input case: a malformed scene gets reason bad_scene.
TEST_F(DaemonTest, RejectsBadScene) {
  Submit("bad", "ok", R"({"externs": 7})");
  const auto s = AwaitTerminal("bad");
  EXPECT_EQ(s.state, RequestState::kRejected);
  EXPECT_EQ(s.reason, protocol::reason::kBadScene);
}

// Bad input case: a sensing update for an unknown request id gets reason unknown_request.
TEST_F(DaemonTest, RejectsSensingForUnknownRequest) {
  sensing_->Write({"client", "ghost", "n1", "exec", "true", 0, ""});
  const auto s = AwaitTerminal("ghost");
  EXPECT_EQ(s.state, RequestState::kRejected);
  EXPECT_EQ(s.reason, protocol::reason::kUnknownRequest);
}

// A duplicate request id is refused without touching the running request: no "rejected"
// status on its key (watchers would take it for the request's end), and the original can
// still be cancelled as usual.
TEST_F(DaemonTest, DuplicateRequestIdLeavesTheOriginalAlone) {
  Submit("dup", "block");
  AwaitStatus("dup", [](const auto& s) { return s.state == RequestState::kPlanning; });
  Submit("dup", "ok");
  ASSERT_TRUE(AwaitCounter([&] { return daemon_->stats().ignored == 1; }));
  cancels_->Write({"client", "dup", "user asked"});
  const auto s = AwaitTerminal("dup");
  EXPECT_EQ(s.state, RequestState::kCancelled);
  for (const auto& seen : seen_["dup"])
    EXPECT_NE(seen.state, RequestState::kRejected) << seen.reason;
  EXPECT_EQ(daemon_->stats().rejected, 1u);
}

// A sensing update naming a node the plan does not have is refused without touching the
// executing request, which goes on with the next (good) update.
TEST_F(DaemonTest, SensingForUnknownNodeLeavesTheRequestAlone) {
  Submit("r1", "ok", kScene, "{}");
  AwaitStatus("r1", [](const auto& s) { return s.state == RequestState::kExecuting; });
  ASSERT_TRUE(branches_->WaitForData(10s));
  branches_->Take();
  sensing_->Write({"client", "r1", "nowhere", "exec", "true", 0, ""});
  ASSERT_TRUE(AwaitCounter([&] { return daemon_->stats().ignored == 1; }));
  sensing_->Write({"client", "r1", "s", "exec", "true", 0, ""});
  ASSERT_TRUE(branches_->WaitForData(10s));
  EXPECT_EQ(branches_->Take().size(), 1u);
  statuses_->WaitForData(100ms);
  AwaitStatus("r1", [](const auto& s) { return s.state == RequestState::kExecuting; });
  for (const auto& seen : seen_["r1"])
    EXPECT_FALSE(protocol::IsTerminal(seen.state)) << seen.reason;
}

// A request whose executor was lost fails with reason executor_lost once
// executor_lost_timeout_s passed without an executor coming back (it used to stay
// "executing" forever).
TEST_F(DaemonTest, ExecutorLostTimesOut) {
  StopDaemon();
  config_.limits.executor_lost_timeout_s = 0.3;
  StartDaemon();
  auto executor = std::make_unique<protocol::Participant>(config_.dds);
  auto exec_status = std::make_unique<protocol::Writer<protocol::ExecutionStatus>>(*executor);
  ASSERT_TRUE(exec_status->WaitForReaders(1, 10s));
  ASSERT_TRUE(AwaitCounter([&] { return daemon_->stats().executors_alive == 1; }));
  Submit("r1", "ok", kScene, "{}");
  AwaitStatus("r1", [](const auto& s) { return s.state == RequestState::kExecuting; });
  exec_status.reset();
  executor.reset();  // kaboum-exec crashed and nobody restarts it
  const auto lost = AwaitStatus("r1", [](const auto& s) { return s.phase == "executor_lost"; });
  EXPECT_EQ(lost.state, RequestState::kExecuting);
  const auto s = AwaitTerminal("r1");
  EXPECT_EQ(s.state, RequestState::kFailed);
  EXPECT_EQ(s.reason, protocol::reason::kExecutorLost);
  EXPECT_NE(s.message.find("executor_lost_timeout_s"), std::string::npos) << s.message;
  EXPECT_EQ(daemon_->stats().executor_lost, 1u);
}

// Requests re-queued from the journal at start were accepted before: all of them are
// queued even beyond queue_capacity (none dropped), while a new submission meanwhile is
// rejected queue_full.
TEST_F(DaemonTest, JournaledRequestsBypassQueueCapacityNewOnesDoNot) {
  StopDaemon();
  {
    Journal journal(state_.path() / "journal.jsonl");
    for (const char* id : {"j1", "j2", "j3"}) {
      journal.Accepted({"client", id, "block", "problem", "", kScene, R"({"execute":false})"});
    }
  }
  config_.limits.queue_capacity = 1;
  config_.workers = 1;
  StartDaemon();
  EXPECT_EQ(daemon_->stats().resumed, 3u);
  Submit("new", "ok");
  EXPECT_EQ(AwaitTerminal("new").reason, protocol::reason::kQueueFull);
  for (const char* id : {"j1", "j2", "j3"}) cancels_->Write({"client", id, "test over"});
  for (const char* id : {"j1", "j2", "j3"}) {
    EXPECT_EQ(AwaitTerminal(id).state, RequestState::kCancelled) << id;
  }
}

// Bad input case: an oversized payload gets reason payload_too_large; the daemon goes on.
TEST_F(DaemonTest, RejectsOversizedPayloadAndKeepsServing) {
  Submit("big", std::string(std::size_t{100} * 1024, 'x'));
  const auto s = AwaitTerminal("big");
  EXPECT_EQ(s.state, RequestState::kRejected);
  EXPECT_EQ(s.reason, protocol::reason::kPayloadTooLarge);
  Submit("after", "ok");
  EXPECT_EQ(AwaitTerminal("after").state, RequestState::kSucceeded);
}

// Cancelling a planning request stops it and reports why; others are still served.
TEST_F(DaemonTest, CancelsPlanningRequest) {
  Submit("slow", "block");
  AwaitStatus("slow", [](const auto& s) { return s.state == RequestState::kPlanning; });
  cancels_->Write({"client", "slow", "user asked"});
  const auto s = AwaitTerminal("slow");
  EXPECT_EQ(s.state, RequestState::kCancelled);
  EXPECT_EQ(s.reason, protocol::reason::kCancelled);
  Submit("next", "ok");
  EXPECT_EQ(AwaitTerminal("next").state, RequestState::kSucceeded);
}

// A request over its time limit is stopped and reports time_limit with the stop time.
TEST_F(DaemonTest, EnforcesTimeLimit) {
  Submit("slow", "block", kScene, R"({"execute":false,"time_limit_s":0.2})");
  const auto s = AwaitTerminal("slow");
  EXPECT_EQ(s.state, RequestState::kFailed);
  EXPECT_EQ(s.reason, protocol::reason::kTimeLimit);
  const json stats = json::parse(s.stats_json);
  EXPECT_GE(stats["stopped_after_s"].get<double>(), 0.2);
}

// A request accepted before a restart (still planning when the daemon stopped) is resumed
// from the journal by the next daemon.
TEST_F(DaemonTest, ResumesJournaledRequestsAfterRestart) {
  Submit("long", "block", kScene, R"({"execute":false,"time_limit_s":0.3})");
  AwaitStatus("long", [](const auto& s) { return s.state == RequestState::kPlanning; });
  StopDaemon();
  StartDaemon();
  EXPECT_EQ(daemon_->stats().resumed, 1u);
  // The resumed request runs into its time limit again and finishes this time.
  seen_.clear();
  const auto s =
      AwaitStatus("long", [](const auto& st) { return st.state == RequestState::kFailed; });
  EXPECT_EQ(s.reason, protocol::reason::kTimeLimit);
}

// Reload: a loader that throws changes nothing (counted, message kept); a valid one applies
// to the next request and names restart-only changes.
TEST_F(DaemonTest, ReloadRejectsBadConfigAndAppliesGoodOne) {
  auto bad = daemon_->Reload([]() -> ServerConfig { throw InvalidArgument("bad value x"); });
  EXPECT_FALSE(bad.applied);
  EXPECT_NE(bad.message.find("bad value x"), std::string::npos);
  EXPECT_EQ(daemon_->stats().config_reload_failures, 1u);
  ServerConfig next = config_;
  next.limits.max_payload_bytes = 2048;
  next.workers = config_.workers + 1;
  const auto good = daemon_->Reload([&] { return next; });
  EXPECT_TRUE(good.applied);
  EXPECT_NE(good.message.find("workers"), std::string::npos) << good.message;
  EXPECT_EQ(daemon_->stats().config_reloads, 1u);
  Submit("big", "ok", kScene, R"({"execute":false,"pad":")" + std::string(3000, 'x') + "\"}");
  EXPECT_EQ(AwaitTerminal("big").reason, protocol::reason::kPayloadTooLarge);
  Submit("small", "ok");
  EXPECT_EQ(AwaitTerminal("small").state, RequestState::kSucceeded);
}

// Beyond finished_retention, the oldest finished requests are forgotten (bounded memory);
// a forgotten id may be submitted again.
TEST_F(DaemonTest, ForgetsFinishedRequestsBeyondRetention) {
  StopDaemon();
  config_.limits.finished_retention = 2;
  StartDaemon();
  for (const char* id : {"a", "b", "c", "d"}) {
    Submit(id, "ok");
    EXPECT_EQ(AwaitTerminal(id).state, RequestState::kSucceeded);
  }
  EXPECT_EQ(daemon_->stats().forgotten, 2u);
  seen_.clear();
  Submit("a", "ok");
  EXPECT_EQ(AwaitTerminal("a").state, RequestState::kSucceeded);
}

// Forgotten requests leave no durable status or result behind and their slots are reused:
// a late joiner sees the statuses of the retained requests only, on at most retention + 1
// slots (the DDS instances stay bounded; Cyclone 0.10.2 never frees unregistered ones).
TEST_F(DaemonTest, ForgottenRequestsSlotsAreVacatedAndReused) {
  StopDaemon();
  config_.limits.finished_retention = 2;
  StartDaemon();
  const std::vector<std::string> ids = {"a", "b", "c", "d", "e", "f"};
  for (const auto& id : ids) {
    Submit(id, "ok");
    EXPECT_EQ(AwaitTerminal(id).state, RequestState::kSucceeded);
  }
  // The last finished request vacates the oldest retained one right after its own status,
  // so read until each slot's latest status and result name only retained requests.
  protocol::Participant late(config_.dds);
  protocol::Reader<protocol::PlanStatus> statuses(late);
  protocol::Reader<protocol::PlanResult> results(late);
  std::map<std::uint32_t, std::string> status_of, result_of;  // slot -> latest request id
  const auto named = [](const std::map<std::uint32_t, std::string>& latest) {
    std::set<std::string> out;
    for (const auto& [slot, id] : latest) {
      if (!id.empty()) out.insert(id);
    }
    return out;
  };
  const std::set<std::string> retained = {"e", "f"};
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while ((named(status_of) != retained || named(result_of) != retained) &&
         std::chrono::steady_clock::now() < deadline) {
    for (const auto& st : statuses.Take(256)) status_of[st.slot] = st.request_id;
    for (const auto& r : results.Take(64)) result_of[r.slot] = r.request_id;
    statuses.WaitForData(50ms);
  }
  EXPECT_EQ(named(status_of), retained);
  EXPECT_EQ(named(result_of), retained);
  std::set<std::uint32_t> slots;
  for (const auto& [slot, id] : status_of) slots.insert(slot);
  for (const auto& [slot, id] : result_of) slots.insert(slot);
  EXPECT_LE(slots.size(), 3u);
}

// A running daemon compacts its journal: 40 requests with journal_compact_bytes = 1 KiB
// leave a file that never held more than the bound, compactions counted in the stats, and
// a restart on the same state dir resumes nothing (every request finished).
TEST_F(DaemonTest, CompactsItsJournalWhileRunning) {
  StopDaemon();
  config_.journal_compact_bytes = 1024;
  config_.limits.finished_retention = 2;
  StartDaemon();
  const auto journal = state_.path() / "journal.jsonl";
  for (int i = 0; i < 40; ++i) {
    const std::string id = std::to_string(i) + "j";  // ("j" + to_string trips GCC 12 -Wrestrict)
    Submit(id, "ok");
    EXPECT_EQ(AwaitTerminal(id).state, RequestState::kSucceeded);
    // Nothing is pending between requests and the two finished requests kept have records
    // under 2 KiB, so the file is under max(1024, 2 x 2 x 2 KiB) plus a record.
    EXPECT_LE(std::filesystem::file_size(journal), 2u * 2u * 2048u + 2048u) << id;
  }
  const DaemonStats stats = daemon_->stats();
  EXPECT_GT(stats.journal_compactions, 0u);
  EXPECT_EQ(stats.journal_bytes, std::filesystem::file_size(journal));
  StopDaemon();
  StartDaemon();
  EXPECT_EQ(daemon_->stats().resumed, 0u);
}

}  // namespace
}  // namespace kaboum::server
