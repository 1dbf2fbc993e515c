#include "kaboum/server/scene_store.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "kaboum/common/check.h"
#include "kaboum/common/error.h"
#include "kaboum/common/file.h"
#include "kaboum/common/hash.h"
#include "kaboum/server/tamp_backend.h"

namespace kaboum::server {
namespace {
using nlohmann::json;

bool IsHash(const std::string& h) {
  if (h.size() != 16) return false;
  for (char c : h) {
    if (!std::isxdigit(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

// An exclusive flock(2) on a file, held for the object's lifetime. flock locks belong to the
// open file, so two stores in one process exclude each other as two daemons do. A lock file
// that cannot be opened (a read-only folder) is logged and not locked: the entry is then
// preprocessed without waiting for other daemons, which costs time, not correctness.
class FileLock {
 public:
  explicit FileLock(const std::filesystem::path& path)
      : fd_(::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644)) {
    if (fd_ < 0) {
      spdlog::warn("scene cache: cannot open lock file {}: {}", path.string(),
                   std::strerror(errno));
      return;
    }
    while (::flock(fd_, LOCK_EX) != 0) {
      if (errno == EINTR) continue;
      spdlog::warn("scene cache: cannot lock {}: {}", path.string(), std::strerror(errno));
      break;
    }
  }
  ~FileLock() {
    if (fd_ >= 0) ::close(fd_);  // releases the lock
  }
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_;
};

std::string WriterName() {
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0) std::strcpy(host, "?");
  std::random_device random;
  const std::uint64_t r = (std::uint64_t{random()} << 32) ^ random();
  return std::string(host) + ":" + std::to_string(::getpid()) + ":" +
         ContentHasher().Add(std::to_string(r)).hex();
}
}  // namespace

const char* ToString(SceneSource source) {
  switch (source) {
    case SceneSource::kPreprocessed:
      return "preprocessed";
    case SceneSource::kMemory:
      return "memory";
    case SceneSource::kDisk:
      return "disk";
  }
  return "unknown";
}

std::optional<std::string> ChunkAssembler::Add(const protocol::SceneChunk& c,
                                               std::size_t max_bytes) {
  if (!IsHash(c.scene_hash)) {
    throw InvalidArgument("scene chunk: hash '" + c.scene_hash + "' is not 16 hex digits");
  }
  if (c.count == 0 || c.index >= c.count) {
    throw InvalidArgument("scene chunk " + std::to_string(c.index) + " of " +
                          std::to_string(c.count) + " for " + c.scene_hash +
                          ": index out of range");
  }
  if (c.total_bytes > max_bytes) {
    throw InvalidArgument("scene " + c.scene_hash + " is " + std::to_string(c.total_bytes) +
                          " bytes, larger than the limit of " + std::to_string(max_bytes));
  }
  std::lock_guard lock(mutex_);
  Partial& p = partials_[c.scene_hash];
  if (p.parts.empty()) {
    p.count = c.count;
    p.total = c.total_bytes;
  } else if (p.count != c.count || p.total != c.total_bytes) {
    partials_.erase(c.scene_hash);
    throw InvalidArgument("scene chunks of " + c.scene_hash + " disagree on count or size");
  }
  p.parts[c.index] = c.data;
  if (p.parts.size() < p.count) return std::nullopt;
  std::string text;
  text.reserve(p.total);
  for (auto& [i, part] : p.parts) text += part;
  partials_.erase(c.scene_hash);
  if (text.size() != c.total_bytes) {
    throw InvalidArgument("scene " + c.scene_hash + ": chunks add up to " +
                          std::to_string(text.size()) + " bytes, expected " +
                          std::to_string(c.total_bytes));
  }
  if (ContentHasher().Add(text).hex() != c.scene_hash) {
    throw InvalidArgument("scene " + c.scene_hash + ": content hash mismatch");
  }
  return text;
}

void ChunkAssembler::Forget(const std::string& hash) {
  std::lock_guard lock(mutex_);
  partials_.erase(hash);
}

std::vector<protocol::SceneChunk> MakeChunks(const std::string& text, std::size_t chunk_bytes) {
  if (chunk_bytes == 0) throw InvalidArgument("MakeChunks: chunk_bytes must be > 0");
  const std::string hash = ContentHasher().Add(text).hex();
  const std::size_t count = std::max<std::size_t>(1, (text.size() + chunk_bytes - 1) / chunk_bytes);
  std::vector<protocol::SceneChunk> out;
  for (std::size_t i = 0; i < count; ++i) {
    protocol::SceneChunk c;
    c.scene_hash = hash;
    c.index = static_cast<std::uint32_t>(i);
    c.count = static_cast<std::uint32_t>(count);
    c.total_bytes = text.size();
    c.data = text.substr(i * chunk_bytes, chunk_bytes);
    out.push_back(std::move(c));
  }
  return out;
}

SceneStore::SceneStore(std::filesystem::path cache_dir, Preprocessor preprocessor,
                       SceneStoreOptions options)
    : cache_dir_(std::move(cache_dir)),
      preprocessor_(preprocessor ? std::move(preprocessor) : Preprocessor(&PreprocessFactScene)),
      options_(std::move(options)),
      writer_(WriterName()) {
  if (options_.max_memory_scenes < 1) {
    throw InvalidArgument("SceneStore: max_memory_scenes is 0, expected >= 1");
  }
  if (!cache_dir_.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(cache_dir_, ec);
    if (ec)
      throw IoError("cannot create scene cache '" + cache_dir_.string() + "': " + ec.message());
  }
}

json SceneStore::PreprocessFactScene(const json& scene) {
  if (!scene.is_object()) throw InvalidArgument("bad scene: expected a JSON object");
  if (scene.contains("name") && !scene["name"].is_string()) {
    throw InvalidArgument("bad scene: 'name' must be a string, got " +
                          scene["name"].dump().substr(0, 80));
  }
  json facts = json::object();
  if (scene.contains("externs")) {
    if (!scene["externs"].is_object()) {
      throw InvalidArgument("bad scene: 'externs' must map extern names to argument tuples");
    }
    for (const auto& [name, table] : scene["externs"].items()) {
      if (!table.is_array()) {
        throw InvalidArgument("bad scene: extern '" + name + "' must be an array of tuples, got " +
                              table.dump().substr(0, 80));
      }
      json rows = json::array();
      for (const auto& row : table) {
        if (!row.is_array()) {
          throw InvalidArgument("bad scene: extern '" + name + "' row " + row.dump().substr(0, 80) +
                                " is not an array of names");
        }
        for (const auto& a : row) {
          if (!a.is_string()) {
            throw InvalidArgument("bad scene: extern '" + name + "' argument " + a.dump() +
                                  " is not a name");
          }
        }
        rows.push_back(row);
      }
      facts[name] = rows;
    }
  }
  for (const char* key : {"world", "actions", "abstraction"}) {
    if (scene.contains(key) && !scene[key].is_object()) {
      throw InvalidArgument(std::string("bad scene: '") + key + "' must be an object");
    }
  }
  const json abstraction = scene.value("abstraction", json::object());
  for (const auto& [predicate, rule] : abstraction.items()) {
    const bool regions =
        rule.is_object() && rule.contains("in_region") && rule["in_region"].is_array();
    const bool held = rule.is_object() && rule.value("held", false) == true;
    if (!rule.is_object() || (!regions && !held) || rule.size() != 1)
      throw InvalidArgument("bad scene: abstraction '" + predicate + "' is " +
                            rule.dump().substr(0, 80) +
                            ", expected {\"in_region\": [region names]} or {\"held\": true}");
    if (regions)
      for (const auto& r : rule["in_region"])
        if (!r.is_string())
          throw InvalidArgument("bad scene: abstraction '" + predicate + "' lists " + r.dump() +
                                ", not a region name");
  }
  return {{"name", scene.value("name", "")},
          {"facts", facts},
          {"abstraction", abstraction},
          {"execution",
           {{"world", scene.value("world", json::object())},
            {"actions", scene.value("actions", json::object())}}}};
}

std::shared_ptr<Scene> SceneStore::FromArtefact(const std::string& hash, const json& a) const {
  auto scene = std::make_shared<Scene>();
  scene->hash = hash;
  scene->name = a.value("name", "");
  const json facts = a.value("facts", json::object());
  for (const auto& [name, rows] : facts.items()) {
    auto& set = scene->facts[name];
    for (const auto& row : rows) set.insert(row.get<std::vector<std::string>>());
  }
  scene->execution = a.value("execution", json::object());
  scene->abstraction = a.value("abstraction", json::object());
  scene->preprocess_seconds = a.value("preprocess_seconds", 0.0);
  scene->extern_cache_key = hash;
  if (a.value("kind", "facts") == "tamp") {
    TampScene tamp = LoadTampScene(a.value("document", json::object()), options_.scene_roots);
    scene->kind = "tamp";
    scene->world = std::move(tamp.world);
    scene->extern_cache_key = tamp.extern_cache_key;
    scene->execution = std::move(tamp.execution);
    scene->scene_text = std::move(tamp.scene_text);
  }
  return scene;
}

std::filesystem::path SceneStore::PathOf(const std::string& hash) const {
  return cache_dir_ / (hash + ".scene.json");
}

SceneLookup SceneStore::Get(const std::string& text) {
  auto hit = Lookup(ContentHasher().Add(text).hex(), &text);
  KABOUM_DEMAND(hit.has_value());
  return *hit;
}

std::optional<SceneLookup> SceneStore::GetByHash(const std::string& hash) {
  return Lookup(hash, nullptr);
}

void SceneStore::InsertLocked(const std::string& hash, std::shared_ptr<const Scene> scene) {
  scenes_[hash] = {std::move(scene), ++use_clock_};
  while (scenes_.size() > options_.max_memory_scenes) {
    auto oldest = scenes_.begin();
    for (auto it = scenes_.begin(); it != scenes_.end(); ++it) {
      if (it->second.last_use < oldest->second.last_use) oldest = it;
    }
    scenes_.erase(oldest);
    ++evictions_;
  }
}

std::optional<SceneLookup> SceneStore::Lookup(const std::string& hash, const std::string* text) {
  std::promise<std::shared_ptr<const Scene>> promise;
  {
    std::unique_lock lock(mutex_);
    if (auto it = scenes_.find(hash); it != scenes_.end()) {
      it->second.last_use = ++use_clock_;
      ++memory_hits_;
      return SceneLookup{it->second.scene, SceneSource::kMemory, 0.0};
    }
    if (auto it = loading_.find(hash); it != loading_.end()) {
      // Another lookup is preprocessing this scene: wait for it (its exception is ours).
      auto pending = it->second;
      lock.unlock();
      const auto& scene = pending.get();
      if (!scene) return text ? Lookup(hash, text) : std::nullopt;  // it was a by-hash miss
      ++memory_hits_;
      return SceneLookup{scene, SceneSource::kMemory, 0.0};
    }
    loading_[hash] = promise.get_future().share();
  }
  SceneSource source = SceneSource::kPreprocessed;
  double seconds = 0.0;
  std::shared_ptr<const Scene> scene;
  try {
    scene = Load(hash, text, &source, &seconds);
  } catch (...) {
    {
      std::lock_guard lock(mutex_);
      loading_.erase(hash);
    }
    promise.set_exception(std::current_exception());
    throw;
  }
  {
    std::lock_guard lock(mutex_);
    if (scene) InsertLocked(hash, scene);
    loading_.erase(hash);
  }
  promise.set_value(scene);
  if (!scene) return std::nullopt;
  return SceneLookup{scene, source, seconds};
}

std::shared_ptr<const Scene> SceneStore::Load(const std::string& hash, const std::string* text,
                                              SceneSource* source, double* seconds) {
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  auto disk_hit = [&](std::shared_ptr<Scene> scene) {
    *source = SceneSource::kDisk;
    *seconds = scene->kind == "tamp" ? elapsed() : 0.0;
    return scene;
  };
  const bool on_disk = !cache_dir_.empty() && IsHash(hash);
  bool corrupt = false;  // an entry is there but not valid: logged once, rewritten below
  if (on_disk) {
    if (auto scene = ReadEntry(hash)) return disk_hit(std::move(scene));
    std::error_code ec;
    corrupt = std::filesystem::exists(PathOf(hash), ec);
  }
  if (!text) return nullptr;
  json doc;
  try {
    doc = json::parse(*text);
  } catch (const json::exception& e) {  // parse_error, or out_of_range for "1e999"
    throw InvalidArgument(std::string("bad scene: invalid JSON: ") + e.what());
  }
  // Another daemon on this cache folder may be preprocessing the scene: wait for it, then
  // take its entry.
  std::optional<FileLock> lock;
  if (on_disk) {
    lock.emplace(cache_dir_ / (hash + ".lock"));
    if (!corrupt) {
      if (auto scene = ReadEntry(hash)) return disk_hit(std::move(scene));
    }
  }
  json artefact;
  if (IsTampSceneDocument(doc)) {
    artefact = {
        {"name", doc.value("name", doc.value("dir", ""))}, {"kind", "tamp"}, {"document", doc}};
  } else {
    artefact = preprocessor_(doc);
  }
  auto scene = FromArtefact(hash, artefact);  // TAMP: builds the World (the expensive part)
  *seconds = elapsed();
  artefact["preprocess_seconds"] = *seconds;
  scene->preprocess_seconds = *seconds;
  if (on_disk) WriteEntry(hash, artefact);
  ++preprocessed_;
  *source = SceneSource::kPreprocessed;
  return scene;
}

std::shared_ptr<Scene> SceneStore::ReadEntry(const std::string& hash) {
  const auto path = PathOf(hash);
  std::ifstream in(path, std::ios::binary);
  if (!in) return nullptr;  // not cached
  std::stringstream text;
  text << in.rdbuf();
  std::string why;
  std::shared_ptr<Scene> scene;
  json artefact;
  try {
    artefact = json::parse(text.str());
    if (!artefact.is_object() || !artefact.contains("hash") || artefact["hash"] != hash) {
      why = "it is not the entry of scene " + hash + " (its \"hash\" is " +
            (artefact.is_object() && artefact.contains("hash") ? artefact["hash"].dump()
                                                               : "missing") +
            ")";
    } else {
      scene = FromArtefact(hash, artefact);
    }
  } catch (const json::exception& e) {  // truncated or corrupt text, or a field of a wrong type
    why = e.what();
  }
  if (!scene) {
    spdlog::warn("scene cache: ignoring {} ({} bytes): {}; the scene is preprocessed again",
                 path.string(), text.str().size(), why);
    return nullptr;
  }
  ++disk_hits_;
  if (artefact.value("writer", "") != writer_) ++shared_hits_;
  return scene;
}

void SceneStore::WriteEntry(const std::string& hash, const json& artefact) const {
  json entry = artefact;
  entry["hash"] = hash;
  entry["writer"] = writer_;
  // Readers (other daemons too) see a whole entry or none; no fsync, because a damaged
  // entry is only a miss (ReadEntry checks it) and the scene is preprocessed again.
  const auto written = WriteFileAtomically(PathOf(hash), entry.dump(), {Sync::kNone, {}});
  if (!written) {
    spdlog::warn("scene cache: {}; the scene stays in memory only", written.error().message);
  }
}

bool SceneStore::Remove(const std::string& hash) {
  bool existed = false;
  {
    std::lock_guard lock(mutex_);
    existed = scenes_.erase(hash) > 0;
  }
  if (!cache_dir_.empty() && IsHash(hash)) {
    std::error_code ec;
    existed = std::filesystem::remove(PathOf(hash), ec) || existed;
  }
  return existed;
}

std::vector<std::pair<std::string, std::string>> SceneStore::List() const {
  std::map<std::string, std::string> all;
  {
    std::lock_guard lock(mutex_);
    for (const auto& [h, s] : scenes_) all[h] = s.scene->name;
  }
  if (!cache_dir_.empty()) {
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(cache_dir_, ec)) {
      const std::string f = e.path().filename().string();
      if (f.size() == 16 + 11 && f.ends_with(".scene.json") && !all.count(f.substr(0, 16))) {
        all[f.substr(0, 16)] = "";
      }
    }
  }
  return {all.begin(), all.end()};
}

SceneStoreStats SceneStore::stats() const {
  return {preprocessed_.load(), memory_hits_.load(), disk_hits_.load(), shared_hits_.load(),
          evictions_.load()};
}

}  // namespace kaboum::server
