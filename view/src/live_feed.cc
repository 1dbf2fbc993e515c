// The live view of kaboumd (see live_feed.h): a DDS reader thread folds the daemon's and the
// executor's status samples into per-request state and an event log that the /events
// streams follow.

#include "kaboum/view/live_feed.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <iterator>
#include <map>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "kaboum/common/error.h"
#include "kaboum/protocol/dds.h"
#include "kaboum/protocol/messages.h"
#include "kaboum/view/web_dir.h"

namespace kaboum::view {

namespace {

using nlohmann::json;
namespace fs = std::filesystem;
using Key = std::pair<std::string, std::string>;  // client id, request id

// Events kept for streams that fall behind (a stream further behind ends; its page
// reconnects and starts from a snapshot).
constexpr std::size_t kEventLog = 4096;
// Samples kept per step instance between two takes (running, its progress updates and the
// outcome); the reader takes every 200 ms at most.
constexpr std::uint32_t kStepHistory = 64;
// Step samples folded at most per round, so statuses and plans are not held back.
constexpr std::size_t kStepBatch = 8192;

json ParseOrText(const std::string& text) {
  if (text.empty()) return nullptr;
  try {
    return json::parse(text);
  } catch (const json::exception&) {
    return text;
  }
}

}  // namespace

struct LiveFeed::Impl {
  LiveFeedOptions options;
  protocol::Participant participant;
  protocol::Reader<protocol::PlanStatus> statuses{participant};
  protocol::Reader<protocol::PlanResult> results{participant};
  // Every state of every step (a step that starts and ends between two takes still shows
  // its running state): the topic keeps the last value per step, this reader a history.
  protocol::Reader<protocol::ExecutionStatus> steps{participant, kStepHistory};
  protocol::WaitSet waitset{participant};
  HttpServer server;

  mutable std::mutex mutex;
  std::condition_variable changed;
  std::map<Key, json> requests;
  std::map<Key, std::string> documents;                      // scene_inline of the requests kept
  std::deque<Key> order;                                     // first seen first
  std::deque<std::pair<std::uint64_t, std::string>> events;  // id, SSE text
  std::uint64_t seq = 0;
  bool stopping = false;
  std::thread reader;

  explicit Impl(LiveFeedOptions o)
      : options(std::move(o)), participant(options.dds), server(options.http) {}

  json& RequestLocked(const std::string& client, const std::string& request) {
    const Key key{client, request};
    auto it = requests.find(key);
    if (it != requests.end()) return it->second;
    if (order.size() >= options.max_requests) {
      requests.erase(order.front());
      documents.erase(order.front());
      order.pop_front();
    }
    order.push_back(key);
    return requests[key] = json{{"client_id", client},
                                {"request_id", request},
                                {"status", nullptr},
                                {"plan", nullptr},
                                {"steps", json::array()}};
  }

  void PublishLocked(const char* type, const json& body) {
    ++seq;
    events.emplace_back(
        seq, "id: " + std::to_string(seq) + "\nevent: " + type + "\ndata: " + body.dump() + "\n\n");
    if (events.size() > kEventLog) events.pop_front();
  }

  json SnapshotLocked() const {
    json list = json::array();
    for (const Key& key : order) list.push_back(requests.at(key));
    return {{"seq", seq}, {"requests", std::move(list)}};
  }

