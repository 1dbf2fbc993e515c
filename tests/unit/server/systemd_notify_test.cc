#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdlib>
#include <string>

#include "kaboum/server/systemd_notify.h"
#include "kaboum/testing/data.h"

namespace kaboum::server {
namespace {

// A fake service manager: a Unix datagram socket that $NOTIFY_SOCKET points at.
class FakeNotifySocket {
 public:
  FakeNotifySocket() : path_((dir_.path() / "notify").string()) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    path_.copy(addr.sun_path, sizeof(addr.sun_path) - 1);
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
    timeval timeout{5, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
    ::setenv("NOTIFY_SOCKET", path_.c_str(), 1);
  }
  ~FakeNotifySocket() {
    ::unsetenv("NOTIFY_SOCKET");
    ::unsetenv("WATCHDOG_USEC");
    ::close(fd_);
  }
  std::string Receive() {
    char buffer[4096];
    const ssize_t n = ::recv(fd_, buffer, sizeof(buffer), 0);
    return n > 0 ? std::string(buffer, static_cast<std::size_t>(n)) : std::string{};
  }

 private:
  testing::TempDir dir_{"kaboum-notify"};
  std::string path_;
  int fd_ = -1;
};

// Without $NOTIFY_SOCKET every call is a harmless no-op that reports success.
TEST(SystemdNotify, NoOpOutsideSystemd) {
  ::unsetenv("NOTIFY_SOCKET");
  EXPECT_FALSE(SystemdNotifier::enabled());
  EXPECT_TRUE(SystemdNotifier::Ready("loaded"));
  EXPECT_FALSE(SystemdNotifier::watchdog_interval().has_value());
}

// READY, STATUS, WATCHDOG and STOPPING reach the manager's socket in the sd_notify format.
TEST(SystemdNotify, MessagesReachFakeManager) {
  FakeNotifySocket manager;
  ASSERT_TRUE(SystemdNotifier::enabled());
  ASSERT_TRUE(SystemdNotifier::Ready("3 scenes\nloaded"));
  EXPECT_EQ(manager.Receive(), "READY=1\nSTATUS=3 scenes loaded");
  ASSERT_TRUE(SystemdNotifier::Status("planning request 7"));
  EXPECT_EQ(manager.Receive(), "STATUS=planning request 7");
  ASSERT_TRUE(SystemdNotifier::Watchdog());
  EXPECT_EQ(manager.Receive(), "WATCHDOG=1");
  ASSERT_TRUE(SystemdNotifier::Stopping("draining"));
  EXPECT_EQ(manager.Receive(), "STOPPING=1\nSTATUS=draining");
}

// WatchdogSec= reaches the process as WATCHDOG_USEC; the interval is read back from it.
TEST(SystemdNotify, WatchdogIntervalFromEnvironment) {
  FakeNotifySocket manager;
  ::setenv("WATCHDOG_USEC", "2000000", 1);
  const auto interval = SystemdNotifier::watchdog_interval();
  ASSERT_TRUE(interval.has_value());
  EXPECT_EQ(interval->count(), 2000000);
}

}  // namespace
}  // namespace kaboum::server
