#include "kaboum/geometry/mesh_winding.h"

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>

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

// Brute force: w just behind triangle t's centroid, Σ over the other triangles' solid
// angles / 4π + ½ (t itself contributes −½ or +½ on its two sides).
std::vector<double> BruteForceBackSides(const TriangleMesh& mesh) {
  std::vector<double> back(mesh.triangles.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const Eigen::Vector3d c =
        (mesh.vertices[tri[0]] + mesh.vertices[tri[1]] + mesh.vertices[tri[2]]) / 3.0;
    double sum = 0.0;
    for (std::size_t u = 0; u < mesh.triangles.size(); ++u) {
      if (u == t) continue;
      const auto& tu = mesh.triangles[u];
      sum += TriangleSolidAngle(mesh.vertices[tu[0]], mesh.vertices[tu[1]], mesh.vertices[tu[2]], c);
    }
    back[t] = sum / (4.0 * M_PI) + 0.5;
  }
  return back;
}

// `other` rotated by a seeded random rotation, scaled, shifted and optionally turned inside
// out, appended to `mesh`.
void AppendTransformed(TriangleMesh& mesh, const TriangleMesh& other, double scale,
                       const Eigen::Vector3d& offset, bool inverted, std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  const Eigen::Quaterniond q = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized();
  const auto base = static_cast<std::uint32_t>(mesh.vertices.size());
  for (const auto& v : other.vertices) mesh.vertices.push_back(q * (scale * v) + offset);
  for (auto t : other.triangles) {
    if (inverted) std::swap(t[1], t[2]);
    mesh.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  }
}

TEST(FastWindingNumberTest, BackSidesMatchBruteForceOnSeededRandomMeshes) {
  // Property (oracle: brute-force solid angles over all triangles): on seeded random closed
  // meshes — single blobs, overlapping (self-intersecting) blobs, nested shells, inside-out
  // shells inside and across others (inverted flaps), an axis-aligned box whose ray
  // directions have zero components — the exact ray counts equal the brute-force values
  // (integers); on open meshes (random triangles removed) the approximation is within 0.1
  // and classifies against the simplifier's 0.6 wherever the exact value is not within 0.1
  // of it.
  std::mt19937 rng(20261214);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int closed_meshes = 0;
  int open_meshes = 0;
  bool saw_inverted = false;
  bool saw_nested = false;
  for (int round = 0; round < 12; ++round) {
    TriangleMesh mesh = MakeBlob(2 + round % 2, 0.3, 100 + round);
    const int extra = 1 + round % 3;
    for (int k = 0; k < extra; ++k) {
      const bool inverted = (round + k) % 3 == 1;
      const double scale = k == 0 && round % 4 == 0 ? 0.35 : 0.5 + 0.4 * (u(rng) + 1.0);
      const Eigen::Vector3d offset =
          k == 0 && round % 4 == 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(u(rng), u(rng), u(rng));
      AppendTransformed(mesh, round % 5 == 2 ? MakeBox(Eigen::Vector3d(0.4, 0.3, 0.2), 2)
                                             : MakeBlob(2, 0.3, 200 + round * 7 + k),
                        scale, offset, inverted, rng);
    }
    if (round % 5 == 2) AppendMesh(mesh, MakeBox(Eigen::Vector3d(0.3, 0.3, 0.3), 3), Eigen::Vector3d(3, 0, 0));
    const bool open = round % 3 == 2;
    if (open) {
      for (int k = 0; k < 5; ++k) {
        mesh.triangles.erase(mesh.triangles.begin() +
                             static_cast<long>(rng() % mesh.triangles.size()));
      }
    }
    const FastWindingNumber fast(mesh);
    ASSERT_EQ(fast.closed(), !open) << round;
    const std::vector<double> back = fast.BackSideWindingNumbers();
    const std::vector<double> exact = BruteForceBackSides(mesh);
    for (std::size_t t = 0; t < back.size(); ++t) {
      if (open) {
        EXPECT_NEAR(back[t], exact[t], 0.1) << round << " " << t;
        if (std::abs(exact[t] - 0.6) > 0.1) {
          EXPECT_EQ(back[t] < 0.6, exact[t] < 0.6) << round << " " << t;
        }
      } else {
        EXPECT_EQ(back[t], std::round(exact[t])) << round << " " << t << " " << exact[t];
        EXPECT_NEAR(back[t], exact[t], 1e-6) << round << " " << t;
        saw_inverted = saw_inverted || back[t] <= 0.0;
        saw_nested = saw_nested || back[t] >= 2.0;
      }
    }
    (open ? open_meshes : closed_meshes) += 1;
  }
  EXPECT_EQ(closed_meshes, 8);
  EXPECT_EQ(open_meshes, 4);
  EXPECT_TRUE(saw_inverted);
  EXPECT_TRUE(saw_nested);
}

