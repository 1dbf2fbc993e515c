#include "kaboum/server/scene_uploads.h"

#include <utility>

#include "kaboum/common/error.h"
#include "kaboum/common/hash.h"

namespace kaboum::server {

SceneUploads::SceneUploads(SceneStore& scenes) : scenes_(scenes), thread_([this] { Prepare(); }) {}

SceneUploads::~SceneUploads() { Stop(); }

void SceneUploads::Add(const protocol::SceneChunk& c, std::size_t max_scene_bytes) {
  try {
    if (auto text = chunks_.Add(c, max_scene_bytes)) {
      std::lock_guard lock(mu_);
      bad_.erase(c.scene_hash);
      preparing_.insert(c.scene_hash);
      queue_.push_back(std::move(*text));
      cv_.notify_one();
    }
  } catch (const Error& e) {
    std::lock_guard lock(mu_);
    bad_[c.scene_hash] = e.what();
    chunks_.Forget(c.scene_hash);
  }
}

SceneUploads::State SceneUploads::Find(const std::string& hash, std::string* why) const {
  std::lock_guard lock(mu_);
  if (auto it = bad_.find(hash); it != bad_.end()) {
    if (why) *why = it->second;
    return State::kBad;
  }
  return preparing_.count(hash) ? State::kPreparing : State::kNone;
}

void SceneUploads::Stop() {
  {
    std::lock_guard lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void SceneUploads::Prepare() {
  while (true) {
    std::string text;
    {
      std::unique_lock lock(mu_);
      cv_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (stop_) return;
      text = std::move(queue_.front());
      queue_.pop_front();
    }
    const std::string hash = ContentHasher().Add(text).hex();
    std::string error;
    try {
      scenes_.Put(text);
    } catch (const std::exception& e) {
      error = e.what();
    }
    std::lock_guard lock(mu_);
    if (!error.empty()) bad_[hash] = error;
    preparing_.erase(hash);
  }
}

}  // namespace kaboum::server
