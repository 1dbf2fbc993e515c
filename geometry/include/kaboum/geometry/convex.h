#pragma once
/// @file
/// Convex polytopes: the one shape every bounded predicate works on. A bounding convex
/// decomposition, an ε-enlarged or ε-trimmed set, and each piece of a swept volume are
/// all `ConvexPolytope`s (or sets of them).

#include <vector>

#include <Eigen/Core>

namespace kaboum::geometry {

/// A bounded convex polytope given both ways: its vertices (V) and its facet planes (H).
/// Plane i is (n_i, d_i) with unit outward normal n_i: points x inside satisfy
/// n_i·x + d_i ≤ 0. Invariants (established by the functions that build one): every vertex
/// satisfies every plane to within 1e-9 · bounding-box diagonal, and conv(vertices) is the
/// H-polytope. `faces` optionally lists each facet's vertex indices counter-clockwise seen
/// from outside (for export and drawing; empty when not computed).
struct ConvexPolytope {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector4d> planes;
  std::vector<std::vector<int>> faces;

  std::size_t num_vertices() const { return vertices.size(); }
  std::size_t num_planes() const { return planes.size(); }
};

/// A union of convex polytopes (a bounding convex decomposition of one rigid body).
using ConvexSet = std::vector<ConvexPolytope>;

}  // namespace kaboum::geometry
