#include "kaboum/geometry/convex_decomposition.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "kaboum/common/error.h"
#include "kaboum/geometry/containment.h"
#include "kaboum/geometry/convex_hull.h"
#include "kaboum/geometry/hausdorff_certificate.h"
#include "kaboum/geometry/mesh_io.h"
#include "kaboum/geometry/mesh_metrics.h"
#include "kaboum/geometry/mesh_shapes.h"
#include "kaboum/testing/data.h"

namespace kaboum::geometry {
namespace {

void ExpectDecomposition(const TriangleMesh& mesh, double eps, std::size_t max_pieces,
                         DecompositionStats* stats_out = nullptr, bool final_merge = true) {
  DecompositionOptions options;
  options.epsilon = eps;
  options.final_merge = final_merge;
  DecompositionStats stats;
  const ConvexSet pieces = ComputeBoundingConvexDecomposition(mesh, options, &stats);
  ASSERT_FALSE(pieces.empty());
  EXPECT_LE(pieces.size(), max_pieces);
  for (const auto& piece : pieces) {
    // Every piece is convex: all its vertices satisfy all its planes.
    for (const auto& v : piece.vertices) EXPECT_TRUE(ConvexContains(piece, v, 1e-9));
  }
  MeasureOptions measure;
  measure.samples = 4000;
  const ApproximationReport report = MeasureApproximation(mesh, pieces, measure);
  EXPECT_EQ(report.vertices_outside, 0u) << "worst " << report.max_outside_distance;
  EXPECT_LE(report.hausdorff, eps);
  if (stats_out != nullptr) *stats_out = stats;
}

TEST(DecompositionTest, TorusIsCoveredByFewConvexPiecesWithinEpsilon) {
  // A torus (non-convex, genus 1): union of pieces encloses every vertex, Hausdorff ≤ ε.
  ExpectDecomposition(MakeTorus(1.0, 0.3, 48, 16), 0.1, 40);
}

TEST(DecompositionTest, SeededBlobsAreEnclosed) {
  // Property test over seeded random non-convex blobs.
  for (std::uint32_t seed = 1; seed <= 3; ++seed) {
    SCOPED_TRACE(seed);
    ExpectDecomposition(MakeBlob(3, 0.3, seed), 0.25, 60);
  }
}

TEST(DecompositionTest, FinalMergeOnlyRemovesPiecesAndStaysWithinEpsilon) {
  // Step 5 starts from exactly the reduced pieces of the pipeline without it, never adds
  // pieces, and its output still encloses every vertex within Hausdorff ε (torus, blobs).
  const std::vector<TriangleMesh> meshes = {MakeTorus(1.0, 0.3, 48, 16), MakeBlob(3, 0.3, 4),
                                            MakeBlob(3, 0.3, 5)};
  std::size_t merged_away = 0;
  for (std::size_t k = 0; k < meshes.size(); ++k) {
    SCOPED_TRACE(k);
    DecompositionStats without;
    DecompositionStats with;
    ExpectDecomposition(meshes[k], 0.1, 60, &without, false);
    ExpectDecomposition(meshes[k], 0.1, 60, &with, true);
    EXPECT_EQ(with.pieces_before_final_merge, without.pieces);
    EXPECT_LE(with.pieces, without.pieces);
    merged_away += without.pieces - with.pieces;
  }
  EXPECT_GT(merged_away, 0u);
}

TEST(MeshDistanceQueryTest, WithinDistanceDecidesLikeDistance) {
  // Property: WithinDistance(p, r) == (Distance(p) <= r) at seeded random points and radii
  // around a lumpy blob, including r equal to the distance itself and r = 0.
  const MeshDistanceQuery query(MakeBlob(3, 0.3, 12));
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.6, 1.6);
  std::uniform_real_distribution<double> r(0.0, 0.5);
  for (int k = 0; k < 500; ++k) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    const double d = query.Distance(p);
    for (double bound : {r(rng), d, std::nextafter(d, 0.0), 0.0}) {
      EXPECT_EQ(query.WithinDistance(p, bound), d <= bound) << p.transpose() << " " << bound;
    }
  }
  EXPECT_FALSE(MeshDistanceQuery(TriangleMesh{}).WithinDistance(Eigen::Vector3d::Zero(), 1.0));
}

