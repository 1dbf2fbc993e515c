#pragma once
/// @file
/// GJK (Gilbert–Johnson–Keerthi) on convex shapes given by their vertices: a boolean
/// "within margin" test and a distance query, both with a certified answer. Every result
/// carries a lower bound on the true distance (from the support-plane separation) and an
/// upper bound (the distance of the current closest simplex point): "free" is reported only
/// when the lower bound exceeds the margin, so round-off or an iteration cap can only make
/// the answer conservative ("collision"), never miss one.
///
/// The ε-enlargement of the paper is a margin: shape ⊕ ball(r) is tested exactly by
/// comparing distances against r, no enlarged polytope is built. A shape may also be
/// *swept*: the convex hull of its vertices at two poses (paper Eq. 4), whose support
/// function is the maximum of the two poses' supports.

#include <Eigen/Core>

#include "kaboum/geometry/convex.h"
#include "kaboum/geometry/pose.h"

namespace kaboum::geometry {

/// A non-owning view of a convex polytope's vertices placed in the world, optionally swept
/// between two poses, optionally grown by a ball of radius `margin` (m).
struct ConvexShape {
  const Eigen::Vector3d* vertices = nullptr;  ///< local frame; not owned
  int num_vertices = 0;
  Eigen::Matrix3d R0 = Eigen::Matrix3d::Identity();  ///< rotation of pose 0 (X_W0)
  Eigen::Vector3d t0 = Eigen::Vector3d::Zero();      ///< translation of pose 0
  bool swept = false;  ///< if true the shape is conv(X_W0·V ∪ X_W1·V)
  Eigen::Matrix3d R1 = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t1 = Eigen::Vector3d::Zero();
  double margin = 0.0;  ///< radius of the ball added to the shape (m, ≥ 0)
};

/// A shape for `polytope` placed at X_WP. The view borrows the polytope's vertices.
ConvexShape MakeShape(const ConvexPolytope& polytope, const Pose& X_WP, double margin = 0.0);
/// The hull of `polytope` at X_W0 and X_W1 (a swept piece).
ConvexShape MakeSweptShape(const ConvexPolytope& polytope, const Pose& X_W0, const Pose& X_W1,
                           double margin = 0.0);

/// The point of the shape (without its margin) farthest along direction `d` (world).
/// O(num_vertices), twice that for a swept shape.
Eigen::Vector3d Support(const ConvexShape& shape, const Eigen::Vector3d& d);

/// Options shared by the GJK queries.
struct GjkOptions {
  /// Extra separation (m) counted as contact, on top of both shapes' margins. Default 0.
  double margin = 0.0;
  /// Iteration cap; hitting it yields a conservative answer. Default 64.
  int max_iterations = 64;
  /// Relative gap ‖v‖² − v·w ≤ tolerance·‖v‖² at which the distance is accepted. Default 1e-12.
  double tolerance = 1e-12;
};

/// Outcome of a GJK query. Distances exclude the margins (they are between the bare shapes).
struct GjkResult {
  /// distance ≤ total margin (shapes' margins + options.margin) is possible: contact.
  bool collide = false;
  /// Certified lower bound on the distance between the bare shapes (0 when overlapping).
  double distance_lower = 0.0;
  /// Upper bound on that distance (the closest simplex point found; 0 when overlapping).
  double distance_upper = 0.0;
  int iterations = 0;
};

/// Whether the shapes come within the total margin. Stops as soon as either a separating
/// support plane farther than the margin or a closest point nearer than it is found.
/// Thread safe; no allocation.
GjkResult GjkCollide(const ConvexShape& a, const ConvexShape& b, const GjkOptions& options = {});

/// The distance between the bare shapes (runs to convergence; `collide` also set).
GjkResult GjkDistance(const ConvexShape& a, const ConvexShape& b, const GjkOptions& options = {});

/// Baseline for tests and benchmarks: libccd's GJK intersection test (ccdGJKIntersect) on
/// the same support functions, margins ignored. Returns true on intersection.
bool LibccdCollide(const ConvexShape& a, const ConvexShape& b);

}  // namespace kaboum::geometry
