#include "kaboum/geometry/gjk.h"

#include <random>

#include <gtest/gtest.h>

#include "kaboum/geometry/convex_hull.h"
#include "kaboum/geometry/exact_baseline.h"

namespace kaboum::geometry {
namespace {

// A random convex polytope: `n` points on a random ellipsoid (all extreme), hulled.
ConvexPolytope RandomPolytope(std::mt19937& rng, int n, double size) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> axis(0.3, 1.0);
  const Eigen::Vector3d radii(axis(rng) * size, axis(rng) * size, axis(rng) * size);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d u = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
    points.push_back(u.cwiseProduct(radii));
  }
  return ComputeConvexHull(points);
}

Pose RandomPose(std::mt19937& rng, double extent) {
  std::uniform_real_distribution<double> u(-extent, extent);
  const Eigen::Quaterniond q = Eigen::Quaterniond::UnitRandom();  // uses rand(): seed below
  Pose X = Pose::Identity();
  X.linear() = q.toRotationMatrix();
  X.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng));
  return X;
}

// Exact oracle: surface distance by FCL on the hull meshes, plus containment by planes.
double OracleDistance(const ConvexPolytope& a, const Pose& X_WA, const ConvexPolytope& b,
                      const Pose& X_WB) {
  const ExactMesh ma(ConvexToMesh(a)), mb(ConvexToMesh(b));
  const double d = ExactDistance(ma, X_WA, mb, X_WB);
  if (d == 0) return 0;
  if (ConvexContains(b, X_WB.inverse() * (X_WA * a.vertices[0])) ||
      ConvexContains(a, X_WA.inverse() * (X_WB * b.vertices[0])))
    return 0;  // nested
  return d;
}

// GJK distance matches FCL's exact mesh distance, and GJK never calls an overlapping pair
// free; libccd is measured on the same pairs and does not do better.
TEST(GjkTest, AgreesWithExactDistanceAndIsAtLeastAsCorrectAsLibccd) {
  std::mt19937 rng(1234);
  std::srand(1234);
  int mine_wrong = 0, ccd_wrong = 0, separated = 0, overlapping = 0;
  for (int trial = 0; trial < 1500; ++trial) {
    const ConvexPolytope a = RandomPolytope(rng, 44, 0.2), b = RandomPolytope(rng, 44, 0.2);
    const Pose X_WA = RandomPose(rng, 0.3), X_WB = RandomPose(rng, 0.3);
    const double exact = OracleDistance(a, X_WA, b, X_WB);
    const ConvexShape sa = MakeShape(a, X_WA), sb = MakeShape(b, X_WB);
    const GjkResult dist = GjkDistance(sa, sb);
    const GjkResult hit = GjkCollide(sa, sb);
    EXPECT_LE(dist.distance_lower, exact + 1e-9);
    if (exact > 0) {
      ++separated;
      EXPECT_NEAR(dist.distance_upper, exact, 1e-6) << trial;
    } else {
      ++overlapping;
      EXPECT_TRUE(hit.collide) << "false free at trial " << trial;
      EXPECT_TRUE(dist.collide);
    }
    if (exact > 1e-7 || exact == 0) {  // outside the round-off band
      mine_wrong += hit.collide != (exact == 0);
      ccd_wrong += LibccdCollide(sa, sb) != (exact == 0);
    }
  }
  EXPECT_GT(separated, 200);
  EXPECT_GT(overlapping, 200);
  EXPECT_EQ(mine_wrong, 0);
  EXPECT_LE(mine_wrong, ccd_wrong);
  RecordProperty("libccd_wrong", ccd_wrong);
}

