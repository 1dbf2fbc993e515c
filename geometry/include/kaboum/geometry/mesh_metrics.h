#pragma once
/// @file
/// Measuring approximations independently of the algorithms that build them: closest-point
/// distances (AABB tree), dense surface sampling, one-sided Hausdorff distances and the
/// enclosure check "how many input vertices lie outside the approximation" with the
/// winding-number definition of inside (containment.h).

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "kaboum/geometry/convex.h"
#include "kaboum/geometry/mesh.h"

namespace kaboum::geometry {

/// Closest-point queries on a triangle mesh (median-split AABB tree, branch and bound).
/// Immutable after construction; queries are thread safe. Build O(n log n), query
/// O(log n) typical. Copies the mesh.
class MeshDistanceQuery {
 public:
  explicit MeshDistanceQuery(TriangleMesh mesh);
  /// Distance from `point` to the surface (metres). Infinity for an empty mesh.
  double Distance(const Eigen::Vector3d& point) const;
  /// Distance(point), and in `*triangle` the index of a closest triangle (unchanged for an
  /// empty mesh).
  double Distance(const Eigen::Vector3d& point, std::uint32_t* triangle) const;
  /// Whether Distance(point) <= bound, decided exactly as that comparison would, but
  /// usually much cheaper: boxes farther than bound are skipped and the search stops at the
  /// first triangle within bound. False for an empty mesh.
  bool WithinDistance(const Eigen::Vector3d& point, double bound) const;
  const TriangleMesh& mesh() const { return mesh_; }

 private:
  struct Node {
    Eigen::Vector3d lo, hi;
    std::uint32_t first, count;  // leaf: triangle range in order_; inner: count = 0
    std::uint32_t left, right;
  };
  std::uint32_t Build(std::uint32_t first, std::uint32_t count, int depth);
  TriangleMesh mesh_;
  std::vector<std::uint32_t> order_;
  std::vector<Node> nodes_;
};

/// The diagonal of the axis-aligned bounding box of `points` (metres; 0 when empty): the
/// scale every relative tolerance and ε share of the geometry module is taken of.
double BoundingBoxDiagonal(const std::vector<Eigen::Vector3d>& points);
/// BoundingBoxDiagonal of the mesh's vertices.
inline double BoundingBoxDiagonal(const TriangleMesh& mesh) {
  return BoundingBoxDiagonal(mesh.vertices);
}

/// `count` points on the surface, area-weighted, from a seeded generator, plus every
/// vertex. Deterministic for a given seed.
std::vector<Eigen::Vector3d> SampleSurface(const TriangleMesh& mesh, std::size_t count,
                                           std::uint32_t seed = 1);

/// Options of MeasureApproximation.
struct MeasureOptions {
  /// Surface samples of the approximation for the Hausdorff distance. Default 20000.
  std::size_t samples = 20000;
  std::uint32_t seed = 1;
  /// An input vertex within this fraction of the input's bounding-box diagonal of the
  /// approximation's surface counts as enclosed. Default 1e-9 (the acceptance tolerance).
  double tolerance = 1e-9;
  /// Test at most this many input vertices (evenly strided); 0 = all.
  std::size_t max_vertices = 0;
};

/// Enclosure and precision of an approximation of `input`.
struct ApproximationReport {
  std::size_t vertices_tested = 0;
  /// Input vertices outside the approximation (every one counts, wherever it is).
  std::size_t vertices_outside = 0;
  /// Of vertices_outside, those where the input's own winding number is ≤ 0 (inverted or
  /// self-intersecting input regions): a diagnostic, they are included in vertices_outside.
  std::size_t vertices_outside_inverted = 0;
  double max_outside_distance = 0;   ///< how far the worst of them is (metres)
  /// One-sided Hausdorff from the approximation's surface to the input solid: samples
  /// inside the input (w ≥ ½) count 0, others their distance to the input surface.
  double hausdorff = 0;
  std::size_t samples = 0;
  double diagonal = 0;               ///< input bounding-box diagonal
};

/// Measures a mesh approximation (e.g. a bounding mesh). Brute-force winding numbers of
/// `approx` at the input vertices: O(V_in · T_approx).
ApproximationReport MeasureApproximation(const TriangleMesh& input, const TriangleMesh& approx,
                                         const MeasureOptions& options = {});

/// Measures a convex-set approximation: an input vertex is enclosed when some piece
/// contains it within the tolerance (plane test); samples on piece surfaces that lie inside
/// another piece are skipped (they are not on the union's surface).
ApproximationReport MeasureApproximation(const TriangleMesh& input, const ConvexSet& approx,
                                         const MeasureOptions& options = {});

}  // namespace kaboum::geometry
