#include "kaboum/geometry/hausdorff_certificate.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "kaboum/common/error.h"
#include "kaboum/geometry/convex_hull.h"
#include "kaboum/geometry/mesh_metrics.h"
#include "kaboum/geometry/mesh_shapes.h"

namespace kaboum::geometry {
namespace {

ConvexPolytope Box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  std::vector<Eigen::Vector3d> corners;
  for (int k = 0; k < 8; ++k) {
    corners.emplace_back(k & 1 ? hi.x() : lo.x(), k & 2 ? hi.y() : lo.y(), k & 4 ? hi.z() : lo.z());
  }
  return ComputeConvexHull(corners);
}

TriangleMesh Shifted(TriangleMesh mesh, const Eigen::Vector3d& offset) {
  for (auto& v : mesh.vertices) v += offset;
  return mesh;
}

// Sampled max of f over ∂A for a mesh A (independent oracle: DistanceToSolid at samples).
double SampledMax(const HausdorffCertifier& certifier, const TriangleMesh& approx,
                  std::size_t samples) {
  double worst = 0.0;
  for (const auto& p : SampleSurface(approx, samples, 3)) {
    worst = std::max(worst, certifier.DistanceToSolid(p));
  }
  return worst;
}

TEST(HausdorffCertificateTest, FindsTheMaximumThatDenseSamplingMisses) {
  // Two unit cubes 0.2 apart, bridged by a bar 1e-5 thick: the bar's middle is 0.1 from
  // both cubes, but its area is ~1e-6 of the whole, so 20,000 samples (and every vertex)
  // miss it; the certified bound finds it and its witness is in the bar's middle.
  TriangleMesh input = Shifted(MakeBox(Eigen::Vector3d(0.5, 0.5, 0.5), 2), {-0.6, 0, 0});
  AppendMesh(input, MakeBox(Eigen::Vector3d(0.5, 0.5, 0.5), 2), {0.6, 0, 0});
  TriangleMesh approx = input;
  // The bar: 8 corners, no vertex in its middle.
  AppendMesh(approx, ConvexToMesh(Box({-0.11, 0.2, 0.3}, {0.11, 0.2 + 1e-5, 0.3 + 1e-5})),
             Eigen::Vector3d::Zero());
  const HausdorffCertifier certifier(input);
  ASSERT_TRUE(certifier.input_closed());
  const double sampled = MeasureApproximation(input, approx).hausdorff;
  CertifyOptions options;
  options.tolerance = 1e-4;
  const HausdorffCertificate c = certifier.Certify(approx, options);
  EXPECT_LT(sampled, 0.05);
  EXPECT_GE(c.certified_hausdorff, 0.1);
  EXPECT_LE(c.certified_hausdorff, 0.1 + 2e-4);
  EXPECT_GE(c.lower_bound, 0.1 - 2e-4);
  EXPECT_NEAR(c.witness.x(), 0.0, 1e-3);
  EXPECT_NEAR(certifier.DistanceToSolid(c.witness), c.lower_bound, 1e-12);
  RecordProperty("sampled", std::to_string(sampled));
  RecordProperty("certified", std::to_string(c.certified_hausdorff));
}

TEST(HausdorffCertificateTest, BoundsDenseSamplingOnSeededShapes) {
  // On seeded blobs enlarged and shifted by random amounts, and on an open sheet (distance
  // to the surface), lower_bound ≤ the sampled max ≤ certified bound ≤ lower_bound + tol.
  std::mt19937 rng(1234);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 6; ++trial) {
    SCOPED_TRACE(trial);
    const TriangleMesh input = MakeBlob(2, 0.3, 100 + trial);
    const double scale = 1.0 + 0.1 * (u(rng) + 1.0);
    TriangleMesh approx = MakeBlob(2, 0.3, 200 + trial);
    for (auto& v : approx.vertices) v = scale * v + 0.1 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    const HausdorffCertifier certifier(input);
    CertifyOptions options;
    options.tolerance = 2e-3;
    const HausdorffCertificate c = certifier.Certify(approx, options);
    const double sampled = SampledMax(certifier, approx, 20000);
    EXPECT_LE(c.lower_bound, sampled + 1e-12);
    EXPECT_GE(c.certified_hausdorff, sampled);
    EXPECT_LE(c.certified_hausdorff, c.lower_bound + options.tolerance + 1e-9);
  }
  // An open square sheet: A = a box around it, f = the distance to the sheet.
  TriangleMesh sheet;
  sheet.vertices = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
  sheet.triangles = {{0, 1, 2}, {0, 2, 3}};
  const HausdorffCertifier certifier(sheet);
  EXPECT_FALSE(certifier.input_closed());
  const ConvexSet box = {Box({-1, -1, -0.3}, {1, 1, 0.2})};
  const HausdorffCertificate c = certifier.Certify(box);
  EXPECT_NEAR(c.certified_hausdorff, 0.3, certifier.diagonal() * 1e-3 + 1e-9);
  EXPECT_NEAR(c.lower_bound, 0.3, 1e-9);
}

