#pragma once
/// @file
/// Raw HTTP/1.1 over loopback for tests of the view's server: a request is sent exactly as
/// given (so malformed and hostile ones can be), the answer read until it is complete.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <string>

namespace kaboum::testing {

/// The length of a complete answer at the start of `answer` (headers and a body of its
/// Content-Length, or chunks up to the last one; none for HEAD), or 0 while incomplete.
inline std::size_t HttpAnswerLength(const std::string& answer, bool head) {
  const std::size_t end = answer.find("\r\n\r\n");
  if (end == std::string::npos) return 0;
  const std::size_t chunked = answer.find("\r\nTransfer-Encoding: chunked\r\n");
  if (chunked != std::string::npos && chunked < end && !head) {
    const std::size_t last = answer.find("\r\n0\r\n\r\n", end);
    return last == std::string::npos ? 0 : last + 7;
  }
  std::size_t length = 0;
  const std::string key = "\r\nContent-Length: ";
  const std::size_t at = answer.find(key);
  if (at != std::string::npos && at < end && !head)
    length = std::stoul(answer.substr(at + key.size()));
  return answer.size() >= end + 4 + length ? end + 4 + length : 0;
}

/// Sends `request` as it is to 127.0.0.1:port and returns the server's answer: one complete
/// response, or what came until it closed the connection (or 5 s passed without a byte).
/// "" if nothing listens there.
inline std::string HttpExchange(int port, const std::string& request) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return "";
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return "";
  }
  std::size_t sent = 0;
  while (sent < request.size()) {
    const ssize_t n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;  // the server may close early on a refused request
    sent += static_cast<std::size_t>(n);
  }
  std::string answer;
  char buffer[4096];
  pollfd p{fd, POLLIN, 0};
  while (::poll(&p, 1, 5000) > 0) {
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n <= 0) break;
    answer.append(buffer, static_cast<std::size_t>(n));
    if (HttpAnswerLength(answer, request.rfind("HEAD ", 0) == 0) > 0) break;
  }
  ::close(fd);
  return answer;
}

/// The status code of an answer ("HTTP/1.1 200 OK" → 200), -1 if it is not one.
inline int HttpStatus(const std::string& answer) {
  if (answer.size() < 12 || answer.rfind("HTTP/1.", 0) != 0) return -1;
  return std::stoi(answer.substr(9, 3));
}

/// The body of an answer.
inline std::string HttpBody(const std::string& answer) {
  const std::size_t at = answer.find("\r\n\r\n");
  return at == std::string::npos ? "" : answer.substr(at + 4);
}

/// GET `target` (closing the connection after the answer).
inline std::string HttpGet(int port, const std::string& target) {
  return HttpExchange(
      port, "GET " + target + " HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n");
}

}  // namespace kaboum::testing
