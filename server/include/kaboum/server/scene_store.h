#pragma once
/// @file
/// Preprocessed scenes kept across requests: in memory and in a disk cache, both keyed by
/// the content hash of the scene text, so the same scene is preprocessed once per daemon
/// lifetime and once per machine (a restarted daemon loads the cached artefact).
///
/// Two kinds of scene document:
///  - fact scenes ({"format": "kaboum-fact-scene/1"} or no format):
///      {"name": "bartender",
///       "externs": {"isReachable": [["loc0","left"], ...], ...},  // fact tables: true iff listed
///       "world": {...}, "actions": {...},  // execution context for kaboum-exec
///                                          // (simulated_driver.h, plan_follower.h)
///       "abstraction": {"isRemoved": {"in_region": ["storage"]}}}  // Scene::abstraction
///    Preprocessing validates it and builds the fact tables.
///  - TAMP scenes ({"format": "kaboum-tamp-scene/1"}, tamp_backend.h): preprocessing loads
///    the scene into a tamp::World (robots, bounding decompositions, bounded bodies) whose
///    generic externs answer the planner. The World lives in memory only; the disk cache
///    keeps the validated document, and a disk hit rebuilds the World (geometry's own disk
///    cache keeps the decompositions, so that is fast).
/// Memory holds at most SceneStoreOptions::max_memory_scenes scenes; the least recently used
/// one is dropped from memory (not from disk) beyond that. Concurrent first lookups of one
/// scene preprocess it once (the others wait for it).
///
/// Several daemons may share one cache folder (docs/deploy.md, Several daemons): a scene is
/// preprocessed once per folder, not once per daemon.
///  - An entry `<hash>.scene.json` is written to a file of its own and renamed into place, so
///    a reader sees a whole entry or none.
///  - A daemon about to preprocess holds an exclusive flock(2) on `<hash>.lock` and looks at
///    the folder again once it has it: a second daemon asking for the same scene waits for
///    the first and then loads its entry (a disk hit) instead of preprocessing it too. The
///    kernel releases the lock of a daemon that dies.
///  - An entry is validated on read (JSON, and the hash it names is its file's): a corrupt,
///    truncated or misplaced entry is a miss, logged as a warning, and rewritten.
///  - Each entry names the store that wrote it; SceneStoreStats::shared_hits counts the disk
///    hits of entries written by another store (another daemon, or this one before a restart).
///
/// Thread safety: all members may be called concurrently.

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "kaboum/protocol/messages.h"

namespace kaboum::tamp {
class World;
}  // namespace kaboum::tamp

