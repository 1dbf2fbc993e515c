#pragma once
/// @file
/// kaboumd's body, apart from its command line and signal handlers: the configuration
/// from the flags (file, then flags), the knowledge backend with its extern cache, the
/// Daemon serving until `stop`, the systemd notifications (READY once serving, WATCHDOG at
/// half the unit's period, RELOADING / READY around a reload, STOPPING at the end) and the
/// configuration reload whenever `reload` is set (SIGHUP): the file and the same flags are
/// read again and the live part applied (Daemon::Reload; a bad file is logged and the
/// running configuration stays).

#include <atomic>
#include <functional>

#include "kaboum/protocol/messages.h"
#include "kaboum/server/config.h"
#include "kaboum/server/scene_store.h"

namespace kaboum::server {

/// What drives RunDaemon from outside (kaboumd's signal handlers set both flags).
struct DaemonControl {
  /// Serving ends once this is true (SIGTERM, SIGINT).
  const std::atomic<bool>* stop = nullptr;
  /// Set to reload the configuration (SIGHUP); RunDaemon clears it when it reloads.
  std::atomic<bool>* reload = nullptr;
  /// Called with the configuration once the daemon has joined DDS and opened its state,
  /// before it serves (kaboumd starts its live view and installs its signal handlers
  /// there, so a signal before that kills it), and the daemon's scene store (Daemon::scenes,
  /// valid until RunDaemon returns).
  std::function<void(const ServerConfig&, SceneStore&)> on_started;
  /// Called once serving ended (also when it failed), before the daemon and its scene
  /// store are destroyed (kaboumd stops its live view there).
  std::function<void()> on_stopped;
  /// Called on the DDS thread with every PlanRequest the daemon takes (Daemon::ObserveRequests).
  std::function<void(const protocol::PlanRequest&)> on_request;
};

/// Runs kaboumd until `*control.stop`. Requests in flight stay journaled and resume on the
/// next start. Throws what BuildServerConfig and the Daemon's constructor throw (a bad
/// configuration, an unwritable state folder, DDS that cannot start).
void RunDaemon(const ServerFlags& flags, const DaemonControl& control);

}  // namespace kaboum::server
