// kaboum-exec: the executor process (see drivers/include/kaboum/drivers/executor_service.h):
// parses the command line, adds the systemd notifications and runs drivers::RunExecutor.
// Signals: SIGTERM/SIGINT stop the robot safely and exit.
#include <malloc.h>
#include <spdlog/spdlog.h>
#include <systemd/sd-daemon.h>

#include <CLI/CLI.hpp>
#include <csignal>
#include <iostream>

#include "kaboum/common/exit_code.h"
#include "kaboum/drivers/executor_service.h"
#include "kaboum/protocol/dds_options.h"

namespace {
std::atomic<bool> g_stop{false};
extern "C" void OnSignal(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
  // One malloc arena for all threads, set before Cyclone DDS starts its threads: with
  // glibc's default (an arena per thread, up to 8 per core) the DDS receive threads'
  // per-request churn (discovery of each client that comes and goes) spread over several
  // arenas, and the executor's resident memory creeps up while its live heap stays flat
  // (docs/deploy.md, Soak). The executor allocates little; contention is
  // not a concern.
  ::mallopt(M_ARENA_MAX, 1);
  CLI::App app{"kaboum-exec: follows KABouM plan trees on the robot drivers"};
  kaboum::drivers::ExecutorFlags flags;
  std::string level = "info";
  app.add_option("-c,--config", flags.config_path,
                 "JSON configuration (deploy/config/kaboum-exec.json)");
  app.add_option("--hidden-world", flags.hidden_world,
                 "hidden-world JSON answering sensing (simulation)");
  app.add_option("--time-scale", flags.time_scale, "simulated seconds per second (0 = instant)");
  app.add_option("--state-dir", flags.state_dir,
                 "folder of the execution journal (executions.jsonl)");
  kaboum::protocol::AddDdsOptions(app, flags.dds);
  app.add_option("--log-level", level, "trace|debug|info|warn|error");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return kaboum::ToInt(kaboum::ExitCodeForUsage(app.exit(e)));
  }
  try {
    kaboum::ThrowIfInternalErrorTestHook();
    spdlog::set_default_logger(spdlog::default_logger()->clone("kaboum-exec"));
    spdlog::set_level(spdlog::level::from_str(level));
    kaboum::drivers::ExecutorOptions options = kaboum::drivers::BuildExecutorOptions(flags);
    // systemd (Type=notify, WatchdogSec=): no-ops when not started by systemd.
    std::uint64_t watchdog_usec = 0;
    const bool watchdog = sd_watchdog_enabled(0, &watchdog_usec) > 0;
    auto last_kick = std::chrono::steady_clock::now();
    options.on_ready = [] { sd_notify(0, "READY=1\nSTATUS=following plans"); };
    options.heartbeat = [&] {
      const auto now = std::chrono::steady_clock::now();
      if (watchdog && now - last_kick > std::chrono::microseconds(watchdog_usec / 2)) {
        sd_notify(0, "WATCHDOG=1");
        last_kick = now;
      }
    };
    std::signal(SIGTERM, OnSignal);
    std::signal(SIGINT, OnSignal);
    kaboum::drivers::RunExecutor(options, g_stop);
    sd_notify(0, "STOPPING=1");
    return kaboum::ToInt(kaboum::ExitCode::kSuccess);
  } catch (const std::exception& e) {
    std::cerr << "kaboum-exec: error: " << e.what() << "\n";
    return kaboum::ToInt(kaboum::ExitCodeForException(e));
  }
}
