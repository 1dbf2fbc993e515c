#pragma once
/// @file
/// Bounded geometric predicates on convex bodies (paper §4.2–4.3) and the exact baseline.
///
/// A `ConvexBody` is conv(points) ⊕ Ball(radius): a bounding polytope of a primitive, a
/// swept piece (the hull of one primitive's bounding polytope at two consecutive path
/// samples), or either of them ε-enlarged (radius += ε). `BodiesIntersect` runs GJK
/// (libccd) on their support functions. Cylinders are enclosed by circumscribed 16-gon
/// prisms, so bodies only ever over-approximate the exact shape: a "free" answer is never
/// wrong, a "collides" answer may be conservative within ε plus the prism slack.
///
/// `ExactShapesCollide` is the exact oracle on the original primitives (FCL), used for
/// dense-replay validation and for the exact-predicate variant of benchmarks.
/// Thread safety: all functions are pure.

#include <vector>

#include <Eigen/Core>

#include "kaboum/tamp/scene.h"

namespace kaboum::tamp {

/// conv(points) ⊕ Ball(radius), world frame (m).
struct ConvexBody {
  std::vector<Eigen::Vector3d> points;
  double radius = 0;
  Eigen::Vector3d aabb_min = Eigen::Vector3d::Zero();  ///< includes radius
  Eigen::Vector3d aabb_max = Eigen::Vector3d::Zero();
  /// Recomputes the AABB from points and radius.
  void UpdateBounds();
};

/// A body enclosing `shape` placed at X_WS.
ConvexBody BoundingBody(const Shape& shape, const Pose& X_WS);
/// The hull of a and b (both bodies' points, the larger radius) plus `enlarge` (m, ≥ 0).
ConvexBody HullOf(const ConvexBody& a, const ConvexBody& b, double enlarge);
/// True if the bodies intersect (AABB test first, then GJK).
bool BodiesIntersect(const ConvexBody& a, const ConvexBody& b);

/// Exact collision (FCL) between two primitives at world poses; touching counts.
bool ExactShapesCollide(const Shape& a, const Pose& X_WA, const Shape& b, const Pose& X_WB);

/// True if `inner` (a primitive at X_WI) lies in the region box shrunk by `trim` (m) on every
/// side (ε-trimmed inclusion: never a false "inside"). Uses the bounding body's points.
bool InsideRegion(const Shape& inner, const Pose& X_WI, const RegionSpec& region, double trim);

}  // namespace kaboum::tamp
