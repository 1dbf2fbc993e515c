#include "kaboum/geometry/preprocess_cache.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <vector>

#include "kaboum/common/error.h"
#include "kaboum/common/file.h"
#include "kaboum/common/hash.h"

namespace kaboum::geometry {
namespace {

constexpr char kMagic[4] = {'K', 'B', 'M', 'C'};
constexpr std::uint32_t kKindMesh = 1;
constexpr std::uint32_t kKindConvexSet = 2;

class Writer {
 public:
  template <typename T>
  void Put(const T& value) {
    const auto* p = reinterpret_cast<const char*>(&value);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  void PutString(const std::string& s) {
    Put(static_cast<std::uint32_t>(s.size()));
    bytes_.insert(bytes_.end(), s.begin(), s.end());
  }
  void PutVector(const Eigen::Vector3d& v) {
    Put(v.x());
    Put(v.y());
    Put(v.z());
  }
  const std::vector<char>& bytes() const { return bytes_; }

 private:
  std::vector<char> bytes_;
};

class Reader {
 public:
  explicit Reader(std::vector<char> bytes) : bytes_(std::move(bytes)) {}
  template <typename T>
  bool Get(T* value) {
    if (pos_ + sizeof(T) > bytes_.size()) return false;
    std::memcpy(value, bytes_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return true;
  }
  bool GetString(std::string* s) {
    std::uint32_t n = 0;
    if (!Get(&n) || pos_ + n > bytes_.size()) return false;
    s->assign(bytes_.data() + pos_, n);
    pos_ += n;
    return true;
  }
  bool GetVector(Eigen::Vector3d* v) { return Get(&v->x()) && Get(&v->y()) && Get(&v->z()); }
  // A count that cannot exceed the remaining bytes (guards corrupt sizes).
  bool GetCount(std::uint64_t* n, std::size_t min_item_bytes) {
    return Get(n) && *n <= (bytes_.size() - pos_) / std::max<std::size_t>(min_item_bytes, 1);
  }
  bool done() const { return pos_ == bytes_.size(); }

 private:
  std::vector<char> bytes_;
  std::size_t pos_ = 0;
};

void WriteHeader(Writer& w, const CacheKey& key, std::uint32_t kind) {
  for (char c : kMagic) w.Put(c);
  w.Put(kCacheFormatVersion);
  w.Put(kind);
  w.Put(key.digest);
  w.PutString(key.parameters);
}

bool ReadHeader(Reader& r, const CacheKey& key, std::uint32_t kind) {
  char magic[4];
  for (char& c : magic) {
    if (!r.Get(&c)) return false;
  }
  if (std::memcmp(magic, kMagic, 4) != 0) return false;
  std::uint32_t version = 0;
  std::uint32_t stored_kind = 0;
  std::uint64_t digest = 0;
  std::string parameters;
  if (!r.Get(&version) || version != kCacheFormatVersion) return false;
  if (!r.Get(&stored_kind) || stored_kind != kind) return false;
  if (!r.Get(&digest) || digest != key.digest) return false;
  return r.GetString(&parameters) && parameters == key.parameters;
}

std::optional<std::vector<char>> ReadEntry(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return bytes;
}

// Readers check every entry's header and size (a damaged one is a miss), so no fsync.
void WriteEntry(const std::filesystem::path& path, const std::vector<char>& bytes) {
  const auto written = WriteFileAtomically(path, {bytes.data(), bytes.size()}, {Sync::kNone, {}});
  if (!written) throw IoError(written.error().message);
}

void PutMesh(Writer& w, const TriangleMesh& mesh) {
  w.Put(static_cast<std::uint64_t>(mesh.vertices.size()));
  for (const auto& v : mesh.vertices) w.PutVector(v);
  w.Put(static_cast<std::uint64_t>(mesh.triangles.size()));
  for (const auto& t : mesh.triangles) {
    for (auto i : t) w.Put(i);
  }
}

bool GetMesh(Reader& r, TriangleMesh* mesh) {
  std::uint64_t nv = 0;
  if (!r.GetCount(&nv, 24)) return false;
  mesh->vertices.resize(nv);
  for (auto& v : mesh->vertices) {
    if (!r.GetVector(&v)) return false;
  }
  std::uint64_t nt = 0;
  if (!r.GetCount(&nt, 12)) return false;
  mesh->triangles.resize(nt);
  for (auto& t : mesh->triangles) {
    for (auto& i : t) {
      if (!r.Get(&i) || i >= nv) return false;
    }
  }
  return true;
}

void PutCertificate(Writer& w, const CachedCertificate& c) {
  w.Put(c.certified_hausdorff);
  w.Put(c.lower_bound);
  w.PutVector(c.witness);
}

bool GetCertificate(Reader& r, CachedCertificate* c) {
  return r.Get(&c->certified_hausdorff) && r.Get(&c->lower_bound) && r.GetVector(&c->witness);
}

}  // namespace

std::string CacheKey::hex() const {
  char out[17];
  std::snprintf(out, sizeof(out), "%016llx", static_cast<unsigned long long>(digest));
  return out;
}

CacheKey MakeCacheKey(const TriangleMesh& mesh, const std::string& parameters) {
  ContentHasher h;
  h.AddValue(kCacheFormatVersion);
  h.AddValue(static_cast<std::uint64_t>(mesh.vertices.size()));
  if (!mesh.vertices.empty())
    h.Add(mesh.vertices.data(), mesh.vertices.size() * sizeof(Eigen::Vector3d));
  h.AddValue(static_cast<std::uint64_t>(mesh.triangles.size()));
  if (!mesh.triangles.empty()) {
    h.Add(mesh.triangles.data(), mesh.triangles.size() * sizeof(mesh.triangles[0]));
  }
  h.Add(parameters);
  return CacheKey{h.digest(), parameters};
}

PreprocessCache::PreprocessCache(std::filesystem::path directory)
    : directory_(std::move(directory)) {
  std::error_code ec;
  std::filesystem::create_directories(directory_, ec);
  if (ec || !std::filesystem::is_directory(directory_)) {
    throw IoError(directory_.string() + ": cannot create cache folder" +
                  (ec ? ": " + ec.message() : std::string()));
  }
}

std::filesystem::path PreprocessCache::DefaultDirectory() {
  if (const char* dir = std::getenv("KABOUM_CACHE_DIR"); dir != nullptr && *dir != '\0') return dir;
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg != nullptr && *xdg != '\0') {
    return std::filesystem::path(xdg) / "kaboum";
  }
  if (const char* home = std::getenv("HOME"); home != nullptr && *home != '\0') {
    return std::filesystem::path(home) / ".cache" / "kaboum";
  }
  return std::filesystem::temp_directory_path() / "kaboum-cache";
}

std::filesystem::path PreprocessCache::PathFor(const CacheKey& key, std::uint32_t kind) const {
  return directory_ / (key.hex() + (kind == kKindMesh ? ".mesh" : ".cvx") + ".v" +
                       std::to_string(kCacheFormatVersion));
}

std::optional<TriangleMesh> PreprocessCache::LoadMesh(const CacheKey& key,
                                                      CachedCertificate* certificate) const {
  auto bytes = ReadEntry(PathFor(key, kKindMesh));
  if (!bytes) return std::nullopt;
  Reader r(std::move(*bytes));
  TriangleMesh mesh;
  CachedCertificate stored;
  if (!ReadHeader(r, key, kKindMesh) || !GetMesh(r, &mesh) || !GetCertificate(r, &stored) ||
      !r.done()) {
    return std::nullopt;
  }
  if (certificate != nullptr) *certificate = stored;
  return mesh;
}

void PreprocessCache::StoreMesh(const CacheKey& key, const TriangleMesh& mesh,
                                const CachedCertificate& certificate) const {
  Writer w;
  WriteHeader(w, key, kKindMesh);
  PutMesh(w, mesh);
  PutCertificate(w, certificate);
  WriteEntry(PathFor(key, kKindMesh), w.bytes());
}

std::optional<ConvexSet> PreprocessCache::LoadConvexSet(const CacheKey& key,
                                                        CachedCertificate* certificate) const {
  auto bytes = ReadEntry(PathFor(key, kKindConvexSet));
  if (!bytes) return std::nullopt;
  Reader r(std::move(*bytes));
  if (!ReadHeader(r, key, kKindConvexSet)) return std::nullopt;
  std::uint64_t count = 0;
  if (!r.GetCount(&count, 24)) return std::nullopt;
  ConvexSet pieces(count);
  for (auto& piece : pieces) {
    std::uint64_t nv = 0;
    if (!r.GetCount(&nv, 24)) return std::nullopt;
    piece.vertices.resize(nv);
    for (auto& v : piece.vertices) {
      if (!r.GetVector(&v)) return std::nullopt;
    }
    std::uint64_t np = 0;
    if (!r.GetCount(&np, 32)) return std::nullopt;
    piece.planes.resize(np);
    for (auto& p : piece.planes) {
      for (int k = 0; k < 4; ++k) {
        if (!r.Get(&p[k])) return std::nullopt;
      }
    }
    std::uint64_t nf = 0;
    if (!r.GetCount(&nf, 8)) return std::nullopt;
    piece.faces.resize(nf);
    for (auto& f : piece.faces) {
      std::uint64_t n = 0;
      if (!r.GetCount(&n, 4)) return std::nullopt;
      f.resize(n);
      for (auto& i : f) {
        if (!r.Get(&i) || i < 0 || static_cast<std::uint64_t>(i) >= nv) return std::nullopt;
      }
    }
  }
  CachedCertificate stored;
  if (!GetCertificate(r, &stored) || !r.done()) return std::nullopt;
  if (certificate != nullptr) *certificate = stored;
  return pieces;
}

void PreprocessCache::StoreConvexSet(const CacheKey& key, const ConvexSet& pieces,
                                     const CachedCertificate& certificate) const {
  Writer w;
  WriteHeader(w, key, kKindConvexSet);
  w.Put(static_cast<std::uint64_t>(pieces.size()));
  for (const auto& piece : pieces) {
    w.Put(static_cast<std::uint64_t>(piece.vertices.size()));
    for (const auto& v : piece.vertices) w.PutVector(v);
    w.Put(static_cast<std::uint64_t>(piece.planes.size()));
    for (const auto& p : piece.planes) {
      for (int k = 0; k < 4; ++k) w.Put(p[k]);
    }
    w.Put(static_cast<std::uint64_t>(piece.faces.size()));
    for (const auto& f : piece.faces) {
      w.Put(static_cast<std::uint64_t>(f.size()));
      for (int i : f) w.Put(i);
    }
  }
  PutCertificate(w, certificate);
  WriteEntry(PathFor(key, kKindConvexSet), w.bytes());
}

}  // namespace kaboum::geometry
