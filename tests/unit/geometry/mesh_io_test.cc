#include "kaboum/geometry/mesh_io.h"

#include <assimp/scene.h>
#include <gtest/gtest.h>

#include <assimp/Importer.hpp>
#include <cstdint>
#include <cstring>
#include <fstream>

#include "kaboum/common/error.h"
#include "kaboum/geometry/bounding_mesh.h"
#include "kaboum/geometry/convex_decomposition.h"
#include "kaboum/geometry/mesh_metrics.h"
#include "kaboum/geometry/mesh_repair.h"
#include "kaboum/geometry/mesh_shapes.h"
#include "kaboum/testing/data.h"

namespace kaboum::geometry {
namespace {

using kaboum::testing::TempDir;

void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

// Expects LoadMesh to throw IoError whose message names the file and contains `problem`.
void ExpectLoadError(const std::filesystem::path& path, const std::string& problem) {
  try {
    LoadMesh(path);
    FAIL() << "no error for " << path;
  } catch (const IoError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path.string()), std::string::npos) << what;
    EXPECT_NE(what.find(problem), std::string::npos) << what;
  }
}

TEST(MeshIoTest, RoundTripsEveryOutputFormat) {
  // A mesh written as STL, PLY, OBJ, glTF and GLB reads back with the same topology.
  TempDir dir;
  const TriangleMesh sphere = MakeIcosphere(0.5, 2);
  for (const char* ext : {".stl", ".ply", ".obj", ".gltf", ".glb"}) {
    SCOPED_TRACE(ext);
    const auto path = dir.path() / (std::string("sphere") + ext);
    SaveMesh(sphere, path);
    const LoadedMesh loaded = LoadMesh(path);
    EXPECT_EQ(loaded.mesh.num_vertices(), sphere.num_vertices());
    EXPECT_EQ(loaded.mesh.num_triangles(), sphere.num_triangles());
    EXPECT_TRUE(AnalyzeTopology(loaded.mesh).closed_manifold());
  }
}

// The .glb container: header words, the JSON chunk padded with spaces and the BIN chunk with
// zeros to 4 bytes, lengths counting the padding.
TEST(MeshIoTest, GlbFileLaysOutTheHeaderAndPaddedChunks) {
  const std::string glb = GlbFile(R"({"a":1})", std::string("\x01\x02\x03\x04\x05", 5));
  const auto word = [&glb](std::size_t at) {
    std::uint32_t v = 0;
    for (int k = 0; k < 4; ++k)
      v |= static_cast<std::uint32_t>(static_cast<unsigned char>(glb[at + k])) << (8 * k);
    return v;
  };
  ASSERT_EQ(glb.size(), 12u + 8u + 8u + 8u + 8u);
  EXPECT_EQ(word(0), 0x46546C67u);  // "glTF"
  EXPECT_EQ(word(4), 2u);
  EXPECT_EQ(word(8), glb.size());
  EXPECT_EQ(word(12), 8u);
  EXPECT_EQ(word(16), 0x4E4F534Au);  // "JSON"
  EXPECT_EQ(glb.substr(20, 8), R"({"a":1} )");
  EXPECT_EQ(word(28), 8u);
  EXPECT_EQ(word(32), 0x004E4942u);  // "BIN\0"
  EXPECT_EQ(glb.substr(36), std::string("\x01\x02\x03\x04\x05\0\0\0", 8));
}

TEST(MeshIoTest, WeldsStlSoupAndReportsRepairs) {
  // STL stores a triangle soup: loading welds shared corners back into a closed mesh.
  TempDir dir;
  const auto path = dir.path() / "box.stl";
  SaveMesh(MakeBox(Eigen::Vector3d(1, 2, 3), 1), path);
  const LoadedMesh loaded = LoadMesh(path);
  EXPECT_GT(loaded.repair.welded_vertices, 0u);
  EXPECT_TRUE(AnalyzeTopology(loaded.mesh).closed_manifold());
  EXPECT_EQ(AnalyzeTopology(loaded.mesh).euler_characteristic, 2);
}

TEST(MeshIoTest, RepairFixesWindingDropsDegenerateAndDuplicates) {
  // Flipped triangles are re-oriented, zero-area and duplicate ones dropped, all counted.
  TriangleMesh mesh = MakeIcosphere(1.0, 1);
  std::swap(mesh.triangles[3][1], mesh.triangles[3][2]);
  mesh.triangles.push_back(mesh.triangles[0]);
  mesh.triangles.push_back({0, 0, 1});
  const MeshRepairReport report = RepairMesh(mesh);
  EXPECT_EQ(report.flipped_triangles, 1u);
  EXPECT_EQ(report.duplicate_triangles, 1u);
  EXPECT_EQ(report.degenerate_triangles, 1u);
  EXPECT_TRUE(AnalyzeTopology(mesh).closed_manifold());
  EXPECT_FALSE(report.Summary().empty());
}

TEST(MeshIoTest, EmptyFileIsAnError) {
  // Bad input 1: a 0-byte file.
  TempDir dir;
  WriteText(dir.path() / "empty.stl", "");
  ExpectLoadError(dir.path() / "empty.stl", "empty file");
}

TEST(MeshIoTest, UnknownFormatIsAnError) {
  // Bad input 2: an extension no importer knows.
  TempDir dir;
  WriteText(dir.path() / "mesh.notamesh", "hello");
  ExpectLoadError(dir.path() / "mesh.notamesh", "unknown mesh format");
}

