// kaboumd: the KABouM planning daemon (see server/include/kaboum/server/daemon.h).
#include <csignal>
#include <iostream>

#include <CLI/CLI.hpp>

#include "kaboum/protocol/dds.h"
#include "kaboum/server/daemon.h"
#include "kaboum/server/knowledge_backend.h"
#include "kaboum/server/systemd_notify.h"

namespace {
std::atomic<bool> g_stop{false};
extern "C" void OnSignal(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"kaboumd: the KABouM planning daemon"};
  std::string config_path, state_dir, level, xml, tag;
  int domain = -1, workers = 0;
  app.add_option("-c,--config", config_path, "JSON configuration (deploy/config/kaboumd.json)");
  app.add_option("--state-dir", state_dir, "journal and disk caches (empty: memory only)");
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
    if (workers > 0) config.workers = workers;
    if (domain >= 0) config.dds.domain_id = static_cast<std::uint32_t>(domain);
    if (!tag.empty()) config.dds.xml = kaboum::protocol::LoopbackXml(tag);
    if (!xml.empty()) config.dds.xml = xml;
    if (!level.empty()) config.log_level = level;
    auto backend = std::make_unique<kaboum::server::KnowledgeBackend>(
        config.state_dir.empty() ? std::filesystem::path{} : config.state_dir / "externs");
    kaboum::server::Daemon daemon(config, std::move(backend));
    std::signal(SIGTERM, OnSignal);
    std::signal(SIGINT, OnSignal);
    std::thread notify([&] {
      if (daemon.WaitReady(std::chrono::seconds(30))) kaboum::server::SystemdNotifier::Ready("serving");
    });
    daemon.Run(g_stop);
    kaboum::server::SystemdNotifier::Stopping("stopped");
    notify.join();
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "kaboumd: error: " << e.what() << "\n";
    return 1;
  }
}
