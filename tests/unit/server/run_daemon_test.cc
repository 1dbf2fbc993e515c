#include "kaboum/server/run_daemon.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <thread>

#include "kaboum/common/error.h"
#include "kaboum/testing/data.h"

namespace kaboum::server {
namespace {

using namespace std::chrono_literals;

// A configuration out of range is refused before anything starts.
TEST(RunDaemon, RefusesABadConfiguration) {
  ServerFlags flags;
  flags.workers = 1000;
  std::atomic<bool> stop{true}, reload{false};
  DaemonControl control{&stop, &reload, {}};
  EXPECT_THROW(RunDaemon(flags, control), InvalidArgument);
}

// kaboumd's body serves from its flags, reloads its configuration when asked (the flag is
// cleared once done) and returns when stopped, with its journal in the state folder; it
// reports its stop once, while the scene store it handed out at start is still alive.
TEST(RunDaemon, ServesReloadsAndStops) {
  testing::TempDir state("kaboum-run-daemon");
  ServerFlags flags;
  flags.state_dir = state.path();
  flags.log_level = "off";
  flags.workers = 1;
  flags.dds.domain = static_cast<int>(100 + ::getpid() % 99);
  flags.dds.tag = "unit-run-daemon-" + std::to_string(::getpid());
  std::atomic<bool> stop{false}, reload{true}, started{false};
  std::atomic<int> stopped{0};
  SceneStore* store = nullptr;
  DaemonControl control{&stop, &reload, [&](const ServerConfig&, SceneStore& scenes) {
                          store = &scenes;
                          started = true;
                        }};
  control.on_stopped = [&] {
    ++stopped;
    EXPECT_TRUE(store != nullptr && store->List().empty());
  };
  std::thread daemon([&] {
    try {
      RunDaemon(flags, control);
    } catch (const std::exception& e) {
      ADD_FAILURE() << e.what();
    }
  });
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (reload && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(10ms);
  stop = true;
  daemon.join();
  EXPECT_TRUE(started);
  EXPECT_EQ(stopped, 1);
  EXPECT_FALSE(reload) << "the reload was never done";
  EXPECT_TRUE(std::filesystem::exists(state.path() / "journal.jsonl"));
}

}  // namespace
}  // namespace kaboum::server
