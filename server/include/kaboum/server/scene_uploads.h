#pragma once
/// @file
/// Scenes uploaded as protocol::SceneChunk samples (`kaboum scene put`): the chunks are
/// reassembled, and each complete scene is preprocessed into the SceneStore on a thread of
/// its own, off the daemon's DDS loop (a TAMP scene takes seconds). Until then the scene's
/// hash is "preparing"; a scene whose chunks or contents were bad is remembered with the
/// reason, until chunks of that hash arrive again.
///
/// Thread safety: every method may be called concurrently.

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include "kaboum/protocol/messages.h"
#include "kaboum/server/scene_store.h"

namespace kaboum::server {

class SceneUploads {
 public:
  /// Starts the preprocessing thread. `scenes` must outlive the uploads.
  explicit SceneUploads(SceneStore& scenes);
  /// Stop()s.
  ~SceneUploads();
  SceneUploads(const SceneUploads&) = delete;
  SceneUploads& operator=(const SceneUploads&) = delete;

  /// Adds a chunk; a scene over `max_scene_bytes` or inconsistent chunks make its hash bad.
  void Add(const protocol::SceneChunk& chunk, std::size_t max_scene_bytes);
  /// Where the upload of `hash` is.
  enum class State {
    kNone,       ///< no complete upload is waiting (the SceneStore may still hold it)
    kPreparing,  ///< complete, queued or being preprocessed
    kBad,        ///< rejected: see `why`
  };
  State Find(const std::string& hash, std::string* why = nullptr) const;
  /// Stops the thread after the scene it preprocesses; later uploads are not preprocessed.
  void Stop();

 private:
  void Prepare();

  SceneStore& scenes_;
  ChunkAssembler chunks_;
  mutable std::mutex mu_;  // guards the members below
  std::condition_variable cv_;
  std::deque<std::string> queue_;           // complete scene texts, oldest first
  std::set<std::string> preparing_;         // hashes queued or being preprocessed
  std::map<std::string, std::string> bad_;  // hash -> why its upload was rejected
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace kaboum::server
