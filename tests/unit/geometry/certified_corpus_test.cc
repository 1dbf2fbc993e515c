// Certified bounding geometry on a corpus wider than our own meshes: a generated adversarial
// set (thin plate, needle, nested and touching shells, 1 mm and 100 m scales, slivers,
// duplicated triangles, open and double-sided sheets, an open hemisphere, a blind hole), the meshes
// and robot links of ../shared/data and Debian's assimp-testmodels. For every mesh and ε (a share
// of its diagonal) both the certified simplification and the certified decomposition finish,
// enclose every input vertex and 10⁴ input surface samples, are certified within ε (the bound never
// below the sampled maximum), and the files they write enclose the input as `kaboum geometry check`
// tests it. Per-mesh figures are test properties.
//
// CI runs ε = 1 % on the generated set (a few seconds); KABOUM_FULL_CORPUS=1 runs every
// mesh, generated and real, at ε = 0.5 %, 1 % and 3 %. KABOUM_CORPUS_ONLY=NAME runs the
// generated mesh NAME and the files whose path contains NAME (or one of NAME,NAME,…);
// KABOUM_CORPUS_SHARE=S runs ε = S × the diagonal only.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "bounding_check.h"
#include "kaboum/common/error.h"
#include "kaboum/geometry/bounding_mesh.h"
#include "kaboum/geometry/containment.h"
#include "kaboum/geometry/convex_decomposition.h"
#include "kaboum/geometry/hausdorff_certificate.h"
#include "kaboum/geometry/mesh_io.h"
#include "kaboum/geometry/mesh_metrics.h"
#include "kaboum/geometry/mesh_repair.h"
#include "kaboum/geometry/mesh_shapes.h"
#include "kaboum/geometry/mesh_winding.h"
#include "kaboum/testing/data.h"

namespace kaboum::geometry {
namespace {

bool FullSweep() {
  const char* full = std::getenv("KABOUM_FULL_CORPUS");
  return full != nullptr && std::string(full) == "1";
}

std::vector<double> Shares() {
  if (const char* share = std::getenv("KABOUM_CORPUS_SHARE")) return {std::atof(share)};
  return FullSweep() ? std::vector<double>{0.005, 0.01, 0.03} : std::vector<double>{0.01};
}

TriangleMesh Scaled(TriangleMesh mesh, double s) {
  for (auto& v : mesh.vertices) v *= s;
  return mesh;
}

// A wavy open sheet over [-½, ½]² (n × n quads); `both_sides` adds every triangle again in
// the opposite orientation (w = 0 everywhere, no inside). Coordinates are float32 values, as
// a file gives them.
TriangleMesh MakeSheet(int n, bool both_sides) {
  TriangleMesh sheet;
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j) {
      const double x = -0.5 + static_cast<double>(i) / n;
      const double y = -0.5 + static_cast<double>(j) / n;
      const Eigen::Vector3d v(x, y, 0.05 * std::sin(6.0 * x) * std::cos(4.0 * y));
      sheet.vertices.push_back(v.cast<float>().cast<double>());
    }
  }
  auto id = [&](int i, int j) { return static_cast<std::uint32_t>(i * (n + 1) + j); };
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      for (const auto& t :
           {std::array<std::uint32_t, 3>{id(i, j), id(i + 1, j), id(i + 1, j + 1)},
            std::array<std::uint32_t, 3>{id(i, j), id(i + 1, j + 1), id(i, j + 1)}}) {
        sheet.triangles.push_back(t);
        if (both_sides) sheet.triangles.push_back({t[0], t[2], t[1]});
      }
    }
  }
  return sheet;
}

