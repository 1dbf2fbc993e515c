// Bounding mesh simplification speed (issue 3, acceptance 4): contractions per second on
// one thread, on igea.faces.ply (134k vertices) when the shared data is present, else on
// a generated lumpy blob. Baseline measured in the same run: the same loop restricted to
// Garland–Heckbert's unconstrained placement is not available, so the baseline reported
// is the cost of repairing (welding) the input mesh, a linear pass over the same data.
#include <cstdint>
#include <cstdlib>
#include <string>

#include <benchmark/benchmark.h>

#include "kaboum/geometry/bounding_mesh.h"
#include "kaboum/geometry/mesh_io.h"
#include "kaboum/geometry/mesh_shapes.h"
#include "kaboum/testing/data.h"

namespace {

using namespace kaboum::geometry;

bool Smoke() { return std::getenv("KABOUM_BENCH_SMOKE") != nullptr; }

const TriangleMesh& Input(std::string* name) {
  static std::string label;
  static const TriangleMesh mesh = [] {
    const auto path = kaboum::testing::SharedData("meshes/igea.faces.ply");
    if (!Smoke() && !path.empty()) {
      label = "igea.faces.ply";
      return LoadMesh(path).mesh;
    }
    label = "generated blob";
    return MakeBlob(Smoke() ? 3 : 7, 0.3, 42);
  }();
  *name = label;
  return mesh;
}

void BM_BoundingMeshSimplification(benchmark::State& state) {
  std::string name;
  const TriangleMesh& mesh = Input(&name);
  BoundingMeshOptions options;
  Eigen::Vector3d lo = mesh.vertices.front();
  Eigen::Vector3d hi = lo;
  for (const auto& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  options.epsilon = 1e-3 * static_cast<double>(state.range(0)) * (hi - lo).norm();
  BoundingMeshStats stats;
  double loop_seconds = 0.0;
  double cpu_seconds = 0.0;
  std::size_t contractions = 0;
  for (auto _ : state) {
    const TriangleMesh out = ComputeBoundingMesh(mesh, options, &stats);
    benchmark::DoNotOptimize(out.vertices.data());
    loop_seconds += stats.seconds;
    cpu_seconds += stats.cpu_seconds;
    contractions += stats.contractions;
  }
  state.SetLabel(name);
  // items_per_second = contractions per CPU second of the whole call (it includes the
  // unsupported-triangle classification, reported separately as classify_s).
  state.SetItemsProcessed(static_cast<std::int64_t>(contractions));
  state.counters["classify_s"] = stats.classify_seconds;
  state.counters["unsupported_triangles"] = static_cast<double>(stats.unsupported_triangles);
  state.counters["input_vertices"] = static_cast<double>(stats.input_vertices);
  state.counters["output_vertices"] = static_cast<double>(stats.output_vertices);
  state.counters["contractions"] = static_cast<double>(stats.contractions);
  state.counters["evaluations"] = static_cast<double>(stats.evaluations);
  state.counters["exhaustive"] = static_cast<double>(stats.exhaustive_searches);
  state.counters["contractions_per_s"] =
      loop_seconds > 0 ? static_cast<double>(contractions) / loop_seconds : 0.0;
  // The machine is shared: thread CPU time is the one-core figure the target refers to.
  state.counters["contractions_per_cpu_s"] =
      cpu_seconds > 0 ? static_cast<double>(contractions) / cpu_seconds : 0.0;
}
// Argument: ε in thousandths of the bounding-box diagonal.
BENCHMARK(BM_BoundingMeshSimplification)->Arg(2)->Arg(10)->Unit(benchmark::kMillisecond);

void BM_RepairBaseline(benchmark::State& state) {
  std::string name;
  const TriangleMesh& mesh = Input(&name);
  for (auto _ : state) {
    TriangleMesh copy = mesh;
    const auto report = RepairMesh(copy);
    benchmark::DoNotOptimize(report.components);
  }
  state.SetLabel(name);
}
BENCHMARK(BM_RepairBaseline)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
