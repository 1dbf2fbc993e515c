#include "kaboum/geometry/mesh_io.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <system_error>
#include <utility>

#include "kaboum/common/error.h"
#include "kaboum/geometry/containment.h"
#include "kaboum/geometry/convex_hull.h"
#include "kaboum/geometry/mesh_metrics.h"
#include "kaboum/geometry/mesh_winding.h"

namespace kaboum::geometry {
namespace {

std::string Lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

[[noreturn]] void Fail(const std::filesystem::path& path, const std::string& problem) {
  throw IoError(path.string() + ": " + problem);
}

void Flatten(const aiScene& scene, const aiNode& node, const aiMatrix4x4& parent, double scale,
             TriangleMesh& out, const std::filesystem::path& path) {
  const aiMatrix4x4 transform = parent * node.mTransformation;
  for (unsigned m = 0; m < node.mNumMeshes; ++m) {
    const aiMesh& mesh = *scene.mMeshes[node.mMeshes[m]];
    const auto base = static_cast<std::uint32_t>(out.vertices.size());
    for (unsigned i = 0; i < mesh.mNumVertices; ++i) {
      const aiVector3D p = transform * mesh.mVertices[i];
      Eigen::Vector3d v(p.x, p.y, p.z);
      if (!v.allFinite()) {
        std::ostringstream msg;
        msg << "vertex " << i << " of solid " << node.mMeshes[m] << " has a non-finite "
            << "coordinate (" << mesh.mVertices[i].x << " " << mesh.mVertices[i].y << " "
            << mesh.mVertices[i].z << "), expected finite numbers";
        Fail(path, msg.str());
      }
      out.vertices.push_back(v * scale);
    }
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const aiFace& face = mesh.mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines carry no surface
      out.triangles.push_back(
          {base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]});
    }
  }
  for (unsigned c = 0; c < node.mNumChildren; ++c) {
    Flatten(scene, *node.mChildren[c], transform, scale, out, path);
  }
}

// Fills an aiMesh from a triangle mesh (single precision, as assimp stores it).
aiMesh* MakeAiMesh(const TriangleMesh& mesh, const std::string& name) {
  auto* out = new aiMesh();
  out->mName = aiString(name);
  out->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  out->mMaterialIndex = 0;
  out->mNumVertices = static_cast<unsigned>(mesh.vertices.size());
  out->mVertices = new aiVector3D[mesh.vertices.size()];
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const auto& v = mesh.vertices[i];
    out->mVertices[i] = aiVector3D(static_cast<ai_real>(v.x()), static_cast<ai_real>(v.y()),
                                   static_cast<ai_real>(v.z()));
  }
  out->mNumFaces = static_cast<unsigned>(mesh.triangles.size());
  out->mFaces = new aiFace[mesh.triangles.size()];
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    aiFace& face = out->mFaces[t];
    face.mNumIndices = 3;
    face.mIndices = new unsigned[3];
    for (int k = 0; k < 3; ++k) face.mIndices[k] = mesh.triangles[t][k];
  }
  return out;
}

// OBJ is written by hand in full double precision (%.17g), so a bounding mesh written
// as .obj keeps its exact enclosure; assimp's exporters store 32-bit floats.
void WriteObj(const std::vector<const TriangleMesh*>& meshes, const std::filesystem::path& path) {
  FILE* out = std::fopen(path.string().c_str(), "w");
  if (out == nullptr) Fail(path, std::string("cannot write: ") + std::strerror(errno));
  std::fprintf(out, "# kaboum\n");
  std::size_t base = 1;
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    std::fprintf(out, "o piece_%zu\n", i);
    for (const auto& v : meshes[i]->vertices) {
      std::fprintf(out, "v %.17g %.17g %.17g\n", v.x(), v.y(), v.z());
    }
    for (const auto& t : meshes[i]->triangles) {
      std::fprintf(out, "f %zu %zu %zu\n", t[0] + base, t[1] + base, t[2] + base);
    }
    base += meshes[i]->vertices.size();
  }
  const bool ok = std::ferror(out) == 0;
  if (std::fclose(out) != 0 || !ok) Fail(path, "write failed");
}

