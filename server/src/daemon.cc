#include "kaboum/server/daemon.h"

#include <malloc.h>
#include <spdlog/spdlog.h>

#include <thread>

#include "kaboum/common/check.h"
#include "kaboum/protocol/dds.h"
#include "kaboum/server/cluster.h"
#include "kaboum/server/command_handler.h"
#include "kaboum/server/journal.h"
#include "kaboum/server/planning_worker.h"
#include "kaboum/server/request_check.h"
#include "kaboum/server/request_table.h"
#include "kaboum/server/scene_uploads.h"
#include "kaboum/server/status_publisher.h"

namespace kaboum::server {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

std::filesystem::path CacheRoot(const ServerConfig& c) {
  return c.cache_dir.empty() ? c.state_dir : c.cache_dir;
}

}  // namespace

json DaemonStats::ToJson() const {
  return {{"accepted", accepted},
          {"rejected", rejected},
          {"succeeded", succeeded},
          {"failed", failed},
          {"cancelled", cancelled},
          {"branches_sent", branches_sent},
          {"sensing_updates", sensing_updates},
          {"replans", replans},
          {"resumed", resumed},
          {"interrupted", interrupted},
          {"executor_lost", executor_lost},
          {"forgotten", forgotten},
          {"ignored", ignored},
          {"config_reloads", config_reloads},
          {"config_reload_failures", config_reload_failures},
          {"last_reload", last_reload},
          {"executors_alive", executors_alive},
          {"scenes_preprocessed", scenes.preprocessed},
          {"scene_memory_hits", scenes.memory_hits},
          {"scene_disk_hits", scenes.disk_hits},
          {"scene_shared_hits", scenes.shared_hits},
          {"scene_evictions", scenes.evictions},
          {"journal_bytes", journal_bytes},
          {"journal_compactions", journal_compactions}};
}

struct Daemon::Impl {
  ServerConfig config;  // its limits are guarded by the table's lock (Reload)
  std::unique_ptr<PlannerBackend> backend;
  std::function<void(const protocol::PlanRequest&)> observer;  // ObserveRequests
  SceneStore scenes;
  Journal journal;
  protocol::Participant participant;
  protocol::Reader<protocol::PlanRequest> requests{participant};
  protocol::Reader<protocol::Cancel> cancels{participant};
  protocol::Reader<protocol::SensingUpdate> sensing{participant};
  protocol::Reader<protocol::SceneChunk> chunk_reader{participant};
  protocol::Reader<protocol::Command> commands{participant};
  protocol::Reader<protocol::ExecutionStatus> exec_status{participant};
  protocol::WaitSet waitset{participant};
  StatusPublisher out{participant, protocol::ProcessSource("kaboumd")};
  RequestTable table;
  PlanningWorker worker{table, out, *backend, scenes};
  SceneUploads uploads{scenes};
  CommandHandler commander{scenes, uploads, table, [this] { return StatsBody(); }};
  // Several daemons on the domain (config.cluster): who plans which request.
  std::unique_ptr<Cluster> cluster;
  const Clock::time_point epoch = Clock::now();  // the origin of the cluster's clock
  std::atomic<bool> ready{false};
  // Reload's counters, guarded by the table's lock.
  DaemonStats reloads;

  Impl(ServerConfig c, std::unique_ptr<PlannerBackend> b)
      : config((ValidateServerConfig(c), std::move(c))),
        backend(std::move(b)),
        scenes(CacheRoot(config).empty() ? std::filesystem::path{} : CacheRoot(config) / "scenes",
               {}, SceneStoreOptions{config.scene_roots, config.max_memory_scenes}),
        journal(
            config.state_dir.empty() ? std::filesystem::path{} : config.state_dir / "journal.jsonl",
            JournalOptions{config.journal_compact_bytes, {}, config.limits.finished_retention}),
        participant(config.dds, protocol::PeerRole::kDaemon),
        table(journal, out, config.limits, out.source()) {
    KABOUM_DEMAND(backend != nullptr);
    spdlog::set_level(spdlog::level::from_str(config.limits.log_level));
    for (const auto& problem : journal.problems()) spdlog::warn("kaboumd: {}", problem);
    waitset.Attach(requests);
    waitset.Attach(cancels);
    waitset.Attach(sensing);
    waitset.Attach(chunk_reader);
    waitset.Attach(commands);
    waitset.Attach(exec_status);
    if (config.cluster) cluster = std::make_unique<Cluster>(participant, out.source());
  }

