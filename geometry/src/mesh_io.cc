#include "kaboum/geometry/mesh_io.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>
#include <system_error>

#include <Eigen/Geometry>
#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include "kaboum/common/error.h"
#include "kaboum/geometry/convex_hull.h"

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

void Flatten(const aiScene& scene, const aiNode& node, const aiMatrix4x4& parent,
             double scale, TriangleMesh& out, const std::filesystem::path& path) {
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
      out.triangles.push_back({base + face.mIndices[0], base + face.mIndices[1],
                               base + face.mIndices[2]});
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

void Export(const std::vector<const TriangleMesh*>& meshes, const std::filesystem::path& path) {
  const std::string ext = Lower(path.extension().string());
  if (ext == ".obj") {
    WriteObj(meshes, path);
    return;
  }
  std::string format;
  if (ext == ".stl") format = "stlb";
  else if (ext == ".ply") format = "plyb";
  else if (ext == ".obj") format = "obj";
  else if (ext == ".gltf") format = "gltf2";
  else if (ext == ".glb") format = "glb2";
  else Fail(path, "unknown output format '" + ext + "', expected .stl, .ply, .obj, .gltf or .glb");
  auto scene = std::make_unique<aiScene>();
  scene->mNumMaterials = 1;
  scene->mMaterials = new aiMaterial*[1];
  scene->mMaterials[0] = new aiMaterial();
  scene->mNumMeshes = static_cast<unsigned>(meshes.size());
  scene->mMeshes = new aiMesh*[meshes.size()];
  scene->mRootNode = new aiNode();
  scene->mRootNode->mName = aiString("root");
  const bool one_node_per_piece = meshes.size() > 1 || format.rfind("gl", 0) == 0;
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
      if (!(fields >> v.x() >> v.y() >> v.z())) Fail(path, "line " + std::to_string(number) + ": bad vertex");
      mesh.vertices.push_back(v);
    } else if (tag == "f") {
      std::array<long, 3> idx{};
      if (!(fields >> idx[0] >> idx[1] >> idx[2])) Fail(path, "line " + std::to_string(number) + ": bad face");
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
        Fail(path, "vertex " + std::to_string(i) + " has a non-finite coordinate, expected finite numbers");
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

// A mesh whose float32 coordinates move every vertex outwards: vertex v moves along its
// unit (area-weighted) normal n by s = 2·√3·u / min_f (m_f·n) over its incident triangles'
// unit normals m_f (u: one float step of the largest coordinate), then each coordinate is
// rounded towards the side n points to. Rounding moves v by at most √3·u against any m_f, so every incident
// triangle's plane moves outwards by at least √3·u at each of its corners: the written
// surface lies outside the computed one.
TriangleMesh RoundMeshOutward(const TriangleMesh& mesh) {
  std::vector<Eigen::Vector3d> normals(mesh.vertices.size(), Eigen::Vector3d::Zero());
  double largest = 0.0;
  for (const auto& v : mesh.vertices) largest = std::max(largest, v.cwiseAbs().maxCoeff());
  const float top = static_cast<float>(largest);
  const double u = static_cast<double>(std::nextafter(top, std::numeric_limits<float>::infinity())) -
                   static_cast<double>(top);
  std::vector<Eigen::Vector3d> face_normals(mesh.triangles.size(), Eigen::Vector3d::Zero());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const Eigen::Vector3d n = (mesh.vertices[tri[1]] - mesh.vertices[tri[0]])
                                  .cross(mesh.vertices[tri[2]] - mesh.vertices[tri[0]]);
    for (auto v : tri) normals[v] += n;
    if (n.squaredNorm() > 0.0) face_normals[t] = n.normalized();
  }
  std::vector<double> alignment(mesh.vertices.size(), 1.0);  // min_f m_f·n
  for (auto& n : normals) {
    if (n.squaredNorm() > 0.0) n.normalize();
  }
  // (at a vertex whose normal is zero every alignment is 0: it is only rounded)
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (auto v : mesh.triangles[t]) {
      alignment[v] = std::min(alignment[v], face_normals[t].dot(normals[v]));
    }
  }
  TriangleMesh out = mesh;
  for (std::size_t i = 0; i < out.vertices.size(); ++i) {
    // A vertex that is a float32 point already is written exactly: no rounding moves it
    // inwards, and its incident planes keep their place at that corner. Input vertices a
    // simplification kept (boundaries of open sheets, frozen folds) stay on the input.
    if (IsFloat(mesh.vertices[i])) continue;
    const Eigen::Vector3d& n = normals[i];
    // At a fold (an incident triangle at ≥ 75° from the normal) no direction moves every
    // incident plane outwards: such a vertex is only rounded, to itself when it is a float.
    const double factor = alignment[i] >= 0.25 ? 1.0 / alignment[i] : 0.0;
    const Eigen::Vector3d moved = mesh.vertices[i] + 2.0 * std::sqrt(3.0) * u * factor * n;
    for (int k = 0; k < 3; ++k) out.vertices[i][k] = RoundFloat(moved[k], n[k]);
  }
  return out;
}

