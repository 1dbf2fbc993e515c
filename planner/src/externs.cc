#include "kaboum/planner/externs.h"

#include <chrono>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "kaboum/common/error.h"

namespace kaboum::planner {

std::string ExternValue::AsTermName() const {
  switch (kind) {
    case Kind::kTruth:
      return truth ? "true" : "false";
    case Kind::kSymbol:
      return symbol;
    case Kind::kNumber: {
      char buffer[64];
      std::snprintf(buffer, sizeof(buffer), "%.17g", number);
      return buffer;
    }
  }
  return {};
}

std::string ExternCache::Key(std::string_view name, std::span<const std::string> args) {
  // '\x1f' (unit separator) cannot appear in a parsed symbol, so keys are unambiguous.
  std::string key(name);
  for (const auto& arg : args) {
    key += '\x1f';
    key += arg;
  }
  return key;
}

bool ExternCache::Lookup(std::string_view name, std::span<const std::string> args,
                         ExternValue* out) const {
  const std::string key = Key(name, args);
  std::lock_guard lock(mutex_);
  auto it = entries_.find(key);
  if (it == entries_.end()) return false;
  *out = it->second;
  return true;
}

void ExternCache::Store(std::string_view name, std::span<const std::string> args,
                        ExternValue value) {
  std::string key = Key(name, args);
  std::lock_guard lock(mutex_);
  entries_.insert_or_assign(std::move(key), std::move(value));
}

std::size_t ExternCache::size() const {
  std::lock_guard lock(mutex_);
  return entries_.size();
}

void ExternCache::Clear() {
  std::lock_guard lock(mutex_);
  entries_.clear();
}

std::string ExternCache::ToJson() const {
  nlohmann::json out = nlohmann::json::array();
  std::lock_guard lock(mutex_);
  for (const auto& [key, value] : entries_) {
    nlohmann::json entry;
    std::vector<std::string> parts;
    std::size_t start = 0;
    while (true) {
      const std::size_t end = key.find('\x1f', start);
      parts.push_back(key.substr(start, end == std::string::npos ? end : end - start));
      if (end == std::string::npos) break;
      start = end + 1;
    }
    entry["proc"] = parts.front();
    entry["args"] = std::vector<std::string>(parts.begin() + 1, parts.end());
    switch (value.kind) {
      case ExternValue::Kind::kTruth:
        entry["kind"] = "truth";
        entry["value"] = value.truth;
        break;
      case ExternValue::Kind::kSymbol:
        entry["kind"] = "symbol";
        entry["value"] = value.symbol;
        break;
      case ExternValue::Kind::kNumber:
        entry["kind"] = "number";
        entry["value"] = value.number;
        break;
    }
    out.push_back(std::move(entry));
  }
  return out.dump();
}

void ExternCache::LoadJson(std::string_view json) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(json);
  } catch (const nlohmann::json::parse_error& e) {
    throw ParseError({"<extern cache>", 1, e.byte}, std::string("malformed JSON: ") + e.what());
  }
  if (!doc.is_array()) throw ParseError({"<extern cache>", 1, 1}, "expected a JSON array");
  std::size_t i = 0;
  for (const auto& entry : doc) {
    ++i;
    const auto bad = [&](const std::string& what) {
      throw ParseError({"<extern cache>", 1, 1},
                       "entry " + std::to_string(i) + ": " + what);
    };
    if (!entry.is_object() || !entry.contains("proc") || !entry["proc"].is_string() ||
        !entry.contains("args") || !entry["args"].is_array() || !entry.contains("kind") ||
        !entry.contains("value"))
      bad("expected {\"proc\": string, \"args\": [strings], \"kind\", \"value\"}");
    std::vector<std::string> args;
    for (const auto& a : entry["args"]) {
      if (!a.is_string()) bad("expected string arguments");
      args.push_back(a.get<std::string>());
    }
    const std::string kind = entry["kind"].is_string() ? entry["kind"].get<std::string>() : "";
    ExternValue value;
    const auto& v = entry["value"];
    if (kind == "truth" && v.is_boolean()) {
      value = ExternValue::Truth(v.get<bool>());
    } else if (kind == "symbol" && v.is_string()) {
      value = ExternValue::Symbol(v.get<std::string>());
    } else if (kind == "number" && v.is_number()) {
      value = ExternValue::Number(v.get<double>());
    } else {
      bad("expected kind truth/symbol/number with a matching value, got kind '" + kind + "'");
    }
    Store(entry["proc"].get<std::string>(), args, std::move(value));
  }
}