  double ClusterNow() const { return std::chrono::duration<double>(Clock::now() - epoch).count(); }

  // The limits of the live configuration (Reload may change them).
  ServerLimits LiveLimits() const {
    auto lock = table.Lock();
    return config.limits;
  }

  void Accept(const protocol::PlanRequest& r, bool resumed,
              const RequestTable::Takeover* takeover = nullptr) {
    const RequestCheck check = CheckPlanRequest(r, LiveLimits());
    auto lock = table.Lock();
    if (!check) {
      table.Reject(r.client_id, r.request_id, check.error().kind, check.error().message);
      return;
    }
    table.Accept(r, *check, resumed, takeover);
  }

  // Several daemons: what the claim book decided this round.
  void ServeCluster() {
    bool accepting = false;
    {
      auto lock = table.Lock();
      accepting = table.queue().size() < config.limits.queue_capacity;
    }
    Cluster::Work work = cluster->Poll(ClusterNow(), accepting);
    for (const auto& start : work.start) {
      if (start.taken_over_from.empty()) {
        Accept(start.request, start.from_journal);
      } else {
        const RequestTable::Takeover takeover{start.taken_over_from, start.was_executing};
        spdlog::warn("request {}/{}: taken over from {}", start.request.client_id,
                     start.request.request_id, start.taken_over_from);
        Accept(start.request, start.from_journal, &takeover);
      }
    }
    auto lock = table.Lock();
    for (const auto& key : work.yield) table.Yield({key.client_id, key.request_id});
  }

  // Several daemons: a message about a request this daemon does not hold belongs to the
  // request's owner, so it is not answered here (no "unknown_request" status).
  bool HeldElsewhere(const std::string& client_id, const std::string& request_id) {
    if (!cluster) return false;
    auto lock = table.Lock();
    return !table.Find({client_id, request_id});
  }

  void Reply(const protocol::Command& c, const CommandOutcome& outcome) {
    protocol::Reply r;
    r.client_id = c.client_id;
    r.command_id = c.command_id;
    r.ok = outcome.has_value();
    r.message = outcome ? outcome->message : outcome.error().message;
    r.body_json = !outcome || outcome->body.is_null() ? "" : outcome->body.dump();
    out.PublishReply(std::move(r), LiveLimits().finished_retention);
  }

  // Precondition: the table's lock held.
  DaemonStats StatsLocked() const {
    DaemonStats s = table.counters();
    s.config_reloads = reloads.config_reloads;
    s.config_reload_failures = reloads.config_reload_failures;
    s.last_reload = reloads.last_reload;
    s.scenes = scenes.stats();
    s.journal_bytes = journal.file_bytes();
    s.journal_compactions = journal.compactions();
    return s;
  }

  // The "stats" command's body: the counters and the live limits.
  json StatsBody() const {
    auto lock = table.Lock();
    json body = StatsLocked().ToJson();
    const ServerLimits& live = config.limits;
    body["limits"] = {{"queue_capacity", live.queue_capacity},
                      {"finished_retention", live.finished_retention},
                      {"max_payload_bytes", live.max_payload_bytes},
                      {"max_scene_bytes", live.max_scene_bytes},
                      {"max_memory_bytes", live.max_memory_bytes},
                      {"default_time_limit_s", live.default_time_limit_s},
                      {"max_time_limit_s", live.max_time_limit_s},
                      {"executor_lost_timeout_s", live.executor_lost_timeout_s},
                      {"log_level", live.log_level}};
    if (cluster) body["cluster"] = cluster->Stats();
    return body;
  }

  ReloadResult Reload(const std::function<ServerConfig()>& load) {
    ReloadResult r;
    ServerConfig next;
    try {
      next = load();
      ValidateServerConfig(next);
    } catch (const std::exception& ex) {
      r.message = std::string("configuration rejected, keeping the current one: ") + ex.what();
      spdlog::error("kaboumd: SIGHUP: {}", r.message);
      auto lock = table.Lock();
      ++reloads.config_reload_failures;
      reloads.last_reload = r.message;
      return r;
    }
    auto lock = table.Lock();
    const auto restart = RestartOnlyChanges(config, next);
    config.limits = next.limits;
    spdlog::set_level(spdlog::level::from_str(config.limits.log_level));
    table.SetLimits(config.limits);
    r.applied = true;
    r.message = "configuration applied";
    if (!restart.empty()) {
      r.message += "; changes to";
      for (const auto& f : restart) r.message += " " + f;
      r.message += " take effect on restart";
    }
    ++reloads.config_reloads;
    reloads.last_reload = r.message;
    spdlog::info("kaboumd: SIGHUP: {}", r.message);
    return r;
  }

