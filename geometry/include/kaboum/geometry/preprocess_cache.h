#pragma once
/// @file
/// On-disk cache of preprocessing results (bounding meshes, convex decompositions), keyed
/// by a content hash of the input mesh's bytes and the parameters, so a repeated run is
/// instant. Format (little endian): magic "KBMC", u32 format version (kCacheFormatVersion),
/// u32 kind, u64 key digest, u32 length + parameter text (checked on read, guarding hash
/// collisions), payload. A missing, foreign, older-version or corrupt entry is a miss,
/// never an error; writes go to a temporary file renamed into place (atomic on POSIX).

#include <cstdint>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "kaboum/geometry/convex.h"
#include "kaboum/geometry/mesh.h"

namespace kaboum::geometry {

/// Bumped whenever the payload layout or an algorithm's output changes, so a cache written
/// by other code is never read as if this code had made it (git log of this line says why
/// each bump was made).
inline constexpr std::uint32_t kCacheFormatVersion = 7;

/// The certificate stored with a result (see hausdorff_certificate.h); NaN bounds when the
/// result was not certified.
struct CachedCertificate {
  double certified_hausdorff = std::numeric_limits<double>::quiet_NaN();
  double lower_bound = std::numeric_limits<double>::quiet_NaN();
  Eigen::Vector3d witness = Eigen::Vector3d::Zero();
};

/// A cache key: digest of mesh bytes + parameters, and the parameters in clear text.
struct CacheKey {
  std::uint64_t digest = 0;
  std::string parameters;
  /// 16 hex digits (the entry's file stem).
  std::string hex() const;
};

/// Builds the key for `mesh` (vertex and index bytes) and a parameter description (e.g.
/// "decompose eps=0.03 share=0.4/0.3"); the format version is part of the digest.
CacheKey MakeCacheKey(const TriangleMesh& mesh, const std::string& parameters);

/// A cache folder. Thread compatible (one writer per key at a time; concurrent readers
/// are fine thanks to atomic renames).
class PreprocessCache {
 public:
  /// Creates `directory` if needed. Throws IoError if it cannot be created.
  explicit PreprocessCache(std::filesystem::path directory);

  /// The stored mesh, and its certificate in `*certificate` when not null.
  std::optional<TriangleMesh> LoadMesh(const CacheKey& key,
                                       CachedCertificate* certificate = nullptr) const;
  /// Throws IoError when the entry cannot be written.
  void StoreMesh(const CacheKey& key, const TriangleMesh& mesh,
                 const CachedCertificate& certificate = {}) const;

  /// The stored pieces, and their certificate in `*certificate` when not null.
  std::optional<ConvexSet> LoadConvexSet(const CacheKey& key,
                                         CachedCertificate* certificate = nullptr) const;
  /// Throws IoError when the entry cannot be written.
  void StoreConvexSet(const CacheKey& key, const ConvexSet& pieces,
                      const CachedCertificate& certificate = {}) const;

  const std::filesystem::path& directory() const { return directory_; }
  /// The default folder: $KABOUM_CACHE_DIR, else $XDG_CACHE_HOME/kaboum, else
  /// $HOME/.cache/kaboum, else the system temp folder + "/kaboum-cache".
  static std::filesystem::path DefaultDirectory();

 private:
  std::filesystem::path PathFor(const CacheKey& key, std::uint32_t kind) const;
  std::filesystem::path directory_;
};

}  // namespace kaboum::geometry