TEST(MeshIoTest, MissingFileIsAnError) {
  // A path that does not exist names the file.
  ExpectLoadError("/nonexistent/kaboum/mesh.stl", "no such file");
}

TEST(MeshIoTest, NanCoordinatesAreAnError) {
  // Bad input 3: NaN coordinates are rejected with the vertex named.
  TempDir dir;
  WriteText(dir.path() / "nan.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n");
  ExpectLoadError(dir.path() / "nan.obj", "non-finite");
}

TEST(MeshIoTest, ZeroAreaMeshIsAnError) {
  // Bad input 4: every triangle degenerate (collinear corners).
  TempDir dir;
  WriteText(dir.path() / "flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 3 2\n");
  ExpectLoadError(dir.path() / "flat.obj", "zero-area");
}

TEST(MeshIoTest, TruncatedBinaryStlIsAnError) {
  // Bad input 5: a binary STL whose header promises more triangles than the file holds.
  TempDir dir;
  const auto path = dir.path() / "cut.stl";
  std::string bytes(80, ' ');
  bytes.replace(0, 6, "binary");
  const std::uint32_t count = 100;
  bytes.append(reinterpret_cast<const char*>(&count), 4);
  bytes.append(std::size_t{50} * 3, '\0');  // only 3 of the promised 100 facets
  WriteText(path, bytes);
  try {
    LoadMesh(path);
    FAIL() << "truncated STL loaded";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos);
  }
}

TEST(MeshIoTest, NonPositiveEpsilonIsAnError) {
  // Bad input 6: ε ≤ 0 for the algorithms that take one.
  BoundingMeshOptions options;
  options.epsilon = -0.01;
  EXPECT_THROW(ComputeBoundingMesh(MakeIcosphere(1, 1), options), InvalidArgument);
  DecompositionOptions dec;
  dec.epsilon = 0.0;
  EXPECT_THROW(ComputeBoundingConvexDecomposition(MakeIcosphere(1, 1), dec), InvalidArgument);
}

TEST(MeshIoTest, ConvexSetGlbHasOneNodePerPiece) {
  // A decomposition exported as .glb re-imports in assimp with one node (and mesh) per piece.
  TempDir dir;
  DecompositionOptions options;
  options.epsilon = 0.1;
  const ConvexSet pieces = ComputeBoundingConvexDecomposition(MakeTorus(1.0, 0.3, 32, 12), options);
  ASSERT_GT(pieces.size(), 1u);
  const auto path = dir.path() / "pieces.glb";
  SaveConvexSet(pieces, path);
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(path.string(), 0);
  ASSERT_NE(scene, nullptr) << importer.GetErrorString();
  EXPECT_EQ(scene->mNumMeshes, pieces.size());
  ASSERT_NE(scene->mRootNode, nullptr);
  EXPECT_EQ(scene->mRootNode->mNumChildren, pieces.size());
  for (unsigned i = 0; i < scene->mRootNode->mNumChildren; ++i) {
    EXPECT_EQ(scene->mRootNode->mChildren[i]->mNumMeshes, 1u);
  }
}

TEST(MeshIoTest, FloatFilesEncloseWhatWasComputed) {
  // A decomposition (.glb) and a bounding mesh (.stl, .glb) of a shape far from the origin
  // (coordinates ~1e3, so a float step is ~6e-5 m) and not float-representable: read
  // back, every input vertex is inside the written file, as `kaboum geometry check` tests.
  TempDir dir;
  TriangleMesh input = MakeBlob(2, 0.3, 7);
  for (auto& v : input.vertices) v = 0.37 * v + Eigen::Vector3d(1000.1, -700.3, 433.7);
  DecompositionOptions options;
  options.epsilon = 0.02;
  SaveConvexSet(ComputeBoundingConvexDecomposition(input, options), dir.path() / "pieces.glb");
  BoundingMeshOptions simplify;
  simplify.epsilon = 0.01;
  const TriangleMesh bounding = ComputeBoundingMesh(input, simplify);
  SaveMesh(bounding, dir.path() / "bounding.stl", input);
  SaveMesh(bounding, dir.path() / "bounding.glb", input);
  MeshLoadOptions raw;
  raw.repair.orient_consistently = false;
  for (const char* name : {"pieces.glb", "bounding.stl", "bounding.glb"}) {
    SCOPED_TRACE(name);
    const LoadedMesh written = LoadMesh(dir.path() / name, raw);
    const ApproximationReport r = MeasureApproximation(input, written.mesh);
    EXPECT_EQ(r.vertices_outside, 0u) << "max " << r.max_outside_distance;
  }
}

TEST(MeshIoTest, LoadsMessySharedMeshes) {
  // Real messy STL files (holes, several solids, binary/ASCII) load and report repairs.
  KABOUM_REQUIRE_SHARED_DATA("meshes/messy");
  for (const auto& entry :
       std::filesystem::directory_iterator(kaboum::testing::SharedData("meshes/messy"))) {
    if (entry.path().extension() != ".stl") continue;
    SCOPED_TRACE(entry.path().string());
    const LoadedMesh loaded = LoadMesh(entry.path());
    EXPECT_GT(loaded.mesh.num_triangles(), 0u);
  }
}

}  // namespace
}  // namespace kaboum::geometry