  // One round of the DDS loop: every sample that arrived, then the deadlines and the
  // executors' liveliness.
  void Serve() {
    try {
      for (const auto& r : requests.Take()) {
        if (observer) observer(r);
        if (cluster) {
          cluster->Offer(r, ClusterNow());
        } else {
          Accept(r, false);
        }
      }
      for (const auto& c : cancels.Take()) {
        if (HeldElsewhere(c.client_id, c.request_id)) continue;
        auto lock = table.Lock();
        table.Cancel(c);
      }
      for (const auto& u : sensing.Take()) {
        if (HeldElsewhere(u.client_id, u.request_id)) continue;
        auto lock = table.Lock();
        table.Sense(u);
      }
      for (const auto& c : chunk_reader.Take(256)) uploads.Add(c, LiveLimits().max_scene_bytes);
      for (const auto& c : commands.Take()) {
        if (auto answer = commander.Handle(c, Clock::now())) Reply(c, *answer);
      }
      for (const auto& s : exec_status.Take(256)) worker.FinishExecution(s);
      for (const auto& a : commander.Poll(Clock::now())) Reply(a.command, a.outcome);
      if (cluster) ServeCluster();
    } catch (const std::exception& ex) {
      // The edge of the request handler: log and keep serving.
      spdlog::error("kaboumd: error while handling a message: {}", ex.what());
    }
    const std::size_t alive = exec_status.alive_writers();
    auto lock = table.Lock();
    // Stops planning requests whose time limit passed (a few ms of slack, well under 100 ms).
    table.ExpireDeadlines(Clock::now());
    table.WatchExecutors(alive, Clock::now());
  }

  void Run(const std::atomic<bool>& stop) {
    // The observer (kaboumd's live view) learns the scene documents of the requests from
    // before a restart too: the finished ones the table restored and the pending ones.
    if (observer) {
      for (const auto& f : journal.finished()) {
        protocol::PlanRequest r;
        r.client_id = f.client_id;
        r.request_id = f.request_id;
        r.scene_inline = f.scene_inline;
        observer(r);
      }
      for (const auto& r : journal.pending()) observer(r);
    }
    for (const auto& r : journal.pending()) {
      if (cluster) {
        cluster->Offer(r, ClusterNow(), /*from_journal=*/true);
      } else {
        Accept(r, true);
      }
    }
    std::vector<std::thread> workers;
    for (int i = 0; i < config.workers; ++i) workers.emplace_back([this] { worker.Run(); });
    ready = true;
    auto next_trim = Clock::now() + 10s;
    spdlog::info("kaboumd: serving on DDS domain {} with {} workers, backend {}",
                 participant.domain_id(), config.workers, backend->name());
    while (!stop) {
      waitset.Wait(10ms);
      Serve();
      if (Clock::now() >= next_trim) {
        // A daemon that runs for months: hand freed heap pages back to the system, so the
        // resident size follows the live data rather than the high-water mark of many
        // short-lived requests and DDS participants.
        ::malloc_trim(0);
        next_trim = Clock::now() + 10s;
      }
    }
    spdlog::info("kaboumd: stopping");
    {
      auto lock = table.Lock();
      table.Stop();
    }
    for (auto& w : workers) w.join();
    uploads.Stop();
  }
};

Daemon::Daemon(ServerConfig config, std::unique_ptr<PlannerBackend> backend)
    : impl_(std::make_unique<Impl>(std::move(config), std::move(backend))) {}
Daemon::~Daemon() = default;

void Daemon::Run(const std::atomic<bool>& stop) { impl_->Run(stop); }

void Daemon::ObserveRequests(std::function<void(const protocol::PlanRequest&)> observer) {
  impl_->observer = std::move(observer);
}

SceneStore& Daemon::scenes() { return impl_->scenes; }

bool Daemon::WaitReady(std::chrono::milliseconds timeout) const {
  const auto deadline = Clock::now() + timeout;
  while (!impl_->ready) {
    if (Clock::now() > deadline) return false;
    std::this_thread::sleep_for(1ms);
  }
  return true;
}

Daemon::ReloadResult Daemon::Reload(const std::function<ServerConfig()>& load) {
  return impl_->Reload(load);
}

DaemonStats Daemon::stats() const {
  auto lock = impl_->table.Lock();
  return impl_->StatsLocked();
}

}  // namespace kaboum::server