  void Read() {
    waitset.Attach(statuses);
    waitset.Attach(results);
    waitset.Attach(steps);
    while (true) {
      {
        std::lock_guard lock(mutex);
        if (stopping) return;
      }
      waitset.Wait(std::chrono::milliseconds(200));
      std::vector<protocol::PlanStatus> s = statuses.Take(256);
      std::vector<protocol::PlanResult> r = results.Take(64);
      std::vector<protocol::ExecutionStatus> e = steps.Take(1024);
      while (e.size() < kStepBatch) {
        std::vector<protocol::ExecutionStatus> more = steps.Take(1024);
        if (more.empty()) break;
        e.insert(e.end(), std::make_move_iterator(more.begin()),
                 std::make_move_iterator(more.end()));
      }
      // A take returns the samples instance by instance; the executor stamps each from one
      // steady clock, so its samples in execution order are the stamps' order.
      std::stable_sort(e.begin(), e.end(), [](const auto& a, const auto& b) {
        return a.source != b.source ? a.source < b.source : a.stamp_ns < b.stamp_ns;
      });
      if (s.empty() && r.empty() && e.empty()) continue;
      std::lock_guard lock(mutex);
      for (const protocol::PlanStatus& x : s) {
        if (x.request_id.empty()) continue;
        json status{{"state", std::string(protocol::ToString(x.state))},
                    {"phase", x.phase},
                    {"progress", x.progress},
                    {"reason", x.reason},
                    {"message", x.message}};
        // The structured failures of a request that found no plan (tamp/failure.h: stage,
        // robot, link, body, distance), for the page to show where they happened.
        if (const json stats = ParseOrText(x.stats_json);
            stats.is_object() && stats.contains("failures") && stats["failures"].is_array()) {
          status["failures"] = stats["failures"];
        }
        RequestLocked(x.client_id, x.request_id)["status"] = status;
        PublishLocked("status", {{"client_id", x.client_id},
                                 {"request_id", x.request_id},
                                 {"status", std::move(status)}});
      }
      for (const protocol::PlanResult& x : r) {
        if (x.request_id.empty()) continue;
        json plan = x.found ? ParseOrText(x.plan_json) : json(nullptr);
        RequestLocked(x.client_id, x.request_id)["plan"] = plan;
        PublishLocked("plan", {{"client_id", x.client_id},
                               {"request_id", x.request_id},
                               {"found", x.found},
                               {"plan", std::move(plan)}});
      }
      for (const protocol::ExecutionStatus& x : e) {
        if (x.request_id.empty()) continue;  // a vacated slot
        json step{{"node_id", x.node_id},
                  {"action", x.action},
                  {"state", std::string(protocol::ToString(x.state))},
                  {"progress", x.progress},
                  {"message", x.message}};
        if (x.node_id == "__end__") step["world"] = ParseOrText(x.world_json);
        RequestLocked(x.client_id, x.request_id)["steps"].push_back(step);
        PublishLocked(
            "step",
            {{"client_id", x.client_id}, {"request_id", x.request_id}, {"step", std::move(step)}});
      }
      changed.notify_all();
    }
  }

  // The scene document of the request named by the query, or nullopt.
  std::optional<std::string> DocumentOf(const HttpRequest& r) const {
    std::lock_guard lock(mutex);
    const auto it =
        documents.find({r.param("client_id").value_or(""), r.param("request_id").value_or("")});
    if (it == documents.end()) return std::nullopt;
    return it->second;
  }

  std::optional<HttpReply> Scene(const HttpRequest& r) const {
    const std::optional<std::string> document = DocumentOf(r);
    if (!options.scenes || !document) return std::nullopt;
    const std::optional<json> scene = options.scenes->Scene(*document);
    if (!scene) return std::nullopt;
    return HttpReply{200, "application/json; charset=utf-8", scene->dump()};
  }

  std::optional<HttpReply> Step(const HttpRequest& r) const {
    const std::optional<std::string> document = DocumentOf(r);
    if (!options.scenes || !document) return std::nullopt;
    const std::string node_id = r.param("node").value_or("");
    json node;
    {
      std::lock_guard lock(mutex);
      const auto it =
          requests.find({r.param("client_id").value_or(""), r.param("request_id").value_or("")});
      if (it == requests.end()) return std::nullopt;
      node = FindNode(it->second["plan"], node_id);
    }
    if (node.is_null()) return std::nullopt;
    json motions = json::array();
    if (node.contains("trajectories") && node["trajectories"].is_array()) {
      for (const json& t : node["trajectories"]) {
        const std::string robot = t.value("robot", "");
        const json positions = t.value("positions", json::array());
        motions.push_back({{"robot", robot},
                           {"joints", t.value("joints", json::array())},
                           {"times", t.value("times", json::array())},
                           {"waypoints", positions},
                           {"links", options.scenes->LinkPoses(*document, robot, positions)},
                           {"held", options.scenes->HeldPoses(*document, robot, positions,
                                                              t.value("held", json::array()))}});
      }
    }
    return HttpReply{200, "application/json; charset=utf-8",
                     json{{"node", node_id},
                          {"action", node.value("action", "")},
                          {"motions", std::move(motions)}}
                         .dump()};
  }

  // The node with id `id` in a protocol plan tree (nested "next" / "branches"), or null.
  static json FindNode(const json& tree, const std::string& id) {
    std::vector<const json*> stack = {&tree};
    while (!stack.empty()) {
      const json& node = *stack.back();
      stack.pop_back();
      if (!node.is_object()) continue;
      if (node.contains("id") && node["id"].is_string() && node["id"] == id) return node;
      if (node.contains("branches") && node["branches"].is_object()) {
        for (const auto& [outcome, child] : node["branches"].items()) stack.push_back(&child);
      }
      if (node.contains("next")) stack.push_back(&node["next"]);
    }
    return nullptr;
  }

