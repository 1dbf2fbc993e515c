#pragma once
/// @file
/// Certified one-sided Hausdorff distance from an approximation A (a bounding mesh or a
/// union of convex pieces) to an input solid M: an upper bound computed by branch and bound
/// over A's facets, not by sampling, and a witness point that attains a lower bound.
///
/// The metric (docs/geometry.md, "Guarantee"): d(A → M) = sup over p ∈ ∂A of f(p), where
/// ∂A is the boundary of the union of the pieces (a point of a piece's surface inside
/// another piece is not on it) or the surface of a bounding mesh, and f(p) is the distance
/// from p to M: 0 when M is closed (a 2-cycle) and p is inside it (winding number ≥ ½),
/// else the distance to M's surface (open and double-sided M are measured to their
/// surface).
///
/// Why the bound holds: f is 1-Lipschitz (a distance to a closed set), so on a triangle S
/// with centroid c and circumscribing radius r = max |v − c| over its corners,
/// sup_S f ≤ f(c) + r. When M is closed, c is inside (exact ray count) and the distance
/// from c to M's surface exceeds r, the ball around c holds no surface, so S is inside and
/// contributes 0. A triangle of piece i is dropped where it lies in the interior of another
/// piece, or in the closed piece j < i (a point of ∂A lies on the boundary of the
/// lowest-numbered piece that contains it, where it is not dropped). Facets are split into
/// four by their edge midpoints, best upper bound first, until the largest upper bound is
/// within `tolerance` of the largest value found at a boundary point (the witness).

#include <cstddef>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "kaboum/geometry/convex.h"
#include "kaboum/geometry/mesh.h"
#include "kaboum/geometry/mesh_metrics.h"
#include "kaboum/geometry/mesh_winding.h"

namespace kaboum::geometry {

/// Options of HausdorffCertifier::Certify.
struct CertifyOptions {
  /// Absolute gap (metres) between the bound and the witness's value at which the search
  /// stops. 0 (default): 1e-3 × the input's bounding-box diagonal. Must be ≥ 0.
  double tolerance = 0.0;
  /// Budget (metres): a piece whose bound is at or below it is not tightened further once
  /// some boundary point is known to be farther than budget − tolerance, so
  /// `piece_bounds[i] > budget` only for pieces that reach within `tolerance` of their
  /// bound. Default +infinity: only the overall bound is tight.
  double budget = std::numeric_limits<double>::infinity();
  /// Cap on distance evaluations (0 = none). When reached, the bound stays valid (the
  /// largest remaining upper bound), only looser.
  std::size_t max_evaluations = 20'000'000;
  /// Decide, do not measure: a piece stops as soon as all of its upper bounds are at or
  /// below `budget` (then `piece_bounds[i] ≤ budget`, not tightened further) or some
  /// boundary point of it is at `budget − tolerance` or farther (then `piece_bounds[i] >
  /// budget`, a valid but loose bound). A piece within `tolerance` under the budget may be
  /// judged over it. Needs a finite budget. Default false.
  bool decide = false;
  /// (pieces only) Which pieces' surfaces are bounded; the others only cover (a point of
  /// a bounded piece inside them is not on ∂A) and get piece_bounds 0. Empty (default):
  /// every piece. Otherwise one entry per piece.
  std::vector<bool> bounded;
};

/// The result of one certification.
struct HausdorffCertificate {
  /// Upper bound of d(A → M) in metres (+infinity only for an A with no facet).
  double certified_hausdorff = 0.0;
  /// f(witness), a lower bound of d(A → M): the true value lies in
  /// [lower_bound, certified_hausdorff].
  double lower_bound = 0.0;
  /// A point of ∂A at distance lower_bound from M (the first facet vertex when A is within
  /// the input everywhere).
  Eigen::Vector3d witness = Eigen::Vector3d::Zero();
  /// The piece that holds the witness (0 for a bounding mesh).
  std::size_t witness_piece = 0;
  /// Per piece, an upper bound of f over the piece's part of ∂A (one entry for a mesh).
  std::vector<double> piece_bounds;
  bool input_closed = false;  ///< M is a 2-cycle (its inside counts 0)
  std::size_t evaluations = 0;  ///< distance evaluations (facet points)
  double seconds = 0.0;  ///< thread CPU time of the certification
};

/// Certifies approximations of one input mesh M. Builds a distance tree (AABB) and the
/// winding-number ray tree of M once; immutable afterwards, Certify is thread safe.
/// Build O(n log n); a certification costs O(log n) per evaluation, a few evaluations per
/// facet on a bound well within its budget, more around the witness. Copies the mesh.
class HausdorffCertifier {
 public:
  /// Throws InvalidArgument for a mesh without triangles or with out-of-range indices.
  explicit HausdorffCertifier(const TriangleMesh& input);

  /// Certifies a union of convex pieces (each piece's facets from its `faces`, or from its
  /// vertices' hull when it has none). Throws InvalidArgument for a negative tolerance.
  HausdorffCertificate Certify(const ConvexSet& pieces, const CertifyOptions& options = {}) const;
  /// Certifies a bounding mesh (its surface is ∂A).
  HausdorffCertificate Certify(const TriangleMesh& approximation,
                               const CertifyOptions& options = {}) const;

  /// f(point): 0 inside a closed input, else the distance to its surface (metres). When
  /// the inside test is not exact (every ray grazes), the distance to the surface.
  double DistanceToSolid(const Eigen::Vector3d& point) const;

  bool input_closed() const { return winding_.closed(); }
  double diagonal() const { return diagonal_; }

 private:
  struct Facets;
  HausdorffCertificate Run(const Facets& facets, std::size_t pieces,
                           const CertifyOptions& options) const;
  MeshDistanceQuery distance_;
  FastWindingNumber winding_;
  double diagonal_ = 0.0;
  double slack_ = 0.0;  // rounding allowance added to every upper bound
};

}  // namespace kaboum::geometry