std::string Base64(const std::string& bytes) {
  static const char* const kDigits =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    std::uint32_t chunk = static_cast<std::uint8_t>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) chunk |= static_cast<std::uint8_t>(bytes[i + 1]) << 8;
    if (i + 2 < bytes.size()) chunk |= static_cast<std::uint8_t>(bytes[i + 2]);
    out += kDigits[(chunk >> 18) & 63];
    out += kDigits[(chunk >> 12) & 63];
    out += i + 1 < bytes.size() ? kDigits[(chunk >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kDigits[chunk & 63] : '=';
  }
  return out;
}

template <typename T>
void AppendBytes(std::string& buffer, const T& value) {
  buffer.append(reinterpret_cast<const char*>(&value), sizeof(T));
}

}  // namespace

std::string GlbFile(std::string json, std::string bin) {
  while (json.size() % 4 != 0) json += ' ';
  while (bin.size() % 4 != 0) bin += '\0';
  std::string out;
  const auto word = [&out](std::uint32_t v) {
    for (int k = 0; k < 4; ++k) out.push_back(static_cast<char>((v >> (8 * k)) & 0xFF));
  };
  word(0x46546C67);  // "glTF"
  word(2);
  word(static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
  word(static_cast<std::uint32_t>(json.size()));
  word(0x4E4F534A);  // "JSON"
  out += json;
  word(static_cast<std::uint32_t>(bin.size()));
  word(0x004E4942);  // "BIN\0"
  out += bin;
  return out;
}

namespace {

// glTF 2.0 written by hand (a .glb, or a .gltf with the buffer as a data URI): assimp's
// glTF exporters join vertices closer than 1e-4 of a mesh's extent, which collapses thin
// pieces and thin walls. Positions are float32 exactly as given (the callers round them),
// one node and one mesh per piece under a root node, 32-bit indices.
void WriteGltf(const std::vector<const TriangleMesh*>& meshes, const std::filesystem::path& path,
               bool binary) {
  std::string buffer;
  nlohmann::json nodes = nlohmann::json::array();
  nlohmann::json gl_meshes = nlohmann::json::array();
  nlohmann::json accessors = nlohmann::json::array();
  nlohmann::json views = nlohmann::json::array();
  nodes.push_back({{"name", "root"}, {"children", nlohmann::json::array()}});
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    const TriangleMesh& mesh = *meshes[i];
    const std::string name = "piece_" + std::to_string(i);
    nodes[0]["children"].push_back(i + 1);
    nodes.push_back({{"name", name}, {"mesh", i}});
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
    Eigen::Vector3f hi = -lo;
    const std::size_t positions_at = buffer.size();
    for (const auto& v : mesh.vertices) {
      const Eigen::Vector3f f = v.cast<float>();
      lo = lo.cwiseMin(f);
      hi = hi.cwiseMax(f);
      for (int k = 0; k < 3; ++k) AppendBytes(buffer, f[k]);
    }
    const std::size_t indices_at = buffer.size();
    for (const auto& t : mesh.triangles) {
      for (int k = 0; k < 3; ++k) AppendBytes(buffer, static_cast<std::uint32_t>(t[k]));
    }
    views.push_back({{"buffer", 0},
                     {"byteOffset", positions_at},
                     {"byteLength", indices_at - positions_at},
                     {"target", 34962}});
    views.push_back({{"buffer", 0},
                     {"byteOffset", indices_at},
                     {"byteLength", buffer.size() - indices_at},
                     {"target", 34963}});
    accessors.push_back({{"bufferView", 2 * i},
                         {"componentType", 5126},
                         {"count", mesh.vertices.size()},
                         {"type", "VEC3"},
                         {"min", {lo.x(), lo.y(), lo.z()}},
                         {"max", {hi.x(), hi.y(), hi.z()}}});
    accessors.push_back({{"bufferView", 2 * i + 1},
                         {"componentType", 5125},
                         {"count", 3 * mesh.triangles.size()},
                         {"type", "SCALAR"}});
    gl_meshes.push_back(
        {{"name", name},
         {"primitives",
          {{{"attributes", {{"POSITION", 2 * i}}}, {"indices", 2 * i + 1}, {"mode", 4}}}}});
  }
  nlohmann::json buffer_entry = {{"byteLength", buffer.size()}};
  if (!binary) buffer_entry["uri"] = "data:application/octet-stream;base64," + Base64(buffer);
  const nlohmann::json gltf = {{"asset", {{"version", "2.0"}, {"generator", "kaboum"}}},
                               {"scene", 0},
                               {"scenes", {{{"nodes", {0}}}}},
                               {"nodes", nodes},
                               {"meshes", gl_meshes},
                               {"accessors", accessors},
                               {"bufferViews", views},
                               {"buffers", {buffer_entry}}};
  const std::string file = binary ? GlbFile(gltf.dump(), std::move(buffer)) : gltf.dump();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) Fail(path, std::string("cannot write: ") + std::strerror(errno));
  out.write(file.data(), static_cast<std::streamsize>(file.size()));
  if (!out.flush()) Fail(path, "write failed");
}

