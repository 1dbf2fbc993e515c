#pragma once
/// @file
/// A small read-only HTTP server for the 3D view (`kaboum view`): static files from a few
/// mounted folders and JSON endpoints answered by callbacks, on cpp-httplib.
///
/// What it refuses, and how:
/// - binding to an address that is not loopback (127.0.0.0/8, ::1, localhost) unless
///   HttpOptions::allow_remote is set (Start throws InvalidArgument);
/// - methods other than GET and HEAD: 405 with `Allow: GET, HEAD`;
/// - request bodies and declared Content-Length above max_request_bytes: 413; request lines
///   and headers above cpp-httplib's limits (8192 bytes each): 414 / 400;
/// - malformed request lines and headers: 400 (cpp-httplib's parser);
/// - paths with a ".." segment, a NUL byte or a backslash: 403; paths whose canonical form
///   (symbolic links resolved) leaves the mounted folder: 403; anything else not found: 404;
/// - responses above max_response_bytes (a file or an endpoint's answer): 500 naming the limit.
/// Every answer carries `Cache-Control: no-store` and `X-Content-Type-Options: nosniff`.

#include <cstddef>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

namespace kaboum::view {

/// Options of an HttpServer.
struct HttpOptions {
  /// Address to bind: a loopback address unless allow_remote.
  std::string host = "127.0.0.1";
  /// TCP port; 0 picks a free one (HttpServer::port() tells which).
  int port = 0;
  /// Permits a non-loopback host (the view then serves anyone who can reach the address).
  bool allow_remote = false;
  /// Largest answer body (bytes) a file or endpoint may produce.
  std::size_t max_response_bytes = std::size_t{64} << 20;
  /// Largest request body (bytes); GET and HEAD need none.
  std::size_t max_request_bytes = std::size_t{16} << 10;
};

/// What an endpoint is asked: the decoded path and query parameters.
struct HttpRequest {
  std::string path;
  std::multimap<std::string, std::string> params;
  /// The first value of parameter `name`, or nullopt.
  std::optional<std::string> param(const std::string& name) const;
};

/// An endpoint's answer.
struct HttpReply {
  int status = 200;
  /// "application/json; charset=utf-8" (a bare "application/json" would be compressed by
  /// cpp-httplib with slow brotli, see ContentTypeFor).
  std::string content_type = "application/json; charset=utf-8";
  std::string body;
};

/// The open connection of an event stream (HttpServer::HandleStream).
class EventStream {
 public:
  virtual ~EventStream() = default;
  /// Sends `bytes` now; false once the client went away or the server stops.
  virtual bool Write(std::string_view bytes) = 0;
  /// False once the server stops (or a write failed): the handler should return.
  virtual bool open() const = 0;
};

/// A streaming endpoint: runs on the connection's worker thread for as long as it writes
/// (a server-sent event stream, `text/event-stream`), returning when it is done or the
/// stream closed. The response limit does not apply to it.
using StreamHandler = std::function<void(const HttpRequest&, EventStream&)>;

/// An endpoint: nullopt answers 404. An exception answers 400 (kaboum::InvalidArgument,
/// kaboum::ParseError) or 500 (anything else) with its message.
using HttpHandler = std::function<std::optional<HttpReply>(const HttpRequest&)>;

/// True for 127.0.0.0/8, ::1 and "localhost".
bool IsLoopbackHost(const std::string& host);

/// Throws InvalidArgument for a non-loopback host without allow_remote or a port outside
/// 0..65535 (what Start refuses), so a caller can refuse bad options before other work.
void CheckHttpOptions(const HttpOptions& options);

/// The Content-Type the server sends for a file name (by extension).
std::string ContentTypeFor(const std::filesystem::path& file);

/// The server. Configure with Mount / Handle, then Start; Stop (or the destructor) ends it.
class HttpServer {
 public:
  explicit HttpServer(HttpOptions options = {});
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  /// Serves the files under `dir` at URL prefix `prefix` (starts and ends with '/'; a
  /// folder's index.html answers for it). Throws InvalidArgument for a bad prefix or a
  /// missing folder. Call before Start.
  void Mount(const std::string& prefix, const std::filesystem::path& dir);
  /// Answers paths equal to `path`, or starting with it when it ends with '/', with
  /// `handler` (checked before the mounts, longest match first). Call before Start.
  void Handle(const std::string& path, HttpHandler handler);
  /// Answers GET `path` (exactly) with an event stream written by `handler`; at most
  /// `max_streams` at once (more: 503), since each holds one of the server's 16 workers.
  /// Call before Start.
  void HandleStream(const std::string& path, StreamHandler handler, std::size_t max_streams = 8);

  /// Binds and serves on a background thread; returns the port. Throws InvalidArgument for
  /// a non-loopback host without allow_remote or a port outside 0..65535, IoError when the
  /// address cannot be bound.
  int Start();
  /// Stops serving and joins the thread. Idempotent.
  void Stop();
  /// Blocks until Stop is called (from another thread or a signal handler's thread).
  void Wait();
  int port() const { return port_; }
  const HttpOptions& options() const { return options_; }

 private:
  struct Impl;
  HttpOptions options_;
  int port_ = 0;
  std::unique_ptr<Impl> impl_;
};

}  // namespace kaboum::view
