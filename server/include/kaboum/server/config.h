#pragma once
/// @file
/// kaboumd configuration: a JSON file (deploy/config/kaboumd.json documents every key)
/// overridden by command-line flags. Every field has a documented default.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

#include "kaboum/protocol/topics.h"

namespace kaboum::server {

struct ServerConfig {
  protocol::DdsConfig dds;
  /// Planning worker threads, 1..64. Default 2.
  int workers = 2;
  /// Requests waiting for a worker, 1..100000; a request beyond it is rejected with
  /// reason "queue_full". Default 256.
  std::size_t queue_capacity = 256;
  /// Largest domain + problem + inline scene of one PlanRequest, and largest chunked scene,
  /// in bytes; larger ones are rejected with "payload_too_large". Default 8 MiB.
  std::size_t max_payload_bytes = 8u << 20;
  /// Planning time limit when a request gives none, seconds (> 0). Default 60.
  double default_time_limit_s = 60.0;
  /// Upper bound on a request's time limit, seconds (>= default). Default 600.
  double max_time_limit_s = 600.0;
  /// State folder: journal (journal.jsonl) and disk scene cache (scenes/). Empty: memory
  /// only (nothing survives a restart). Default empty; deploy/config sets
  /// /var/lib/kaboum.
  std::filesystem::path state_dir;
  /// Disk caches (scenes/: preprocessed scenes, externs/: extern* results), both keyed by
  /// scene content hash. Empty: state_dir. Default empty.
  std::filesystem::path cache_dir;
  /// spdlog level name (trace, debug, info, warn, error, off), applied to the default
  /// logger when the Daemon is built. Default "info".
  std::string log_level = "info";
};

/// Reads a configuration file over `defaults` (keys starting with '_' are comments). Throws
/// IoError if unreadable, ParseError on malformed JSON, InvalidArgument on an unknown key or a value out of range (naming both).
ServerConfig LoadServerConfig(const std::filesystem::path& path, const ServerConfig& defaults);
/// LoadServerConfig over the documented defaults.
ServerConfig LoadServerConfig(const std::filesystem::path& path);
/// Checks ranges. Throws InvalidArgument naming the field, its value and the valid range.
void ValidateServerConfig(const ServerConfig& config);

}  // namespace kaboum::server
