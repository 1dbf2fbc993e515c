// The view's HTTP server over real loopback sockets: raw requests (so malformed and hostile
// ones can be sent as they are) against a running kaboum::view::HttpServer.

#include "kaboum/view/http_server.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "kaboum/common/error.h"
#include "kaboum/testing/data.h"
#include "kaboum/testing/http.h"

namespace kaboum::view {
namespace {

namespace fs = std::filesystem;

using testing::HttpBody;
using testing::HttpExchange;
using testing::HttpGet;
using testing::HttpStatus;

std::string Exchange(int port, const std::string& request) { return HttpExchange(port, request); }
int Status(const std::string& answer) { return HttpStatus(answer); }
std::string Body(const std::string& answer) { return HttpBody(answer); }
std::string Get(int port, const std::string& target) { return HttpGet(port, target); }

void WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// A served folder `root/page` with index.html, a sub-folder and a secret beside it.
class HttpServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    page_ = tmp_.path() / "page";
    fs::create_directories(page_ / "sub");
    WriteFile(page_ / "index.html", "<html>kaboum</html>");
    WriteFile(page_ / "sub" / "a.js", "export const a = 1;");
    WriteFile(tmp_.path() / "secret.txt", "secret");
    fs::create_symlink(tmp_.path() / "secret.txt", page_ / "link.txt");
  }
  int Serve(const HttpOptions& options = {}) {
    server_ = std::make_unique<HttpServer>(options);
    server_->Mount("/", page_);
    server_->Handle("/api/echo", [](const HttpRequest& r) -> std::optional<HttpReply> {
      return HttpReply{200, "application/json", "{\"x\":\"" + r.param("x").value_or("") + "\"}"};
    });
    server_->Handle("/api/none",
                    [](const HttpRequest&) -> std::optional<HttpReply> { return std::nullopt; });
    server_->Handle("/api/bad", [](const HttpRequest&) -> std::optional<HttpReply> {
      throw InvalidArgument("bad q: expected 6 numbers");
    });
    server_->Handle("/api/big", [](const HttpRequest&) -> std::optional<HttpReply> {
      return HttpReply{200, "text/plain", std::string(5000, 'x')};
    });
    return server_->Start();
  }
  testing::TempDir tmp_{"kaboum-http"};
  fs::path page_;
  std::unique_ptr<HttpServer> server_;
};

