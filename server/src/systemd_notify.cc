#include "kaboum/server/systemd_notify.h"

#include <systemd/sd-daemon.h>

#include <algorithm>
#include <cstdlib>

namespace kaboum::server {
namespace {

std::string OneLine(std::string text) {
  std::replace(text.begin(), text.end(), '\n', ' ');
  return text;
}

bool Send(const std::string& message) {
  // sd_notify returns > 0 when sent, 0 when $NOTIFY_SOCKET is unset, < 0 on error.
  return sd_notify(/*unset_environment=*/0, message.c_str()) >= 0;
}

}  // namespace

bool SystemdNotifier::enabled() { return std::getenv("NOTIFY_SOCKET") != nullptr; }

std::optional<std::chrono::microseconds> SystemdNotifier::watchdog_interval() {
  uint64_t usec = 0;
  if (sd_watchdog_enabled(/*unset_environment=*/0, &usec) > 0 && usec > 0)
    return std::chrono::microseconds(usec);
  return std::nullopt;
}

bool SystemdNotifier::Ready(const std::string& status) {
  return Send(status.empty() ? "READY=1" : "READY=1\nSTATUS=" + OneLine(status));
}
bool SystemdNotifier::Status(const std::string& status) {
  return Send("STATUS=" + OneLine(status));
}
bool SystemdNotifier::Watchdog() { return Send("WATCHDOG=1"); }
bool SystemdNotifier::Reloading() { return Send("RELOADING=1"); }
bool SystemdNotifier::Stopping(const std::string& status) {
  return Send(status.empty() ? "STOPPING=1" : "STOPPING=1\nSTATUS=" + OneLine(status));
}

}  // namespace kaboum::server
