#pragma once
// Shared by the real-mesh acceptance tests (../shared/data and Debian's assimp-testmodels).
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "kaboum/geometry/bounding_mesh.h"
#include "kaboum/geometry/mesh_io.h"
#include "kaboum/geometry/mesh_metrics.h"
#include "kaboum/geometry/mesh_repair.h"

namespace kaboum::geometry::testing_internal {

// Bounding mesh at ε = 1% of the diagonal: enclosure (independent winding-number oracle,
// up to 8000 evenly strided input vertices per mesh), Hausdorff ≤ ε, topology kept.
inline void CheckBoundingMesh(const std::filesystem::path& path) {
  SCOPED_TRACE(path.string());
  const LoadedMesh in = LoadMesh(path);
  MeasureOptions measure;
  measure.samples = 3000;
  measure.max_vertices = 8000;
  BoundingMeshOptions options;
  options.epsilon = 0.01 * BoundingBoxDiagonal(in.mesh);
  BoundingMeshStats stats;
  const TriangleMesh out = ComputeBoundingMesh(in.mesh, options, &stats);
  const ApproximationReport r = MeasureApproximation(in.mesh, out, measure);
  EXPECT_EQ(r.vertices_outside, 0u) << "max " << r.max_outside_distance;
  EXPECT_LE(r.hausdorff, options.epsilon);
  const MeshTopology before = AnalyzeTopology(in.mesh);
  if (before.closed_manifold()) {
    const MeshTopology after = AnalyzeTopology(out);
    EXPECT_TRUE(after.closed_manifold());
    EXPECT_EQ(after.euler_characteristic, before.euler_characteristic);
  }
  ::testing::Test::RecordProperty(path.filename().string(),
                                  std::to_string(in.mesh.num_vertices()) + "->" +
                                      std::to_string(out.num_vertices()) + " hausdorff " +
                                      std::to_string(r.hausdorff) + " eps " +
                                      std::to_string(options.epsilon) + " unsupported " +
                                      std::to_string(stats.unsupported_triangles));
}

}  // namespace kaboum::geometry::testing_internal
