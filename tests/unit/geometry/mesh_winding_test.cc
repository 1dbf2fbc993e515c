#include "kaboum/geometry/mesh_winding.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "kaboum/common/error.h"
#include "kaboum/geometry/containment.h"
#include "kaboum/geometry/mesh_shapes.h"

namespace kaboum::geometry {
namespace {

// A closed blob plus a second, inside-out sphere beside it (w = -1 inside that one).
TriangleMesh BlobWithInvertedSphere() {
  TriangleMesh mesh = MakeBlob(3, 0.3, 11);
  TriangleMesh inverted = MakeIcosphere(0.3, 3);
  const auto offset = static_cast<std::uint32_t>(mesh.vertices.size());
  for (const auto& v : inverted.vertices) mesh.vertices.push_back(v + Eigen::Vector3d(3, 0, 0));
  for (auto t : inverted.triangles) {
    mesh.triangles.push_back({t[0] + offset, t[2] + offset, t[1] + offset});
  }
  return mesh;
}

TEST(FastWindingNumberTest, AgreesWithBruteForceAtSeededPoints) {
  // Property: the hierarchical value is within 0.1 (the margin the simplifier's threshold
  // 0.6 relies on) of the exact (brute-force) winding number at random points in and
  // around a lumpy blob, a torus and an inverted sphere.
  std::mt19937 rng(1234);
  for (const TriangleMesh& mesh :
       {MakeBlob(4, 0.3, 7), MakeTorus(1.0, 0.3, 48, 16), BlobWithInvertedSphere()}) {
    const FastWindingNumber fast(mesh);
    Eigen::Vector3d lo = mesh.vertices.front();
    Eigen::Vector3d hi = lo;
    for (const auto& v : mesh.vertices) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int k = 0; k < 300; ++k) {
      const Eigen::Vector3d p = lo - 0.1 * (hi - lo) +
                                1.2 * (hi - lo).cwiseProduct(Eigen::Vector3d(u(rng), u(rng), u(rng)));
      EXPECT_NEAR(fast.Evaluate(p), WindingNumber(mesh, p), 0.1) << p.transpose();
    }
  }
}

TEST(FastWindingNumberTest, BackSidesAreInsideExceptOnTheInvertedSphere) {
  // Every triangle of the outward blob has its back side inside (w = 1); every triangle of
  // the inside-out sphere has w ≤ 0 behind it.
  const TriangleMesh mesh = BlobWithInvertedSphere();
  const std::size_t blob_triangles = MakeBlob(3, 0.3, 11).triangles.size();
  const std::vector<double> back = FastWindingNumber(mesh).BackSideWindingNumbers();
  ASSERT_EQ(back.size(), mesh.triangles.size());
  for (std::size_t t = 0; t < back.size(); ++t) {
    if (t < blob_triangles) {
      EXPECT_NEAR(back[t], 1.0, 0.05) << t;
    } else {
      EXPECT_NEAR(back[t], 0.0, 0.05) << t;
    }
  }
}

TEST(FastWindingNumberTest, RayCountsMatchTheApproximationOnAClosedMesh) {
  // On a 2-cycle the exact ray counts agree with the hierarchical values (which are used
  // for open meshes) to within 0.1 on every triangle of two overlapping blobs (w = 2 in
  // the overlap, so the back sides there read 2).
  TriangleMesh mesh = MakeBlob(3, 0.3, 3);
  const TriangleMesh other = MakeBlob(3, 0.3, 4);
  const auto offset = static_cast<std::uint32_t>(mesh.vertices.size());
  for (const auto& v : other.vertices) mesh.vertices.push_back(v + Eigen::Vector3d(0.5, 0, 0));
  for (auto t : other.triangles) mesh.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  const FastWindingNumber fast(mesh);
  ASSERT_TRUE(fast.closed());
  const std::vector<double> back = fast.BackSideWindingNumbers();
  bool saw_two = false;
  for (std::uint32_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const Eigen::Vector3d c =
        (mesh.vertices[tri[0]] + mesh.vertices[tri[1]] + mesh.vertices[tri[2]]) / 3.0;
    double exact = 0.0;  // brute-force oracle without t itself (t has no defined side at c)
    for (std::uint32_t u = 0; u < mesh.triangles.size(); ++u) {
      const auto& tu = mesh.triangles[u];
      if (u != t) exact += TriangleSolidAngle(mesh.vertices[tu[0]], mesh.vertices[tu[1]], mesh.vertices[tu[2]], c);
    }
    EXPECT_NEAR(back[t], exact / (4.0 * M_PI) + 0.5, 0.1) << t;
    EXPECT_EQ(back[t], std::round(back[t]));
    saw_two = saw_two || back[t] == 2.0;
  }
  EXPECT_TRUE(saw_two);
}

TEST(FastWindingNumberTest, RejectsBadInput) {
  // beta < 1 and out-of-range indices are caller errors.
  EXPECT_THROW(FastWindingNumber(MakeIcosphere(1.0, 1), 0.5), InvalidArgument);
  TriangleMesh bad = MakeIcosphere(1.0, 0);
  bad.triangles.push_back({0, 1, 999});
  EXPECT_THROW(FastWindingNumber{bad}, InvalidArgument);
}

}  // namespace
}  // namespace kaboum::geometry
