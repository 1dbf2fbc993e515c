#include "kaboum/geometry/bounding_mesh.h"

#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "bounding_check.h"
#include "kaboum/common/error.h"
#include "kaboum/geometry/containment.h"
#include "kaboum/geometry/mesh_repair.h"
#include "kaboum/geometry/mesh_shapes.h"

namespace kaboum::geometry {
namespace {

// Independent oracle: input vertex p is outside `outer` iff w_outer(p) < ½ and p is more
// than tol from outer's surface (both brute force over outer's triangles).
std::size_t CountOutside(const TriangleMesh& input, const TriangleMesh& outer, double tol) {
  std::size_t outside = 0;
  for (const auto& p : input.vertices) {
    if (WindingNumber(outer, p) >= 0.5) continue;
    if (DistanceToMeshBruteForce(outer, p) <= tol) continue;
    ++outside;
  }
  return outside;
}

// Max distance from sampled points of `approx` (vertices + triangle samples) to `input`.
double SampledHausdorff(const TriangleMesh& approx, const TriangleMesh& input, int per_tri) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double worst = 0.0;
  for (const auto& t : approx.triangles) {
    for (int s = 0; s < per_tri; ++s) {
      double a = u(rng);
      double b = u(rng);
      if (a + b > 1.0) {
        a = 1.0 - a;
        b = 1.0 - b;
      }
      const Eigen::Vector3d p = approx.vertices[t[0]] +
                                a * (approx.vertices[t[1]] - approx.vertices[t[0]]) +
                                b * (approx.vertices[t[2]] - approx.vertices[t[0]]);
      worst = std::max(worst, DistanceToMeshBruteForce(input, p));
    }
  }
  return worst;
}

void ExpectBounding(const TriangleMesh& input, double eps, BoundingDirection dir,
                    std::size_t max_output_vertices) {
  BoundingMeshOptions options;
  options.epsilon = eps;
  options.direction = dir;
  BoundingMeshStats stats;
  const TriangleMesh out = ComputeBoundingMesh(input, options, &stats);
  const double tol = 1e-9 * BoundingBoxDiagonal(input);
  EXPECT_GT(stats.contractions, 0u);
  EXPECT_LE(out.num_vertices(), max_output_vertices);
  const MeshTopology before = AnalyzeTopology(input);
  const MeshTopology after = AnalyzeTopology(out);
  if (before.closed_manifold()) {
    EXPECT_TRUE(after.closed_manifold());
    EXPECT_EQ(after.euler_characteristic, before.euler_characteristic);
  }
  if (dir == BoundingDirection::kOutward) {
    EXPECT_EQ(CountOutside(input, out, tol), 0u);
  } else {
    // Inward: every output vertex lies inside (or on) the input.
    EXPECT_EQ(CountOutside(out, input, tol), 0u);
  }
  EXPECT_LE(SampledHausdorff(out, input, 4), eps * 1.0001);
}

TEST(BoundingMeshTest, SphereIsEnclosedWithinEpsilonAndStaysASphere) {
  // Property: zero input vertices outside, Hausdorff ≤ ε, same Euler characteristic (2).
  ExpectBounding(MakeIcosphere(1.0, 4), 0.02, BoundingDirection::kOutward, 1000);
}

TEST(BoundingMeshTest, TorusKeepsGenusOne) {
  // A torus (χ = 0) stays a closed manifold torus and encloses the input.
  ExpectBounding(MakeTorus(1.0, 0.3, 64, 24), 0.01, BoundingDirection::kOutward, 1200);
}

TEST(BoundingMeshTest, SeededRandomBlobsAreEnclosed) {
  // Property test over seeded lumpy blobs (non-convex): enclosure, precision, topology.
  for (std::uint32_t seed = 1; seed <= 4; ++seed) {
    SCOPED_TRACE(seed);
    ExpectBounding(MakeBlob(4, 0.35, seed), 0.02, BoundingDirection::kOutward, 2000);
  }
}

TEST(BoundingMeshTest, InwardVariantIsEnclosedByInput) {
  // The inward variant's vertices all lie inside the input, within ε of it.
  ExpectBounding(MakeBlob(4, 0.3, 11), 0.02, BoundingDirection::kInward, 2000);
}

TEST(BoundingMeshTest, FlatBoxFacesCollapseToFewVertices) {
  // Flat faces cost nothing to simplify: a finely split box reduces to a handful of
  // vertices, still enclosing the original exactly.
  const TriangleMesh box = MakeBox(Eigen::Vector3d(1.0, 0.5, 0.25), 6);
  BoundingMeshOptions options;
  options.epsilon = 1e-4;
  const TriangleMesh out = ComputeBoundingMesh(box, options);
  EXPECT_LE(out.num_vertices(), 40u);
  EXPECT_EQ(CountOutside(box, out, 1e-9 * BoundingBoxDiagonal(box)), 0u);
  EXPECT_TRUE(AnalyzeTopology(out).closed_manifold());
}

TEST(BoundingMeshTest, OpenMeshKeepsItsBoundary) {
  // A sphere with a hole: boundary vertices are frozen, the boundary stays, enclosure of
  // every input vertex (winding-number definition) holds.
  TriangleMesh sphere = MakeIcosphere(1.0, 4);
  std::vector<std::array<std::uint32_t, 3>> kept;
  for (const auto& t : sphere.triangles) {
    const Eigen::Vector3d c =
        (sphere.vertices[t[0]] + sphere.vertices[t[1]] + sphere.vertices[t[2]]) / 3.0;
    if (c.z() < 0.8) kept.push_back(t);
  }
  sphere.triangles = kept;
  RepairMesh(sphere);
  const MeshTopology before = AnalyzeTopology(sphere);
  ASSERT_GT(before.boundary_edges, 0u);
  BoundingMeshOptions options;
  options.epsilon = 0.02;
  BoundingMeshStats stats;
  const TriangleMesh out = ComputeBoundingMesh(sphere, options, &stats);
  EXPECT_GT(stats.frozen_vertices, 0u);
  EXPECT_EQ(AnalyzeTopology(out).boundary_edges, before.boundary_edges);
  EXPECT_EQ(CountOutside(sphere, out, 1e-9 * BoundingBoxDiagonal(sphere)), 0u);
}

TEST(BoundingMeshTest, InvertedFlapVerticesStayEnclosed) {
  // Input regions whose back side is outside the input (here an inside-out sphere beside a
  // blob, as CAD folds produce at small scale) are kept fixed: every input vertex is
  // enclosed. Without that, the inverted sphere's vertices end up outside (w_back = 0).
  TriangleMesh mesh = MakeBlob(3, 0.3, 5);
  const TriangleMesh sphere = MakeIcosphere(0.3, 3);
  const auto offset = static_cast<std::uint32_t>(mesh.vertices.size());
  for (const auto& v : sphere.vertices) mesh.vertices.push_back(v + Eigen::Vector3d(3, 0, 0));
  for (auto t : sphere.triangles) mesh.triangles.push_back({t[0] + offset, t[2] + offset, t[1] + offset});
  const double tol = 1e-9 * BoundingBoxDiagonal(mesh);
  BoundingMeshOptions options;
  options.epsilon = 0.02;
  BoundingMeshStats stats;
  const TriangleMesh out = ComputeBoundingMesh(mesh, options, &stats);
  EXPECT_EQ(stats.unsupported_triangles, sphere.triangles.size());
  EXPECT_GT(stats.contractions, 0u);  // the blob is still simplified
  EXPECT_EQ(CountOutside(mesh, out, tol), 0u);
  options.freeze_unsupported = false;
  const TriangleMesh unprotected = ComputeBoundingMesh(mesh, options);
  EXPECT_GT(CountOutside(mesh, unprotected, tol), 0u);
}

TEST(BoundingMeshTest, TargetVertexCountStopsEarly) {
  // target_vertices stops the loop at (about) the requested count.
  BoundingMeshOptions options;
  options.epsilon = 1.0;
  options.target_vertices = 100;
  const TriangleMesh out = ComputeBoundingMesh(MakeIcosphere(1.0, 4), options);
  EXPECT_LE(out.num_vertices(), 100u);
  EXPECT_GE(out.num_vertices(), 50u);
}

TEST(BoundingMeshTest, ActiveSetSolverMatchesTheEnumeration) {
  // The dual active-set QP gives the same optimum (cost and point) as the paper's
  // 0/1/2/3-active-plane enumeration on seeded random positive-definite problems with
  // 1–16 planes (many violated at the unconstrained minimum), and decides almost all of
  // them without falling back to the enumeration.
  std::mt19937 rng(20261213);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  constexpr double kTau = 1e-9;
  int agreed = 0;
  int infeasible = 0;
  int walked = 0;
  int walk_only = 0;
  constexpr int kProblems = 3000;
  for (int trial = 0; trial < kProblems; ++trial) {
    SCOPED_TRACE(trial);
    Eigen::Matrix3d M;
    for (int i = 0; i < 9; ++i) M(i / 3, i % 3) = g(rng);
    const Eigen::Matrix3d A = M * M.transpose() + (0.01 + u(rng)) * Eigen::Matrix3d::Identity();
    const Eigen::Vector3d b(g(rng), g(rng), g(rng));
    const double c = 1.0 + u(rng);
    const Eigen::Vector3d vmin = -A.ldlt().solve(b);
    const int k = 1 + static_cast<int>(u(rng) * 16.0);
    std::vector<ContractionPlane> planes(static_cast<std::size_t>(k));
    // Normals spread around one axis, as around a surface vertex (a non-empty region).
    const Eigen::Vector3d axis = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    for (auto& pl : planes) {
      pl.n = (axis + 0.6 * Eigen::Vector3d(g(rng), g(rng), g(rng))).normalized();
      // Offsets around the unconstrained minimum: most planes cut it off.
      pl.d = -pl.n.dot(vmin) - 0.5 + 0.7 * u(rng);
    }
    const ContractionPoint walk = SolveContractionPoint(A, b, c, planes, kTau);
    const ContractionPoint oracle = EnumerateContractionPoint(A, b, c, planes, kTau);
    if (walk.feasible) {
      for (const auto& pl : planes) EXPECT_GE(pl.n.dot(walk.v) + pl.d, 0.5 * kTau);
    }
    if (walk.feasible && !oracle.feasible) {
      // Rare: three nearly dependent planes meet far away and the enumeration's KKT
      // system is too ill-conditioned for it; the walk's point is checked feasible above.
      ++walk_only;
      continue;
    }
    ASSERT_EQ(walk.feasible, oracle.feasible);
    if (!oracle.feasible) {
      ++infeasible;
      continue;
    }
    if (!walk.enumerated) ++walked;
    EXPECT_NEAR(walk.cost, oracle.cost, 1e-8 * (1.0 + std::abs(oracle.cost)));
    EXPECT_LE((walk.v - oracle.v).norm(), 1e-6 * (1.0 + oracle.v.norm()));
    ++agreed;
  }
  RecordProperty("agreed", agreed);
  RecordProperty("walked", walked);
  RecordProperty("infeasible", infeasible);
  RecordProperty("walk_only", walk_only);
  EXPECT_GT(agreed, kProblems / 2);  // the generator yields mostly feasible problems
  EXPECT_GE(walked, agreed * 99 / 100);
  EXPECT_LT(infeasible, kProblems / 2);
  EXPECT_LE(walk_only, kProblems / 200);
}

TEST(BoundingMeshTest, RejectsNonPositiveEpsilon) {
  // ε ≤ 0 or NaN is a caller error.
  BoundingMeshOptions options;
  options.epsilon = 0.0;
  EXPECT_THROW(ComputeBoundingMesh(MakeIcosphere(1.0, 1), options), InvalidArgument);
  options.epsilon = -1.0;
  EXPECT_THROW(ComputeBoundingMesh(MakeIcosphere(1.0, 1), options), InvalidArgument);
  options.epsilon = NAN;
  EXPECT_THROW(ComputeBoundingMesh(MakeIcosphere(1.0, 1), options), InvalidArgument);
  options.epsilon = 0.1;
  options.unsupported_threshold = 0.0;
  EXPECT_THROW(ComputeBoundingMesh(MakeIcosphere(1.0, 1), options), InvalidArgument);
}

}  // namespace
}  // namespace kaboum::geometry
