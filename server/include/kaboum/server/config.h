#pragma once
/// @file
/// kaboumd configuration: a JSON file (deploy/config/kaboumd.json documents every key)
/// overridden by command-line flags. Every field has a documented default.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "kaboum/protocol/dds_options.h"
#include "kaboum/protocol/topics.h"

namespace kaboum::server {

/// The part of the configuration a running daemon may change (SIGHUP, Daemon::Reload assigns
/// it whole): the limits applied to requests accepted afterwards, the retention and the log
/// level. Everything else in ServerConfig takes effect on restart (RestartOnlyChanges).
struct ServerLimits {
  /// Requests waiting for a worker (queue length), 1..100000; a new request beyond it is
  /// rejected with reason "queue_full". Requests re-queued from the journal at start were
  /// accepted before, so they are never dropped: the limit applies to new submissions only
  /// (a restarted daemon may briefly hold more). Default 256.
  std::size_t queue_capacity = 256;
  /// Largest domain + problem + inline scene + options of one PlanRequest in bytes, >= 1024;
  /// a larger one is rejected with "payload_too_large". Default 8 MiB.
  std::size_t max_payload_bytes = 8u << 20;
  /// Largest scene document in bytes (inline in a request, or uploaded in chunks), >= 1024;
  /// a larger one is rejected with "scene_too_large". Default 64 MiB.
  std::size_t max_scene_bytes = 64u << 20;
  /// Bound on the planner's stored search states of one request in bytes (the planner's
  /// own estimate, planner::SearchOptions::max_memory_bytes), >= 1 MiB; planning that
  /// reaches it fails with "memory_limit". Default 1 GiB.
  std::size_t max_memory_bytes = std::size_t{1} << 30;
  /// Finished requests whose status, result and branches the daemon keeps (for `list`,
  /// late watchers and duplicate-id checks), 1..1000000; older ones are forgotten (their
  /// DDS instances unregistered) so memory stays bounded on a daemon that runs for months.
  /// The same bound applies to the statuses of rejected messages and to command replies,
  /// and to the finished requests the journal keeps for a restart (read at start). Default
  /// 256.
  std::size_t finished_retention = 256;
  /// Planning time limit when a request gives none, seconds (> 0). Default 60.
  double default_time_limit_s = 60.0;
  /// Upper bound on a request's time limit, seconds (>= default). Default 600.
  double max_time_limit_s = 600.0;
  /// How long an executing request waits for an executor after the executor's liveliness
  /// was lost (phase "executor_lost"), seconds (> 0); then it fails with reason
  /// "executor_lost". Default 60.
  double executor_lost_timeout_s = 60.0;
  /// spdlog level name (trace, debug, info, warn, error, off), applied to the default
  /// logger. Default "info".
  std::string log_level = "info";

  bool operator==(const ServerLimits&) const = default;
};

struct ServerConfig {
  protocol::DdsConfig dds;
  /// Planning worker threads, 1..64. Default 2.
  int workers = 2;
  /// What SIGHUP may change (see ServerLimits).
  ServerLimits limits;
  /// State folder: journal (journal.jsonl) and disk scene cache (scenes/). Empty: memory
  /// only (nothing survives a restart). Default empty; deploy/config sets
  /// /var/lib/kaboum.
  std::filesystem::path state_dir;
  /// Disk caches (scenes/: preprocessed scenes, externs/: extern* results), both keyed by
  /// scene content hash. Empty: state_dir. Default empty.
  std::filesystem::path cache_dir;
  /// Folders TAMP scenes ("kaboum-tamp-scene/1", tamp_backend.h) may read robot files
  /// from; the first is the base of a scene document's "dir" (e.g. the source or installed
  /// scenarios/ folder). Empty (default): TAMP scenes are rejected. Restart-only.
  std::vector<std::filesystem::path> scene_roots;
  /// Preprocessed scenes kept in memory (least recently used dropped first; the disk cache
  /// keeps them), 1..100000. Default 16. Restart-only.
  std::size_t max_memory_scenes = 16;
  /// The journal (<state_dir>/journal.jsonl) is compacted while running once it exceeds
  /// this many bytes and twice its pending requests' records (journal.h), >= 1024, so it
  /// stays below max(journal_compact_bytes, 2 x pending). Default 1 MiB. Restart-only.
  std::uint64_t journal_compact_bytes = std::uint64_t{1} << 20;
  /// The live view's HTTP address "HOST:PORT" (view/live_feed.h: the request list and each
  /// request's steps as server-sent events); empty (default): none. A non-loopback HOST
  /// needs http_allow_remote. Restart-only.
  std::string http;
  /// Permits a non-loopback `http` host (no authentication: trusted networks only).
  bool http_allow_remote = false;
  /// Several daemons on one DDS domain (docs/deploy.md, Several daemons): requests are
  /// claimed over the claim topic (server/cluster.h) and a lost daemon's requests are taken
  /// over. Every daemon of the domain must set it. false (default): this daemon plans every
  /// request it reads at once. Restart-only.
  bool cluster = false;

