#pragma once
/// @file
/// Content hashing for caches (preprocessed scenes, meshes): 64-bit FNV-1a over bytes,
/// printed as 16 hex digits. Not cryptographic; collisions are guarded by storing the
/// key's parameters next to the cached value.

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace kaboum {

/// Incremental FNV-1a (64 bit).
class ContentHasher {
 public:
  ContentHasher& Add(const void* data, std::size_t size) {
    const auto* bytes = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < size; ++i) {
      state_ ^= bytes[i];
      state_ *= 0x100000001b3ULL;
    }
    return *this;
  }
  ContentHasher& Add(std::string_view text) { return Add(text.data(), text.size()); }
  template <typename T>
  ContentHasher& AddValue(const T& value) {
    return Add(&value, sizeof(T));
  }
  std::uint64_t digest() const { return state_; }
  std::string hex() const {
    char out[17];
    std::snprintf(out, sizeof(out), "%016llx", static_cast<unsigned long long>(state_));
    return out;
  }

 private:
  std::uint64_t state_ = 0xcbf29ce484222325ULL;
};

}  // namespace kaboum
