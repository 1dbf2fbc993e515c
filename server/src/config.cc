#include "kaboum/server/config.h"

#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "kaboum/common/error.h"

namespace kaboum::server {

void ValidateServerConfig(const ServerConfig& c) {
  auto bad = [](const std::string& field, const std::string& value, const std::string& range) {
    throw InvalidArgument("kaboumd configuration: " + field + " = " + value + ", expected " + range);
  };
  if (c.workers < 1 || c.workers > 64) bad("workers", std::to_string(c.workers), "1..64");
  if (c.queue_capacity < 1 || c.queue_capacity > 100000) {
    bad("queue_capacity", std::to_string(c.queue_capacity), "1..100000");
  }
  if (c.max_payload_bytes < 1024) bad("max_payload_bytes", std::to_string(c.max_payload_bytes), ">= 1024");
  if (!(c.default_time_limit_s > 0.0)) {
    bad("default_time_limit_s", std::to_string(c.default_time_limit_s), "> 0");
  }
  if (!(c.max_time_limit_s >= c.default_time_limit_s)) {
    bad("max_time_limit_s", std::to_string(c.max_time_limit_s), ">= default_time_limit_s");
  }
  if (c.dds.domain_id > 230) bad("dds_domain", std::to_string(c.dds.domain_id), "0..230");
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
  }
  if (!j.is_object()) throw InvalidArgument("kaboumd configuration '" + path.string() + "': expected an object");
  static const std::set<std::string> kKeys = {
      "workers", "queue_capacity", "max_payload_bytes", "default_time_limit_s",
      "max_time_limit_s", "state_dir", "cache_dir", "log_level", "dds_domain", "dds_tag", "dds_xml"};
  for (const auto& [key, value] : j.items()) {
    if (!kKeys.count(key) && key.rfind('_', 0) != 0) {  // "_comment" etc. are comments
      throw InvalidArgument("kaboumd configuration '" + path.string() + "': unknown key '" + key + "'");
    }
  }
  try {
    c.workers = j.value("workers", c.workers);
    c.queue_capacity = j.value("queue_capacity", c.queue_capacity);
    c.max_payload_bytes = j.value("max_payload_bytes", c.max_payload_bytes);
    c.default_time_limit_s = j.value("default_time_limit_s", c.default_time_limit_s);
    c.max_time_limit_s = j.value("max_time_limit_s", c.max_time_limit_s);
    if (j.contains("state_dir")) c.state_dir = j["state_dir"].get<std::string>();
    if (j.contains("cache_dir")) c.cache_dir = j["cache_dir"].get<std::string>();
    c.log_level = j.value("log_level", c.log_level);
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
