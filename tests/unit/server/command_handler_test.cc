#include "kaboum/server/command_handler.h"

#include <gtest/gtest.h>

#include <thread>

#include "kaboum/common/hash.h"
#include "kaboum/server/journal.h"

namespace kaboum::server {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using Clock = CommandHandler::Clock;

const char* kScene = R"J({"name":"s","externs":{"isReachable":[["l0","left"]]},
  "world":{"locations":{"l0":[0,0,0]}},"actions":{}})J";

class NullSink final : public RequestSink {
 public:
  void PublishStatus(const protocol::PlanStatus&) override {}
  void PublishResult(protocol::PlanResult) override {}
  void PublishBranch(protocol::PlanBranch) override {}
  void Vacate(std::uint32_t, std::size_t) override {}
};

// Real scene store (memory only), uploads and request table; no DDS.
struct Fixture {
  SceneStore scenes;
  SceneUploads uploads{scenes};
  Journal journal;
  NullSink sink;
  RequestTable table{journal, sink, {}, "test"};
  CommandHandler handler{scenes, uploads, table, [] { return json{{"accepted", 0}}; }};

  CommandOutcome Answer(const std::string& verb, const std::string& args = "") {
    auto answer = handler.Handle({"c", "k", verb, args}, Clock::now());
    EXPECT_TRUE(answer.has_value()) << verb;
    return answer ? *answer : CommandOutcome(MakeFailure("none", "no answer"));
  }
  // Polls a waiting scene.put until it is answered (bounded).
  CommandOutcome AwaitPut() {
    for (int i = 0; i < 2000; ++i) {
      auto answered = handler.Poll(Clock::now());
      if (!answered.empty()) return answered[0].outcome;
      std::this_thread::sleep_for(5ms);
    }
    ADD_FAILURE() << "the scene.put was never answered";
    return MakeFailure("none", "no answer");
  }
};

// Every verb parses to its command; bad arguments and unknown verbs are failures that say
// what was expected.
TEST(ParseCommand, TypesEveryVerbAndRejectsTheRest) {
  auto put = ParseCommand("scene.put", R"({"hash":"abc","count":3})");
  ASSERT_TRUE(put);
  EXPECT_EQ(std::get<ScenePut>(*put).hash, "abc");
  auto rm = ParseCommand("scene.rm", R"({"hash":"abc"})");
  ASSERT_TRUE(rm);
  EXPECT_EQ(std::get<SceneRemove>(*rm).hash, "abc");
  EXPECT_TRUE(std::holds_alternative<SceneList>(*ParseCommand("scene.list", "")));
  EXPECT_TRUE(std::holds_alternative<ListRequests>(*ParseCommand("list", "{}")));
  EXPECT_TRUE(std::holds_alternative<ShowStats>(*ParseCommand("stats", "")));
  for (const char* args : {"{", "[1]", R"({"hash":3})"}) {
    auto bad = ParseCommand("scene.rm", args);
    ASSERT_FALSE(bad) << args;
    EXPECT_EQ(bad.error().kind, "bad_arguments") << args;
    EXPECT_EQ(bad.error().message.rfind("bad arguments: ", 0), 0u) << bad.error().message;
  }
  auto unknown = ParseCommand("scene.mv", "");
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().kind, "unknown_command");
  EXPECT_EQ(unknown.error().message,
            "unknown command 'scene.mv', expected scene.put|scene.list|scene.rm|list|stats");
}

// An uploaded scene is answered once preprocessed; it is then listed and removable once.
TEST(CommandHandler, ScenePutListRemove) {
  Fixture f;
  EXPECT_EQ(f.Answer("scene.list")->message, "0 scenes");
  const std::string hash = ContentHasher().Add(kScene).hex();
  for (const auto& c : MakeChunks(kScene, 64)) f.uploads.Add(c, 1 << 20);
  const json args = {{"hash", hash}};
  auto put = f.handler.Handle({"c", "put", "scene.put", args.dump()}, Clock::now());
  if (!put) put = f.AwaitPut();
  ASSERT_TRUE(*put) << put->error().message;
  EXPECT_EQ((*put)->message, "scene " + hash + " stored");
  EXPECT_EQ((*put)->body["name"], "s");
  EXPECT_EQ(f.handler.waiting(), 0u);
  auto list = f.Answer("scene.list");
  ASSERT_TRUE(list);
  ASSERT_EQ(list->body.size(), 1u);
  EXPECT_EQ(list->body[0]["hash"], hash);
  EXPECT_EQ(f.Answer("scene.rm", args.dump())->message, "removed");
  auto again = f.Answer("scene.rm", args.dump());
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().kind, "unknown_scene");
}

// A put whose chunks never arrive waits, and fails once its wait is over; a put of a scene
// whose upload was bad fails with the reason.
TEST(CommandHandler, ScenePutTimesOutOrReportsABadUpload) {
  Fixture f;
  const auto t0 = Clock::now();
  EXPECT_FALSE(f.handler.Handle({"c", "k", "scene.put", R"({"hash":"missing"})"}, t0));
  EXPECT_TRUE(f.handler.Poll(t0 + 1s).empty());
  auto late = f.handler.Poll(t0 + 11s);
  ASSERT_EQ(late.size(), 1u);
  EXPECT_EQ(late[0].command.command_id, "k");
  ASSERT_FALSE(late[0].outcome);
  EXPECT_EQ(late[0].outcome.error().kind, "upload_incomplete");

  auto chunks = MakeChunks(R"({"externs":{"isReachable":[["l0", 3]]}})", 1 << 10);
  for (const auto& c : chunks) f.uploads.Add(c, 1 << 20);
  const json args = {{"hash", chunks[0].scene_hash}};
  auto put = f.handler.Handle({"c", "bad", "scene.put", args.dump()}, Clock::now());
  if (!put) put = f.AwaitPut();
  ASSERT_FALSE(*put);
  EXPECT_EQ(put->error().kind, "bad_scene");
  EXPECT_NE(put->error().message.find("isReachable"), std::string::npos) << put->error().message;
}

// "list" shows the table's requests; "stats" answers the daemon's body; a bad command is
// answered at once with its failure.
TEST(CommandHandler, ListsRequestsAndStats) {
  Fixture f;
  {
    auto lock = f.table.Lock();
    f.table.Accept({"c", "r1", "d", "p", "", "", ""}, CheckedRequest{}, false);
  }
  auto list = f.Answer("list");
  ASSERT_TRUE(list);
  EXPECT_EQ(list->message, "1 requests");
  EXPECT_EQ(list->body[0]["request_id"], "r1");
  EXPECT_EQ(list->body[0]["state"], "accepted");
  EXPECT_EQ(f.Answer("stats")->body["accepted"], 0);
  EXPECT_EQ(f.Answer("nope").error().kind, "unknown_command");
}

}  // namespace
}  // namespace kaboum::server
