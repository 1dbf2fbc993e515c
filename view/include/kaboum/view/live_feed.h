#pragma once
/// @file
/// The live view of a running kaboumd (`kaboumd --http 127.0.0.1:P`): a DDS client of the
/// daemon's status topics (PlanStatus, PlanResult, ExecutionStatus: what any client sees)
/// that serves, on an HttpServer,
///   /live.html, /live.js  the live page (web/page): the request list and, per request, its
///                         plan tree with each step's state and the executor's events;
///   /requests, /api/requests  JSON {"seq", "requests": [REQUEST...]}, REQUEST =
///                         {"client_id", "request_id", "status", "plan", "steps"} with
///                         status {"state", "phase", "progress", "reason", "message"} (and
///                         "failures": the status stats' structured failures, if any), plan
///                         the plan tree (protocol/plan_tree.h) or null, steps every
///                         ExecutionStatus seen in arrival order ({"node_id", "action",
///                         "state", "progress", "message"}, "world" on the "__end__" step);
///   /events               a server-sent event stream: first a "snapshot" event (the body
///                         of /requests), then "status", "plan" and "step" events (the
///                         REQUEST fields they change, with client_id and request_id),
///                         each with an increasing id, and a comment every 2 s. It asks
///                         browsers to reconnect after 500 ms (`retry`), and every
///                         connection starts with a fresh snapshot, so a page that lost
///                         the daemon (a restart) shows the current state again;
///   /api/scene?client_id=C&request_id=R  the 3D scene document of request R (tamp/scene_view.h),
///                         from its PlanRequest's scene (handed over by Submitted, so a
///                         request taken before the feed started has none):
///                         404 without LiveFeedOptions::scenes or a geometric scene;
///   /api/step?client_id=C&request_id=R&node=N  the motions of plan node N, from its joint
///                         trajectories in the plan tree: {"node", "action", "motions":
///                         [{"robot", "joints", "times", "waypoints": [q...], "links":
///                         [[POSE per link] per waypoint], "held": [null | {"object",
///                         "type", "pose": POSE} per waypoint]}]} (404: no such node);
///   /three/...            three.js (web/node_modules/three), for the page's 3D view.
/// Read-only like every view server (HttpServer's refusals; a non-loopback address needs
/// HttpOptions::allow_remote). At most max_requests requests are kept (the oldest dropped).
///
/// Thread safety: one thread reads DDS; the HTTP workers read the state under a mutex.

#include <cstddef>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "kaboum/protocol/messages.h"
#include "kaboum/protocol/topics.h"
#include "kaboum/view/http_server.h"

namespace kaboum::view {

/// The geometry behind the live page's 3D view, supplied by the daemon (view/ knows no
/// geometry). Called from the HTTP workers, concurrently: implementations are thread-safe.
class LiveScenes {
 public:
  virtual ~LiveScenes() = default;
  /// The scene document (tamp/scene_view.h) of a PlanRequest's scene_inline text; nullopt
  /// for a scene without geometry. Throws InvalidArgument for a document it cannot load.
  virtual std::optional<nlohmann::json> Scene(const std::string& document) = 0;
  /// The link poses of robot `robot` of that scene at each of `positions` (an array of
  /// joint value arrays): one array of POSE per position. Throws InvalidArgument for an
  /// unknown robot or a position of the wrong size.
  virtual nlohmann::json LinkPoses(const std::string& document, const std::string& robot,
                                   const nlohmann::json& positions) = 0;
  /// The world pose of what robot `robot` holds at each of `positions`: one entry per
  /// position, null or {"object", "type", "pose": POSE}, from a trajectory's "held" runs
  /// (tamp/trajectory_export.h: the tool's pose times X_TO). Throws as LinkPoses.
  virtual nlohmann::json HeldPoses(const std::string& document, const std::string& robot,
                                   const nlohmann::json& positions, const nlohmann::json& held) = 0;
};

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
  /// The requests' 3D scenes; none: /api/scene and /api/step answer 404 (the page shows no 3D).
  std::shared_ptr<LiveScenes> scenes;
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
  /// Records a request's scene document (PlanRequest::scene_inline) for /api/scene and
  /// /api/step; kaboumd calls it with every request it takes. Thread safe.
  void Submitted(const protocol::PlanRequest& request);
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
