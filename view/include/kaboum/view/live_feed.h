#pragma once
/// @file
/// The live view of a running kaboumd (`kaboumd --http 127.0.0.1:P`): a DDS client of the
/// daemon's status topics (PlanStatus, PlanResult, ExecutionStatus: what any client sees)
/// that serves, on an HttpServer,
///   /live.html, /live.js  the live page (web/page): the request list and, per request, its
///                         plan tree with each step's state and the executor's events;
///   /requests             JSON {"seq", "requests": [REQUEST...]}, REQUEST =
///                         {"client_id", "request_id", "status", "plan", "steps"} with
///                         status {"state", "phase", "progress", "reason", "message"}, plan
///                         the plan tree (protocol/plan_tree.h) or null, steps every
///                         ExecutionStatus seen in arrival order ({"node_id", "action",
///                         "state", "progress", "message"}, "world" on the "__end__" step);
///   /events               a server-sent event stream: first a "snapshot" event (the body
///                         of /requests), then "status", "plan" and "step" events (the
///                         REQUEST fields they change, with client_id and request_id),
///                         each with an increasing id, and a comment every 2 s. It asks
///                         browsers to reconnect after 500 ms (`retry`), and every
///                         connection starts with a fresh snapshot, so a page that lost
///                         the daemon (a restart) shows the current state again.
/// Read-only like every view server (HttpServer's refusals; a non-loopback address needs
/// HttpOptions::allow_remote). At most max_requests requests are kept (the oldest dropped).
///
/// Thread safety: one thread reads DDS; the HTTP workers read the state under a mutex.

#include <cstddef>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "kaboum/protocol/topics.h"
#include "kaboum/view/http_server.h"

namespace kaboum::view {

/// Options of a LiveFeed.
struct LiveFeedOptions {
  HttpOptions http;
  /// The web folder (page/live.html); view::FindWebDir() when empty.
  std::filesystem::path web_dir;
  /// The daemon's DDS domain (in kaboumd: its own configuration).
  protocol::DdsConfig dds;
  /// Requests kept, >= 1.
  std::size_t max_requests = 256;
  /// Open event streams at once.
  std::size_t max_streams = 8;
};

class LiveFeed {
 public:
  /// Joins the DDS domain and starts serving. Throws InvalidArgument for a non-loopback
  /// host without allow_remote, IoError for a missing page or an address that cannot be
  /// bound (and what protocol::Participant throws).
  explicit LiveFeed(LiveFeedOptions options);
  ~LiveFeed();
  LiveFeed(const LiveFeed&) = delete;
  LiveFeed& operator=(const LiveFeed&) = delete;

  /// The bound port.
  int port() const;
  /// The body of /requests.
  nlohmann::json Snapshot() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Parses "HOST:PORT" or "[V6]:PORT" (PORT 0..65535) into options.host / options.port.
/// Throws InvalidArgument naming the text and what was expected.
void ParseHttpAddress(const std::string& text, HttpOptions* options);

}  // namespace kaboum::view