void Export(const std::vector<const TriangleMesh*>& meshes, const std::filesystem::path& path) {
  const std::string ext = Lower(path.extension().string());
  if (ext == ".obj") {
    WriteObj(meshes, path);
    return;
  }
  if (ext == ".glb" || ext == ".gltf") {
    WriteGltf(meshes, path, ext == ".glb");
    return;
  }
  std::string format;
  if (ext == ".stl")
    format = "stlb";
  else if (ext == ".ply")
    format = "plyb";
  else
    Fail(path, "unknown output format '" + ext + "', expected .stl, .ply, .obj, .gltf or .glb");
  auto scene = std::make_unique<aiScene>();
  scene->mNumMaterials = 1;
  scene->mMaterials = new aiMaterial*[1];
  scene->mMaterials[0] = new aiMaterial();
  scene->mNumMeshes = static_cast<unsigned>(meshes.size());
  scene->mMeshes = new aiMesh*[meshes.size()];
  scene->mRootNode = new aiNode();
  scene->mRootNode->mName = aiString("root");
  const bool one_node_per_piece = meshes.size() > 1;
  if (one_node_per_piece) {
    scene->mRootNode->mNumChildren = static_cast<unsigned>(meshes.size());
    scene->mRootNode->mChildren = new aiNode*[meshes.size()];
  }
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    const std::string name = "piece_" + std::to_string(i);
    scene->mMeshes[i] = MakeAiMesh(*meshes[i], name);
    if (one_node_per_piece) {
      auto* node = new aiNode();
      node->mName = aiString(name);
      node->mParent = scene->mRootNode;
      node->mNumMeshes = 1;
      node->mMeshes = new unsigned[1]{static_cast<unsigned>(i)};
      scene->mRootNode->mChildren[i] = node;
    }
  }
  if (!one_node_per_piece) {
    scene->mRootNode->mNumMeshes = 1;
    scene->mRootNode->mMeshes = new unsigned[1]{0};
  }
  Assimp::Exporter exporter;
  if (exporter.Export(scene.get(), format, path.string()) != AI_SUCCESS) {
    Fail(path, std::string("cannot write: ") + exporter.GetErrorString());
  }
}

// Reads back the full-precision OBJ files WriteObj produces ("# kaboum" first line);
// assimp would parse them as 32-bit floats. Returns false for any other file.
bool ReadKaboumObj(const std::filesystem::path& path, TriangleMesh& mesh, std::size_t* solids) {
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line) || line != "# kaboum") return false;
  *solids = 0;
  std::size_t number = 1;
  while (std::getline(in, line)) {
    ++number;
    std::istringstream fields(line);
    std::string tag;
    fields >> tag;
    if (tag == "v") {
      Eigen::Vector3d v;
      if (!(fields >> v.x() >> v.y() >> v.z()))
        Fail(path, "line " + std::to_string(number) + ": bad vertex");
      mesh.vertices.push_back(v);
    } else if (tag == "f") {
      std::array<long, 3> idx{};
      if (!(fields >> idx[0] >> idx[1] >> idx[2]))
        Fail(path, "line " + std::to_string(number) + ": bad face");
      std::array<std::uint32_t, 3> t{};
      for (int k = 0; k < 3; ++k) {
        if (idx[k] < 1 || static_cast<std::size_t>(idx[k]) > mesh.vertices.size()) {
          Fail(path, "line " + std::to_string(number) + ": vertex index " + std::to_string(idx[k]) +
                         " out of range 1.." + std::to_string(mesh.vertices.size()));
        }
        t[k] = static_cast<std::uint32_t>(idx[k] - 1);
      }
      mesh.triangles.push_back(t);
    } else if (tag == "o") {
      ++*solids;
    }
  }
  return true;
}

}  // namespace