  bool operator==(const ServerConfig&) const = default;
};

/// A running daemon applies a new configuration's `limits` (Daemon::Reload); changes to
/// everything else (workers, state_dir, cache_dir, scene_roots, max_memory_scenes,
/// journal_compact_bytes, dds, http, cluster) are
/// reported and take effect on restart. Returns the names of those restart-only fields that
/// differ between `a` and `b` (empty iff `a` and `b` agree outside `limits`).
std::vector<std::string> RestartOnlyChanges(const ServerConfig& a, const ServerConfig& b);

/// Command-line overrides of kaboumd (kaboumd --help); zero / negative / empty = not given.
struct ServerFlags {
  std::filesystem::path config_path;  ///< --config: JSON file; empty = built-in defaults
  std::filesystem::path state_dir;    ///< --state-dir
  std::filesystem::path cache_dir;    ///< --cache-dir
  std::vector<std::filesystem::path> scene_roots;  ///< --scene-root (repeatable; replaces the file's)
  std::size_t max_memory_scenes = 0;  ///< --max-memory-scenes
  std::uint64_t journal_compact_bytes = 0;  ///< --journal-compact-bytes
  std::string log_level;              ///< --log-level
  int workers = 0;                    ///< --workers
  std::size_t queue_capacity = 0;     ///< --queue-capacity
  std::size_t finished_retention = 0; ///< --finished-retention
  std::size_t max_payload_bytes = 0;  ///< --max-payload-bytes
  std::size_t max_scene_bytes = 0;    ///< --max-scene-bytes
  std::size_t max_memory_bytes = 0;   ///< --max-memory-bytes
  double default_time_limit_s = -1;   ///< --default-time-limit
  double max_time_limit_s = -1;       ///< --max-time-limit
  double executor_lost_timeout_s = -1;  ///< --executor-lost-timeout
  std::string http;                   ///< --http HOST:PORT
  bool http_allow_remote = false;     ///< --http-allow-remote
  bool cluster = false;               ///< --cluster
  protocol::DdsFlags dds;             ///< --domain, --dds-tag, --dds-xml
};

/// The daemon's configuration: documented defaults with protocol::DefaultDdsConfig(), then
/// the file (if any), then the flags; validated. Called at start and again on SIGHUP.
/// Throws IoError / ParseError / InvalidArgument like LoadServerConfig.
ServerConfig BuildServerConfig(const ServerFlags& flags);

/// Reads a configuration file over `defaults` (keys starting with '_' are comments). Throws
/// IoError if unreadable, ParseError on malformed JSON, InvalidArgument on an unknown key or a value out of range (naming both).
ServerConfig LoadServerConfig(const std::filesystem::path& path, const ServerConfig& defaults);
/// LoadServerConfig over the documented defaults.
ServerConfig LoadServerConfig(const std::filesystem::path& path);
/// Checks ranges. Throws InvalidArgument naming the field, its value and the valid range.
void ValidateServerConfig(const ServerConfig& config);

}  // namespace kaboum::server
