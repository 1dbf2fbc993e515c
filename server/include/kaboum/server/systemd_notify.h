#pragma once
/// @file
/// systemd service notification (Type=notify units): READY once scenes are loaded, STATUS
/// lines, WATCHDOG keep-alives while the planner makes progress, STOPPING on drain. A thin
/// wrapper over libsystemd's sd_notify; every call is a no-op when $NOTIFY_SOCKET is unset
/// (not started by systemd), so code can call it unconditionally.

#include <chrono>
#include <optional>
#include <string>

namespace kaboum::server {

/// Sends state changes to the service manager. Thread-safe (each call is one datagram).
class SystemdNotifier {
 public:
  /// True when a service manager listens ($NOTIFY_SOCKET set).
  static bool enabled();
  /// The watchdog period the unit requested (WatchdogSec=), if any; kick at half of it.
  static std::optional<std::chrono::microseconds> watchdog_interval();

  /// READY=1 plus an optional STATUS line. Returns false if the message could not be sent.
  static bool Ready(const std::string& status = {});
  /// STATUS=<text>: shown by `systemctl status`. Newlines are replaced by spaces.
  static bool Status(const std::string& status);
  /// WATCHDOG=1: proof of progress.
  static bool Watchdog();
  /// RELOADING=1 (on SIGHUP, before re-reading configuration); send Ready() after.
  static bool Reloading();
  /// STOPPING=1 (on SIGTERM, while draining).
  static bool Stopping(const std::string& status = {});
};

}  // namespace kaboum::server