TEST(DecompositionTest, ThickBoxInteriorIsCovered) {
  // The union covers the solid, not only the surface: the box centre and random interior
  // points lie in some piece.
  const TriangleMesh box = MakeBox(Eigen::Vector3d(1.0, 0.2, 0.2), 4);
  DecompositionOptions options;
  options.epsilon = 0.05;
  const ConvexSet pieces = ComputeBoundingConvexDecomposition(box, options);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(-1.0, 1.0);
  std::uniform_real_distribution<double> uy(-0.2, 0.2);
  for (int i = 0; i < 500; ++i) {
    EXPECT_TRUE(InsideConvexSet(pieces, Eigen::Vector3d(ux(rng), uy(rng), uy(rng)), 1e-12));
  }
}

TEST(DecompositionTest, RepairReplacesOnlyThePiecesOverEpsilon) {
  // A blob whose pipeline leaves one piece over ε: the certified result keeps every piece
  // the certificate finds within ε as it is, replaces the others by a few pieces, is
  // certified within ε and encloses the input's vertices and surface samples.
  const TriangleMesh mesh = MakeBlob(3, 0.3, 9);
  const double eps = 0.08;
  DecompositionOptions options;
  options.epsilon = eps;
  options.certify = false;
  const ConvexSet uncertified = ComputeBoundingConvexDecomposition(mesh, options);
  CertifyOptions certify;
  certify.tolerance = 0.1 * options.certify_tolerance * eps;
  certify.budget = eps;
  const HausdorffCertificate before = HausdorffCertifier(mesh).Certify(uncertified, certify);
  ASSERT_GT(before.certified_hausdorff, eps) << "the case no longer needs a repair";

  options.certify = true;
  std::vector<RepairProgress> progress;
  options.progress = [&](const RepairProgress& p) { progress.push_back(p); };
  DecompositionStats stats;
  const ConvexSet pieces = ComputeBoundingConvexDecomposition(mesh, options, &stats);
  EXPECT_TRUE(stats.certified);
  EXPECT_LE(stats.certified_hausdorff, eps);
  // One report per repaired piece, in order, the last one with the result's piece count.
  ASSERT_EQ(progress.size(), stats.repaired_pieces);
  EXPECT_EQ(progress.back().round, stats.repair_rounds);
  EXPECT_EQ(progress.back().repaired, progress.back().over);
  EXPECT_EQ(progress.back().pieces, pieces.size());
  std::size_t over = 0;
  for (std::size_t i = 0; i < uncertified.size(); ++i) {
    if (before.piece_bounds[i] > eps) {
      ++over;
      continue;
    }
    const bool kept = std::any_of(pieces.begin(), pieces.end(), [&](const ConvexPolytope& p) {
      return p.vertices == uncertified[i].vertices;
    });
    EXPECT_TRUE(kept) << "piece " << i << " within eps was replaced";
  }
  EXPECT_EQ(stats.repaired_pieces, over);
  EXPECT_LE(pieces.size(), uncertified.size() + 2 * over);
  for (const auto& v : mesh.vertices) EXPECT_TRUE(InsideConvexSet(pieces, v, 1e-9));
  std::size_t outside = 0;
  for (const auto& p : SampleSurface(mesh, 2000, 3)) {
    outside += InsideConvexSet(pieces, p, 1e-9) ? 0 : 1;
  }
  EXPECT_EQ(outside, 0u);
}

TEST(DecompositionTest, RejectsBadOptions) {
  // ε ≤ 0, bad shares and empty meshes throw InvalidArgument.
  DecompositionOptions options;
  options.epsilon = 0.0;
  EXPECT_THROW(ComputeBoundingConvexDecomposition(MakeIcosphere(1, 1), options), InvalidArgument);
  options.epsilon = 0.1;
  options.simplify_share = 0.8;
  EXPECT_THROW(ComputeBoundingConvexDecomposition(MakeIcosphere(1, 1), options), InvalidArgument);
  EXPECT_THROW(ComputeBoundingConvexDecomposition(TriangleMesh{}, DecompositionOptions{}),
               InvalidArgument);
}

}  // namespace
}  // namespace kaboum::geometry