// A margin r is exactly a Minkowski sum with a ball: contact iff distance <= r.
TEST(GjkTest, MarginActsAsBallEnlargement) {
  std::mt19937 rng(99);
  std::srand(99);
  for (int trial = 0; trial < 500; ++trial) {
    const ConvexPolytope a = RandomPolytope(rng, 30, 0.1), b = RandomPolytope(rng, 30, 0.1);
    const Pose X_WA = RandomPose(rng, 0.3), X_WB = RandomPose(rng, 0.3);
    const double d = GjkDistance(MakeShape(a, X_WA), MakeShape(b, X_WB)).distance_upper;
    for (double r : {0.0, 0.01, 0.05, 0.1}) {
      if (std::abs(d - r) < 1e-7) continue;
      EXPECT_EQ(GjkCollide(MakeShape(a, X_WA, r / 2), MakeShape(b, X_WB, r / 2)).collide, d <= r);
      GjkOptions options;
      options.margin = r;
      EXPECT_EQ(GjkCollide(MakeShape(a, X_WA), MakeShape(b, X_WB), options).collide, d <= r);
    }
  }
}

// A swept shape behaves like the explicit hull of both poses' vertices.
TEST(GjkTest, SweptShapeEqualsExplicitHullOfBothPoses) {
  std::mt19937 rng(5);
  std::srand(5);
  for (int trial = 0; trial < 300; ++trial) {
    const ConvexPolytope a = RandomPolytope(rng, 20, 0.1), b = RandomPolytope(rng, 20, 0.1);
    const Pose X0 = RandomPose(rng, 0.3), X1 = RandomPose(rng, 0.3), X_WB = RandomPose(rng, 0.3);
    std::vector<Eigen::Vector3d> both;
    for (const auto& v : a.vertices) {
      both.push_back(X0 * v);
      both.push_back(X1 * v);
    }
    const ConvexPolytope hull = ComputeConvexHull(both);
    const double implicit = GjkDistance(MakeSweptShape(a, X0, X1), MakeShape(b, X_WB)).distance_upper;
    const double explicit_hull = GjkDistance(MakeShape(hull, Pose::Identity()), MakeShape(b, X_WB)).distance_upper;
    EXPECT_NEAR(implicit, explicit_hull, 1e-7);
  }
}

// Edge cases: identical shapes, touching boxes, deep containment, flat shapes.
TEST(GjkTest, DegenerateAndTouchingCases) {
  const std::vector<Eigen::Vector3d> cube = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0},
                                             {0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {1, 1, 1}};
  const ConvexPolytope box = ComputeConvexHull(cube);
  EXPECT_TRUE(GjkCollide(MakeShape(box, Pose::Identity()), MakeShape(box, Pose::Identity())).collide);
  // Face contact: distance 0 -> contact.
  EXPECT_TRUE(GjkCollide(MakeShape(box, Pose::Identity()), MakeShape(box, MakePose({1, 0, 0}))).collide);
  // Separated by 1e-3 along x.
  const GjkResult r = GjkDistance(MakeShape(box, Pose::Identity()), MakeShape(box, MakePose({1.001, 0.2, 0.3})));
  EXPECT_FALSE(r.collide);
  EXPECT_NEAR(r.distance_upper, 1e-3, 1e-9);
  // A small box deep inside a big one.
  std::vector<Eigen::Vector3d> small;
  for (const auto& v : cube) small.push_back(0.1 * v + Eigen::Vector3d(0.45, 0.45, 0.45));
  ConvexPolytope inner;
  inner.vertices = small;
  EXPECT_TRUE(GjkCollide(MakeShape(box, Pose::Identity()), MakeShape(inner, Pose::Identity())).collide);
  // A flat square (4 coplanar vertices) above the cube at height 0.5.
  ConvexPolytope square;
  square.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  const GjkResult above = GjkDistance(MakeShape(box, Pose::Identity()), MakeShape(square, MakePose({0.2, 0.1, 1.5})));
  EXPECT_NEAR(above.distance_upper, 0.5, 1e-9);
  EXPECT_TRUE(GjkCollide(MakeShape(box, Pose::Identity()), MakeShape(square, MakePose({0.2, 0.1, 0.5}))).collide);
  // A single point.
  ConvexPolytope point;
  point.vertices = {{0, 0, 0}};
  EXPECT_NEAR(GjkDistance(MakeShape(box, Pose::Identity()), MakeShape(point, MakePose({2, 0.5, 0.5}))).distance_upper, 1.0, 1e-12);
}

}  // namespace
}  // namespace kaboum::geometry