namespace kaboum::server {

/// A preprocessed scene. Immutable; shared by the requests that use it.
struct Scene {
  std::string hash;  ///< ContentHasher hex of the scene text
  std::string name;
  /// "facts" or "tamp".
  std::string kind = "facts";
  /// extern name -> set of argument tuples for which it is true (fact scenes).
  std::map<std::string, std::set<std::vector<std::string>>> facts;
  /// TAMP scenes: the preprocessed geometry answering the generic externs; null otherwise.
  std::shared_ptr<const tamp::World> world;
  /// Key of the scene's extern* cache: `hash` for fact scenes; for TAMP scenes the hash of
  /// the document and of the robot files it loaded.
  std::string extern_cache_key;
  /// {"world": ..., "actions": ...} sent to the executor with the root branch.
  nlohmann::json execution;
  /// Fact scenes: how the executor's world decides unary predicates over objects (for the
  /// goal check after execution, KnowledgeBackend::VerifyGoal): {"<predicate>":
  /// {"in_region": [region names]}} (true iff the world lists the object in one of them) or
  /// {"<predicate>": {"held": true}} (true iff a robot holds it).
  nlohmann::json abstraction = nlohmann::json::object();
  /// TAMP scenes: the scene.json text (for findings with line and column); empty otherwise.
  std::string scene_text;
  /// Seconds the preprocessing took when it ran (also when loaded from disk: the original).
  double preprocess_seconds = 0.0;
};

/// Where a scene came from on one lookup.
enum class SceneSource { kPreprocessed, kMemory, kDisk };
const char* ToString(SceneSource source);

struct SceneLookup {
  std::shared_ptr<const Scene> scene;
  SceneSource source = SceneSource::kPreprocessed;
  /// Preprocessing time spent by this lookup: 0 for memory hits and fact-scene disk hits;
  /// a TAMP disk hit rebuilds its World and reports that time.
  double seconds = 0.0;
};

/// Counters (monotonic).
struct SceneStoreStats {
  std::uint64_t preprocessed = 0;
  std::uint64_t memory_hits = 0;
  std::uint64_t disk_hits = 0;
  /// Disk hits of entries another store wrote (another daemon on the same cache folder, or
  /// this daemon before a restart); included in disk_hits.
  std::uint64_t shared_hits = 0;
  /// Scenes dropped from memory by the LRU limit (still on disk).
  std::uint64_t evictions = 0;
};

/// Options of a SceneStore.
struct SceneStoreOptions {
  /// Folders TAMP scenes may read files from; the first is the base of a document's `dir`
  /// (tamp_backend.h). Empty (default): TAMP scenes are rejected.
  std::vector<std::filesystem::path> scene_roots;
  /// Scenes kept in memory (LRU), >= 1. Default 16.
  std::size_t max_memory_scenes = 16;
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
  /// cannot). `preprocessor` empty: the fact-table preprocessor described above (used for
  /// every document that is not a TAMP scene).
  explicit SceneStore(std::filesystem::path cache_dir = {}, Preprocessor preprocessor = {},
                      SceneStoreOptions options = {});

  /// The scene for `text`: memory, else disk cache, else preprocessed now (and cached).
  /// Throws InvalidArgument (message starts "bad scene:") for malformed scene text; a bad
  /// TAMP scene throws the scene loader's ParseError / IoError / InvalidArgument unchanged.
  SceneLookup Get(const std::string& text);
  /// The scene with content hash `hash` previously Put or cached; nullopt if unknown.
  /// Throws as Get when a cached TAMP scene cannot be rebuilt (its files changed).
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
  struct Cached {
    std::shared_ptr<const Scene> scene;
    std::uint64_t last_use = 0;
  };
  std::filesystem::path cache_dir_;
  Preprocessor preprocessor_;
  SceneStoreOptions options_;
  mutable std::mutex mutex_;
  std::map<std::string, Cached> scenes_;
  std::uint64_t use_clock_ = 0;
  // Scenes being loaded or preprocessed now: later lookups of the same hash wait for them.
  std::map<std::string, std::shared_future<std::shared_ptr<const Scene>>> loading_;
  std::atomic<std::uint64_t> preprocessed_{0}, memory_hits_{0}, disk_hits_{0}, shared_hits_{0},
      evictions_{0};
  // Names this store in the entries it writes: host, process and a random part.
  std::string writer_;

  std::optional<SceneLookup> Lookup(const std::string& hash, const std::string* text);
  // Disk, else (with text) preprocessing; null if neither has it.
  std::shared_ptr<const Scene> Load(const std::string& hash, const std::string* text,
                                    SceneSource* source, double* seconds);
  void InsertLocked(const std::string& hash, std::shared_ptr<const Scene> scene);
  std::shared_ptr<Scene> FromArtefact(const std::string& hash,
                                      const nlohmann::json& artefact) const;
  std::filesystem::path PathOf(const std::string& hash) const;
  // The valid disk entry of `hash` (counted as a disk hit), else null; a corrupt one is
  // logged. Throws as GetByHash when a TAMP entry's files changed.
  std::shared_ptr<Scene> ReadEntry(const std::string& hash);
  void WriteEntry(const std::string& hash, const nlohmann::json& artefact) const;
};

}  // namespace kaboum::server
