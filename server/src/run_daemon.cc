#include "kaboum/server/run_daemon.h"

#include <chrono>
#include <memory>
#include <thread>

#include "kaboum/common/check.h"
#include "kaboum/server/daemon.h"
#include "kaboum/server/knowledge_backend.h"
#include "kaboum/server/systemd_notify.h"

namespace kaboum::server {

void RunDaemon(const ServerFlags& flags, const DaemonControl& control) {
  KABOUM_DEMAND(control.stop != nullptr && control.reload != nullptr);
  const ServerConfig config = BuildServerConfig(flags);
  const auto caches = config.cache_dir.empty() ? config.state_dir : config.cache_dir;
  auto backend = std::make_unique<KnowledgeBackend>(caches.empty() ? std::filesystem::path{}
                                                                   : caches / "externs");
  Daemon daemon(config, std::move(backend));
  if (control.on_request) daemon.ObserveRequests(control.on_request);
  // Destroyed before the daemon: what on_started was given is still valid in on_stopped.
  struct Stopped {
    const std::function<void()>& on_stopped;
    ~Stopped() {
      if (on_stopped) on_stopped();
    }
  } stopped{control.on_stopped};
  if (control.on_started) control.on_started(config, daemon.scenes());
  std::atomic<bool> done{false};
  std::thread notify([&] {
    if (!daemon.WaitReady(std::chrono::seconds(60))) return;
    SystemdNotifier::Ready("serving");
    const auto period = SystemdNotifier::watchdog_interval();
    auto next = std::chrono::steady_clock::now();
    while (!done) {
      if (control.reload->exchange(false)) {
        SystemdNotifier::Reloading();
        const auto r = daemon.Reload([&] { return BuildServerConfig(flags); });
        SystemdNotifier::Ready(r.applied ? "serving (configuration reloaded)"
                                         : "serving (configuration reload rejected)");
      }
      if (period && std::chrono::steady_clock::now() >= next) {
        SystemdNotifier::Watchdog();
        next = std::chrono::steady_clock::now() + *period / 2;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  try {
    daemon.Run(*control.stop);
  } catch (...) {
    done = true;
    notify.join();
    throw;
  }
  done = true;
  SystemdNotifier::Stopping("stopped");
  notify.join();
}

}  // namespace kaboum::server