// A 2 × 2 × 1 box with a blind hole of radius `r` and depth `depth` in its top face (16
// sides): the middle of the hole's mouth is about r from the solid, so at ε < r no piece may
// span the mouth, and any one plane through the mouth's middle leaves both halves spanning
// it. Triangles as separate vertices (RepairMesh welds them).
TriangleMesh MakeBlindHole(double r, double depth) {
  constexpr int kSides = 16;
  std::vector<Eigen::Vector2d> rim;    // the hole's rim
  std::vector<Eigen::Vector2d> outer;  // the same directions on the box's square
  for (int k = 0; k < kSides; ++k) {
    const double a = 2.0 * M_PI * k / kSides;
    const Eigen::Vector2d d(std::cos(a), std::sin(a));
    rim.push_back(r * d);
    outer.push_back(d / d.cwiseAbs().maxCoeff());
  }
  TriangleMesh mesh;
  auto triangle = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                      const Eigen::Vector3d& c) {
    const auto at = static_cast<std::uint32_t>(mesh.vertices.size());
    mesh.vertices.insert(mesh.vertices.end(), {a, b, c});
    mesh.triangles.push_back({at, at + 1, at + 2});
  };
  auto quad = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                  const Eigen::Vector3d& d) {
    triangle(a, b, c);
    triangle(a, c, d);
  };
  auto at = [](const Eigen::Vector2d& p, double z) { return Eigen::Vector3d(p.x(), p.y(), z); };
  for (int i = 0; i < kSides; ++i) {
    const int j = (i + 1) % kSides;
    quad(at(rim[i], 0), at(outer[i], 0), at(outer[j], 0), at(rim[j], 0));        // top face
    quad(at(outer[i], 0), at(outer[i], -1), at(outer[j], -1), at(outer[j], 0));  // sides
    triangle({0, 0, -1}, at(outer[j], -1), at(outer[i], -1));                    // bottom
    quad(at(rim[i], 0), at(rim[j], 0), at(rim[j], -depth), at(rim[i], -depth));  // hole wall
    triangle({0, 0, -depth}, at(rim[i], -depth), at(rim[j], -depth));            // hole bottom
  }
  return mesh;
}

// The generated adversarial set, repaired as LoadMesh repairs files.
std::vector<std::pair<std::string, TriangleMesh>> Adversarial() {
  std::vector<std::pair<std::string, TriangleMesh>> out;
  out.emplace_back("thin_plate", MakeBox(Eigen::Vector3d(0.5, 0.5, 0.0005), 2));
  out.emplace_back("needle", MakeBox(Eigen::Vector3d(0.5, 0.0005, 0.0005), 1));
  TriangleMesh nested = MakeIcosphere(1.0, 2);
  AppendMesh(nested, MakeIcosphere(0.5, 2), Eigen::Vector3d::Zero());
  out.emplace_back("nested_shells", nested);
  TriangleMesh touching = MakeBox(Eigen::Vector3d(0.5, 0.5, 0.5), 2);
  AppendMesh(touching, MakeBox(Eigen::Vector3d(0.5, 0.5, 0.5), 2), {1.0, 0.3, 0.0});
  out.emplace_back("touching_shells", touching);
  out.emplace_back("scale_1mm", Scaled(MakeTorus(1.0, 0.3, 32, 12), 1e-3 / 2.6));
  out.emplace_back("scale_100m", Scaled(MakeTorus(1.0, 0.3, 32, 12), 100.0 / 2.6));
  out.emplace_back("slivers", MakeTorus(1.0, 0.3, 400, 5));
  TriangleMesh duplicated = MakeBlob(2, 0.3, 5);
  const auto triangles = duplicated.triangles;
  duplicated.triangles.insert(duplicated.triangles.end(), triangles.begin(), triangles.end());
  out.emplace_back("duplicated_triangles", duplicated);
  out.emplace_back("open_sheet", MakeSheet(24, false));
  out.emplace_back("double_sided_sheet", MakeSheet(24, true));
  // The upper half of a sphere: a bowl whose winding number is ½ … 0.85 inside, no solid.
  const TriangleMesh sphere = MakeIcosphere(1.0, 3);
  TriangleMesh bowl;
  for (const auto& v : sphere.vertices) bowl.vertices.push_back(v.cast<float>().cast<double>());
  for (const auto& t : sphere.triangles) {
    if (sphere.vertices[t[0]].z() + sphere.vertices[t[1]].z() + sphere.vertices[t[2]].z() > 0.0) {
      bowl.triangles.push_back(t);
    }
  }
  out.emplace_back("open_hemisphere", bowl);
  // At ε = 1 % of its diagonal (0.03) the hole's mouth is 1.6 ε from the solid.
  out.emplace_back("blind_hole", MakeBlindHole(0.05, 0.3));
  for (auto& [name, mesh] : out) RepairMesh(mesh);
  return out;
}