TEST_F(HttpServerTest, ServesFilesEndpointsAndHead) {
  const int port = Serve();
  const std::string index = Get(port, "/");
  EXPECT_EQ(Status(index), 200);
  EXPECT_EQ(Body(index), "<html>kaboum</html>");
  EXPECT_NE(index.find("Content-Type: text/html"), std::string::npos);
  EXPECT_NE(index.find("Cache-Control: no-store"), std::string::npos);
  EXPECT_EQ(Body(Get(port, "/sub/a.js")), "export const a = 1;");
  EXPECT_EQ(Body(Get(port, "/api/echo?x=42")), "{\"x\":\"42\"}");
  EXPECT_EQ(Status(Get(port, "/api/none")), 404);
  const std::string bad = Get(port, "/api/bad");
  EXPECT_EQ(Status(bad), 400);
  EXPECT_NE(Body(bad).find("expected 6 numbers"), std::string::npos);
  EXPECT_EQ(Status(Get(port, "/missing.html")), 404);
  const std::string head =
      Exchange(port, "HEAD /index.html HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(Status(head), 200);
  EXPECT_EQ(Body(head), "");
}

TEST_F(HttpServerTest, RefusesPathsOutsideItsRoots) {
  const int port = Serve();
  for (const char* target :
       {"/../secret.txt", "/%2e%2e/secret.txt", "/sub/../../secret.txt",
        "/sub/%2E%2E/%2e%2e/secret.txt", "/..%2fsecret.txt", "/sub\\..\\..\\secret.txt"}) {
    const std::string answer = Get(port, target);
    EXPECT_EQ(Status(answer), 403) << target;
    EXPECT_EQ(answer.find("secret\n"), std::string::npos) << target;
  }
  // A symbolic link inside the root that points outside it.
  EXPECT_EQ(Status(Get(port, "/link.txt")), 403);
  EXPECT_EQ(Status(Get(port, "/%00index.html")), 403);
}

TEST_F(HttpServerTest, RefusesMethodsOtherThanGetAndHead) {
  const int port = Serve();
  for (const std::string& method :
       std::vector<std::string>{"POST", "PUT", "DELETE", "PATCH", "OPTIONS"}) {
    const std::string answer =
        Exchange(port, method +
                           " /index.html HTTP/1.1\r\nHost: localhost\r\nContent-Length: "
                           "2\r\nConnection: close\r\n\r\nhi");
    EXPECT_EQ(Status(answer), 405) << method;
    EXPECT_NE(answer.find("Allow: GET, HEAD"), std::string::npos) << method;
  }
  EXPECT_EQ(Body(Get(port, "/index.html")), "<html>kaboum</html>");  // nothing was written
}

TEST_F(HttpServerTest, RefusesOversizedRequests) {
  HttpOptions options;
  options.max_request_bytes = 1024;
  const int port = Serve(options);
  const std::string body(4096, 'b');
  EXPECT_EQ(
      Status(Exchange(
          port,
          "GET / HTTP/1.1\r\nHost: localhost\r\nContent-Length: 4096\r\nConnection: close\r\n\r\n" +
              body)),
      413);
  EXPECT_EQ(Status(Exchange(
                port,
                "GET / HTTP/1.1\r\nHost: localhost\r\nContent-Length: 99999999999999999999999\r\n"
                "Connection: close\r\n\r\n")),
            413);
  const std::string long_uri = Get(port, "/" + std::string(10000, 'a'));
  EXPECT_EQ(Status(long_uri), 414);
  const std::string long_header =
      Exchange(port, "GET / HTTP/1.1\r\nHost: localhost\r\nX-Big: " + std::string(10000, 'h') +
                         "\r\nConnection: close\r\n\r\n");
  EXPECT_NE(Status(long_header), 200);
}

TEST_F(HttpServerTest, RefusesMalformedRequests) {
  const int port = Serve();
  for (const std::string& request :
       {std::string("GARBAGE\r\n\r\n"), std::string("GET\r\n\r\n"),
        std::string("GET / HTTP/1.1 extra\r\n\r\n"), std::string("BREW / HTTP/1.1\r\n\r\n"),
        std::string("GET / HTTP/1.1\r\nContent-Length: twelve\r\n\r\n")}) {
    const std::string answer = Exchange(port, request);
    EXPECT_TRUE(answer.empty() || Status(answer) == 400)
        << request << " -> " << answer.substr(0, 40);
  }
  EXPECT_EQ(Status(Get(port, "/")), 200);  // still serving
}

TEST_F(HttpServerTest, LimitsEveryResponse) {
  HttpOptions options;
  options.max_response_bytes = 1000;
  WriteFile(page_ / "large.txt", std::string(2000, 'l'));
  const int port = Serve(options);
  const std::string file = Get(port, "/large.txt");
  EXPECT_EQ(Status(file), 500);
  EXPECT_NE(Body(file).find("exceeds the response limit of 1000"), std::string::npos);
  EXPECT_EQ(Status(Get(port, "/api/big")), 500);
  EXPECT_EQ(Status(Get(port, "/index.html")), 200);
}

TEST(HttpServer, BindsLoopbackOnlyUnlessAllowed) {
  EXPECT_TRUE(IsLoopbackHost("127.0.0.1"));
  EXPECT_TRUE(IsLoopbackHost("127.1.2.3"));
  EXPECT_TRUE(IsLoopbackHost("::1"));
  EXPECT_TRUE(IsLoopbackHost("localhost"));
  EXPECT_FALSE(IsLoopbackHost("0.0.0.0"));
  EXPECT_FALSE(IsLoopbackHost("192.168.1.2"));
  EXPECT_FALSE(IsLoopbackHost("example.org"));
  HttpOptions options;
  options.host = "0.0.0.0";
  HttpServer refused(options);
  EXPECT_THROW(refused.Start(), InvalidArgument);
  options.allow_remote = true;
  HttpServer allowed(options);
  EXPECT_GT(allowed.Start(), 0);
  allowed.Stop();
  HttpOptions bad_port;
  bad_port.port = 70000;
  EXPECT_THROW(HttpServer(bad_port).Start(), InvalidArgument);
  HttpServer first;
  HttpOptions same;
  same.port = first.Start();
  HttpServer second(same);
  EXPECT_THROW(second.Start(), IoError);  // the port is taken: no silent sharing of it
  HttpServer server;
  EXPECT_THROW(server.Mount("nope", "/"), InvalidArgument);
  EXPECT_THROW(server.Mount("/x/", "/definitely/not/a/folder"), InvalidArgument);
}

// An event stream: its bytes arrive as written (text/event-stream, not compressed), at most
// max_streams are open at once (503 beyond), and Stop ends one that is still open.
TEST(HttpServerStreamTest, StreamsLimitsOpenStreamsAndStopsThem) {
  HttpServer server;
  std::atomic<bool> release{false};
  std::atomic<int> entered{0};
  server.HandleStream(
      "/events",
      [&](const HttpRequest& r, EventStream& out) {
        out.Write("data: " + r.param("x").value_or("") + "\n\n");
        ++entered;
        while (out.open() && !release) std::this_thread::sleep_for(std::chrono::milliseconds(5));
      },
      1);
  const int port = server.Start();
  std::string first, third;
  const auto wait_entered = [&](int n) {
    for (int i = 0; i < 1000 && entered < n; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    return entered >= n;
  };
  std::thread a([&] { first = Get(port, "/events?x=1"); });
  if (!wait_entered(1)) {
    release = true;
    a.join();
    FAIL() << "the first stream never started: " << first;
  }
  const std::string second = Get(port, "/events?x=busy");
  EXPECT_EQ(Status(second), 503) << second;
  release = true;
  a.join();
  EXPECT_EQ(Status(first), 200) << first;
  EXPECT_NE(first.find("Content-Type: text/event-stream\r\n"), std::string::npos) << first;
  EXPECT_NE(first.find("data: 1"), std::string::npos) << first;

  release = false;
  // The first stream's slot is given back once its connection is done, just after its client
  // read the end: a client that comes right then may still be refused.
  std::thread b([&] {
    for (int i = 0; i < 200; ++i) {
      third = Get(port, "/events?x=2");
      if (Status(third) != 503) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  });
  EXPECT_TRUE(wait_entered(2));
  server.Stop();
  b.join();
  EXPECT_NE(third.find("data: 2"), std::string::npos) << third;
}

}  // namespace
}  // namespace kaboum::view
