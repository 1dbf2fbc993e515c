// The files `kaboum geometry simplify` and `decompose` write enclose their input as
// `kaboum geometry check INPUT FILE` decides: every input vertex has winding number ≥ ½ in
// the file read back as one mesh (all its solids), or lies within 1e-9 · the input's
// diagonal of its surface. Each mesh goes through what the commands do (certified
// simplification or decomposition at ε = 1 % of the diagonal, then SaveMesh with the
// input / SaveConvexSet) into every format they write, is read back as the check reads it
// and measured with the check's own function (MeasureApproximation, brute-force winding
// numbers, every vertex).
//
// CI: a generated adversarial set (flat, thin, tiny, huge and far from the origin) and the
// assimp-testmodels whose float32 files used to leave vertices outside. KABOUM_FULL_CORPUS=1:
// every STL/OBJ/PLY of Debian's assimp-testmodels and every mesh and robot link of
// ../shared/data, written as .stl and .glb. Per-file results are test properties.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "kaboum/common/error.h"
#include "kaboum/geometry/bounding_mesh.h"
#include "kaboum/geometry/convex_decomposition.h"
#include "kaboum/geometry/mesh_io.h"
#include "kaboum/geometry/mesh_metrics.h"
#include "kaboum/geometry/mesh_repair.h"
#include "kaboum/geometry/mesh_shapes.h"
#include "kaboum/testing/data.h"

namespace kaboum::geometry {
namespace {

using kaboum::testing::TempDir;

const std::filesystem::path kAssimpModels = "/usr/share/assimp/models";

bool FullCorpus() {
  const char* full = std::getenv("KABOUM_FULL_CORPUS");
  return full != nullptr && std::string(full) == "1";
}

// Input vertices outside `file`, as `kaboum geometry check` counts them.
std::size_t OutsideFile(const TriangleMesh& input, const std::filesystem::path& file,
                        double* worst) {
  MeshLoadOptions raw;
  raw.repair.orient_consistently = false;
  const LoadedMesh written = LoadMesh(file, raw);
  MeasureOptions measure;
  measure.samples = 0;
  const ApproximationReport r = MeasureApproximation(input, written.mesh, measure);
  *worst = std::max(*worst, r.max_outside_distance);
  return r.vertices_outside;
}

// Simplifies and decomposes `input` as the commands do, writes each result in every format
// of `formats` and checks the files; returns a one-line summary.
std::string CheckWrittenFiles(const std::string& name, const TriangleMesh& input,
                              const std::vector<std::string>& formats) {
  SCOPED_TRACE(name);
  TempDir dir;
  const double eps = 0.01 * BoundingBoxDiagonal(input);
  BoundingMeshOptions simplify;
  simplify.epsilon = eps;
  simplify.certify = true;
  const TriangleMesh bounding = ComputeBoundingMesh(input, simplify);
  DecompositionOptions decompose;
  decompose.epsilon = eps;
  const ConvexSet pieces = ComputeBoundingConvexDecomposition(input, decompose);
  std::size_t outside = 0;
  double worst = 0.0;
  for (const auto& ext : formats) {
    SCOPED_TRACE(ext);
    const auto mesh_file = dir.path() / ("bounding" + ext);
    SaveMesh(bounding, mesh_file, input);
    const std::size_t mesh_outside = OutsideFile(input, mesh_file, &worst);
    EXPECT_EQ(mesh_outside, 0u) << "simplify → " << ext;
    const auto pieces_file = dir.path() / ("pieces" + ext);
    SaveConvexSet(pieces, pieces_file);
    const std::size_t pieces_outside = OutsideFile(input, pieces_file, &worst);
    EXPECT_EQ(pieces_outside, 0u) << "decompose → " << ext;
    outside += mesh_outside + pieces_outside;
  }
  std::string line = std::to_string(input.num_vertices()) + " vertices, " +
                     std::to_string(bounding.num_vertices()) + " bounding vertices, " +
                     std::to_string(pieces.size()) + " pieces: " + std::to_string(outside) +
                     " vertices outside the files";
  if (outside > 0) line += " (max " + std::to_string(worst) + " m)";
  ::testing::Test::RecordProperty(name, line);
  return line;
}

const std::vector<std::string> kAllFormats = {".stl", ".ply", ".glb", ".gltf", ".obj"};

// The mesh scaled and moved, its coordinates then rounded to float32 as a file holds them.
TriangleMesh Moved(TriangleMesh mesh, double scale, const Eigen::Vector3d& offset) {
  for (auto& v : mesh.vertices) v = (scale * v + offset).cast<float>().cast<double>();
  RepairMesh(mesh);
  return mesh;
}

// A flat open polygon (a fan of triangles in the plane x = c, float32 coordinates as a
// file gives them): every piece of its decomposition is a slab thinner than a float step.
TriangleMesh MakeFlatPolygon(int n, double c) {
  TriangleMesh mesh;
  mesh.vertices.push_back(Eigen::Vector3d(c, 0.0, 0.0).cast<float>().cast<double>());
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * M_PI * i / n;
    const double r = i % 2 == 0 ? 1.0 : 0.45;  // a star: concave
    mesh.vertices.push_back(
        Eigen::Vector3d(c, r * std::cos(a), r * std::sin(a)).cast<float>().cast<double>());
  }
  for (int i = 0; i < n; ++i) {
    mesh.triangles.push_back(
        {0, static_cast<std::uint32_t>(1 + i), static_cast<std::uint32_t>(1 + (i + 1) % n)});
  }
  RepairMesh(mesh);
  return mesh;
}

// A flat n × n grid in the plane z = c over [0, 1]² + offset (float32 coordinates): its
// simplification contracts vertices of the plane into new points of the plane.
TriangleMesh MakeFlatGrid(int n, double c, const Eigen::Vector3d& offset) {
  TriangleMesh mesh;
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j) {
      const Eigen::Vector3d v = offset + Eigen::Vector3d(double(i) / n, double(j) / n, c);
      mesh.vertices.push_back(v.cast<float>().cast<double>());
    }
  }
  auto id = [&](int i, int j) { return static_cast<std::uint32_t>(i * (n + 1) + j); };
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      mesh.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      mesh.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  RepairMesh(mesh);
  return mesh;
}