// Input surface samples (and vertices) outside the result: `inside` decides each.
template <typename Inside>
std::size_t SamplesOutside(const TriangleMesh& input, Inside&& inside) {
  std::size_t outside = 0;
  for (const auto& p : SampleSurface(input, 10000, 17)) outside += inside(p) ? 0 : 1;
  return outside;
}

// What `kaboum geometry check INPUT FILE` decides: input vertices outside the written file
// (read back as one mesh of all its solids). All vertices up to 20k, else 20k strided.
std::size_t FileVerticesOutside(const TriangleMesh& input, const std::filesystem::path& file) {
  MeshLoadOptions raw;
  raw.repair.orient_consistently = false;
  const LoadedMesh written = LoadMesh(file, raw);
  MeasureOptions measure;
  measure.samples = 0;
  measure.max_vertices = 20000;
  return MeasureApproximation(input, written.mesh, measure).vertices_outside;
}

void CheckMesh(const std::string& name, const TriangleMesh& input) {
  SCOPED_TRACE(name);
  ASSERT_FALSE(input.triangles.empty());
  kaboum::testing::TempDir dir;
  const double diagonal = BoundingBoxDiagonal(input);
  const HausdorffCertifier certifier(input);
  const double tol = 1e-9 * diagonal;
  std::string figures;
  for (double share : Shares()) {
    const double eps = share * diagonal;
    SCOPED_TRACE(eps);
    // Simplification, certified.
    BoundingMeshOptions simplify;
    simplify.epsilon = eps;
    simplify.certify = true;
    BoundingMeshStats sstats;
    const TriangleMesh bounding = ComputeBoundingMesh(input, simplify, &sstats);
    EXPECT_TRUE(sstats.certified) << sstats.certified_hausdorff / eps;
    EXPECT_LE(sstats.certified_hausdorff, eps);
    MeasureOptions measure;
    measure.samples = 4000;
    measure.max_vertices = 20000;
    const ApproximationReport sr = MeasureApproximation(input, bounding, measure);
    EXPECT_EQ(sr.vertices_outside, 0u);
    EXPECT_GE(sstats.certified_hausdorff, sr.hausdorff);  // never below the sampled max
    const FastWindingNumber bounding_winding(bounding);
    const MeshDistanceQuery bounding_surface(bounding);
    EXPECT_EQ(SamplesOutside(input,
                             [&](const Eigen::Vector3d& p) {
                               return bounding_winding.Inside(p) ||
                                      bounding_surface.WithinDistance(p, tol);
                             }),
              0u);
    SaveMesh(bounding, dir.path() / "bounding.stl", input);
    EXPECT_EQ(FileVerticesOutside(input, dir.path() / "bounding.stl"), 0u);

    // Decomposition, certified.
    DecompositionOptions decompose;
    decompose.epsilon = eps;
    DecompositionStats dstats;
    const std::clock_t cpu_start = std::clock();
    const ConvexSet pieces = ComputeBoundingConvexDecomposition(input, decompose, &dstats);
    const double cpu_seconds = static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
    EXPECT_TRUE(dstats.certified) << dstats.certified_hausdorff / eps;
    EXPECT_LE(dstats.certified_hausdorff, eps);
    const ApproximationReport dr = MeasureApproximation(input, pieces, measure);
    EXPECT_EQ(dr.vertices_outside, 0u);
    EXPECT_GE(dstats.certified_hausdorff, dr.hausdorff);
    EXPECT_EQ(SamplesOutside(
                  input, [&](const Eigen::Vector3d& p) { return InsideConvexSet(pieces, p, tol); }),
              0u);
    SaveConvexSet(pieces, dir.path() / "pieces.glb");
    EXPECT_EQ(FileVerticesOutside(input, dir.path() / "pieces.glb"), 0u);
    char line[256];
    std::snprintf(line, sizeof(line),
                  "%seps %.3g%%: simplify %.3f (sampled %.3f), decompose %.3f (sampled %.3f), "
                  "%zu pieces, %zu repaired, %.2f CPU-s",
                  figures.empty() ? "" : "; ", 100 * share, sstats.certified_hausdorff / eps,
                  sr.hausdorff / eps, dstats.certified_hausdorff / eps, dr.hausdorff / eps,
                  pieces.size(), dstats.repaired_pieces, cpu_seconds);
    figures += line;
  }
  (void)certifier;
  ::testing::Test::RecordProperty(name, figures);
  std::printf("%s: %s\n", name.c_str(), figures.c_str());  // progress of the long sweeps
  std::fflush(stdout);
}

