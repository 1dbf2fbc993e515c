// Bounding mesh simplification speed: contractions per CPU second
// of the contraction loop on one thread, on igea.faces.ply (134k vertices) when the shared
// data is present, and always on a generated lumpy blob (icosphere level 6 or 7, 41k/164k
// vertices; level 3 in smoke runs) so a fresh clone measures too. Baseline measured in the
// same run: repairing (welding) the same input, a linear pass over the same data. The
// certified check of the result (HausdorffCertifier) is measured apart.
#include <cstdint>
#include <cstdlib>
#include <string>

#include <benchmark/benchmark.h>

#include "kaboum/geometry/bounding_mesh.h"
#include "kaboum/geometry/hausdorff_certificate.h"
#include "kaboum/geometry/mesh_io.h"
#include "kaboum/geometry/mesh_metrics.h"
#include "kaboum/geometry/mesh_repair.h"
#include "kaboum/geometry/mesh_shapes.h"
#include "kaboum/testing/data.h"

namespace {

using namespace kaboum::geometry;

bool Smoke() { return std::getenv("KABOUM_BENCH_SMOKE") != nullptr; }

const TriangleMesh& Igea() {
  static const TriangleMesh mesh =
      LoadMesh(kaboum::testing::SharedData("meshes/igea.faces.ply")).mesh;
  return mesh;
}

const TriangleMesh& Blob() {
  static const TriangleMesh mesh = MakeBlob(Smoke() ? 3 : 7, 0.3, 42);
  return mesh;
}

// Argument: ε in thousandths of the bounding-box diagonal.
void Simplify(benchmark::State& state, const TriangleMesh& mesh) {
  BoundingMeshOptions options;
  options.epsilon = 1e-3 * static_cast<double>(state.range(0)) * BoundingBoxDiagonal(mesh);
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
  // items_per_second = contractions per CPU second of the whole call (it includes the
  // unsupported-triangle classification, reported separately as classify_s).
  state.SetItemsProcessed(static_cast<std::int64_t>(contractions));
  const auto count = [](std::size_t n) { return static_cast<double>(n); };
  state.counters["classify_s"] = stats.classify_seconds;
  state.counters["unsupported_triangles"] = count(stats.unsupported_triangles);
  state.counters["input_vertices"] = count(stats.input_vertices);
  state.counters["output_vertices"] = count(stats.output_vertices);
  state.counters["contractions"] = count(stats.contractions);
  state.counters["evaluations"] = count(stats.evaluations);
  state.counters["exhaustive"] = count(stats.exhaustive_searches);
  state.counters["evals_per_contraction"] =
      stats.contractions > 0 ? count(stats.evaluations) / count(stats.contractions) : 0.0;
  state.counters["contractions_per_s"] =
      loop_seconds > 0 ? count(contractions) / loop_seconds : 0.0;
  // The machine is shared: thread CPU time of the contraction loop is the one-core figure
  // the target (300k contractions/s) refers to.
  state.counters["contractions_per_cpu_s"] =
      cpu_seconds > 0 ? count(contractions) / cpu_seconds : 0.0;
}

// The certified check of a bounding mesh (HausdorffCertifier: building its trees on the
// input, then the branch and bound over the bounding mesh's triangles), apart from the
// simplification. Argument: ε in thousandths of the diagonal.
void Certify(benchmark::State& state, const TriangleMesh& mesh) {
  BoundingMeshOptions options;
  options.epsilon = 1e-3 * static_cast<double>(state.range(0)) * BoundingBoxDiagonal(mesh);
  const TriangleMesh bounding = ComputeBoundingMesh(mesh, options);
  HausdorffCertificate c;
  for (auto _ : state) {
    const HausdorffCertifier certifier(mesh);
    CertifyOptions certify;
    certify.tolerance = options.certify_tolerance * options.epsilon;
    certify.budget = options.epsilon;
    c = certifier.Certify(bounding, certify);
    benchmark::DoNotOptimize(c.certified_hausdorff);
  }
  state.counters["certified_ratio"] = c.certified_hausdorff / options.epsilon;
  state.counters["lower_ratio"] = c.lower_bound / options.epsilon;
  state.counters["evaluations"] = static_cast<double>(c.evaluations);
  state.counters["branch_and_bound_cpu_s"] = c.seconds;
  state.counters["bounding_triangles"] = static_cast<double>(bounding.num_triangles());
}

void Repair(benchmark::State& state, const TriangleMesh& mesh) {
  for (auto _ : state) {
    TriangleMesh copy = mesh;
    const auto report = RepairMesh(copy);
    benchmark::DoNotOptimize(report.components);
  }
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  struct Input {
    const char* name;
    const TriangleMesh& (*mesh)();
  };
  std::vector<Input> inputs = {{"blob", &Blob}};
  if (!Smoke() && !kaboum::testing::SharedData("meshes/igea.faces.ply").empty()) {
    inputs.insert(inputs.begin(), Input{"igea", &Igea});
  }
  for (const auto& input : inputs) {
    const std::string suffix = std::string("_") + input.name;
    const auto get = input.mesh;
    benchmark::RegisterBenchmark(("BM_BoundingMeshSimplification" + suffix).c_str(),
                                 [get](benchmark::State& s) { Simplify(s, get()); })
        ->Arg(2)
        ->Arg(10)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("BM_CertifyBoundingMesh" + suffix).c_str(),
                                 [get](benchmark::State& s) { Certify(s, get()); })
        ->Arg(2)
        ->Arg(10)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("BM_RepairBaseline" + suffix).c_str(),
                                 [get](benchmark::State& s) { Repair(s, get()); })
        ->Unit(benchmark::kMillisecond);
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