// A convex piece whose float32 vertices' hull contains the double-precision piece: every
// coordinate is rounded away from the piece's centroid; when a vertex of the original is
// still outside the rounded hull (thin pieces, tilted facets), the piece is scaled about
// its centroid by a factor growing from 1 + 2^-22 until the rounded hull contains every
// original vertex (checked against its planes in double precision).
TriangleMesh RoundPieceOutward(const ConvexPolytope& piece) {
  if (piece.vertices.size() < 4) return ConvexToMesh(piece);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& v : piece.vertices) c += v;
  c /= static_cast<double>(piece.vertices.size());
  for (double grow = 0.0; grow < 1.0; grow = grow == 0.0 ? 0x1p-22 : 4.0 * grow) {
    std::vector<Eigen::Vector3d> rounded;
    rounded.reserve(piece.vertices.size());
    for (const auto& v : piece.vertices) {
      const Eigen::Vector3d scaled = c + (1.0 + grow) * (v - c);
      Eigen::Vector3d r;
      for (int k = 0; k < 3; ++k) r[k] = RoundFloat(scaled[k], scaled[k] - c[k]);
      rounded.push_back(r);
    }
    ConvexPolytope hull;
    try {
      hull = ComputeConvexHull(rounded);
    } catch (const InvalidArgument&) {
      continue;
    }
    bool contains = true;
    for (const auto& v : piece.vertices) {
      for (const auto& plane : hull.planes) {
        if (plane.head<3>().dot(v) + plane.w() > 0.0) {
          contains = false;
          break;
        }
      }
      if (!contains) break;
    }
    // The hull's vertices are float32 values, so the file holds exactly this hull.
    if (contains) return ConvexToMesh(hull);
  }
  return ConvexToMesh(piece);
}

bool FloatFormat(const std::filesystem::path& path) {
  return Lower(path.extension().string()) != ".obj";
}

}  // namespace

void SaveMesh(const TriangleMesh& mesh, const std::filesystem::path& path) {
  if (FloatFormat(path)) {
    const TriangleMesh rounded = RoundMeshOutward(mesh);
    Export({&rounded}, path);
    return;
  }
  Export({&mesh}, path);
}

void SaveConvexSet(const ConvexSet& pieces, const std::filesystem::path& path) {
  std::vector<TriangleMesh> meshes;
  meshes.reserve(pieces.size());
  const bool rounded = FloatFormat(path);
  for (const auto& piece : pieces) {
    meshes.push_back(rounded ? RoundPieceOutward(piece) : ConvexToMesh(piece));
  }
  std::vector<const TriangleMesh*> pointers;
  for (const auto& m : meshes) pointers.push_back(&m);
  if (pointers.empty()) Fail(path, "empty convex set, nothing to write");
  Export(pointers, path);
}

}  // namespace kaboum::geometry