LoadedMesh LoadMesh(const std::filesystem::path& path, const MeshLoadOptions& options) {
  if (!(options.scale > 0.0) || !std::isfinite(options.scale)) {
    throw InvalidArgument("LoadMesh: scale = " + std::to_string(options.scale) +
                          ", expected a finite number > 0");
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) Fail(path, "no such file");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) Fail(path, "cannot read: " + ec.message());
  if (size == 0) Fail(path, "empty file (0 bytes), expected a mesh");
  Assimp::Importer importer;
  const std::string ext = Lower(path.extension().string());
  if (ext.empty() || !importer.IsExtensionSupported(ext)) {
    Fail(path, "unknown mesh format '" + ext +
                   "', expected one assimp reads (.stl, .obj, .ply, .dae, .gltf, .glb, ...)");
  }
  LoadedMesh loaded;
  if (ext == ".obj" && ReadKaboumObj(path, loaded.mesh, &loaded.solids)) {
    for (std::size_t i = 0; i < loaded.mesh.vertices.size(); ++i) {
      if (!loaded.mesh.vertices[i].allFinite()) {
        Fail(path, "vertex " + std::to_string(i) +
                       " has a non-finite coordinate, expected finite numbers");
      }
      loaded.mesh.vertices[i] *= options.scale;
    }
  } else {
    // Triangulate only: welding is ours (assimp's join also compares normals).
    const aiScene* scene = importer.ReadFile(path.string(), aiProcess_Triangulate);
    if (scene == nullptr || scene->mRootNode == nullptr) {
      Fail(path, std::string("cannot parse: ") + importer.GetErrorString());
    }
    loaded.solids = scene->mNumMeshes;
    Flatten(*scene, *scene->mRootNode, aiMatrix4x4(), options.scale, loaded.mesh, path);
  }
  if (loaded.mesh.triangles.empty()) Fail(path, "contains no triangles");
  try {
    loaded.repair = RepairMesh(loaded.mesh, options.repair);
  } catch (const InvalidArgument& e) {
    Fail(path, e.what());
  }
  if (loaded.mesh.triangles.empty()) {
    Fail(path, "zero-area mesh: all " + std::to_string(loaded.repair.input_triangles) +
                   " triangles are degenerate, expected a surface");
  }
  return loaded;
}

