// Whole-robot bounding convex decomposition (issue 3, acceptance 3 and 4): UR5 and Panda
// visual meshes at ε = 0.03 m (UR5 also at 0.01 m), reporting pieces, vertices and time; baseline in the same
// run: the bounding mesh simplification alone (step 1 of the pipeline). Without the
// shared data (or with KABOUM_BENCH_SMOKE) a generated torus stands in.
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "kaboum/geometry/bounding_mesh.h"
#include "kaboum/geometry/convex_decomposition.h"
#include "kaboum/geometry/mesh_io.h"
#include "kaboum/geometry/mesh_shapes.h"
#include "kaboum/testing/data.h"

namespace {

using namespace kaboum::geometry;

std::vector<TriangleMesh> Robot(const std::string& folder, std::size_t* triangles) {
  std::vector<TriangleMesh> links;
  *triangles = 0;
  const auto root = kaboum::testing::SharedData(folder);
  if (std::getenv("KABOUM_BENCH_SMOKE") == nullptr && !root.empty()) {
    std::vector<std::filesystem::path> files;
    for (const auto& e : std::filesystem::directory_iterator(root)) {
      if (e.path().extension() == ".stl") files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    for (const auto& f : files) links.push_back(LoadMesh(f).mesh);
  } else {
    links.push_back(MakeTorus(0.2, 0.05, 32, 12));
  }
  for (const auto& l : links) *triangles += l.num_triangles();
  return links;
}

void Decompose(benchmark::State& state, const std::string& folder, double epsilon) {
  std::size_t triangles = 0;
  const auto links = Robot(folder, &triangles);
  DecompositionOptions options;
  options.epsilon = epsilon;
  std::size_t pieces = 0;
  std::size_t vertices = 0;
  for (auto _ : state) {
    pieces = 0;
    vertices = 0;
    for (const auto& link : links) {
      const ConvexSet set = ComputeBoundingConvexDecomposition(link, options);
      pieces += set.size();
      for (const auto& p : set) vertices += p.num_vertices();
    }
  }
  state.counters["links"] = static_cast<double>(links.size());
  state.counters["input_triangles"] = static_cast<double>(triangles);
  state.counters["pieces"] = static_cast<double>(pieces);
  state.counters["vertices"] = static_cast<double>(vertices);
  state.counters["epsilon_m"] = epsilon;
}

void Simplify(benchmark::State& state, const std::string& folder) {
  std::size_t triangles = 0;
  const auto links = Robot(folder, &triangles);
  BoundingMeshOptions options;
  options.epsilon = DecompositionOptions{}.simplify_share * 0.03;  // step 1 of the pipeline
  std::size_t vertices = 0;
  for (auto _ : state) {
    vertices = 0;
    for (const auto& link : links) vertices += ComputeBoundingMesh(link, options).num_vertices();
  }
  state.counters["input_triangles"] = static_cast<double>(triangles);
  state.counters["bounding_mesh_vertices"] = static_cast<double>(vertices);
}

BENCHMARK_CAPTURE(Decompose, ur5, std::string("robots/ur5/meshes/ur5/visual"), 0.03)
    ->Unit(benchmark::kSecond)->Iterations(1);
// ε = 0.01 m: the robot model geom2 loads by default (target: whole UR5 ≤ 5 s).
BENCHMARK_CAPTURE(Decompose, ur5_eps_0_01, std::string("robots/ur5/meshes/ur5/visual"), 0.01)
    ->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK_CAPTURE(Simplify, ur5_baseline, std::string("robots/ur5/meshes/ur5/visual"))
    ->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK_CAPTURE(Decompose, panda, std::string("robots/panda/meshes/visual"), 0.03)
    ->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
