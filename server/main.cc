// kaboumd: the KABouM planning daemon (see server/include/kaboum/server/daemon.h): parses the
// command line and runs server::RunDaemon (run_daemon.h). Signals: SIGTERM/SIGINT stop
// (requests in flight stay journaled and resume on restart); SIGHUP re-reads the
// configuration (file + the same flags), validates it and applies the live part (limits,
// queue, time limits, retention, log level); a bad file is rejected with a log line and the
// running configuration stays.
#include <malloc.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <iostream>

#include "kaboum/common/exit_code.h"
#include "kaboum/protocol/dds_options.h"
#include "kaboum/server/run_daemon.h"
#include "kaboum/view/live_feed.h"
#include "live_scenes.h"

namespace {
std::atomic<bool> g_stop{false};
std::atomic<bool> g_hup{false};
extern "C" void OnSignal(int) { g_stop = true; }
extern "C" void OnHup(int) { g_hup = true; }
}  // namespace

int main(int argc, char** argv) {
  // Two malloc arenas for all threads, set before any thread starts: with glibc's default
  // (an arena per thread) the DDS threads' per-request churn and the workers fragment
  // several arenas and resident memory creeps up while the live heap is flat (docs/deploy.md,
  // Soak). Two, not one, so two planning workers do not serialise on one arena lock.
  ::mallopt(M_ARENA_MAX, 2);
  CLI::App app{"kaboumd: the KABouM planning daemon"};
  kaboum::server::ServerFlags f;
  app.add_option("-c,--config", f.config_path, "JSON configuration (deploy/config/kaboumd.json)");
  app.add_option("--state-dir", f.state_dir, "journal folder (empty: nothing survives a restart)");
  app.add_option("--cache-dir", f.cache_dir, "scene and extern* caches (default: the state dir)");
  app.add_option("--scene-root", f.scene_roots,
                 "folder TAMP scenes may read robot files from (repeatable; the first is the base "
                 "of a scene's dir)");
  app.add_option("--max-memory-scenes", f.max_memory_scenes,
                 "preprocessed scenes kept in memory (LRU)");
  app.add_option("--journal-compact-bytes", f.journal_compact_bytes,
                 "compact the journal while running beyond this size (and 2x its pending records)");
  app.add_option("--workers", f.workers, "planning worker threads");
  app.add_option("--queue-capacity", f.queue_capacity, "requests waiting for a worker");
  app.add_option("--finished-retention", f.finished_retention, "finished requests kept");
  app.add_option("--max-payload-bytes", f.max_payload_bytes, "largest PlanRequest");
  app.add_option("--max-scene-bytes", f.max_scene_bytes, "largest scene (inline or uploaded)");
  app.add_option("--max-memory-bytes", f.max_memory_bytes, "planner state memory per request");
  app.add_option("--default-time-limit", f.default_time_limit_s,
                 "seconds when a request gives none");
  app.add_option("--max-time-limit", f.max_time_limit_s,
                 "upper bound on a request's time limit (s)");
  app.add_option("--executor-lost-timeout", f.executor_lost_timeout_s,
                 "seconds an executing request waits for a lost executor before it fails");
  app.add_option("--log-level", f.log_level, "trace|debug|info|warn|error|off");
  app.add_option("--http", f.http, "serve the live view on HOST:PORT (e.g. 127.0.0.1:8090)");
  app.add_flag("--http-allow-remote", f.http_allow_remote,
               "permit a non-loopback --http host (no authentication: trusted networks only)");
  app.add_flag("--cluster", f.cluster,
               "several kaboumd on this DDS domain: claim requests, take over lost daemons' "
               "(every daemon of the domain sets it; docs/deploy.md)");
  kaboum::protocol::AddDdsOptions(app, f.dds);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return kaboum::ToInt(kaboum::ExitCodeForUsage(app.exit(e)));
  }
  try {
    kaboum::ThrowIfInternalErrorTestHook();
    kaboum::server::DaemonControl control;
    control.stop = &g_stop;
    control.reload = &g_hup;
    // The live view: a DDS client of the daemon's status topics (view/live_feed.h).
    std::unique_ptr<kaboum::view::LiveFeed> live;
    control.on_started = [&live](const kaboum::server::ServerConfig& config,
                                 kaboum::server::SceneStore& scenes) {
      if (!config.http.empty()) {
        kaboum::view::LiveFeedOptions lo;
        kaboum::view::ParseHttpAddress(config.http, &lo.http);
        lo.http.allow_remote = config.http_allow_remote;
        lo.dds = config.dds;
        lo.scenes = kaboum::server::MakeLiveScenes(scenes);
        live = std::make_unique<kaboum::view::LiveFeed>(std::move(lo));
        std::cout << "kaboumd: live view at http://" << config.http << "/live.html" << std::endl;
      }
      std::signal(SIGTERM, OnSignal);
      std::signal(SIGINT, OnSignal);
      std::signal(SIGHUP, OnHup);
    };
    control.on_stopped = [&live] { live.reset(); };
    control.on_request = [&live](const kaboum::protocol::PlanRequest& r) {
      if (live) live->Submitted(r);
    };
    kaboum::server::RunDaemon(f, control);
    return kaboum::ToInt(kaboum::ExitCode::kSuccess);
  } catch (const std::exception& e) {
    std::cerr << "kaboumd: error: " << e.what() << "\n";
    return kaboum::ToInt(kaboum::ExitCodeForException(e));
  }
}