ExternRegistry::ExternRegistry() : cache_(std::make_shared<ExternCache>()) {}

ExternRegistry::ExternRegistry(std::shared_ptr<ExternCache> cache) : cache_(std::move(cache)) {
  if (!cache_) throw InvalidArgument("ExternRegistry: cache must not be null");
}

void ExternRegistry::Register(std::string name, ExternProcedure procedure) {
  if (name.empty()) throw InvalidArgument("ExternRegistry::Register: empty extern name");
  if (!procedure)
    throw InvalidArgument("ExternRegistry::Register: empty procedure for '" + name + "'");
  procedures_.insert_or_assign(std::move(name), std::move(procedure));
}

void ExternRegistry::SetCacheHitHook(
    std::string name, std::function<void(std::span<const std::string>, const ExternValue&)> hook) {
  if (name.empty()) throw InvalidArgument("ExternRegistry::SetCacheHitHook: empty extern name");
  if (!hook) throw InvalidArgument("ExternRegistry::SetCacheHitHook: empty hook for '" + name + "'");
  cache_hit_hooks_.insert_or_assign(std::move(name), std::move(hook));
}

void ExternRegistry::RegisterPredicate(
    std::string name, std::function<bool(std::span<const std::string>)> procedure) {
  if (!procedure)
    throw InvalidArgument("ExternRegistry::RegisterPredicate: empty procedure for '" + name + "'");
  Register(std::move(name), [p = std::move(procedure)](std::span<const std::string> args) {
    return ExternValue::Truth(p(args));
  });
}

void ExternRegistry::RegisterFunction(
    std::string name, std::function<std::string(std::span<const std::string>)> procedure) {
  if (!procedure)
    throw InvalidArgument("ExternRegistry::RegisterFunction: empty procedure for '" + name + "'");
  Register(std::move(name), [p = std::move(procedure)](std::span<const std::string> args) {
    return ExternValue::Symbol(p(args));
  });
}

bool ExternRegistry::Contains(std::string_view name) const {
  return procedures_.find(name) != procedures_.end();
}

std::vector<std::string> ExternRegistry::names() const {
  std::vector<std::string> out;
  for (const auto& [name, proc] : procedures_) out.push_back(name);
  return out;
}

ExternValue ExternRegistry::Call(std::string_view name, std::span<const std::string> args,
                                 bool cached, bool* cache_hit) const {
  if (cache_hit) *cache_hit = false;
  auto it = procedures_.find(name);
  if (it == procedures_.end())
    throw InvalidArgument("extern '" + std::string(name) + "' is not registered");
  if (cached) {
    ExternValue value;
    if (cache_->Lookup(name, args, &value)) {
      {
        std::lock_guard lock(stats_mutex_);
        ++stats_[std::string(name)].cache_hits;
      }
      if (cache_hit) *cache_hit = true;
      if (!cache_hit_hooks_.empty())
        if (auto hook = cache_hit_hooks_.find(name); hook != cache_hit_hooks_.end())
          hook->second(args, value);
      return value;
    }
  }
  const auto start = std::chrono::steady_clock::now();
  ExternValue value = it->second(args);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  {
    std::lock_guard lock(stats_mutex_);
    auto& s = stats_[std::string(name)];
    ++s.calls;
    s.seconds += seconds;
  }
  if (cached) cache_->Store(name, args, value);
  return value;
}

ExternStats ExternRegistry::stats(std::string_view name) const {
  std::lock_guard lock(stats_mutex_);
  auto it = stats_.find(name);
  return it == stats_.end() ? ExternStats{} : it->second;
}

std::map<std::string, ExternStats> ExternRegistry::all_stats() const {
  std::lock_guard lock(stats_mutex_);
  return {stats_.begin(), stats_.end()};
}

void ExternRegistry::ResetStats() {
  std::lock_guard lock(stats_mutex_);
  stats_.clear();
}

}  // namespace kaboum::planner
