#pragma once
/// @file
/// Hierarchical winding numbers (Barill et al. 2018, "Fast winding numbers for soups and
/// clouds"): a bounding-volume tree over the triangles whose far clusters are replaced by
/// their area-weighted normal dipole, near triangles by exact solid angles. Used to find
/// the parts of a mesh whose back side is not inside the mesh's own solid (inverted flaps,
/// folds, open sheets; see bounding_mesh.h), where brute force (containment.h) would cost
/// O(triangles²).

#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "kaboum/geometry/mesh.h"

namespace kaboum::geometry {

/// Approximate generalised winding numbers of one mesh. Immutable after construction;
/// queries are thread safe. Build O(n log n), query O(log n) typical.
class FastWindingNumber {
 public:
  /// `beta` is the far-field ratio: a cluster is approximated when the query point is more
  /// than beta times the cluster's radius from its centre. Larger is more accurate
  /// (absolute error ~ (1/beta)² · the cluster's solid angle). Default 2 (max error 0.04 on the UR5
  /// links, 0.02 at 2.5, 0.09 at 1.5). Range ≥ 1.
  /// Throws InvalidArgument for beta < 1 or out-of-range indices. Copies the mesh.
  explicit FastWindingNumber(TriangleMesh mesh, double beta = 2.0);

  /// w(point), skipping triangle `skip` (use it to evaluate the two sides of a triangle at
  /// a point on it: w_back = value + ½, w_front = value − ½ for an outward triangle).
  double Evaluate(const Eigen::Vector3d& point,
                  std::uint32_t skip = std::numeric_limits<std::uint32_t>::max()) const;

  /// Per triangle: the winding number just behind its centroid (on the side its normal
  /// points away from), w_back(t) = w_{mesh − t}(centroid) + ½. 1 for every triangle of a
  /// closed, embedded, outward mesh; ≤ 0 behind inverted flaps; in (0, 1) for open sheets.
  /// When the mesh is a 2-cycle (every edge used as often in each direction: closed, any
  /// self-intersections) w is an integer off the surface and is counted exactly with a ray
  /// from the centroid (signed crossings; rays grazing an edge or starting on a coincident
  /// triangle are retried in other directions, then fall back to Evaluate); otherwise the
  /// hierarchical value. Degenerate triangles get +infinity (they have no side).
  /// O(n log n).
  std::vector<double> BackSideWindingNumbers() const;

  /// Whether the mesh is a 2-cycle (see BackSideWindingNumbers).
  bool closed() const { return closed_; }

 private:
  struct Node {
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // area-weighted centroid
    Eigen::Vector3d dipole = Eigen::Vector3d::Zero();  // Σ ½ (b − a) × (c − a)
    double radius = 0.0;  // max distance from centre to a cluster vertex
    Eigen::Vector3d lo = Eigen::Vector3d::Zero();  // bounds of the cluster's vertices
    Eigen::Vector3d hi = Eigen::Vector3d::Zero();
    std::uint32_t first = 0, count = 0;  // leaf: triangle range in order_; inner: count = 0
    std::uint32_t left = 0, right = 0;
  };
  std::uint32_t Build(std::uint32_t first, std::uint32_t count);
  // Signed crossings of the ray origin + s·dir, s > 0 (triangle `skip` ignored); false if
  // the ray grazes an edge, a vertex or a coplanar triangle (the count is unreliable).
  bool RayCrossings(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                    std::uint32_t skip, int* count) const;
  bool closed_ = false;
  double diagonal_ = 0.0;
  TriangleMesh mesh_;
  double beta_;
  std::vector<std::uint32_t> order_;
  std::vector<Eigen::Vector3d> centroids_;
  std::vector<Eigen::Vector3d> dipoles_;  // per triangle: ½ (b − a) × (c − a)
  std::vector<double> radius2_;           // per triangle: squared circumradius about centroid
  std::vector<Node> nodes_;
};

}  // namespace kaboum::geometry
