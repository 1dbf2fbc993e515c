#include "kaboum/view/http_server.h"

#include <arpa/inet.h>
#include <httplib.h>
#include <sys/socket.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include "kaboum/common/error.h"

namespace kaboum::view {

namespace fs = std::filesystem;

namespace {

struct MountPoint {
  std::string prefix;
  fs::path root;  // canonical
};

// A path segment ".." (after percent-decoding), a NUL byte or a backslash: never served.
bool SuspiciousPath(const std::string& path) {
  if (path.find('\0') != std::string::npos || path.find('\\') != std::string::npos) return true;
  std::size_t start = 0;
  while (start <= path.size()) {
    std::size_t end = path.find('/', start);
    if (end == std::string::npos) end = path.size();
    if (path.compare(start, end - start, "..") == 0) return true;
    start = end + 1;
  }
  return false;
}

// Whether canonical path `p` is `root` or inside it.
bool Inside(const fs::path& p, const fs::path& root) {
  auto r = root.begin();
  auto q = p.begin();
  for (; r != root.end(); ++r, ++q) {
    if (q == p.end() || *q != *r) return false;
  }
  return true;
}

void Refuse(httplib::Response& res, int status, const std::string& why) {
  res.status = status;
  res.set_content(why + "\n", "text/plain; charset=utf-8");
}

}  // namespace

std::optional<std::string> HttpRequest::param(const std::string& name) const {
  const auto it = params.find(name);
  if (it == params.end()) return std::nullopt;
  return it->second;
}

bool IsLoopbackHost(const std::string& host) {
  if (host == "localhost" || host == "::1" || host == "[::1]") return true;
  in_addr addr{};
  if (::inet_pton(AF_INET, host.c_str(), &addr) != 1) return false;
  return (ntohl(addr.s_addr) >> 24) == 127;
}

std::string ContentTypeFor(const fs::path& file) {
  // cpp-httplib compresses text/*, exactly "application/json" and "application/javascript"
  // with brotli at its slowest quality when the browser accepts it (seconds per megabyte on
  // a loaded machine): scripts and JSON are named with a charset so they go uncompressed.
  static const std::map<std::string, std::string> kTypes = {
      {".html", "text/html; charset=utf-8"},
      {".js", "application/javascript; charset=utf-8"},
      {".mjs", "application/javascript; charset=utf-8"},
      {".css", "text/css; charset=utf-8"},
      {".json", "application/json; charset=utf-8"},
      {".svg", "image/svg+xml"},
      {".png", "image/png"},
      {".glb", "model/gltf-binary"},
      {".gltf", "model/gltf+json"},
      {".txt", "text/plain; charset=utf-8"},
      {".md", "text/plain; charset=utf-8"}};
  const auto it = kTypes.find(file.extension().string());
  return it == kTypes.end() ? "application/octet-stream" : it->second;
}

struct HttpServer::Impl {
  httplib::Server server;
  std::vector<MountPoint> mounts;
  std::vector<std::pair<std::string, HttpHandler>> handlers;  // longest first
  struct Stream {
    StreamHandler handler;
    std::size_t max = 0;
    std::size_t open = 0;  // guarded by mutex
  };
  std::map<std::string, std::shared_ptr<Stream>> streams;
  std::atomic<bool> stopping{false};
  std::thread thread;
  std::mutex mutex;
  std::condition_variable stopped_cv;
  bool stopped = false;
  bool started = false;
};

HttpServer::HttpServer(HttpOptions options)
    : options_(std::move(options)), impl_(std::make_unique<Impl>()) {}

HttpServer::~HttpServer() { Stop(); }

void HttpServer::Mount(const std::string& prefix, const fs::path& dir) {
  if (prefix.empty() || prefix.front() != '/' || prefix.back() != '/') {
    throw InvalidArgument("HttpServer::Mount: prefix '" + prefix + "' must start and end with '/'");
  }
  std::error_code ec;
  const fs::path root = fs::canonical(dir, ec);
  if (ec || !fs::is_directory(root)) {
    throw InvalidArgument("HttpServer::Mount: '" + dir.string() + "' is not a folder");
  }
  impl_->mounts.push_back({prefix, root});
  std::stable_sort(
      impl_->mounts.begin(), impl_->mounts.end(),
      [](const MountPoint& a, const MountPoint& b) { return a.prefix.size() > b.prefix.size(); });
}

void HttpServer::Handle(const std::string& path, HttpHandler handler) {
  if (path.empty() || path.front() != '/') {
    throw InvalidArgument("HttpServer::Handle: path '" + path + "' must start with '/'");
  }
  impl_->handlers.emplace_back(path, std::move(handler));
  std::stable_sort(impl_->handlers.begin(), impl_->handlers.end(),
                   [](const auto& a, const auto& b) { return a.first.size() > b.first.size(); });
}

void HttpServer::HandleStream(const std::string& path, StreamHandler handler,
                              std::size_t max_streams) {
  if (path.empty() || path.front() != '/') {
    throw InvalidArgument("HttpServer::HandleStream: path '" + path + "' must start with '/'");
  }
  auto stream = std::make_shared<Impl::Stream>();
  stream->handler = std::move(handler);
  stream->max = max_streams;
  impl_->streams[path] = std::move(stream);
}

namespace {

// An event stream over cpp-httplib's chunked content provider's sink.
class SinkStream : public EventStream {
 public:
  SinkStream(httplib::DataSink& sink, const std::atomic<bool>& stopping)
      : sink_(sink), stopping_(stopping) {}
  bool Write(std::string_view bytes) override {
    if (!open()) return false;
    if (!sink_.write(bytes.data(), bytes.size())) failed_ = true;
    return !failed_;
  }
  bool open() const override { return !failed_ && !stopping_ && sink_.is_writable(); }

