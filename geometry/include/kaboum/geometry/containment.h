#pragma once
/// @file
/// Point containment, the definition of "inside" used by every mesh algorithm: a point x
/// is inside a triangle mesh iff its generalised winding number w(x) ≥ ½ (Jacobson et al.
/// 2013). w is the signed solid angle of the triangles seen from x over 4π: exactly 1
/// inside and 0 outside a closed, outward-oriented mesh, a smooth harmonic extension for
/// open meshes (holes), 2 where two solids overlap, 0 across a double-sided sheet.

#include <vector>

#include <Eigen/Core>

#include "kaboum/geometry/convex.h"
#include "kaboum/geometry/mesh.h"

namespace kaboum::geometry {

/// Signed solid angle (steradians, in [-2π, 2π]) of triangle (a, b, c) seen from `point`:
/// positive when the point is behind the triangle (on the side opposite to (b−a)×(c−a)).
/// Van Oosterom–Strackee formula; 0 when the point is on the triangle's plane.
double TriangleSolidAngle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                          const Eigen::Vector3d& c, const Eigen::Vector3d& point);

/// Exact generalised winding number of `mesh` at `point` (O(triangles), double precision,
/// Van Oosterom–Strackee solid angles). Points on the surface get an intermediate value.
double WindingNumber(const TriangleMesh& mesh, const Eigen::Vector3d& point);

/// w(point) ≥ ½.
bool InsideMesh(const TriangleMesh& mesh, const Eigen::Vector3d& point);

/// Euclidean distance from `point` to the closest point of `mesh`'s surface (O(triangles)).
double DistanceToMeshBruteForce(const TriangleMesh& mesh, const Eigen::Vector3d& point);

/// Closest point on triangle (a, b, c) to p (Ericson's region test).
Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c);

/// Whether `point` lies in some piece of `pieces` (all planes within `tolerance`, metres).
bool InsideConvexSet(const ConvexSet& pieces, const Eigen::Vector3d& point,
                     double tolerance = 0.0);

}  // namespace kaboum::geometry