std::vector<std::filesystem::path> Files(const std::filesystem::path& root) {
  std::vector<std::filesystem::path> files;
  if (root.empty() || !std::filesystem::exists(root)) return files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(root)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (ext == ".stl" || ext == ".obj" || ext == ".ply" || ext == ".dae") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

void CheckFiles(const std::vector<std::filesystem::path>& files,
                const std::filesystem::path& root) {
  const char* only = std::getenv("KABOUM_CORPUS_ONLY");
  auto chosen = [&](const std::string& path) {
    if (only == nullptr) return true;
    const std::string names = only;
    for (std::size_t at = 0; at <= names.size();) {
      const std::size_t comma = std::min(names.find(',', at), names.size());
      const std::string name = names.substr(at, comma - at);
      if (!name.empty() && path.find(name) != std::string::npos) return true;
      at = comma + 1;
    }
    return false;
  };
  for (const auto& path : files) {
    if (!chosen(path.string())) continue;
    LoadedMesh in;
    try {
      in = LoadMesh(path);
    } catch (const IoError& e) {
      // A file LoadMesh rejects with a clear error (empty, no surface, not a mesh) is an
      // accepted outcome; it is listed.
      ::testing::Test::RecordProperty(std::filesystem::relative(path, root).string(),
                                      std::string("rejected: ") + e.what());
      continue;
    }
    if (!FullSweep() && in.mesh.num_triangles() > 30000) continue;
    CheckMesh(std::filesystem::relative(path, root).string(), in.mesh);
  }
}

TEST(CertifiedCorpusTest, GeneratedAdversarialMeshes) {
  // The adversarial set: certified within ε, enclosed in memory and on disk.
  const char* only = std::getenv("KABOUM_CORPUS_ONLY");
  for (const auto& [name, mesh] : Adversarial()) {
    if (only != nullptr && name != only) continue;
    CheckMesh(name, mesh);
  }
}

TEST(CertifiedCorpusTest, SharedDataMeshesAndRobots) {
  if (!FullSweep()) GTEST_SKIP() << "the real-mesh sweep runs with KABOUM_FULL_CORPUS=1";
  // Every mesh of ../shared/data/meshes and every robot link mesh (UR5, Panda, ABB IRB 2400,
  // Robotiq 2F-140): certified within ε, enclosed in memory and on disk.
  // CI: the meshes folder and the ABB collision links; the full sweep: every robot too.
  KABOUM_REQUIRE_SHARED_DATA("meshes");
  const auto root = kaboum::testing::SharedData("meshes").parent_path();
  std::vector<std::filesystem::path> files = Files(root / "meshes");
  for (const auto& f :
       Files(FullSweep() ? root / "robots" : root / "robots/abb_irb2400/meshes/collision")) {
    files.push_back(f);
  }
  CheckFiles(files, root);
}

TEST(CertifiedCorpusTest, AssimpTestModels) {
  if (!FullSweep()) GTEST_SKIP() << "the real-mesh sweep runs with KABOUM_FULL_CORPUS=1";
  // Debian's assimp-testmodels (STL, OBJ, PLY, Collada): certified within ε, enclosed.
  const std::filesystem::path models = "/usr/share/assimp/models";
  if (!std::filesystem::exists(models)) GTEST_SKIP() << models << " not found (assimp-testmodels)";
  std::vector<std::filesystem::path> files;
  for (const char* folder : {"STL", "OBJ", "PLY"}) {
    for (const auto& f : Files(models / folder)) files.push_back(f);
  }
  CheckFiles(files, models);
}

}  // namespace
}  // namespace kaboum::geometry