namespace {

// The float32 value nearest to x on the side of `direction` (x itself when exact).
double RoundFloat(double x, double direction) {
  float f = static_cast<float>(x);
  if (direction > 0.0 && static_cast<double>(f) < x) {
    f = std::nextafter(f, std::numeric_limits<float>::infinity());
  } else if (direction < 0.0 && static_cast<double>(f) > x) {
    f = std::nextafter(f, -std::numeric_limits<float>::infinity());
  }
  return static_cast<double>(f);
}

bool IsFloat(const Eigen::Vector3d& v) {
  for (int k = 0; k < 3; ++k) {
    if (static_cast<double>(static_cast<float>(v[k])) != v[k]) return false;
  }
  return true;
}

// The spacing of float32 values at magnitude `largest` (upwards from the float nearest
// to it: at a binade boundary the larger spacing). Throws IoError beyond the float range.
double FloatStep(double largest, const std::filesystem::path& path) {
  const float top = static_cast<float>(largest);
  if (!std::isfinite(top)) {
    Fail(path, "a coordinate of magnitude " + std::to_string(largest) +
                   " is beyond the float32 range of this format; write .obj (full precision)");
  }
  return static_cast<double>(std::nextafter(top, std::numeric_limits<float>::infinity())) -
         static_cast<double>(top);
}

double LargestCoordinate(const std::vector<Eigen::Vector3d>& points) {
  double largest = 0.0;
  for (const auto& v : points) largest = std::max(largest, v.cwiseAbs().maxCoeff());
  return largest;
}

Eigen::Vector3d NearestFloat(const Eigen::Vector3d& v) { return v.cast<float>().cast<double>(); }

// The unit direction d maximising a = min_f d·m_f over the unit normals m_f of a vertex's
// incident triangles (a subgradient ascent on the sphere from their area-weighted mean n),
// and that a: moving the vertex by s·d moves every incident plane outwards by ≥ s·a.
std::pair<Eigen::Vector3d, double> OutwardDirection(const std::vector<Eigen::Vector3d>& normals,
                                                    Eigen::Vector3d n) {
  auto worst = [&](const Eigen::Vector3d& d, std::size_t* arg) {
    double a = std::numeric_limits<double>::infinity();
    for (std::size_t f = 0; f < normals.size(); ++f) {
      const double dot = d.dot(normals[f]);
      if (dot < a) {
        a = dot;
        *arg = f;
      }
    }
    return a;
  };
  if (normals.empty() || !(n.squaredNorm() > 0.0)) return {Eigen::Vector3d::UnitZ(), -1.0};
  n.normalize();
  std::size_t arg = 0;
  double best = worst(n, &arg);
  Eigen::Vector3d best_d = n;
  double step = 0.5;
  for (int iter = 0; iter < 60 && best < 0.5; ++iter) {
    const Eigen::Vector3d d = (best_d + step * normals[arg]).normalized();
    std::size_t next = 0;
    const double a = worst(d, &next);
    if (a > best) {
      best = a;
      best_d = d;
      arg = next;
    } else {
      step *= 0.6;
    }
  }
  return {best_d, best};
}

// A mesh whose float32 coordinates move every vertex outwards. Vertex v moves along the
// direction d that moves its incident triangles' planes out the most (OutwardDirection:
// a = min_f d·m_f over their unit normals m_f) by s = 2·√3·u·boost_v / a (u: one float step
// of the largest coordinate), then each coordinate is rounded towards the side d points
// to. Rounding moves v by at most √3·u against any m_f, so every incident triangle's plane
// moves outwards by at least √3·u at each of its corners: the written surface lies outside
// the computed one. A vertex that is a float32 point already is kept (its planes keep
// their place at that corner) unless boosted; a vertex where no direction moves every
// incident plane out by a ≥ 0.1 (a fold: the surface turns back on itself) is kept when it
// is a float, else rounded to the float corner around it that moves its planes in the
// least.
TriangleMesh RoundMeshOutward(const TriangleMesh& mesh, const std::vector<double>& boost = {}) {
  const double largest = LargestCoordinate(mesh.vertices);
  const float top = static_cast<float>(largest);
  const double u =
      static_cast<double>(std::nextafter(top, std::numeric_limits<float>::infinity())) -
      static_cast<double>(top);
  std::vector<Eigen::Vector3d> normals(mesh.vertices.size(), Eigen::Vector3d::Zero());
  std::vector<std::vector<Eigen::Vector3d>> incident(mesh.vertices.size());
  for (const auto& tri : mesh.triangles) {
    const Eigen::Vector3d n = (mesh.vertices[tri[1]] - mesh.vertices[tri[0]])
                                  .cross(mesh.vertices[tri[2]] - mesh.vertices[tri[0]]);
    if (!(n.squaredNorm() > 0.0)) continue;
    for (auto v : tri) {
      normals[v] += n;
      incident[v].push_back(n.normalized());
    }
  }
  TriangleMesh out = mesh;
  for (std::size_t i = 0; i < out.vertices.size(); ++i) {
    const double factor = boost.empty() ? 1.0 : boost[i];
    const Eigen::Vector3d& v = mesh.vertices[i];
    if (IsFloat(v) && factor == 1.0) continue;
    const auto [d, a] = OutwardDirection(incident[i], normals[i]);
    if (a >= 0.1) {
      const Eigen::Vector3d moved = v + 2.0 * std::sqrt(3.0) * u * factor / a * d;
      for (int k = 0; k < 3; ++k) out.vertices[i][k] = RoundFloat(moved[k], d[k]);
      continue;
    }
    if (IsFloat(v)) continue;
    double best = -std::numeric_limits<double>::infinity();
    for (int corner = 0; corner < 8; ++corner) {
      Eigen::Vector3d w;
      for (int k = 0; k < 3; ++k) w[k] = RoundFloat(v[k], (corner >> k) & 1 ? 1.0 : -1.0);
      double inward = std::numeric_limits<double>::infinity();
      for (const auto& m : incident[i]) inward = std::min(inward, (w - v).dot(m));
      if (inward > best) {
        best = inward;
        out.vertices[i] = w;
      }
    }
  }
  return out;
}

// Whether every vertex of `piece` satisfies every plane of `hull` (evaluated in double).
bool HullContains(const ConvexPolytope& hull, const ConvexPolytope& piece) {
  for (const auto& v : piece.vertices) {
    for (const auto& plane : hull.planes) {
      if (plane.head<3>().dot(v) + plane.w() > 0.0) return false;
    }
  }
  return true;
}

// The vertices of {x : n_i·x + d_i ≤ delta for every plane i of `piece`} (delta > 0), by
// the dual hull about the vertex centroid c, where every plane has slack ≥ delta: plane i
// maps to the dual point n_i / h_i (h_i its slack at c) and each dual facet a·q + b = 0
// to the primal vertex c + a / (−b). Empty when the dual hull fails.
std::vector<Eigen::Vector3d> OffsetVertices(const ConvexPolytope& piece, double delta) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& v : piece.vertices) c += v;
  c /= static_cast<double>(piece.vertices.size());
  std::vector<Eigen::Vector3d> dual;
  dual.reserve(piece.planes.size());
  for (const auto& plane : piece.planes) {
    const double slack = delta - (plane.head<3>().dot(c) + plane.w());
    if (!(slack > 0.0)) return {};
    dual.push_back(plane.head<3>() / slack);
  }
  ConvexPolytope dual_hull;
  try {
    dual_hull = ComputeConvexHull(dual, ConvexHullOptions{0.0});
  } catch (const InvalidArgument&) {
    return {};
  }
  std::vector<Eigen::Vector3d> primal;
  primal.reserve(dual_hull.planes.size());
  for (const auto& facet : dual_hull.planes) {
    if (!(facet.w() < 0.0)) return {};  // c is not strictly inside: no bounded dual
    primal.push_back(c + facet.head<3>() / (-facet.w()));
  }
  return primal;
}