  void Stream(EventStream& out) {
    std::unique_lock lock(mutex);
    std::uint64_t sent = seq;
    std::string first = "retry: 500\n\nevent: snapshot\ndata: " + SnapshotLocked().dump() + "\n\n";
    lock.unlock();
    if (!out.Write(first)) return;
    lock.lock();
    while (!stopping && out.open()) {
      if (!changed.wait_for(lock, std::chrono::seconds(2),
                            [&] { return stopping || seq > sent; })) {
        lock.unlock();
        if (!out.Write(": keep-alive\n\n")) return;
        lock.lock();
        continue;
      }
      if (stopping) return;
      if (events.empty() || events.front().first > sent + 1) return;  // fell behind
      std::string batch;
      for (const auto& [id, text] : events) {
        if (id > sent) batch += text;
      }
      sent = seq;
      lock.unlock();
      if (!out.Write(batch)) return;
      lock.lock();
    }
  }
};

LiveFeed::LiveFeed(LiveFeedOptions options) {
  if (options.max_requests == 0) throw InvalidArgument("LiveFeed: max_requests must be >= 1");
  CheckHttpOptions(options.http);
  const fs::path web = options.web_dir.empty() ? fs::path(FindWebDir()) : options.web_dir;
  if (web.empty() || !fs::exists(web / "page" / "live.html")) {
    throw IoError("the live page (web/page/live.html) was not found" +
                  (options.web_dir.empty()
                       ? std::string(" beside the executable; set KABOUM_WEB_DIR")
                       : " in '" + options.web_dir.string() + "'"));
  }
  impl_ = std::make_unique<Impl>(std::move(options));
  Impl* impl = impl_.get();
  impl->server.Mount("/", web / "page");
  if (fs::exists(web / "node_modules" / "three" / "build" / "three.module.min.js"))
    impl->server.Mount("/three/", web / "node_modules" / "three");
  impl->server.Handle("/api/scene", [impl](const HttpRequest& r) { return impl->Scene(r); });
  impl->server.Handle("/api/step", [impl](const HttpRequest& r) { return impl->Step(r); });
  for (const char* list : {"/requests", "/api/requests"}) {
    impl->server.Handle(list, [impl](const HttpRequest&) -> std::optional<HttpReply> {
      std::lock_guard lock(impl->mutex);
      return HttpReply{200, "application/json; charset=utf-8", impl->SnapshotLocked().dump()};
    });
  }
  impl->server.HandleStream(
      "/events", [impl](const HttpRequest&, EventStream& out) { impl->Stream(out); },
      impl->options.max_streams);
  impl->reader = std::thread([impl] { impl->Read(); });
  try {
    impl->server.Start();
  } catch (...) {
    {
      std::lock_guard lock(impl->mutex);
      impl->stopping = true;
    }
    impl->waitset.Wake();
    impl->reader.join();
    throw;
  }
}

LiveFeed::~LiveFeed() {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->changed.notify_all();
  impl_->waitset.Wake();
  impl_->server.Stop();
  if (impl_->reader.joinable()) impl_->reader.join();
}

int LiveFeed::port() const { return impl_->server.port(); }

void LiveFeed::Submitted(const protocol::PlanRequest& request) {
  if (request.request_id.empty() || request.scene_inline.empty()) return;
  std::lock_guard lock(impl_->mutex);
  impl_->RequestLocked(request.client_id, request.request_id);
  impl_->documents[{request.client_id, request.request_id}] = request.scene_inline;
}

json LiveFeed::Snapshot() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->SnapshotLocked();
}

void ParseHttpAddress(const std::string& text, HttpOptions* options) {
  const std::size_t colon = text.rfind(':');
  const auto bad = [&text](const std::string& why) {
    return InvalidArgument("HTTP address '" + text + "': " + why +
                           " (expected HOST:PORT, e.g. 127.0.0.1:8080, or [::1]:8080)");
  };
  if (colon == std::string::npos || colon == 0) throw bad("no HOST:PORT");
  std::string host = text.substr(0, colon);
  const std::string port = text.substr(colon + 1);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  if (port.empty() || port.size() > 5 ||
      port.find_first_not_of("0123456789") != std::string::npos || std::stoi(port) > 65535) {
    throw bad("port '" + port + "' is not in 0..65535");
  }
  options->host = host;
  options->port = std::stoi(port);
}

}  // namespace kaboum::view