 private:
  httplib::DataSink& sink_;
  const std::atomic<bool>& stopping_;
  bool failed_ = false;
};

}  // namespace

void CheckHttpOptions(const HttpOptions& options) {
  if (!IsLoopbackHost(options.host) && !options.allow_remote) {
    throw InvalidArgument(
        "HttpServer: '" + options.host +
        "' is not a loopback address; serving it needs the explicit allow-remote flag");
  }
  if (options.port < 0 || options.port > 65535) {
    throw InvalidArgument("HttpServer: port " + std::to_string(options.port) +
                          " is outside 0..65535");
  }
}

int HttpServer::Start() {
  if (impl_->started) throw InvalidArgument("HttpServer::Start: already started");
  CheckHttpOptions(options_);
  httplib::Server& server = impl_->server;
  Impl* impl = impl_.get();
  const HttpOptions limits = options_;
  server.set_payload_max_length(limits.max_request_bytes);
  // Browsers open idle connections ahead of use; each holds a worker while it waits, so
  // keep more workers than a browser's connections per host and let idle ones go soon.
  // cpp-httplib's default also sets SO_REUSEPORT, which lets a second server bind the same
  // port and take half of the connections: keep SO_REUSEADDR (restarts) only.
  server.set_socket_options([](socket_t sock) {
    int yes = 1;
    ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  server.new_task_queue = [] { return new httplib::ThreadPool(16); };
  server.set_keep_alive_max_count(100);
  server.set_keep_alive_timeout(1);
  server.set_read_timeout(5, 0);
  server.set_write_timeout(5, 0);
  server.set_default_headers(
      {{"Cache-Control", "no-store"}, {"X-Content-Type-Options", "nosniff"}});

  server.set_pre_routing_handler([limits](const httplib::Request& req, httplib::Response& res) {
    if (req.method != "GET" && req.method != "HEAD") {
      res.set_header("Allow", "GET, HEAD");
      res.set_header("Connection", "close");
      Refuse(res, 405,
             "method " + req.method + " not allowed: this server is read-only (GET, HEAD)");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (req.has_header("Content-Length")) {
      const std::string value = req.get_header_value("Content-Length");
      const bool digits =
          !value.empty() && value.size() <= 19 &&
          std::all_of(value.begin(), value.end(), [](char c) { return c >= '0' && c <= '9'; });
      const bool huge =
          !value.empty() && value.size() > 19 &&
          std::all_of(value.begin(), value.end(), [](char c) { return c >= '0' && c <= '9'; });
      if (!digits && !huge) {
        res.set_header("Connection", "close");
        Refuse(res, 400, "malformed Content-Length '" + value + "': expected a byte count");
        return httplib::Server::HandlerResponse::Handled;
      }
      const std::size_t length = huge ? SIZE_MAX : std::stoull(value);
      if (length > limits.max_request_bytes) {
        res.set_header("Connection", "close");
        Refuse(res, 413,
               "request body of " + value + " bytes exceeds the limit of " +
                   std::to_string(limits.max_request_bytes));
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });

  server.Get(".*", [impl, limits](const httplib::Request& req, httplib::Response& res) {
    const std::string& path = req.path;
    if (SuspiciousPath(path)) return Refuse(res, 403, "path refused: " + path);
    if (const auto it = impl->streams.find(path); it != impl->streams.end()) {
      const std::shared_ptr<Impl::Stream> stream = it->second;
      {
        std::lock_guard lock(impl->mutex);
        if (stream->open >= stream->max) {
          return Refuse(res, 503,
                        "too many open streams on " + path + " (at most " +
                            std::to_string(stream->max) + ")");
        }
        ++stream->open;
      }
      // The slot is given back when the last copy of the provider goes (cpp-httplib copies
      // responses, so its resource releaser may run before the stream ends).
      const std::shared_ptr<void> slot(nullptr, [impl, stream](void*) {
        std::lock_guard lock(impl->mutex);
        --stream->open;
      });
      HttpRequest request{path, {}};
      for (const auto& [k, v] : req.params) request.params.emplace(k, v);
      res.set_header("X-Accel-Buffering", "no");
      res.set_chunked_content_provider(
          // Exactly this type: cpp-httplib compresses (and so buffers) any other text/ type.
          "text/event-stream", [impl, stream, request, slot](std::size_t, httplib::DataSink& sink) {
            SinkStream out(sink, impl->stopping);
            try {
              stream->handler(request, out);
            } catch (const std::exception&) {
              // The stream ends; the client reconnects.
            }
            sink.done();
            return true;
          });
      return;
    }
    for (const auto& [prefix, handler] : impl->handlers) {
      const bool match = prefix.back() == '/' ? path.rfind(prefix, 0) == 0 : path == prefix;
      if (!match) continue;
      HttpRequest request{path, {}};
      for (const auto& [k, v] : req.params) request.params.emplace(k, v);
      std::optional<HttpReply> reply;
      try {
        reply = handler(request);
      } catch (const InvalidArgument& e) {
        return Refuse(res, 400, e.what());
      } catch (const ParseError& e) {
        return Refuse(res, 400, e.what());
      } catch (const std::exception& e) {
        return Refuse(res, 500, e.what());
      }
      if (!reply) return Refuse(res, 404, "not found: " + path);
      if (reply->body.size() > limits.max_response_bytes) {
        return Refuse(res, 500,
                      "answer of " + std::to_string(reply->body.size()) +
                          " bytes exceeds the response limit of " +
                          std::to_string(limits.max_response_bytes));
      }
      res.status = reply->status;
      res.set_content(reply->body, reply->content_type.c_str());
      return;
    }
    for (const MountPoint& mount : impl->mounts) {
      if (path.rfind(mount.prefix, 0) != 0) continue;
      fs::path file = mount.root / path.substr(mount.prefix.size());
      std::error_code ec;
      if (fs::is_directory(file, ec)) file /= "index.html";
      const fs::path canonical = fs::weakly_canonical(file, ec);
      if (ec || !Inside(canonical, mount.root)) return Refuse(res, 403, "path refused: " + path);
      if (!fs::is_regular_file(canonical, ec)) return Refuse(res, 404, "not found: " + path);
      const std::uintmax_t size = fs::file_size(canonical, ec);
      if (ec) return Refuse(res, 404, "not found: " + path);
      if (size > limits.max_response_bytes) {
        return Refuse(res, 500,
                      "file of " + std::to_string(size) + " bytes exceeds the response limit of " +
                          std::to_string(limits.max_response_bytes));
      }
      std::ifstream in(canonical, std::ios::binary);
      std::string body(static_cast<std::size_t>(size), '\0');
      if (!in.read(body.data(), static_cast<std::streamsize>(size))) {
        return Refuse(res, 500, "cannot read " + path);
      }
      res.set_content(body, ContentTypeFor(canonical).c_str());
      return;
    }
    Refuse(res, 404, "not found: " + path);
  });

  int port = options_.port;
  if (port == 0) {
    port = server.bind_to_any_port(options_.host);
    if (port <= 0) throw IoError("HttpServer: cannot bind " + options_.host + " (any port)");
  } else if (!server.bind_to_port(options_.host, port)) {
    throw IoError("HttpServer: cannot bind " + options_.host + ":" + std::to_string(port) +
                  " (in use, or not a local address)");
  }
  port_ = port;
  impl_->started = true;
  impl_->thread = std::thread([impl] {
    impl->server.listen_after_bind();
    std::lock_guard lock(impl->mutex);
    impl->stopped = true;
    impl->stopped_cv.notify_all();
  });
  return port_;
}

void HttpServer::Stop() {
  if (!impl_ || !impl_->started) return;
  impl_->stopping = true;  // event streams return, so their workers can be joined
  // stop() only acts once the listening loop runs: repeat it until the thread is done.
  {
    std::unique_lock lock(impl_->mutex);
    while (!impl_->stopped) {
      impl_->server.stop();
      impl_->stopped_cv.wait_for(lock, std::chrono::milliseconds(10));
    }
  }
  if (impl_->thread.joinable()) impl_->thread.join();
}

void HttpServer::Wait() {
  std::unique_lock lock(impl_->mutex);
  impl_->stopped_cv.wait(lock, [this] { return impl_->stopped || !impl_->started; });
}

}  // namespace kaboum::view