TEST(FastWindingNumberTest, TinyAndDegenerateClosedMeshes) {
  // A tetrahedron (root is a leaf) reads 1 on every back side; zero-area triangles get
  // +infinity and are never crossed; a mesh of only degenerate triangles has no ray tree.
  TriangleMesh tet;
  tet.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  tet.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  for (double b : FastWindingNumber(tet).BackSideWindingNumbers()) EXPECT_EQ(b, 1.0);
  TriangleMesh sphere = MakeIcosphere(1.0, 2);
  const auto p = static_cast<std::uint32_t>(sphere.vertices.size());
  for (double x : {0.0, 0.1, 0.2}) sphere.vertices.emplace_back(x, 0.05, 0.0);  // collinear
  sphere.triangles.push_back({p, p + 1, p + 2});  // zero area, both ways: still a 2-cycle
  sphere.triangles.push_back({p, p + 2, p + 1});
  const FastWindingNumber with_degenerate(sphere);
  ASSERT_TRUE(with_degenerate.closed());
  const std::vector<double> back = with_degenerate.BackSideWindingNumbers();
  for (std::size_t t = 0; t + 2 < back.size(); ++t) EXPECT_EQ(back[t], 1.0) << t;
  EXPECT_TRUE(std::isinf(back[back.size() - 1]));
  EXPECT_TRUE(std::isinf(back[back.size() - 2]));
  TriangleMesh flat;
  flat.vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  flat.triangles = {{0, 1, 2}, {0, 2, 1}};
  const FastWindingNumber only_degenerate(flat);
  ASSERT_TRUE(only_degenerate.closed());
  for (double b : only_degenerate.BackSideWindingNumbers()) EXPECT_TRUE(std::isinf(b));
}

TEST(FastWindingNumberTest, InsideMatchesBruteForceAtSeededPoints) {
  // Property (oracle: brute-force solid angles): Inside(p) == (w(p) >= ½) at seeded random
  // points around closed meshes (ray counts: two overlapping blobs, an axis-aligned box,
  // points on the box's grid planes included) and an open one (approximation, checked
  // where the exact w is not within 0.1 of ½).
  std::mt19937 rng(77);
  std::uniform_real_distribution<double> u(-1.4, 1.4);
  TriangleMesh overlapping = MakeBlob(3, 0.3, 8);
  AppendMesh(overlapping, MakeBlob(2, 0.3, 9), Eigen::Vector3d(0.6, 0.1, 0));
  TriangleMesh open = MakeBlob(3, 0.3, 10);
  open.triangles.resize(open.triangles.size() - 40);
  for (const TriangleMesh& mesh : {overlapping, MakeBox(Eigen::Vector3d(0.5, 0.5, 0.5), 2), open}) {
    const FastWindingNumber fast(mesh);
    for (int k = 0; k < 400; ++k) {
      Eigen::Vector3d p(u(rng), u(rng), u(rng));
      if (k % 4 == 0) p.x() = 0.0;  // on a symmetry plane of the box's grid
      const double exact = WindingNumber(mesh, p);
      if (!fast.closed() && std::abs(exact - 0.5) <= 0.1) continue;
      EXPECT_EQ(fast.Inside(p), exact >= 0.5) << p.transpose() << " w = " << exact;
    }
  }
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
