// Whole-robot bounding convex decomposition: UR5 and Panda
// visual meshes at ε = 0.03 m (UR5 also at 0.01 m), reporting pieces, vertices and time; baseline in the same
// run: the bounding mesh simplification alone (step 1 of the pipeline). Sensitivity: the
// UR5 ε = 0.01 piece counts under small changes of the bounding mesh. Without the
// shared data (or with KABOUM_BENCH_SMOKE) a generated torus stands in.
#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <random>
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

void Decompose(benchmark::State& state, const std::string& folder, double epsilon,
               bool final_merge = true) {
  std::size_t triangles = 0;
  const auto links = Robot(folder, &triangles);
  DecompositionOptions options;
  options.epsilon = epsilon;
  options.final_merge = final_merge;
  std::size_t pieces = 0;
  std::size_t vertices = 0;
  double worst_ratio = 0.0;   // largest certified bound / ε over the links
  double certify_s = 0.0;     // certification and repair, CPU, all links
  double max_certify_s = 0.0;  // the same, the costliest link
  double repaired = 0.0;
  for (auto _ : state) {
    pieces = 0;
    vertices = 0;
    worst_ratio = certify_s = max_certify_s = repaired = 0.0;
    for (const auto& link : links) {
      DecompositionStats stats;
      const ConvexSet set = ComputeBoundingConvexDecomposition(link, options, &stats);
      pieces += set.size();
      for (const auto& p : set) vertices += p.num_vertices();
      worst_ratio = std::max(worst_ratio, stats.certified_hausdorff / epsilon);
      certify_s += stats.certify_seconds;
      max_certify_s = std::max(max_certify_s, stats.certify_seconds);
      repaired += static_cast<double>(stats.repaired_pieces);
    }
  }
  state.counters["certified_ratio"] = worst_ratio;
  state.counters["certify_cpu_s"] = certify_s;
  state.counters["max_link_certify_cpu_s"] = max_certify_s;
  state.counters["repaired_pieces"] = repaired;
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

// The same link with its vertices and triangles in a seeded random order (each triangle's
// corners rotated too, orientation kept): the same surface, a different input order for
// the simplification's tie-breaking and therefore a slightly different bounding mesh B.
TriangleMesh Shuffled(const TriangleMesh& mesh, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<std::uint32_t> perm(mesh.vertices.size());
  for (std::uint32_t v = 0; v < perm.size(); ++v) perm[v] = v;
  std::shuffle(perm.begin(), perm.end(), rng);
  TriangleMesh out;
  out.vertices.resize(mesh.vertices.size());
  for (std::size_t v = 0; v < perm.size(); ++v) out.vertices[perm[v]] = mesh.vertices[v];
  out.triangles = mesh.triangles;
  std::shuffle(out.triangles.begin(), out.triangles.end(), rng);
  for (auto& t : out.triangles) {
    t = {perm[t[0]], perm[t[1]], perm[t[2]]};
    std::rotate(t.begin(), t.begin() + rng() % 3, t.end());
  }
  return out;
}

// The link after a first bounding-mesh pass at `epsilon` (outward, within it): decomposing
// it runs step 1 on contractions already made at a finer level, i.e. B is built by a
// different contraction order (two-stage), the perturbation a change of the simplification
// schedule or keys makes.
TriangleMesh PreSimplified(const TriangleMesh& mesh, double epsilon) {
  BoundingMeshOptions options;
  options.epsilon = epsilon;
  return ComputeBoundingMesh(mesh, options);
}

// Sensitivity of the piece count to small changes of B: ε₁ share 0.28 / 0.30 / 0.32 of ε,
// three shuffled input orders at 0.30 and two two-stage simplifications at 0.30 (a first
// pass at 0.05 ε and at 0.1 ε, then step 1 as usual: another contraction order).
// Counters: the pieces of each variant, their min, max and spread (max − min), and the
// total vertices of each.
void Sensitivity(benchmark::State& state, const std::string& folder, double epsilon) {
  std::size_t triangles = 0;
  const auto links = Robot(folder, &triangles);
  struct Variant {
    std::string name;
    double share;
    std::uint32_t input;  // 0: input order, 1-3: shuffles, 4-5: two-stage
  };
  const std::vector<Variant> variants = {
      {"share_0_28", 0.28, 0}, {"share_0_30", 0.30, 0},    {"share_0_32", 0.32, 0},
      {"shuffle_1", 0.30, 1},  {"shuffle_2", 0.30, 2},     {"shuffle_3", 0.30, 3},
      {"two_stage_0_05", 0.30, 4}, {"two_stage_0_10", 0.30, 5}};
  std::vector<std::vector<TriangleMesh>> inputs(6);
  inputs[0] = links;
  for (std::uint32_t seed = 1; seed <= 3; ++seed) {
    for (const auto& link : links) inputs[seed].push_back(Shuffled(link, seed));
  }
  for (const auto& link : links) {
    inputs[4].push_back(PreSimplified(link, 0.05 * epsilon));
    inputs[5].push_back(PreSimplified(link, 0.10 * epsilon));
  }
  std::vector<std::size_t> pieces(variants.size());
  std::vector<std::size_t> vertices(variants.size());
  for (auto _ : state) {
    for (std::size_t k = 0; k < variants.size(); ++k) {
      DecompositionOptions options;
      options.epsilon = epsilon;
      options.simplify_share = variants[k].share;
      pieces[k] = 0;
      vertices[k] = 0;
      for (const auto& link : inputs[variants[k].input]) {
        const ConvexSet set = ComputeBoundingConvexDecomposition(link, options);
        pieces[k] += set.size();
        for (const auto& p : set) vertices[k] += p.num_vertices();
      }
    }
  }
  for (std::size_t k = 0; k < variants.size(); ++k) {
    state.counters["pieces_" + variants[k].name] = static_cast<double>(pieces[k]);
    state.counters["vertices_" + variants[k].name] = static_cast<double>(vertices[k]);
  }
  const auto [lo, hi] = std::minmax_element(pieces.begin(), pieces.end());
  state.counters["pieces_min"] = static_cast<double>(*lo);
  state.counters["pieces_max"] = static_cast<double>(*hi);
  state.counters["pieces_spread"] = static_cast<double>(*hi - *lo);
  const auto [vlo, vhi] = std::minmax_element(vertices.begin(), vertices.end());
  state.counters["vertices_spread"] = static_cast<double>(*vhi - *vlo);
}

BENCHMARK_CAPTURE(Decompose, ur5, std::string("robots/ur5/meshes/ur5/visual"), 0.03)
    ->Unit(benchmark::kSecond)->Iterations(1);
// ε = 0.01 m: the robot model geom2 loads by default (target: whole UR5 ≤ 5 s).
BENCHMARK_CAPTURE(Decompose, ur5_eps_0_01, std::string("robots/ur5/meshes/ur5/visual"), 0.01)
    ->Unit(benchmark::kSecond)->Iterations(1);
// Same-run baseline: the pipeline without the final merge of the reduced pieces.
BENCHMARK_CAPTURE(Decompose, ur5_eps_0_01_no_final_merge,
                  std::string("robots/ur5/meshes/ur5/visual"), 0.01, false)
    ->Unit(benchmark::kSecond)->Iterations(1);
// ε = 0.005 m: what a World with scene ε = 0.01 decomposes every link at (LinkModelEpsilon),
// the first (uncached) daemon start.
BENCHMARK_CAPTURE(Decompose, ur5_eps_0_005, std::string("robots/ur5/meshes/ur5/visual"), 0.005)
    ->Unit(benchmark::kSecond)->Iterations(1);
// The collision meshes at ε = 0.005 m: the link models of the REMOVE n scenario's UR5
// (scene ε = 0.01, kaboum_tamp_scenarios_bench), whose piece count sets its planning time.
BENCHMARK_CAPTURE(Decompose, ur5_collision_eps_0_005,
                  std::string("robots/ur5/meshes/ur5/collision"), 0.005)
    ->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK_CAPTURE(Decompose, ur5_eps_0_005_no_final_merge,
                  std::string("robots/ur5/meshes/ur5/visual"), 0.005, false)
    ->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK_CAPTURE(Simplify, ur5_baseline, std::string("robots/ur5/meshes/ur5/visual"))
    ->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK_CAPTURE(Decompose, panda, std::string("robots/panda/meshes/visual"), 0.03)
    ->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK_CAPTURE(Sensitivity, ur5_eps_0_01, std::string("robots/ur5/meshes/ur5/visual"), 0.01)
    ->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
