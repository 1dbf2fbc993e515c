#pragma once
/// @file
/// Preprocessed scenes kept across requests: in memory and in a disk cache, both keyed by
/// the content hash of the scene text, so the same scene is preprocessed once per daemon
/// lifetime and once per machine (a restarted daemon loads the cached artefact).
///
/// A scene (until the TAMP binding provides geometric ones) is a JSON document:
///   {"name": "bartender",
///    "externs": {"isReachable": [["loc0","left"], ...], ...},  // fact tables: true iff listed
///    "world": {...}, "actions": {...}}    // execution context for kaboum-exec (simulated_driver.h,
///                                         // plan_follower.h)
/// Preprocessing validates it and builds the fact tables; a later TAMP binding plugs in its
/// own Preprocessor (meshes -> bounding convex decompositions) through the same store.
///
/// Thread safety: all members may be called concurrently.

#include <atomic>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "kaboum/protocol/messages.h"

namespace kaboum::server {

/// A preprocessed scene. Immutable; shared by the requests that use it.
struct Scene {
  std::string hash;  ///< ContentHasher hex of the scene text
  std::string name;
  /// extern name -> set of argument tuples for which it is true.
  std::map<std::string, std::set<std::vector<std::string>>> facts;
  /// {"world": ..., "actions": ...} sent to the executor with the root branch.
  nlohmann::json execution;
  /// Seconds the preprocessing took when it ran (also when loaded from disk: the original).
  double preprocess_seconds = 0.0;
};

/// Where a scene came from on one lookup.
enum class SceneSource { kPreprocessed, kMemory, kDisk };
const char* ToString(SceneSource source);

struct SceneLookup {
  std::shared_ptr<const Scene> scene;
  SceneSource source = SceneSource::kPreprocessed;
  /// Preprocessing time spent by this lookup (0 for memory and disk hits).
  double seconds = 0.0;
};

/// Counters (monotonic).
struct SceneStoreStats {
  std::uint64_t preprocessed = 0;
  std::uint64_t memory_hits = 0;
  std::uint64_t disk_hits = 0;
};

/// Reassembles a payload sent as protocol::SceneChunk samples.
class ChunkAssembler {
 public:
  /// Adds a chunk; returns the complete text once all `count` chunks of its hash arrived.
  /// Throws InvalidArgument on inconsistent chunks (count/size mismatch, index out of
  /// range) or when total_bytes exceeds max_bytes.
  std::optional<std::string> Add(const protocol::SceneChunk& chunk, std::size_t max_bytes);
  /// Drops partial payloads of `hash`.
  void Forget(const std::string& hash);

 private:
  struct Partial {
    std::uint32_t count = 0;
    std::uint64_t total = 0;
    std::map<std::uint32_t, std::string> parts;
  };
  std::mutex mutex_;
  std::map<std::string, Partial> partials_;
};

/// Splits `text` into chunks of at most `chunk_bytes` bytes tagged with its content hash.
std::vector<protocol::SceneChunk> MakeChunks(const std::string& text, std::size_t chunk_bytes);

class SceneStore {
 public:
  /// Builds the cached artefact (a JSON document) from a parsed scene; throws
  /// InvalidArgument for a bad scene.
  using Preprocessor = std::function<nlohmann::json(const nlohmann::json& scene)>;

  /// `cache_dir` empty: memory only. Creates the folder if needed (throws IoError if it
  /// cannot). `preprocessor` empty: the fact-table preprocessor described above.
  explicit SceneStore(std::filesystem::path cache_dir = {}, Preprocessor preprocessor = {});

  /// The scene for `text`: memory, else disk cache, else preprocessed now (and cached).
  /// Throws InvalidArgument (message starts "bad scene:") for malformed scene text.
  SceneLookup Get(const std::string& text);
  /// The scene with content hash `hash` previously Put or cached; nullopt if unknown.
  std::optional<SceneLookup> GetByHash(const std::string& hash);
  /// Stores (and preprocesses) `text`; returns its lookup. Throws as Get.
  SceneLookup Put(const std::string& text) { return Get(text); }
  /// Removes a scene from memory and disk; returns whether it existed.
  bool Remove(const std::string& hash);
  /// Hashes and names of every known scene (memory and disk).
  std::vector<std::pair<std::string, std::string>> List() const;
  SceneStoreStats stats() const;

  /// The default preprocessor (fact tables + execution context).
  static nlohmann::json PreprocessFactScene(const nlohmann::json& scene);

 private:
  std::filesystem::path cache_dir_;
  Preprocessor preprocessor_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<const Scene>> scenes_;
  std::atomic<std::uint64_t> preprocessed_{0}, memory_hits_{0}, disk_hits_{0};

  std::shared_ptr<const Scene> FromArtefact(const std::string& hash, const nlohmann::json& artefact) const;
  std::filesystem::path PathOf(const std::string& hash) const;
};

}  // namespace kaboum::server