// A convex piece with float32 vertices that contains `piece`. Each plane is pushed out by
// δ = √3·u (u: the float step of the largest coordinate), the offset polytope's vertices
// are rounded to the nearest float (each moves by at most r = √3·u/2) and their hull is
// taken. For every direction n the support of the result is ≥ that of the offset minus r,
// and the offset's is that of the piece plus δ, so the result contains the piece grown by
// δ − r = r: a flat or needle-thin piece becomes a slab at least 2r thick instead of
// collapsing onto a float plane. The containment is then checked in double precision
// (every vertex of the piece inside every plane of the result); if it fails (a dual hull
// Qhull cannot build), δ grows fourfold, and as a last resort each vertex is replaced by
// the corners of the box [v − δ, v + δ] rounded outwards coordinate by coordinate, whose
// hull contains the piece grown by δ without any rounding argument. Throws IoError if no
// construction is verified.
ConvexPolytope RoundPieceOutward(const ConvexPolytope& piece, const std::filesystem::path& path) {
  if (piece.vertices.size() < 4 || piece.planes.size() < 4) {
    Fail(path, "a convex piece has " + std::to_string(piece.vertices.size()) + " vertices and " +
                   std::to_string(piece.planes.size()) + " planes, expected a solid (≥ 4 each)");
  }
  const double u = FloatStep(LargestCoordinate(piece.vertices), path);
  double delta = std::sqrt(3.0) * u;
  auto verified = [&](const std::vector<Eigen::Vector3d>& points, ConvexPolytope* out) {
    if (points.size() < 4) return false;
    try {
      *out = ComputeConvexHull(points, ConvexHullOptions{0.0});
    } catch (const InvalidArgument&) {
      return false;
    }
    return HullContains(*out, piece);
  };
  ConvexPolytope hull;
  for (int attempt = 0; attempt < 4; ++attempt, delta *= 4.0) {
    std::vector<Eigen::Vector3d> points = OffsetVertices(piece, delta);
    // The offset's vertices may be larger than the piece's (a binade up): δ follows their
    // own float step.
    const double step = points.empty() ? u : FloatStep(LargestCoordinate(points), path);
    if (std::sqrt(3.0) * step > delta) {
      delta = std::sqrt(3.0) * step;
      points = OffsetVertices(piece, delta);
    }
    for (auto& p : points) p = NearestFloat(p);
    if (verified(points, &hull)) return hull;
  }
  std::vector<Eigen::Vector3d> corners;
  corners.reserve(8 * piece.vertices.size());
  for (const auto& v : piece.vertices) {
    for (int k = 0; k < 8; ++k) {
      Eigen::Vector3d corner;
      for (int axis = 0; axis < 3; ++axis) {
        const double side = (k >> axis) & 1 ? 1.0 : -1.0;
        corner[axis] = RoundFloat(v[axis] + side * delta, side);
      }
      corners.push_back(corner);
    }
  }
  if (verified(corners, &hull)) return hull;
  Fail(path, "cannot round a convex piece of " + std::to_string(piece.vertices.size()) +
                 " vertices to float32 so that it still contains the computed one; write .obj "
                 "(full precision)");
}