TEST(FileEnclosureTest, GeneratedAdversarialMeshesInEveryFormat) {
  const Eigen::Vector3d far(1e4, -1e4 + 0.37, 1e4 + 0.11);
  std::vector<std::pair<std::string, TriangleMesh>> meshes = {
      {"flat_star", MakeFlatPolygon(8, -1.146)},
      {"flat_star_far", Moved(MakeFlatPolygon(12, 0.0), 1.0, far)},
      {"thin_plate", MakeBox(Eigen::Vector3d(0.5, 0.5, 1e-6), 2)},
      {"needle", MakeBox(Eigen::Vector3d(0.5, 1e-6, 1e-6), 1)},
      {"thin_plate_far", Moved(MakeBox(Eigen::Vector3d(0.5, 0.5, 0.002), 2), 1.0, far)},
      {"tiny_sphere", Moved(MakeIcosphere(1.0, 1), 1e-5, Eigen::Vector3d(1e-5, 0.0, 0.0))},
      {"torus_far", Moved(MakeTorus(1.0, 0.3, 12, 6), 0.3, far)},
      {"huge_box",
       Moved(MakeBox(Eigen::Vector3d(300.0, 200.0, 0.01), 2), 1.0, Eigen::Vector3d(0.1, 0.2, 0.3))},
  };
  if (FullCorpus()) {
    meshes.emplace_back("flat_grid", MakeFlatGrid(16, 0.3, Eigen::Vector3d(-0.37, 0.11, 0.0)));
    meshes.emplace_back("flat_grid_far", MakeFlatGrid(16, 0.3, far));
    meshes.emplace_back("tiny_blob",
                        Moved(MakeBlob(2, 0.3, 3), 1e-5, Eigen::Vector3d(1e-5, 0.0, 0.0)));
    meshes.emplace_back("huge_torus",
                        Moved(MakeTorus(1.0, 0.3, 24, 10), 1e3, Eigen::Vector3d::Zero()));
    meshes.emplace_back("blob_far", Moved(MakeBlob(2, 0.3, 5), 0.3, far));
  }
  for (const auto& [name, mesh] : meshes) CheckWrittenFiles(name, mesh, kAllFormats);
}

// Every STL/OBJ/PLY file under `root` (or only those named in `only` when not empty).
void CheckFolder(const std::filesystem::path& root, const std::vector<std::string>& only) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(root)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext != ".stl" && ext != ".obj" && ext != ".ply") continue;
    if (!only.empty() &&
        std::find(only.begin(), only.end(), e.path().filename().string()) == only.end()) {
      continue;
    }
    files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  for (const auto& path : files) {
    const std::string name = std::filesystem::relative(path, root).string();
    LoadedMesh in;
    try {
      in = LoadMesh(path);
    } catch (const IoError& e) {
      ::testing::Test::RecordProperty(name, std::string("rejected: ") + e.what());
      continue;
    }
    try {
      CheckWrittenFiles(name, in.mesh, {".stl", ".glb"});
    } catch (const Error& e) {
      ADD_FAILURE() << name << ": " << e.what();
    }
  }
}

TEST(FileEnclosureTest, AssimpTestModels) {
  if (!std::filesystem::exists(kAssimpModels)) {
    GTEST_SKIP() << kAssimpModels << " not found (Debian package assimp-testmodels, "
                 << "installed by deploy/setup.sh)";
  }
  if (FullCorpus()) {
    for (const char* folder : {"STL", "OBJ", "PLY"}) CheckFolder(kAssimpModels / folder, {});
    return;
  }
  CheckFolder(kAssimpModels / "OBJ",
              {"concave_polygon.obj", "space_in_material_name.obj", "empty_mat.obj"});
}

TEST(FileEnclosureTest, SharedDataMeshesAndRobots) {
  if (!FullCorpus()) GTEST_SKIP() << "the ../shared/data sweep runs with KABOUM_FULL_CORPUS=1";
  KABOUM_REQUIRE_SHARED_DATA("meshes");
  const auto root = kaboum::testing::SharedData("meshes").parent_path();
  CheckFolder(root / "meshes", {});
  CheckFolder(root / "robots", {});
}

}  // namespace
}  // namespace kaboum::geometry
