// kaboumd: the KABouM planning daemon (see server/include/kaboum/server/daemon.h).
// Signals: SIGTERM/SIGINT stop (requests in flight stay journaled and resume on restart);
// SIGHUP is acknowledged (configuration changes take effect on restart).
#include <csignal>
#include <iostream>
#include <thread>

#include <CLI/CLI.hpp>

#include "kaboum/protocol/dds.h"
#include "kaboum/server/daemon.h"
#include "kaboum/server/knowledge_backend.h"
#include "kaboum/server/systemd_notify.h"

namespace {
std::atomic<bool> g_stop{false};
std::atomic<bool> g_hup{false};
extern "C" void OnSignal(int) { g_stop = true; }
extern "C" void OnHup(int) { g_hup = true; }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"kaboumd: the KABouM planning daemon"};
  std::string config_path, state_dir, cache_dir, level, xml, tag;
  int domain = -1, workers = 0;
  app.add_option("-c,--config", config_path, "JSON configuration (deploy/config/kaboumd.json)");
  app.add_option("--state-dir", state_dir, "journal folder (empty: nothing survives a restart)");
  app.add_option("--cache-dir", cache_dir, "scene and extern* caches (default: the state dir)");
  app.add_option("--workers", workers, "planning worker threads");
  app.add_option("--domain", domain, "DDS domain id (default $KABOUM_DDS_DOMAIN or 0)");
  app.add_option("--dds-tag", tag, "discovery tag of the loopback configuration");
  app.add_option("--dds-xml", xml, "Cyclone XML configuration (overrides loopback)");
  app.add_option("--log-level", level, "trace|debug|info|warn|error|off");
  CLI11_PARSE(app, argc, argv);
  try {
    kaboum::server::ServerConfig config;
    config.dds = kaboum::protocol::DefaultDdsConfig();
    if (!config_path.empty()) config = kaboum::server::LoadServerConfig(config_path, config);
    if (!state_dir.empty()) config.state_dir = state_dir;
    if (!cache_dir.empty()) config.cache_dir = cache_dir;
    if (workers > 0) config.workers = workers;
    if (domain >= 0) config.dds.domain_id = static_cast<std::uint32_t>(domain);
    if (!tag.empty()) config.dds.xml = kaboum::protocol::LoopbackXml(tag);
    if (!xml.empty()) config.dds.xml = xml;
    if (!level.empty()) config.log_level = level;
    const auto caches = config.cache_dir.empty() ? config.state_dir : config.cache_dir;
    auto backend = std::make_unique<kaboum::server::KnowledgeBackend>(
        caches.empty() ? std::filesystem::path{} : caches / "externs");
    kaboum::server::Daemon daemon(config, std::move(backend));
    std::signal(SIGTERM, OnSignal);
    std::signal(SIGINT, OnSignal);
    std::signal(SIGHUP, OnHup);
    std::atomic<bool> done{false};
    // systemd: READY once serving, WATCHDOG at half the unit's period, RELOADING on SIGHUP.
    std::thread notify([&] {
      using kaboum::server::SystemdNotifier;
      if (!daemon.WaitReady(std::chrono::seconds(60))) return;
      SystemdNotifier::Ready("serving");
      const auto period = SystemdNotifier::watchdog_interval();
      auto next = std::chrono::steady_clock::now();
      while (!done) {
        if (g_hup.exchange(false)) {
          SystemdNotifier::Reloading();
          std::cerr << "kaboumd: SIGHUP: configuration changes take effect on restart\n";
          SystemdNotifier::Ready("serving");
        }
        if (period && std::chrono::steady_clock::now() >= next) {
          SystemdNotifier::Watchdog();
          next = std::chrono::steady_clock::now() + *period / 2;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    });
    daemon.Run(g_stop);
    done = true;
    kaboum::server::SystemdNotifier::Stopping("stopped");
    notify.join();
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "kaboumd: error: " << e.what() << "\n";
    return 1;
  }
}