TEST(HausdorffCertificateTest, FacetsInsideAnotherPieceAreNotOnTheBoundary) {
  // A cube with a spherical cavity, covered by two overlapping slabs: the union's boundary
  // is the cube's surface (distance 0), but each slab's inner facet crosses the cavity
  // (distance up to 0.8); it lies inside the other slab, so it does not count. Two copies
  // of one piece (each inside the other) still count once.
  TriangleMesh input = MakeBox(Eigen::Vector3d(2, 2, 2), 2);
  TriangleMesh cavity = MakeIcosphere(0.8, 2);
  for (auto& t : cavity.triangles) std::swap(t[1], t[2]);
  AppendMesh(input, cavity, Eigen::Vector3d::Zero());
  const HausdorffCertifier certifier(input);
  ASSERT_TRUE(certifier.input_closed());
  const ConvexSet slabs = {Box({-2, -2, -2}, {0.1, 2, 2}), Box({-0.1, -2, -2}, {2, 2, 2})};
  const HausdorffCertificate c = certifier.Certify(slabs);
  EXPECT_LE(c.certified_hausdorff, certifier.diagonal() * 1e-3 + 1e-9);
  ASSERT_EQ(c.piece_bounds.size(), 2u);

  const TriangleMesh ball = MakeIcosphere(1.0, 3);
  const HausdorffCertifier ball_certifier(ball);
  const ConvexPolytope cube = Box({-1, -1, -1}, {1, 1, 1});
  const HausdorffCertificate twice = ball_certifier.Certify(ConvexSet{cube, cube});
  const HausdorffCertificate once = ball_certifier.Certify(ConvexSet{cube});
  EXPECT_GE(twice.certified_hausdorff, std::sqrt(3.0) - 1.0);
  EXPECT_NEAR(twice.certified_hausdorff, once.certified_hausdorff, 1e-12);
}

TEST(HausdorffCertificateTest, BoundsOnlyTheChosenPiecesAndDecidesAgainstTheBudget) {
  // A unit ball covered by the cube [-1, 1]³ (worst point a corner, √3 − 1 from the ball)
  // and a box beyond it. Bounding only one piece gives that piece's bound of the full
  // certification (the other still covers); a piece inside another bounds to 0; deciding
  // against a budget says which side of it each piece is, without tightening.
  const TriangleMesh ball = MakeIcosphere(1.0, 3);
  const HausdorffCertifier certifier(ball);
  const double corner = std::sqrt(3.0) - 1.0;
  const ConvexSet pieces = {Box({-1, -1, -1}, {1, 1, 1}), Box({1.5, -0.1, -0.1}, {1.7, 0.1, 0.1})};
  CertifyOptions tight;
  tight.tolerance = 1e-4;
  const HausdorffCertificate all = certifier.Certify(pieces, tight);
  // The worst points: a cube corner and the far corners of the box (the icosphere lies in
  // the unit ball, so they are at least that far from it).
  const std::array<double, 2> worst = {corner, std::sqrt(1.7 * 1.7 + 0.02) - 1.0};
  for (const std::size_t which : {0u, 1u}) {
    CertifyOptions one = tight;
    one.bounded = {which == 0, which == 1};
    const HausdorffCertificate c = certifier.Certify(pieces, one);
    // Alone it is tightened to the tolerance; among all, only the worst piece is.
    EXPECT_GE(c.piece_bounds[which], worst[which]) << which;
    EXPECT_LE(c.piece_bounds[which], all.piece_bounds[which] + 1e-4) << which;
    EXPECT_LE(c.piece_bounds[which], c.lower_bound + 1e-4) << which;
    EXPECT_EQ(c.piece_bounds[1 - which], 0.0) << which;
    EXPECT_EQ(c.witness_piece, which);
  }
  EXPECT_NEAR(all.piece_bounds[0], all.certified_hausdorff, 0.0);
  CertifyOptions inner = tight;
  inner.bounded = {false, true};
  const ConvexSet nested = {pieces[0], Box({-0.5, -0.5, -0.5}, {0.5, 0.5, 0.5})};
  EXPECT_EQ(certifier.Certify(nested, inner).piece_bounds[1], 0.0);

  CertifyOptions decide;
  decide.tolerance = 1e-3;
  decide.decide = true;
  decide.bounded = {true, false};
  decide.budget = corner + 0.01;
  EXPECT_LE(certifier.Certify(pieces, decide).piece_bounds[0], decide.budget);
  decide.budget = corner - 0.01;
  EXPECT_GT(certifier.Certify(pieces, decide).piece_bounds[0], decide.budget);

  CertifyOptions bad = tight;
  bad.bounded = {true};
  EXPECT_THROW(certifier.Certify(pieces, bad), InvalidArgument);
  bad.bounded.clear();
  bad.decide = true;  // no finite budget
  EXPECT_THROW(certifier.Certify(pieces, bad), InvalidArgument);
}

TEST(HausdorffCertificateTest, AnEnclosingMeshOfItselfIsWithinTolerance) {
  // A = M: every facet point is on M, the bound is within the tolerance of 0.
  const TriangleMesh torus = MakeTorus(1.0, 0.3, 32, 12);
  const HausdorffCertifier certifier(torus);
  const HausdorffCertificate c = certifier.Certify(torus);
  EXPECT_LE(c.certified_hausdorff, 1e-3 * certifier.diagonal() + 1e-9);
  EXPECT_EQ(c.lower_bound, 0.0);
  EXPECT_THROW(HausdorffCertifier(TriangleMesh{}), InvalidArgument);
  CertifyOptions bad;
  bad.tolerance = -1.0;
  EXPECT_THROW(certifier.Certify(torus, bad), InvalidArgument);
}

}  // namespace
}  // namespace kaboum::geometry