// Input vertices of `enclosed` outside `written`, as `kaboum geometry check` decides
// (inside: winding number ≥ ½, or within 1e-9 · the input's diagonal of the surface). The
// winding number is the exact ray count where `written` is a 2-cycle, else the
// hierarchical value, recomputed by brute force when it is within ¼ of ½.
std::vector<std::size_t> Unenclosed(const TriangleMesh& enclosed, const TriangleMesh& written) {
  const FastWindingNumber winding(written);
  const MeshDistanceQuery surface(written);
  const double tolerance = 1e-9 * BoundingBoxDiagonal(enclosed);
  std::vector<std::size_t> outside;
  for (std::size_t i = 0; i < enclosed.vertices.size(); ++i) {
    const Eigen::Vector3d& p = enclosed.vertices[i];
    bool exact = false;
    bool inside = winding.Inside(p, &exact);
    if (!exact) {
      const double w = winding.Evaluate(p);
      inside = std::abs(w - 0.5) > 0.25 ? w >= 0.5 : WindingNumber(written, p) >= 0.5;
    }
    if (inside || surface.WithinDistance(p, tolerance)) continue;
    outside.push_back(i);
  }
  return outside;
}

// RoundMeshOutward, then repaired until it encloses `enclosed`: the corners of the written
// triangle closest to each input vertex left outside move 4^k times farther (round k, from
// the computed mesh again). Throws IoError when six rounds leave a vertex outside.
TriangleMesh RoundMeshEnclosing(const TriangleMesh& mesh, const TriangleMesh& enclosed,
                                const std::filesystem::path& path) {
  FloatStep(LargestCoordinate(mesh.vertices), path);  // in the float32 range
  std::vector<double> boost(mesh.vertices.size(), 1.0);
  TriangleMesh written = RoundMeshOutward(mesh, boost);
  std::vector<std::size_t> outside = Unenclosed(enclosed, written);
  for (int round = 0; round < 6 && !outside.empty(); ++round) {
    const MeshDistanceQuery surface(written);
    for (std::size_t i : outside) {
      std::uint32_t t = 0;
      surface.Distance(enclosed.vertices[i], &t);
      for (auto v : written.triangles[t]) boost[v] = std::max(boost[v], std::pow(4.0, round + 1));
    }
    written = RoundMeshOutward(mesh, boost);
    outside = Unenclosed(enclosed, written);
  }
  if (!outside.empty()) {
    Fail(path, std::to_string(outside.size()) + " input vertices (e.g. vertex " +
                   std::to_string(outside.front()) +
                   ") would be outside the float32 file; write .obj (full precision)");
  }
  return written;
}

bool FloatFormat(const std::filesystem::path& path) {
  return Lower(path.extension().string()) != ".obj";
}

}  // namespace

TriangleMesh SaveMesh(const TriangleMesh& mesh, const std::filesystem::path& path) {
  if (FloatFormat(path)) {
    TriangleMesh rounded = RoundMeshOutward(mesh);
    Export({&rounded}, path);
    return rounded;
  }
  Export({&mesh}, path);
  return mesh;
}

TriangleMesh SaveMesh(const TriangleMesh& mesh, const std::filesystem::path& path,
                      const TriangleMesh& encloses) {
  if (FloatFormat(path)) {
    TriangleMesh rounded = RoundMeshEnclosing(mesh, encloses, path);
    Export({&rounded}, path);
    return rounded;
  }
  Export({&mesh}, path);
  return mesh;
}

ConvexSet SaveConvexSet(const ConvexSet& pieces, const std::filesystem::path& path) {
  if (pieces.empty()) Fail(path, "empty convex set, nothing to write");
  ConvexSet written;
  written.reserve(pieces.size());
  const bool rounded = FloatFormat(path);
  for (const auto& piece : pieces)
    written.push_back(rounded ? RoundPieceOutward(piece, path) : piece);
  std::vector<TriangleMesh> meshes;
  meshes.reserve(written.size());
  for (const auto& piece : written) meshes.push_back(ConvexToMesh(piece));
  std::vector<const TriangleMesh*> pointers;
  pointers.reserve(meshes.size());
  for (const auto& m : meshes) pointers.push_back(&m);
  Export(pointers, path);
  return written;
}

}  // namespace kaboum::geometry
