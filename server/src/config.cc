#include "kaboum/server/config.h"

#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "kaboum/common/check.h"
#include "kaboum/common/error.h"

namespace kaboum::server {

void ValidateServerConfig(const ServerConfig& config) {
  const ServerLimits& c = config.limits;
  auto bad = [](const std::string& field, const std::string& value, const std::string& range) {
    throw InvalidArgument("kaboumd configuration: " + field + " = " + value + ", expected " +
                          range);
  };
  if (config.workers < 1 || config.workers > 64)
    bad("workers", std::to_string(config.workers), "1..64");
  if (c.queue_capacity < 1 || c.queue_capacity > 100000) {
    bad("queue_capacity", std::to_string(c.queue_capacity), "1..100000");
  }
  if (c.finished_retention < 1 || c.finished_retention > 1000000) {
    bad("finished_retention", std::to_string(c.finished_retention), "1..1000000");
  }
  if (c.max_payload_bytes < 1024)
    bad("max_payload_bytes", std::to_string(c.max_payload_bytes), ">= 1024");
  if (c.max_scene_bytes < 1024)
    bad("max_scene_bytes", std::to_string(c.max_scene_bytes), ">= 1024");
  if (c.max_memory_bytes < (1u << 20)) {
    bad("max_memory_bytes", std::to_string(c.max_memory_bytes), ">= 1048576 (1 MiB)");
  }
  static const std::set<std::string> kLevels = {"trace", "debug",    "info", "warn",
                                                "error", "critical", "off"};
  if (!kLevels.count(c.log_level))
    bad("log_level", "'" + c.log_level + "'", "trace|debug|info|warn|error|critical|off");
  if (!(c.default_time_limit_s > 0.0)) {
    bad("default_time_limit_s", std::to_string(c.default_time_limit_s), "> 0");
  }
  if (!(c.max_time_limit_s >= c.default_time_limit_s)) {
    bad("max_time_limit_s", std::to_string(c.max_time_limit_s), ">= default_time_limit_s");
  }
  if (config.max_memory_scenes < 1 || config.max_memory_scenes > 100000) {
    bad("max_memory_scenes", std::to_string(config.max_memory_scenes), "1..100000");
  }
  if (!(c.executor_lost_timeout_s > 0.0)) {
    bad("executor_lost_timeout_s", std::to_string(c.executor_lost_timeout_s), "> 0");
  }
  if (config.journal_compact_bytes < 1024) {
    bad("journal_compact_bytes", std::to_string(config.journal_compact_bytes), ">= 1024");
  }
  if (config.dds.domain_id > 230) bad("dds_domain", std::to_string(config.dds.domain_id), "0..230");
}

std::vector<std::string> RestartOnlyChanges(const ServerConfig& a, const ServerConfig& b) {
  std::vector<std::string> out;
  if (a.workers != b.workers) out.push_back("workers");
  if (a.state_dir != b.state_dir) out.push_back("state_dir");
  if (a.cache_dir != b.cache_dir) out.push_back("cache_dir");
  if (a.scene_roots != b.scene_roots) out.push_back("scene_roots");
  if (a.max_memory_scenes != b.max_memory_scenes) out.push_back("max_memory_scenes");
  if (a.journal_compact_bytes != b.journal_compact_bytes) out.push_back("journal_compact_bytes");
  if (a.dds != b.dds) out.push_back("dds");
  if (a.http != b.http || a.http_allow_remote != b.http_allow_remote) out.push_back("http");
  if (a.cluster != b.cluster) out.push_back("cluster");
  // Every field outside `limits` must be listed above: a new one that is not would be
  // silently ignored by Reload.
  ServerConfig b_with_a_limits = b;
  b_with_a_limits.limits = a.limits;
  KABOUM_DEMAND(out.empty() == (b_with_a_limits == a));
  return out;
}

ServerConfig BuildServerConfig(const ServerFlags& f) {
  ServerConfig c;
  c.dds = protocol::DefaultDdsConfig(protocol::DdsRole::kService);
  if (!f.config_path.empty()) c = LoadServerConfig(f.config_path, c);
  if (!f.state_dir.empty()) c.state_dir = f.state_dir;
  if (!f.cache_dir.empty()) c.cache_dir = f.cache_dir;
  if (!f.scene_roots.empty()) c.scene_roots = f.scene_roots;
  if (f.max_memory_scenes > 0) c.max_memory_scenes = f.max_memory_scenes;
  if (f.journal_compact_bytes > 0) c.journal_compact_bytes = f.journal_compact_bytes;
  if (!f.http.empty()) c.http = f.http;
  if (f.http_allow_remote) c.http_allow_remote = true;
  if (f.cluster) c.cluster = true;
  if (!f.log_level.empty()) c.limits.log_level = f.log_level;
  if (f.workers > 0) c.workers = f.workers;
  if (f.queue_capacity > 0) c.limits.queue_capacity = f.queue_capacity;
  if (f.finished_retention > 0) c.limits.finished_retention = f.finished_retention;
  if (f.max_payload_bytes > 0) c.limits.max_payload_bytes = f.max_payload_bytes;
  if (f.max_scene_bytes > 0) c.limits.max_scene_bytes = f.max_scene_bytes;
  if (f.max_memory_bytes > 0) c.limits.max_memory_bytes = f.max_memory_bytes;
  if (f.default_time_limit_s > 0) c.limits.default_time_limit_s = f.default_time_limit_s;
  if (f.max_time_limit_s > 0) c.limits.max_time_limit_s = f.max_time_limit_s;
  if (f.executor_lost_timeout_s > 0) c.limits.executor_lost_timeout_s = f.executor_lost_timeout_s;
  f.dds.ApplyTo(c.dds, protocol::DdsRole::kService);
  ValidateServerConfig(c);
  return c;
}

ServerConfig LoadServerConfig(const std::filesystem::path& path) {
  const ServerConfig defaults;
  return LoadServerConfig(path, defaults);
}

ServerConfig LoadServerConfig(const std::filesystem::path& path, const ServerConfig& defaults) {
  ServerConfig c = defaults;
  std::ifstream in(path);
  if (!in) throw IoError("cannot read kaboumd configuration '" + path.string() + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ss.str(), nullptr, true, /*ignore_comments=*/true);
  } catch (const nlohmann::json::parse_error& e) {
    throw ParseError({path.string(), 1, e.byte}, std::string("invalid JSON: ") + e.what());
  } catch (const nlohmann::json::exception& e) {  // out_of_range: a number like 1e999
    throw ParseError({path.string(), 1, 1}, std::string("invalid JSON: ") + e.what());
  }
  if (!j.is_object())
    throw InvalidArgument("kaboumd configuration '" + path.string() + "': expected an object");
  static const std::set<std::string> kKeys = {"workers",
                                              "queue_capacity",
                                              "finished_retention",
                                              "max_payload_bytes",
                                              "max_scene_bytes",
                                              "max_memory_bytes",
                                              "default_time_limit_s",
                                              "max_time_limit_s",
                                              "executor_lost_timeout_s",
                                              "state_dir",
                                              "cache_dir",
                                              "scene_roots",
                                              "max_memory_scenes",
                                              "journal_compact_bytes",
                                              "log_level",
                                              "dds_domain",
                                              "dds_tag",
                                              "dds_xml",
                                              "http",
                                              "http_allow_remote",
                                              "cluster"};
  for (const auto& [key, value] : j.items()) {
    if (!kKeys.count(key) && key.rfind('_', 0) != 0) {  // "_comment" etc. are comments
      throw InvalidArgument("kaboumd configuration '" + path.string() + "': unknown key '" + key +
                            "'");
    }
  }
  try {
    c.workers = j.value("workers", c.workers);
    c.limits.queue_capacity = j.value("queue_capacity", c.limits.queue_capacity);
    c.limits.finished_retention = j.value("finished_retention", c.limits.finished_retention);
    c.limits.max_payload_bytes = j.value("max_payload_bytes", c.limits.max_payload_bytes);
    c.limits.max_scene_bytes = j.value("max_scene_bytes", c.limits.max_scene_bytes);
    c.limits.max_memory_bytes = j.value("max_memory_bytes", c.limits.max_memory_bytes);
    c.limits.default_time_limit_s = j.value("default_time_limit_s", c.limits.default_time_limit_s);
    c.limits.max_time_limit_s = j.value("max_time_limit_s", c.limits.max_time_limit_s);
    c.limits.executor_lost_timeout_s =
        j.value("executor_lost_timeout_s", c.limits.executor_lost_timeout_s);
    if (j.contains("state_dir")) c.state_dir = j["state_dir"].get<std::string>();
    if (j.contains("cache_dir")) c.cache_dir = j["cache_dir"].get<std::string>();
    if (j.contains("scene_roots")) {
      if (!j["scene_roots"].is_array()) {
        throw InvalidArgument("kaboumd configuration '" + path.string() + "': scene_roots is " +
                              j["scene_roots"].dump().substr(0, 80) +
                              ", expected an array of folders");
      }
      c.scene_roots.clear();
      for (const auto& r : j["scene_roots"]) c.scene_roots.emplace_back(r.get<std::string>());
    }
    c.max_memory_scenes = j.value("max_memory_scenes", c.max_memory_scenes);
    c.journal_compact_bytes = j.value("journal_compact_bytes", c.journal_compact_bytes);
    c.limits.log_level = j.value("log_level", c.limits.log_level);
    c.http = j.value("http", c.http);
    c.http_allow_remote = j.value("http_allow_remote", c.http_allow_remote);
    c.cluster = j.value("cluster", c.cluster);
    if (j.contains("dds_domain")) c.dds.domain_id = j["dds_domain"].get<std::uint32_t>();
    if (j.contains("dds_tag")) c.dds.xml = protocol::LoopbackXml(j["dds_tag"].get<std::string>());
    if (j.contains("dds_xml") && !j["dds_xml"].get<std::string>().empty()) {
      c.dds.xml = j["dds_xml"].get<std::string>();
    }
  } catch (const nlohmann::json::exception& e) {
    throw InvalidArgument("kaboumd configuration '" + path.string() + "': " + e.what());
  }
  ValidateServerConfig(c);
  return c;
}

}  // namespace kaboum::server
